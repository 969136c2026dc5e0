"""The seed's standing fitness, from its t (time standing), p (position), v (velocity).

    fitness = 10 t + 1 p + 0.1 v (+ 0 com + 0 settle)          at most 0 (a perfect stand)
    t = time_alive / duration - 1              in [-1, 0]: minus the fraction of time lost
    p = -e_p / (1 + e_p),  e_p = pose_err_sq / time_alive   mean |q|^2 while standing (rad^2)
    v = -e_v / (1 + e_v),  e_v = vel_sq / time_alive        mean |dq|^2 while standing ((rad/s)^2)
    com = -com_max_dev                         largest COM x excursion from the start (m)
    settle = -last_unsettled / duration        settling time as a fraction of the episode
                                               (-1 for an episode that fell: it never settled)
The seed's formula is lost (its image did not survive); this keeps its three quantities.
p and v are -e for small errors and saturate at -1, so a falling motion's huge rates cannot
outweigh t: any episode that stands a fifth of the duration longer scores higher, and
means over the time alive give no reward for falling early.
t is offset so that standing scores near 0, not near 10: float32 then resolves the small p
and v differences between genomes that all stand (near 10 its step is ~1e-6).
A diverged episode (non-finite simulation) scores -inf whatever its terms (`Fitness`).
"""

from __future__ import annotations

import jax.numpy as jnp

from fitness.base import Fitness, register
from mjx_biped.sim.episode import EpisodeConfig, Metrics

_MIN_TIME = 1e-6  # s: guards the means of an episode that ended in its first step


def alive_mean(integral: jnp.ndarray, m: Metrics) -> jnp.ndarray:
    """A time integral as a mean over the time the episode was alive."""
    return integral / jnp.maximum(m.time_alive, _MIN_TIME)


def saturate(e: jnp.ndarray) -> jnp.ndarray:
    """e / (1 + e) for e >= 0: ~e when small, below 1 always (inf -> 1)."""
    return jnp.where(jnp.isinf(e), 1.0, e / (1.0 + e))


def time_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """t: minus the fraction of the episode lost to a fall (exactly 0 when it stands to the end:
    time alive is a float32 count of float32 steps, 3000 x 1 ms = 3.0000002)."""
    return jnp.where(m.alive, 0.0, m.time_alive / cfg.duration - 1.0)


def pose_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """p: minus the (saturated) mean squared joint-angle error from standing (rad^2)."""
    return -saturate(alive_mean(m.pose_err_sq, m))


def velocity_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """v: minus the (saturated) mean squared joint rate ((rad/s)^2)."""
    return -saturate(alive_mean(m.vel_sq, m))


def com_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """minus the largest horizontal COM excursion from its start (m)."""
    return -m.com_max_dev


def settle_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """minus the settling time (last time any angle or rate was outside the band) / duration;
    -1 for an episode that fell, which never settled (else falling early would settle "sooner")."""
    return -jnp.where(m.alive, m.last_unsettled, cfg.duration) / cfg.duration


def standing_terms(m: Metrics, cfg: EpisodeConfig) -> dict[str, jnp.ndarray]:
    return {
        "time": time_term(m, cfg),
        "pose": pose_term(m, cfg),
        "velocity": velocity_term(m, cfg),
        "com": com_term(m, cfg),
        "settle": settle_term(m, cfg),
    }


STANDING_WEIGHTS = {"time": 10.0, "pose": 1.0, "velocity": 0.1, "com": 0.0, "settle": 0.0}


@register("standing")
class Standing(Fitness):
    """Stand as long as possible, close to the standing pose, moving little (the seed's t, p, v)."""

    needs_push = True  # at rest, every controller that holds the pose scores alike

    default_weights = STANDING_WEIGHTS

    def terms(self, m: Metrics, cfg: EpisodeConfig) -> dict[str, jnp.ndarray]:
        return standing_terms(m, cfg)
