"""Parent selection on an evaluated population: tournament and truncation.

Fitness is ranked with NaN as -inf, so a non-finite individual is never preferred over
a finite one; ties go to the lower index (deterministic).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.options import GAOptions


def rankable(fitness: jnp.ndarray) -> jnp.ndarray:
    """Fitness with NaN mapped to -inf (the worst)."""
    return jnp.where(jnp.isnan(fitness), -jnp.inf, fitness)


def ranking(fitness: jnp.ndarray) -> jnp.ndarray:
    """Indices best first; NaN and -inf last, ties in index order."""
    return jnp.argsort(-rankable(fitness), stable=True)


def tournament(key: jax.Array, fitness: jnp.ndarray, n: int, size: int) -> jnp.ndarray:
    """n parent indices, each the best of `size` individuals drawn with replacement."""
    f = rankable(fitness)
    entrants = jax.random.randint(key, (n, size), 0, f.shape[0])
    winner = jnp.argmax(f[entrants], axis=1)  # first of equals
    return jnp.take_along_axis(entrants, winner[:, None], axis=1)[:, 0]


def truncation(key: jax.Array, fitness: jnp.ndarray, n: int, fraction: float) -> jnp.ndarray:
    """n parent indices drawn uniformly from the best round(fraction x N) individuals."""
    top = max(1, round(fraction * fitness.shape[0]))
    best = ranking(fitness)[:top]
    return best[jax.random.randint(key, (n,), 0, top)]


def select(key: jax.Array, fitness: jnp.ndarray, n: int, options: GAOptions) -> jnp.ndarray:
    """n parent indices by the configured selection."""
    if options.selection == "tournament":
        return tournament(key, fitness, n, options.tournament_size)
    return truncation(key, fitness, n, options.truncation_fraction)
