"""The course walker's cost, negated: fitness = -(sum of per-step costs + crash charge).

The course sums, over each 1 ms step of an episode,
    1e-7 sum_j u_j^2  +  1e-3 (1 m/s - vx)^2  +  10 sum_swing min(h - 0.02 m, 0)^2
    + 1e-6 F_h^2  +  1e-6 (F_v - M g)^2  +  0.1 pitch_rate^2
and adds 100 x (seconds remaining) once the walker has crashed. Our metrics are time
integrals (x dt), so each per-step term is integral / 1 ms: the course's weights then apply
unchanged whatever our timestep. Terms (each <= 0; weights are the course's):
    torque     = -sum_j torque_sq_j / 1 ms       weight 1e-7
    speed      = -speed_err_sq / 1 ms            weight 1e-3   (target episode.target_speed)
    clearance  = -swing_clear_sq / 1 ms          weight 10     (episode.swing_clearance)
    grf_h      = -grf_h_sq / 1 ms                weight 1e-6
    grf_v      = -grf_v_err_sq / 1 ms            weight 1e-6
    pitch_rate = -pitch_rate_sq / 1 ms           weight 0.1
    crash      = -(duration - fall_time)  (s)    weight 100
Ground forces are the episode's estimates from the COM acceleration. A diverged episode
scores -inf.
"""

from __future__ import annotations

import jax.numpy as jnp

from fitness.base import Fitness, register
from mjx_biped.sim.episode import EpisodeConfig, Metrics

COURSE_STEP = 0.001  # s: the course's per-step costs are summed over 1 ms steps


def per_step(integral: jnp.ndarray) -> jnp.ndarray:
    """A time integral as the sum of its per-1-ms-step values."""
    return integral / COURSE_STEP


def torque_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    return -per_step(jnp.sum(m.torque_sq, axis=-1))


def speed_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    return -per_step(m.speed_err_sq)


def clearance_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    return -per_step(m.swing_clear_sq)


def grf_h_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    return -per_step(m.grf_h_sq)


def grf_v_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    return -per_step(m.grf_v_err_sq)


def pitch_rate_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    return -per_step(m.pitch_rate_sq)


def crash_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """minus the seconds of the episode left when it crashed (0 if it never did)."""
    return -(cfg.duration - m.fall_time)


@register("walking_cost")
class WalkingCost(Fitness):
    """Minimise the course walker's cost: effort, speed error, scuffing, jolts, crashing."""

    default_weights = {
        "torque": 1e-7,
        "speed": 1e-3,
        "clearance": 10.0,
        "grf_h": 1e-6,
        "grf_v": 1e-6,
        "pitch_rate": 0.1,
        "crash": 100.0,
    }

    def terms(self, m: Metrics, cfg: EpisodeConfig) -> dict[str, jnp.ndarray]:
        return {
            "torque": torque_term(m, cfg),
            "speed": speed_term(m, cfg),
            "clearance": clearance_term(m, cfg),
            "grf_h": grf_h_term(m, cfg),
            "grf_v": grf_v_term(m, cfg),
            "pitch_rate": pitch_rate_term(m, cfg),
            "crash": crash_term(m, cfg),
        }
