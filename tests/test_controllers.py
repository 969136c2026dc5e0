"""Controller constructors: shapes, validation, and the staged/trajectory laws."""

import jax.numpy as jnp
import numpy as np
import pytest

from mjx_biped.errors import ConfigError, ShapeError
from mjx_biped.sim import controllers as ctl


def test_pd_is_diagonal_feedback():
    c = ctl.pd([1, 2, 3], [4, 5, 6])
    K = np.asarray(c.K[0])
    assert K.shape == (6, 12)
    np.testing.assert_allclose(np.diag(K[:, :6]), [1, 2, 3, 1, 2, 3])
    np.testing.assert_allclose(np.diag(K[:, 6:]), [4, 5, 6, 4, 5, 6])
    u, _ = ctl.act(c, ctl.init_state(jnp.zeros(12), 0.0), jnp.ones(12), 0.0, False)
    np.testing.assert_allclose(np.asarray(u), -np.array([5, 7, 9, 5, 7, 9]))


@pytest.mark.parametrize(
    "make, error",
    [
        (lambda: ctl.pd([1, 2], 1.0), ShapeError),
        (lambda: ctl.linear(np.zeros((6, 11))), ShapeError),
        (lambda: ctl.linear(np.zeros((6, 12)), target=np.zeros(5)), ShapeError),
        (lambda: ctl.pd(np.nan, 1.0), ConfigError),
        (lambda: ctl.linear(np.full((6, 12), np.inf)), ConfigError),
        (lambda: ctl.staged([ctl.manual_pd()], [-1.0]), ConfigError),
        (lambda: ctl.staged([ctl.manual_pd()], [1.0], switch="sometimes"), ConfigError),
        (lambda: ctl.staged([ctl.manual_pd()] * 2, [1.0, 1.0], loop_to=2), ConfigError),
    ],
)
def test_bad_input_is_a_clear_error(make, error):
    with pytest.raises(error):
        make()


def test_staged_switches_on_time_and_cycles():
    a, b = ctl.pd(1.0, 0.0, target=np.full(6, 1.0)), ctl.pd(1.0, 0.0, target=np.full(6, -1.0))
    c = ctl.staged([a, b], [0.5, 0.5], loop_to=0)
    s = ctl.init_state(jnp.zeros(12), 0.0)
    stages = []
    for t in np.arange(0, 2.0, 0.25):
        u, s = ctl.act(c, s, jnp.zeros(12), jnp.float32(t), False)
        stages.append(int(s.stage))
    assert stages == [0, 0, 1, 1, 0, 0, 1, 1]


def test_touchdown_switch_and_trajectory_ramp():
    c = ctl.trajectory_pd(1.0, 0.0, targets=[np.zeros(6), np.full(6, 2.0)], durations=[10.0, 1.0], switch="touchdown")
    s = ctl.init_state(jnp.zeros(12), 0.0)
    _, s = ctl.act(c, s, jnp.zeros(12), jnp.float32(0.3), False)
    assert int(s.stage) == 0  # no touchdown yet, even if a time would have passed
    _, s = ctl.act(c, s, jnp.zeros(12), jnp.float32(0.5), True)
    assert int(s.stage) == 1 and float(s.t0) == pytest.approx(0.5)
    # halfway along a 1 s ramp from pose 0 to target 2: the set point is 1, so u = -(0 - 1) = 1
    u, _ = ctl.act(c, s, jnp.zeros(12), jnp.float32(1.0), False)
    np.testing.assert_allclose(np.asarray(u), 1.0, atol=1e-6)
