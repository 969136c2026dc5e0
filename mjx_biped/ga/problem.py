"""The biped problem for the GA: decode each genome, score it in MJX under every scenario.

The evaluation context is `(biped, scenarios)`, passed into the jitted generation as
arguments, so the GA scores with the same program shape as `evaluate.score_jit`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from genomes.base import Encoder
from mjx_biped.disturbance import Push
from mjx_biped.episode import Metrics
from mjx_biped.evaluate import Objective, score
from mjx_biped.ga.engine import EvaluateFn
from mjx_biped.model import Biped


def biped_evaluate(encoder: Encoder, objective: Objective) -> EvaluateFn:
    """evaluate((biped, scenarios), genomes) -> (fitness (N,), terms, metrics (N, E))."""
    decode = jax.vmap(encoder.decode)

    def evaluate(context: tuple[Biped, Push], genomes: jnp.ndarray) -> tuple[jnp.ndarray, dict, Metrics]:
        biped, scenarios = context
        return score(biped, decode(genomes), scenarios, objective)

    return evaluate
