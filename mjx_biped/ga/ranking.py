"""Ranking an evaluated pool, ties broken at random.

Fitness is ranked with NaN as -inf, so a non-finite individual is never preferred over a
finite one. Equal fitness is ordered by a seeded random permutation, not by index: the
elites sit at the front of the pool, and index order would let them win every tie.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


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
