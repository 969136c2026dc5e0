"""Tournament selection: each parent the best of `ga.tournament_size` individuals drawn with replacement."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.operators import selection
from mjx_biped.ga.ranking import rankable


@selection("tournament")
def tournament(key: jax.Array, fitness: jnp.ndarray, n: int, structure) -> jnp.ndarray:
    """n parent indices (ties: the first drawn, which is a random one)."""
    f = rankable(fitness)
    entrants = jax.random.randint(key, (n, structure.tournament_size), 0, f.shape[0])
    winner = jnp.argmax(f[entrants], axis=1)
    return jnp.take_along_axis(entrants, winner[:, None], axis=1)[:, 0]
