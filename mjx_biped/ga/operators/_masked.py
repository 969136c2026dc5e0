"""What the per-gene mutations share: with probability `ga.mutation_rate` a gene takes a step drawn by
`sample(key, shape, dtype)`, scaled by the child's step multiplier, the gene's scale and `ga.mutation_scale`."""

from __future__ import annotations

from collections.abc import Callable

import jax
import jax.numpy as jnp


def masked_step(key: jax.Array, x: jnp.ndarray, sigma: jnp.ndarray, scale: jnp.ndarray, params,
                sample: Callable) -> jnp.ndarray:  # fmt: skip
    k_which, k_step = jax.random.split(key)
    which = jax.random.bernoulli(k_which, params.mutation_rate, x.shape)
    step = sample(k_step, x.shape, x.dtype) * sigma * (params.mutation_scale * scale)
    return x + jnp.where(which, step, 0.0)
