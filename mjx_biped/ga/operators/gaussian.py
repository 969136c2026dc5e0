"""Gaussian mutation: each gene, with probability `ga.mutation_rate`, plus N(0, (sigma x scale x
`ga.mutation_scale`)^2), sigma the child's step multiplier and scale the gene's mutation scale."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.operators import mutation


@mutation("gaussian")
def gaussian(key: jax.Array, x: jnp.ndarray, sigma: jnp.ndarray, scale: jnp.ndarray, params) -> jnp.ndarray:
    k_which, k_step = jax.random.split(key)
    which = jax.random.bernoulli(k_which, params.mutation_rate, x.shape)
    step = jax.random.normal(k_step, x.shape, x.dtype) * sigma * (params.mutation_scale * scale)
    return x + jnp.where(which, step, 0.0)
