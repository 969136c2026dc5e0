"""Gaussian mutation: each gene, with probability `ga.mutation_rate`, plus N(0, (sigma x scale x
`ga.mutation_scale`)^2), sigma the child's step multiplier and scale the gene's mutation scale."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.operators import mutation
from mjx_biped.ga.operators._masked import masked_step


@mutation("gaussian")
def gaussian(key: jax.Array, x: jnp.ndarray, sigma: jnp.ndarray, scale: jnp.ndarray, params) -> jnp.ndarray:
    return masked_step(key, x, sigma, scale, params, jax.random.normal)
