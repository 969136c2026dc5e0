"""Parent selection on an evaluated pool: tournament and truncation, ties broken at random.

Fitness is ranked with NaN as -inf, so a non-finite individual is never preferred over a
finite one. Equal fitness is ordered by a seeded random permutation, not by index: the
elites sit at the front of the pool, and index order would let them win every tie.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.params import Structure


def rankable(fitness: jnp.ndarray) -> jnp.ndarray:
    """Fitness with NaN mapped to -inf (the worst)."""
    return jnp.where(jnp.isnan(fitness), -jnp.inf, fitness)


def ranking(fitness: jnp.ndarray, key: jax.Array | None = None) -> jnp.ndarray:
    """Indices best first, NaN and -inf last; ties in a random order drawn from `key`
    (in index order without one)."""
    f = rankable(fitness)
    if key is None:
        return jnp.argsort(-f, stable=True)
    perm = jax.random.permutation(key, f.shape[0])
    return perm[jnp.argsort(-f[perm], stable=True)]


def tournament(key: jax.Array, fitness: jnp.ndarray, n: int, size: int) -> jnp.ndarray:
    """n parent indices, each the best of `size` individuals drawn with replacement (ties: the
    first drawn, which is a random one)."""
    f = rankable(fitness)
    entrants = jax.random.randint(key, (n, size), 0, f.shape[0])
    winner = jnp.argmax(f[entrants], axis=1)
    return jnp.take_along_axis(entrants, winner[:, None], axis=1)[:, 0]


def truncation(key: jax.Array, fitness: jnp.ndarray, n: int, top: int) -> jnp.ndarray:
    """n parent indices drawn uniformly from the best `top` individuals (ties at the cut: random)."""
    k_rank, k_draw = jax.random.split(key)
    best = ranking(fitness, k_rank)[:top]
    return best[jax.random.randint(k_draw, (n,), 0, top)]


def select(key: jax.Array, fitness: jnp.ndarray, n: int, structure: Structure) -> jnp.ndarray:
    """n parent indices by the structure's selection."""
    if structure.selection == "tournament":
        return tournament(key, fitness, n, structure.tournament_size)
    return truncation(key, fitness, n, structure.truncation_count)
