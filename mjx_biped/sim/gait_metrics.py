"""Gait metrics of an episode from its `Metrics`: what a walk did, in physical units.

`gait_metrics(m, duration)` works on any leading batch shape and never returns NaN or inf:
quantities that need something that did not happen (a step period with fewer than two
steps, an RMS over no time alive) are 0, and the cost of transport divides by at least
`MIN_DISTANCE`, so an episode that goes nowhere (or backwards) has a large, finite cost.
"""

from __future__ import annotations

import jax.numpy as jnp

from mjx_biped.sim.episode import GRAVITY, Metrics
from mjx_biped.sim.model import TOTAL_MASS

MIN_DISTANCE = 1e-3  # m: the cost of transport's smallest distance
# torque / rate columns of each joint kind in the seed order [ankle_l, knee_l, hip_l, ankle_r, knee_r, hip_r]
JOINTS = {"ankle": (0, 3), "knee": (1, 4), "hip": (2, 5)}

UNITS = {
    "steps": "count",
    "distance": "m",
    "speed": "m/s",
    "time_to_fall": "s",
    "step_length": "m",
    "step_period": "s",
    "cost_of_transport": "1 (J / (N m))",
    **{f"torque_peak_{j}": "N m" for j in JOINTS},
    **{f"torque_rms_{j}": "N m" for j in JOINTS},
}


def _safe_div(a: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """a / b where b > 0, else 0 (no NaN from 0 / 0)."""
    ok = b > 0
    return jnp.where(ok, a / jnp.where(ok, b, 1.0), 0.0)


def gait_metrics(m: Metrics, duration: float) -> dict[str, jnp.ndarray]:
    """Per-episode gait metrics (see `UNITS`); every value has m's batch shape, finite.

    steps: alternating steps (feet.py); distance: COM x, start to end or fall; speed:
    distance / time alive; time_to_fall: fall time, `duration` if it never fell;
    step_length: mean distance of the landing foot ahead of the other; step_period: mean
    time between steps (0 with < 2 steps); cost_of_transport: work / (M g max(distance,
    MIN_DISTANCE)) with work the integral of sum_j |tau_j omega_j|; torque_peak/rms_{joint}:
    over both legs, while alive.
    """
    steps = m.steps.astype(jnp.float32)
    distance = m.distance
    time_alive = m.time_alive
    out = {
        "steps": steps,
        "distance": distance,
        "speed": _safe_div(distance, time_alive),
        "time_to_fall": jnp.where(m.alive, jnp.float32(duration), m.fall_time),
        "step_length": _safe_div(m.step_length_sum, steps),
        "step_period": _safe_div(m.last_step_time - m.first_step_time, steps - 1.0),
        "cost_of_transport": m.work / (TOTAL_MASS * GRAVITY * jnp.maximum(distance, MIN_DISTANCE)),
    }
    for name, (left, right) in JOINTS.items():
        out[f"torque_peak_{name}"] = jnp.maximum(m.torque_peak[..., left], m.torque_peak[..., right])
        mean_sq = _safe_div(m.torque_sq[..., left] + m.torque_sq[..., right], 2.0 * time_alive)
        out[f"torque_rms_{name}"] = jnp.sqrt(mean_sq)
    return out
