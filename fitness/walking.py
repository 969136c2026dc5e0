"""The seed's walking fitness, from its d (distance), stepCount, p (position), omega (angular velocity).

    fitness = 1 d + 1 steps + 0.1 p + 0.01 omega (+ 0 time)
    d = distance                                   COM x travelled, start to end or fall (m)
    steps = steps                                  touchdowns ahead of the other foot
    p = -e_p / (1 + e_p)        e_p = pose_err_sq / time_alive, as in `standing` (rad^2)
    omega = -e_w / (1 + e_w)    e_w = pitch_rate_sq / time_alive, mean torso pitch rate^2 ((rad/s)^2)
    time = time_alive / duration - 1               not the seed's; weight 0 unless configured
The seed's formula is lost; with these weights one step (1) is worth more than any fall can
gain in d (the episode stops counting at the fall, hip below 0.45 m or pitch past 1 rad,
with the COM well short of 1 m ahead), and falling forward is all the seed's best
three-stage controllers did.
A diverged episode scores -inf.
"""

from __future__ import annotations

import jax.numpy as jnp

from fitness.base import Fitness, register
from fitness.standing import alive_mean, pose_term, saturate, time_term
from mjx_biped.sim.episode import EpisodeConfig, Metrics


def distance_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """d: forward COM distance (m), to the end or to the fall."""
    return m.distance


def steps_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """stepCount: touchdowns at least min_step_length ahead of the other foot."""
    return m.steps.astype(jnp.float32)


def omega_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """omega: minus the (saturated) mean squared torso pitch rate while alive ((rad/s)^2)."""
    return -saturate(alive_mean(m.pitch_rate_sq, m))


@register("walking")
class Walking(Fitness):
    """Go far in many steps, staying near the standing pose with a steady torso."""

    default_weights = {"distance": 1.0, "steps": 1.0, "pose": 0.1, "omega": 0.01, "time": 0.0}

    def terms(self, m: Metrics, cfg: EpisodeConfig) -> dict[str, jnp.ndarray]:
        return {
            "distance": distance_term(m, cfg),
            "steps": steps_term(m, cfg),
            "pose": pose_term(m, cfg),
            "omega": omega_term(m, cfg),
            "time": time_term(m, cfg),
        }
