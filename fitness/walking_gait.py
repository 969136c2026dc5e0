"""Walking that is walking (issue 21): walking_speed's terms, a flight penalty, a heavier effort.

    fitness = 1 time + 1 progress + 0.5 steps + 2 flight + 0.25 effort
    time, progress, steps, effort   as `walking_speed` (steps by the episode's rule: with
                                    episode.steps = "walking" a step lands ahead, alternating, from a
                                    stance foot that stayed down, and the body is up 0.3 s later)
    flight = -flight_time / time_alive   the share of the time up with both feet off the ground
Why these weights (tests/test_fitness.py measures each on metrics of the two motions):
- a hop-skip airborne 30 % of the time loses 0.6, more than the whole steps term (0.5) it could
  win; a walk has no flight phase and loses nothing;
- effort 0.25: the speed-fitness lunge (cost of transport 1.78, saturated motors) loses 0.25 x (1.78
  - 0.5) = 0.32 against a walk at the same speed with a cost of transport of 0.5: more than a
  lunge can win in steps (at most 0.5 x the walk's step shortfall) without also taking flights.
A diverged episode scores -inf.
"""

from __future__ import annotations

import jax.numpy as jnp

from fitness.base import Fitness, register
from fitness.walking_speed import effort_term, progress_term, steps_term, time_term
from mjx_biped.sim.episode import EpisodeConfig, Metrics


def flight_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """Minus the share of the time alive spent with both feet off the ground (0 to -1)."""
    return -jnp.clip(m.flight_time / jnp.maximum(m.time_alive, 1e-6), 0.0, 1.0)


@register("walking_gait")
class WalkingGait(Fitness):
    """Alive all episode, at the target speed, in walking steps with a foot always down, cheaply."""

    default_weights = {"time": 1.0, "progress": 1.0, "steps": 0.5, "flight": 2.0, "effort": 0.25}

    def terms(self, m: Metrics, cfg: EpisodeConfig) -> dict[str, jnp.ndarray]:
        return {
            "time": time_term(m, cfg),
            "progress": progress_term(m, cfg),
            "steps": steps_term(m, cfg),
            "flight": flight_term(m, cfg),
            "effort": effort_term(m, cfg),
        }
