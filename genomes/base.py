"""The encoder contract and the registry of encoders by name.

An encoder owns a controller space: its genome size, gene names, bounds, initial
distribution, and a pure-JAX `decode` (vmappable) from a flat genome to a `Controller`.
Modules register themselves with `@register("name")`; `get(name, **options)` builds one.
"""

from __future__ import annotations

import abc

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.errors import ConfigError
from mjx_biped.registry import Registry
from mjx_biped.sim.controllers import Controller

_REGISTRY = Registry("genomes", "encoder", "genome.encoder")  # every module of the package but this one
REGISTRY = _REGISTRY.classes  # name -> class, filled as the modules are imported
register = _REGISTRY.register
_load_all = _REGISTRY.load_all


def get(name: str, **options) -> Encoder:
    """The encoder `name` built with its options; unknown names list the valid ones."""
    cls = _REGISTRY.lookup(name)
    try:
        return cls(**options)
    except ConfigError:  # an option check's own error: it names the option
        raise
    except (TypeError, ValueError) as e:  # an unknown option name, or a value no option check caught
        raise ConfigError(f"genome.options: {e}") from None


class Encoder(abc.ABC):
    """A controller space as a flat genome of `size` floats within [lower, upper]."""

    name: str = ""

    @property
    @abc.abstractmethod
    def gene_names(self) -> tuple[str, ...]: ...

    @property
    def size(self) -> int:
        return len(self.gene_names)

    @property
    @abc.abstractmethod
    def lower(self) -> np.ndarray: ...

    @property
    @abc.abstractmethod
    def upper(self) -> np.ndarray: ...

    @abc.abstractmethod
    def decode(self, genome: jnp.ndarray) -> Controller:
        """Pure JAX, vmappable: genome (size,) -> one controller (static structure)."""

    @abc.abstractmethod
    def encode(self, controller: Controller) -> np.ndarray:
        """Host-side inverse of `decode` for controllers of this space (clipped to bounds)."""

    def clip(self, genomes: jnp.ndarray) -> jnp.ndarray:
        return jnp.clip(genomes, jnp.asarray(self.lower, genomes.dtype), jnp.asarray(self.upper, genomes.dtype))

    def sigma(self) -> np.ndarray:
        """Per-gene mutation scale: a tenth of each gene's range by default."""
        return 0.1 * (self.upper - self.lower)

    def init(self, key: jax.Array, n: int) -> jnp.ndarray:
        """n genomes drawn uniformly within bounds (as the seed did)."""
        lo, hi = jnp.asarray(self.lower, jnp.float32), jnp.asarray(self.upper, jnp.float32)
        return jax.random.uniform(key, (n, self.size), jnp.float32, lo, hi)

    def around(self, key: jax.Array, n: int, genome: np.ndarray, scale: float = 0.1) -> jnp.ndarray:
        """n genomes seeded around `genome`: the first is it, the rest Gaussian with sd
        `scale` x each gene's mutation scale, clipped to bounds."""
        g = jnp.asarray(self.clip(jnp.asarray(genome, jnp.float32)))
        noise = jax.random.normal(key, (n, self.size), jnp.float32) * jnp.asarray(scale * self.sigma(), jnp.float32)
        return self.clip(g[None] + noise.at[0].set(0.0))
