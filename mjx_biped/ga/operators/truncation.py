"""Truncation selection: parents drawn uniformly from the best `ga.truncation_fraction` of the pool."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.operators import selection
from mjx_biped.ga.ranking import ranking


@selection("truncation")
def truncation(key: jax.Array, fitness: jnp.ndarray, n: int, structure) -> jnp.ndarray:
    """n parent indices drawn uniformly from the best `structure.truncation_count` (ties at the cut: random)."""
    top = structure.truncation_count
    k_rank, k_draw = jax.random.split(key)
    best = ranking(fitness, k_rank)[:top]
    return best[jax.random.randint(k_draw, (n,), 0, top)]
