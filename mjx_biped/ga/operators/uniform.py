"""Uniform crossover: each gene (and its step multiplier) from parent a or b with probability 1/2."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.ga.operators import crossover


@crossover("uniform")
def uniform(key: jax.Array, a, b, sa, sb, params) -> tuple[jnp.ndarray, jnp.ndarray]:
    from_a = jax.random.bernoulli(key, 0.5, a.shape)
    return jnp.where(from_a, a, b), jnp.where(from_a, sa, sb)
