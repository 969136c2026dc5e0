"""Walking metrics that a GA cannot game: gait_metrics, and scripted episodes in MJX."""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from mjx_biped.episode import GRAVITY, Metrics
from mjx_biped.gait import MIN_DISTANCE, UNITS, gait_metrics
from mjx_biped.model import TOTAL_MASS

_SHAPES = {"torque_sq": (6,), "torque_peak": (6,), "contact_time": (2,), "touchdowns": (2,), "com0": (2,),
           "com": (2,), "final_state": (12,)}  # fmt: skip


def _metrics(**values) -> Metrics:
    """A Metrics of zeros (alive, nothing happened) with `values` set."""
    base = {f.name: jnp.zeros(_SHAPES.get(f.name, ())) for f in dataclasses.fields(Metrics)}
    base.update(alive=jnp.bool_(True), diverged=jnp.bool_(False), steps=jnp.int32(0))
    base.update({k: jnp.asarray(v, jnp.float32) if k != "steps" else jnp.int32(v) for k, v in values.items()})
    return Metrics(**base)


def test_gait_metrics_of_a_walk():
    m = _metrics(steps=4, com0=[0.0, 0.8], com=[1.2, 0.8], time_alive=2.0, fall_time=2.0, step_length_sum=1.0,
                 first_step_time=0.5, last_step_time=1.7, work=300.0,
                 torque_peak=[10, 20, 30, 40, 5, 6], torque_sq=[2, 8, 0, 6, 0, 0])  # fmt: skip
    g = {k: float(v) for k, v in gait_metrics(m, 2.0).items()}
    assert set(g) == set(UNITS)
    assert g["steps"] == 4 and g["distance"] == pytest.approx(1.2) and g["speed"] == pytest.approx(0.6)
    assert g["step_length"] == pytest.approx(0.25) and g["step_period"] == pytest.approx(0.4)
    assert g["cost_of_transport"] == pytest.approx(300.0 / (TOTAL_MASS * GRAVITY * 1.2))
    assert (g["torque_peak_ankle"], g["torque_peak_knee"], g["torque_peak_hip"]) == (40, 20, 30)
    assert g["torque_rms_ankle"] == pytest.approx(np.sqrt(8 / 4)) and g["torque_rms_knee"] == pytest.approx(np.sqrt(2))


def test_gait_metrics_are_finite_when_nothing_happened():
    """No steps, no time alive, no distance (or backwards): zeros and a large finite cost."""
    stood = _metrics(work=5.0, com0=[0.0, 0.8], com=[-0.3, 0.8])
    dead = _metrics(alive=False, fall_time=0.0)
    one_step = _metrics(steps=1, first_step_time=0.4, last_step_time=0.4, step_length_sum=0.2, time_alive=1.0)
    for m in (stood, dead, one_step):
        g = gait_metrics(m, 3.0)
        assert all(np.isfinite(np.asarray(v)).all() for v in g.values())
    g_stood, g_dead, g_one = (gait_metrics(m, 3.0) for m in (stood, dead, one_step))
    assert float(g_stood["cost_of_transport"]) == pytest.approx(5.0 / (TOTAL_MASS * GRAVITY * MIN_DISTANCE))
    assert float(g_dead["time_to_fall"]) == 0.0 and float(g_stood["time_to_fall"]) == 3.0
    assert float(g_one["step_period"]) == 0.0 and float(g_one["step_length"]) == pytest.approx(0.2)
