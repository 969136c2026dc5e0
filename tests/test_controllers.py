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


def _two() -> ctl.Controller:
    return ctl.staged([ctl.manual_pd()] * 2, [1.0, 1.0])


@pytest.mark.parametrize(
    "args, error",
    [
        ((_two(), np.zeros((2, 6)), [1, -1], [1, -1]), ShapeError),
        ((_two(), np.zeros((2, 12)), [2, -1], [1, -1]), ConfigError),  # no stage 2
        ((_two(), np.zeros((2, 12)), [1], [1]), ConfigError),  # one index for two stages
        ((_two(), np.full((2, 12), np.nan), [1, -1], [1, -1]), ConfigError),
        ((_two(), np.zeros((2, 12)), [1, -1], [1, -1], [0, 2]), ConfigError),  # successor past the last
        ((ctl.manual_pd(), np.zeros((1, 12)), [-1], [-1]), ConfigError),  # one stage: nothing to switch to
        ((_two(), np.zeros((2, 12)), [0, -1], [1, -1]), ConfigError),  # into its own stage: it would restart
        ((_two(), np.zeros((2, 12)), [1.7, -1], [1, -1]), ConfigError),  # not an index
        ((_two(), np.zeros((2, 12)), None, [1, -1]), ConfigError),
    ],
)
def test_bad_triggers_are_clear_errors(args, error):
    with pytest.raises(error, match="trigger|successor"):
        ctl.with_triggers(*args)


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


def triggered() -> ctl.Controller:
    """Stage 0 holds until dankle_l >= 1 (to stage 1) or <= -1 (to stage 2); 1 and 2 hold for ever."""
    stages = [ctl.pd(1.0, 0.0, target=np.full(6, v)) for v in (0.0, 1.0, -1.0)]
    c = ctl.staged(stages, [0.1, 0.1, 0.1], switch="time")
    w = np.zeros((3, 12))
    w[0, 6] = 1.0
    return ctl.with_triggers(c, w, up=[1, -1, -1], down=[2, -1, -1], successor=[0, 1, 2])


@pytest.mark.parametrize("rate, stage", [(0.5, 0), (-0.99, 0), (1.0, 1), (3.0, 1), (-1.0, 2), (-2.0, 2)])
def test_a_trigger_goes_either_way_and_its_stage_holds(rate, stage):
    c = triggered()
    s = ctl.init_state(jnp.zeros(12), 0.0)
    x = jnp.zeros(12).at[6].set(rate)
    for t in (0.0, 0.2, 0.5):  # the stages' 0.1 s durations pass: successor holds each
        u, s = ctl.act(c, s, x, jnp.float32(t), True)
        assert int(s.stage) == stage
    _, s = ctl.act(c, s, jnp.zeros(12).at[6].set(-rate), jnp.float32(1.0), True)  # stages 1, 2 have no trigger
    assert int(s.stage) == stage
    np.testing.assert_allclose(np.asarray(u)[:6], [0.0, 1.0, -1.0][stage])


def test_an_untriggered_controller_is_as_before():
    c = ctl.staged([ctl.manual_pd()] * 2, [0.5, 0.5], loop_to=0)
    assert not c.triggered and c.trigger is None
    assert c.quiet_fields == ("trigger", "successor", "trigger_up", "trigger_down")
    assert triggered().triggered and triggered().quiet_fields == ()


def test_a_trigger_goes_first_and_a_successor_needs_triggers():
    """On a step where stage 0's time is up (its successor: stage 2) and its trigger fires (stage 1), the
    trigger wins; a `successor` set without triggers is not used (it is saved only with them)."""
    c = triggered().replace(successor=(2, 1, 2))
    _, s = ctl.act(c, ctl.init_state(jnp.zeros(12), 0.0), jnp.zeros(12).at[6].set(2.0), jnp.float32(0.5), False)
    assert int(s.stage) == 1
    _, s = ctl.act(c, ctl.init_state(jnp.zeros(12), 0.0), jnp.zeros(12), jnp.float32(0.5), False)
    assert int(s.stage) == 2  # no trigger: the time switch, to the successor
    plain = ctl.staged([ctl.manual_pd()] * 3, [0.1] * 3).replace(successor=(0, 1, 2))
    _, s = ctl.act(plain, ctl.init_state(jnp.zeros(12), 0.0), jnp.zeros(12), jnp.float32(0.5), False)
    assert int(s.stage) == 1  # the plain order
