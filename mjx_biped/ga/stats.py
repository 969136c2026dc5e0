"""One generation's statistics: fitness, the champion, diversity, genes on a bound."""

from __future__ import annotations

import jax.numpy as jnp

from mjx_biped.struct import pytree


@pytree
class GenerationStats:
    """One generation's pool statistics and its champion, as `tell` gives them (stacked over a scan)."""

    generation: jnp.ndarray  # int32, 0 = the initial population
    best: jnp.ndarray  # max fitness of the pool (-inf if none finite)
    mean: jnp.ndarray  # mean / std over the pool's finite fitness values (NaN if none)
    std: jnp.ndarray
    invalid: jnp.ndarray  # int32: evaluated individuals with non-finite fitness
    best_ever: jnp.ndarray  # the hall of fame's best fitness after it (with host_hall_of_fame: as it came in)
    sigma_mean: jnp.ndarray  # mean self-adaptive step multiplier of the pool
    diversity: jnp.ndarray  # mean over genes of the pool's spread (sd) as a fraction of the gene's range
    on_bound: jnp.ndarray  # share of the pool's genes (individual x gene) sitting on a bound
    evaluated: jnp.ndarray  # int32: genomes evaluated this generation (elites are not)
    champion: jnp.ndarray  # (G,) the generation's best genome
    champion_index: jnp.ndarray  # int32: its index in the pool (elites first, then the children told)
    elite_index: jnp.ndarray  # (E,) int32: the pool indices kept as the next elites, best first


def tree_sum(x: jnp.ndarray, axis: int = 0) -> jnp.ndarray:
    """Sum along `axis` in a fixed pairwise order (zero-padded to a power of two, halves added
    elementwise), whatever the devices the axis is split over: a population sharded over 4 devices
    gets the very bits of one device's sum (XLA would add each device's part, then the parts)."""
    x = jnp.moveaxis(x, axis, 0)
    n = 1 << max(x.shape[0] - 1, 0).bit_length()
    x = jnp.concatenate([x, jnp.zeros((n - x.shape[0], *x.shape[1:]), x.dtype)]) if n > x.shape[0] else x
    while x.shape[0] > 1:
        half = x.shape[0] // 2
        x = x[:half] + x[half:]
    return x[0]


def finite_mean_std(x: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """Mean and sd over the finite values (NaN when none is); `tree_sum`s, so the same bits on any devices."""
    ok = jnp.isfinite(x)
    n = jnp.sum(ok)  # integers: exact in any order
    safe = jnp.where(ok, x, 0.0)
    mean = tree_sum(safe) / jnp.maximum(n, 1)
    var = tree_sum(jnp.where(ok, (x - mean) ** 2, 0.0)) / jnp.maximum(n, 1)
    nan = jnp.float32(jnp.nan)
    return jnp.where(n > 0, mean, nan), jnp.where(n > 0, jnp.sqrt(var), nan)


def diversity(pool: jnp.ndarray, lower: jnp.ndarray, upper: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """(spread, share on a bound) of an (N, G) pool: the per-gene sd over the pool as a fraction of
    the gene's range, averaged over genes (a uniform random pool: 1/sqrt(12) = 0.29), and the
    share of genes equal to their lower or upper bound. Genes with no range are left out."""
    width = upper - lower
    free = width > 0
    mean = tree_sum(pool) / pool.shape[0]
    sd = jnp.sqrt(tree_sum((pool - mean) ** 2) / pool.shape[0])
    spread = sd / jnp.where(free, width, 1.0)
    n_free = jnp.maximum(jnp.sum(free), 1)
    on = ((pool == lower) | (pool == upper)) & free
    return tree_sum(jnp.where(free, spread, 0.0)) / n_free, jnp.sum(on) / (n_free * pool.shape[0])
