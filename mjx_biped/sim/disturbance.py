"""Horizontal pushes on the torso: F newtons for D seconds starting at t (batched)."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from mjx_biped.errors import ConfigError
from mjx_biped.struct import pytree

SEED_FORCE, SEED_LENGTH = 20_000.0, 0.001  # the seed's 20 N s push


@pytree
class Push:
    """P pushes per episode; each leaf is (P,) (or (B, P) for a batch of episodes)."""

    force: jnp.ndarray  # N, +x forward
    start: jnp.ndarray  # s
    length: jnp.ndarray  # s

    def at(self, t: jnp.ndarray, dt: float) -> jnp.ndarray:
        """The mean push force over the step [t, t + dt): each push's impulse is exact at any
        timestep (a 1 ms push inside a 2 ms step acts at half force for the whole step)."""
        overlap = jnp.clip(jnp.minimum(t + dt, self.start + self.length) - jnp.maximum(t, self.start), 0.0, dt)
        return jnp.sum(self.force * overlap, axis=-1) / dt

    @property
    def impulse(self) -> jnp.ndarray:
        return jnp.sum(self.force * self.length, axis=-1)


def push(force=0.0, start: float = 1.0, length: float = SEED_LENGTH) -> Push:
    """Pushes from scalars or (P,) arrays; force may be a (B,) array for a sweep."""
    force = np.asarray(force, dtype=np.float64)
    start, length = np.asarray(start, dtype=np.float64), np.asarray(length, dtype=np.float64)
    for name, a in (("force", force), ("start", start), ("length", length)):
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"push.{name}: must be finite, got {a.tolist()}")
    if np.any(length < 0):
        raise ConfigError(f"push.length: must be >= 0 seconds, got {length.tolist()}")
    if np.any(start < 0):
        raise ConfigError(f"push.start: must be >= 0 seconds, got {start.tolist()}")
    f32 = lambda a: jnp.asarray(a, dtype=jnp.float32)  # noqa: E731
    return Push(f32(np.atleast_1d(force)), f32(np.atleast_1d(start)), f32(np.atleast_1d(length)))


def impulse_sweep(impulses, start: float = 1.0, length: float = SEED_LENGTH) -> Push:
    """A batch (B, 1) of single pushes of the given impulses (N s) lasting `length`."""
    j = np.asarray(impulses, dtype=np.float64).reshape(-1, 1)
    if length <= 0:
        raise ConfigError(f"push.length: must be > 0 for an impulse sweep, got {length}")
    f32 = lambda a: jnp.asarray(a, dtype=jnp.float32)  # noqa: E731
    return Push(f32(j / length), f32(np.full_like(j, start)), f32(np.full_like(j, length)))


def none() -> Push:
    return push(0.0, 0.0, 0.0)
