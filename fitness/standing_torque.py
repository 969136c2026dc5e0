"""The standing fitness plus a charge on torque, which the seed's GA PD fitness lacked.

    fitness = standing (10 t + 1 p + 0.1 v + 0 com + 0 settle) + 1e-4 torque
    torque = -sum_j torque_sq_j / time_alive     mean sum of squared acting torques (N^2 m^2)
The seed's GA found PD gains that stood but "applied torques were much higher" than its
hand-tuned Kp = 1000, Kd = 100, because its fitness ignored them. With 1e-4, under the seed's
20 N s push (at 0.1 s of a 0.6 s episode; tests/test_fitness.py) the manual PD pays 0.43
(4250 N^2 m^2 mean), Kp = 4000 / Kd = 100 pays 0.77 and Kp = 300 / Kd = 30 pays 0.16: enough
to reverse `standing`'s preference for the stiffer PD, far less than the 1.0 that standing a
tenth of the episode less costs.
Acting torques are those applied: ankles clipped to the limit and zero in swing.
"""

from __future__ import annotations

import jax.numpy as jnp

from fitness.base import Fitness, register
from fitness.standing import STANDING_WEIGHTS, alive_mean, standing_terms
from mjx_biped.sim.episode import EpisodeConfig, Metrics


def torque_term(m: Metrics, cfg: EpisodeConfig) -> jnp.ndarray:
    """minus the mean (over the time alive) of the sum of squared joint torques (N^2 m^2)."""
    return -alive_mean(jnp.sum(m.torque_sq, axis=-1), m)


@register("standing_torque")
class StandingTorque(Fitness):
    """Stand long, still and upright, with as little torque as possible."""

    needs_push = True  # at rest, every controller that holds the pose scores alike

    default_weights = {**STANDING_WEIGHTS, "torque": 1e-4}

    def terms(self, m: Metrics, cfg: EpisodeConfig) -> dict[str, jnp.ndarray]:
        return {**standing_terms(m, cfg), "torque": torque_term(m, cfg)}
