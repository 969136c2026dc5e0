"""Cauchy mutation (evolutionary programming's heavy-tailed step, Yao & Liu 1999): as Gaussian, but each
step is Cauchy-distributed with scale sigma x scale x `ga.mutation_scale` (median |step| that scale), so
most steps are small and a few jump far: a population stuck on a plateau still tries distant genomes."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.operators import mutation
from mjx_biped.ga.operators._masked import masked_step


@mutation("cauchy")
def cauchy(key: jax.Array, x: jnp.ndarray, sigma: jnp.ndarray, scale: jnp.ndarray, params) -> jnp.ndarray:
    return masked_step(key, x, sigma, scale, params, jax.random.cauchy)
