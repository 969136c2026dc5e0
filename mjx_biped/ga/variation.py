"""Making children: crossover and mutation (registered operators), self-adaptation, bounds.

All functions are pure JAX over (M, G) batches of parents; kinds come from the static
`Structure`, rates from the traced `Params`. Step sizes are per gene: `scale` (G,) is the
per-gene mutation scale; the optional per-child multipliers `sigma` (M, G) evolve by the
log-normal self-adaptation rule of evolution strategies (Schwefel):
s' = s exp(tau_common n + tau_gene n_i).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga import operators


def crossover(
    key: jax.Array,
    a: jnp.ndarray,
    b: jnp.ndarray,
    sa: jnp.ndarray,
    sb: jnp.ndarray,
    structure,
    params,
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """(children, their step multipliers): by the structure's registered crossover (`ga.operators`) with
    probability crossover_rate, else a copy of a ("none": always a copy)."""
    if structure.crossover == "none":
        return a, sa
    k_do, k_x = jax.random.split(key)
    do = jax.random.bernoulli(k_do, params.crossover_rate, a.shape[:1])[:, None]
    child, s = operators.crossovers()[structure.crossover](k_x, a, b, sa, sb, params)
    return jnp.where(do, child, a), jnp.where(do, s, sa)


def adapt(key: jax.Array, sigma: jnp.ndarray, structure, params) -> jnp.ndarray:
    """Log-normal self-adaptation of step multipliers (M, G), kept within [sigma_min, sigma_max]."""
    if not structure.self_adaptive:
        return sigma
    k0, k1 = jax.random.split(key)
    common = jax.random.normal(k0, sigma.shape[:1] + (1,), sigma.dtype)
    each = jax.random.normal(k1, sigma.shape, sigma.dtype)
    step = jnp.exp(params.tau_common * common + params.tau_gene * each)
    return jnp.clip(sigma * step, params.sigma_min, params.sigma_max)


def mutate(key: jax.Array, x: jnp.ndarray, sigma: jnp.ndarray, scale: jnp.ndarray, structure, params) -> jnp.ndarray:
    """Children mutated by the structure's registered mutation (`ga.operators`; "gaussian": each gene, with
    probability mutation_rate, plus N(0, (sigma x scale x mutation_scale)^2))."""
    return operators.mutations()[structure.mutation](key, x, sigma, scale, params)


def enforce_bounds(x: jnp.ndarray, lower: jnp.ndarray, upper: jnp.ndarray, mode: str) -> jnp.ndarray:
    """Genes back within [lower, upper]: clipped, or reflected off the bounds (any overshoot).

    Reflection is periodic (x = upper + e -> upper - e, folding again past the other bound),
    then clipped against rounding; a gene whose bounds are equal is that bound.
    """
    if mode == "reflect":
        width = upper - lower
        safe = jnp.where(width > 0, width, 1.0)
        y = jnp.mod(x - lower, 2 * safe)
        y = jnp.where(y > safe, 2 * safe - y, y)
        inside = (x >= lower) & (x <= upper)  # untouched (x - lower + lower may round)
        x = jnp.where(inside, x, jnp.where(width > 0, lower + y, lower))
    return jnp.clip(x, lower, upper)
