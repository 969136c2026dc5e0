"""Perturbed starts: the start state moved by small uniform draws, so a champion is judged on starts
it was not tuned to (issue 21: the seed-space champions fell 0.1 mm from their one exact start).

Each draw moves every hip and knee angle, the torso pitch, the whole body's height and every rate by
uniform amounts within `StartNoise`'s half-widths. The feet stay where the legs put them: a start
higher than the equilibrium begins with a drop, a lower one pressed into the floor.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.errors import ConfigError
from mjx_biped.struct import pytree, static_field

JOINTS = (3, 4, 5, 6)  # qpos: hip_l, knee_l, hip_r, knee_r
NQ = 7  # qpos: torso x, z, pitch, then JOINTS
TRAINING_STREAM = 21  # the second word of the training draws' PCG64 seed


@dataclasses.dataclass(frozen=True)
class StartNoise:
    """Half-widths of the uniform perturbations of a start."""

    angles: float = 0.01  # rad, each hip and knee
    pitch: float = 0.01  # rad, the torso
    height: float = 0.0005  # m, the whole body up or down
    rates: float = 0.05  # rad/s (and m/s for the torso's slides), every coordinate

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (0.0 <= v < float("inf")):
                raise ConfigError(f"perturbation.{f.name}: must be a finite half-width >= 0, got {v!r}")

    def widths(self) -> np.ndarray:
        """(4,) float32: angles, pitch, height, rates (what a traced draw reads)."""
        return np.array([self.angles, self.pitch, self.height, self.rates], np.float32)


def start_pose(settled: Sequence[float], start: str) -> np.ndarray:
    """(7,) float64: the unperturbed start that draws move: the settled pose (`Biped.settled_qpos`,
    `settle.settled_qpos`) for `episode.start = "settled"`, else the exact straight one (zeros)."""
    return np.asarray(settled, np.float64) if start == "settled" else np.zeros(NQ)


@pytree
class Starts:
    """K start states an episode batch runs from (each genome from every one): (K, 7) each. `draws`: how
    a run that trained on them drew them ("run": these, throughout; "generation": fresh ones each
    generation, these being the run's evaluation starts its champions are re-simulated on)."""

    qpos: jnp.ndarray
    qvel: jnp.ndarray
    draws: str = static_field(default="run")

    @property
    def count(self) -> int:
        return int(self.qpos.shape[-2])

    @property
    def fresh(self) -> bool:
        """Drawn anew each generation: a champion's GA score is on other starts than these."""
        return self.draws == "generation"


def draw(base_qpos: np.ndarray, noise: StartNoise, n: int, seed: int | Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
    """(qpos (n, 7), qvel (n, 7)) float64: n starts around `base_qpos` (the exact or settled start),
    from numpy's PCG64 seeded by `seed` (the same draws on any machine)."""
    if n < 1:
        raise ConfigError(f"--starts: must be >= 1, got {n}")
    rng = np.random.Generator(np.random.PCG64(seed))
    u = lambda *shape: rng.uniform(-1.0, 1.0, size=shape)  # noqa: E731
    qpos = np.repeat(np.asarray(base_qpos, np.float64)[None], n, axis=0)
    qpos[:, list(JOINTS)] += noise.angles * u(n, len(JOINTS))
    qpos[:, 2] += noise.pitch * u(n)
    qpos[:, 1] += noise.height * u(n)
    qvel = noise.rates * u(n, qpos.shape[1])
    return qpos, qvel


def training_starts(base_qpos: np.ndarray, noise: StartNoise, n: int, run_seed: int, draws: str = "run") -> Starts:
    """A run's fixed training (or evaluation) starts, float32, from its seed on a stream of their own:
    never the robustness report's draws (`draw(..., seed)` with an int seed)."""
    q, v = draw(base_qpos, noise, n, (int(run_seed), TRAINING_STREAM))
    return Starts(jnp.asarray(q, jnp.float32), jnp.asarray(v, jnp.float32), draws)


def traced_starts(key: jax.Array, base_qpos: jnp.ndarray, widths: jnp.ndarray, n: int) -> Starts:
    """n starts drawn inside a jit from `key` (threefry: the same bits on any backend), the same rule
    as `draw`: widths = `StartNoise.widths()`."""
    k1, k2, k3 = jax.random.split(key, 3)
    u = lambda k, shape: jax.random.uniform(k, shape, jnp.float32, -1.0, 1.0)  # noqa: E731
    nq = base_qpos.shape[-1]
    qpos = jnp.broadcast_to(base_qpos.astype(jnp.float32), (n, nq))
    qpos = qpos.at[:, list(JOINTS)].add(widths[0] * u(k1, (n, len(JOINTS))))
    pitch_height = u(k2, (n, 2))
    qpos = qpos.at[:, 2].add(widths[1] * pitch_height[:, 0]).at[:, 1].add(widths[2] * pitch_height[:, 1])
    qvel = widths[3] * u(k3, (n, nq))
    return Starts(qpos, qvel)
