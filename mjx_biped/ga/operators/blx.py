"""BLX-alpha crossover: each gene uniform in [min - alpha d, max + alpha d], d = |a - b|; the child's step
multiplier is the geometric mean of its parents'."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.operators import crossover


@crossover("blx")
def blx(key: jax.Array, a, b, sa, sb, params) -> tuple[jnp.ndarray, jnp.ndarray]:
    lo, hi = jnp.minimum(a, b), jnp.maximum(a, b)
    d = hi - lo
    u = jax.random.uniform(key, a.shape, a.dtype)
    alpha = params.blx_alpha
    return lo - alpha * d + u * (1 + 2 * alpha) * d, jnp.sqrt(sa * sb)
