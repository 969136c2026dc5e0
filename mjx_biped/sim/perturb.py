"""Perturbed starts: the start state moved by small uniform draws, so a champion is judged on starts
it was not tuned to (issue 21: the seed-space champions fell 0.1 mm from their one exact start).

Each draw moves every hip and knee angle, the torso pitch, the whole body's height and every rate by
uniform amounts within `StartNoise`'s half-widths. The feet stay where the legs put them: a start
higher than the equilibrium begins with a drop, a lower one pressed into the floor.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mjx_biped.errors import ConfigError

JOINTS = (3, 4, 5, 6)  # qpos: hip_l, knee_l, hip_r, knee_r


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


def draw(base_qpos: np.ndarray, noise: StartNoise, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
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
