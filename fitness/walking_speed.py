"""Our walking fitness: walk the whole episode at the target speed in real, alternating steps.

    fitness = 1 time + 1 progress + 0.5 steps + 0.05 effort
    time     = time_alive / duration                               0..1
    progress = clip(distance / (target_speed x duration), -1, 1)   COM x travelled, capped at the target
    steps    = min(steps / (step_rate x duration), 1)              alternating steps (feet.py), capped
    effort   = -min(cost_of_transport, 2)                          mechanical work / (weight x distance)
target_speed is `episode.target_speed` (m/s); step_rate is 1.5 steps/s (a 0.4 m step at 0.6 m/s).
Caps are what make it hard to game: beyond the target speed and step rate nothing is gained,
so a throw or a run of tiny taps scores no more than walking; falling forward gains at most
the distance of one fall but loses the time. A diverged episode scores -inf.
"""

from __future__ import annotations

import jax.numpy as jnp

from fitness.base import Fitness, register
from fitness.standing import time_term as standing_time_term
from mjx_biped.sim.episode import EpisodeConfig, Metrics
from mjx_biped.sim.gait_metrics import gait_metrics

STEP_RATE = 1.5  # steps/s at which the steps term saturates
MAX_COT = 2.0  # the effort term's floor: a cost of transport above this (e.g. no distance) is -2


def time_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """The share of the episode alive, 0..1."""
    return standing_time_term(m, cfg) + 1.0


def progress_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    return jnp.clip(m.distance / (cfg.target_speed * cfg.duration), -1.0, 1.0)


def steps_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    return jnp.minimum(m.steps.astype(jnp.float32) / (STEP_RATE * cfg.duration), 1.0)


def effort_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    return -jnp.minimum(gait_metrics(m, cfg.duration)["cost_of_transport"], MAX_COT)


@register("walking_speed")
class WalkingSpeed(Fitness):
    """Alive all episode, at the target speed, in alternating steps, cheaply."""

    default_weights = {"time": 1.0, "progress": 1.0, "steps": 0.5, "effort": 0.05}

    def terms(self, m: Metrics, cfg: EpisodeConfig) -> dict[str, jnp.ndarray]:
        return {
            "time": time_term(m, cfg),
            "progress": progress_term(m, cfg),
            "steps": steps_term(m, cfg),
            "effort": effort_term(m, cfg),
        }
