"""Cauchy mutation (evolutionary programming's heavy-tailed step, Yao & Liu 1999): as Gaussian, but each
step is Cauchy-distributed with scale sigma x scale x `ga.mutation_scale` (median |step| that scale), so
most steps are small and a few jump far: a population stuck on a plateau still tries distant genomes."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.operators import mutation


@mutation("cauchy")
def cauchy(key: jax.Array, x: jnp.ndarray, sigma: jnp.ndarray, scale: jnp.ndarray, params) -> jnp.ndarray:
    k_which, k_step = jax.random.split(key)
    which = jax.random.bernoulli(k_which, params.mutation_rate, x.shape)
    step = jax.random.cauchy(k_step, x.shape, x.dtype) * sigma * (params.mutation_scale * scale)
    return x + jnp.where(which, step, 0.0)
