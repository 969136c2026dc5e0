"""Parent selection on an evaluated pool, by the structure's registered selection (`ga.operators`)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga import operators


def select(key: jax.Array, fitness: jnp.ndarray, n: int, structure) -> jnp.ndarray:
    """n parent indices into the pool, by `structure.selection`."""
    return operators.selections()[structure.selection](key, fitness, n, structure)
