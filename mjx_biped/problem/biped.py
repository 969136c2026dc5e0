"""The biped problem for the GA: decode each genome, score it in MJX under every scenario.

The GA engine is generic; this is what it evaluates. The evaluation context is
`(biped, scenarios, weights)`: the model's arrays, the push scenarios and the fitness
weights, passed into the jitted generation as traced arguments, so experiments that differ
only in their values (and a sweep over them) share one compiled program. What stays static
is `ProblemKey`: the encoder, the episode, the fitness by name, the aggregate.
"""

from __future__ import annotations

import copy
import dataclasses
import json

import jax
import jax.numpy as jnp

from genomes.base import Encoder
from mjx_biped.ga.engine import EvaluateFn
from mjx_biped.problem.evaluate import Objective, score, scored
from mjx_biped.sim.coords import STATE_NAMES
from mjx_biped.sim.disturbance import Push
from mjx_biped.sim.episode import Metrics
from mjx_biped.sim.episode_types import initial_metrics
from mjx_biped.sim.model import Biped

Context = tuple[Biped, Push, dict[str, jnp.ndarray]]


@dataclasses.dataclass(frozen=True)
class ProblemKey:
    """What the compiled evaluation depends on besides its traced context."""

    encoder: str
    encoder_options: str  # JSON, sorted keys
    episode: object  # EpisodeConfig
    fitness: str
    aggregate: str

    @classmethod
    def of(cls, encoder: str, encoder_options: dict, objective: Objective) -> ProblemKey:
        return cls(
            encoder,
            json.dumps(encoder_options, sort_keys=True),
            objective.episode,
            objective.fitness.name,
            objective.aggregate,
        )


def weights_of(objective: Objective) -> dict[str, jnp.ndarray]:
    """The objective's fitness weights as float32 scalars (the traced part of the fitness)."""
    return {k: jnp.float32(v) for k, v in objective.fitness.weights.items()}


def with_weights(objective: Objective, weights: dict) -> Objective:
    """The objective with its fitness weighting by `weights` (traced values inside a jit)."""
    fit = copy.copy(objective.fitness)  # Fitness.__call__ reads self.weights: a shallow copy carries them
    fit.weights = dict(weights)
    return dataclasses.replace(objective, fitness=fit)


def biped_evaluate(encoder: Encoder, objective: Objective) -> EvaluateFn:
    """evaluate((biped, scenarios, weights), genomes) -> (fitness (M,), terms, metrics (M, E))."""
    decode = jax.vmap(encoder.decode)

    def evaluate(context: Context, genomes: jnp.ndarray) -> tuple[jnp.ndarray, dict, Metrics]:
        biped, scenarios, weights = context
        return score(biped, decode(genomes), scenarios, with_weights(objective, weights))

    def output_shapes(context: Context, genomes: jnp.ndarray) -> tuple[jnp.ndarray, dict, Metrics]:
        """What `evaluate` returns, for `jax.eval_shape` only: the fitness of episodes' starting metrics,
        with no simulation traced (the engine sizes the elites' slots with it)."""
        _, scenarios, weights = context
        shape = (genomes.shape[0], scenarios.force.shape[0])
        start = initial_metrics(jnp.bool_(True), objective.episode.duration, jnp.zeros(2), jnp.zeros(len(STATE_NAMES)))
        metrics = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, shape + jnp.shape(a)), start)
        return (*scored(metrics, with_weights(objective, weights)), metrics)

    evaluate.output_shapes = output_shapes
    return evaluate
