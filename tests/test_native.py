"""MJX against native MuJoCo on the same MJCF and the same controller."""

import jax
import numpy as np
from test_walking_metrics import ankle_pusher, thrower

from mjx_biped import controllers as ctl
from mjx_biped import disturbance, model, native
from mjx_biped.episode import EpisodeConfig, broadcast, rollout


def test_mjx_matches_native_on_pd_standing_with_push(biped, native_model):
    """1 s of manual-PD standing with the seed's push at 0.2 s: float32 MJX vs float64
    native agree to 1e-3 (rad, m) over the whole trajectory."""
    cfg = EpisodeConfig(duration=1.0, record_every=10)
    c, p = broadcast(ctl.stack([ctl.manual_pd(), ctl.pd([800, 600, 400], [60, 50, 40])]),
                     disturbance.impulse_sweep([20.0, 10.0], start=0.2))  # fmt: skip
    m, tr = rollout(biped, c, p, cfg)
    nr = native.rollout(native_model, biped.config, c, p, cfg, nthread=1)
    q = np.asarray(tr.qpos)
    assert q.shape == nr.qpos.shape
    assert np.abs(q).max() > 0.01  # the push moved it: the comparison is not of two still poses
    np.testing.assert_allclose(q, nr.qpos, atol=1e-3)
    np.testing.assert_allclose(np.asarray(tr.torque)[:, :, [0, 3]], nr.torque[:, :, [0, 3]], atol=1.0)
    assert np.all(nr.alive) and np.all(np.asarray(m.alive))


def test_native_flags_divergence():
    """Huge gains on unlimited motors blow up both simulations (with the 300 N m default they
    only saturate: tests/test_episode.py)."""
    bcfg = model.BipedConfig(motor_limit=float("inf"))
    cfg = EpisodeConfig(duration=0.3)
    c, p = broadcast(ctl.stack([ctl.pd(1e9, 1e7)]), disturbance.impulse_sweep([20.0], start=0.05))
    nr = native.rollout(model.native_model(bcfg), bcfg, c, p, cfg, nthread=1)
    m, _ = rollout(model.load(bcfg), c, p, cfg)
    assert not nr.alive[0] and not bool(jax.device_get(m.alive)[0])


def test_mjx_matches_native_on_a_staged_trajectory_controller(biped, native_model):
    """A 3-stage PD with ramped targets switched on time (the walking controllers' machinery):
    bend the knees, shift the hips, come back; MJX and native agree to 1e-3 throughout."""
    bend = np.array([0.0, 0.3, -0.15, 0.0, 0.3, -0.15])
    shift = np.array([0.05, 0.2, -0.2, 0.05, 0.2, -0.2])
    staged = ctl.trajectory_pd([800, 800, 600], [60, 60, 50], targets=[bend, shift, np.zeros(6)],
                               durations=[0.3, 0.3, 10.0], loop_to=-1)  # fmt: skip
    cfg = EpisodeConfig(duration=1.0, record_every=10)
    c, p = broadcast(ctl.stack([staged]), disturbance.none())
    m, tr = rollout(biped, c, p, cfg)
    nr = native.rollout(native_model, biped.config, c, p, cfg, nthread=1)
    assert int(np.asarray(tr.stage)[0, -1]) == 2  # it went through every stage
    assert np.abs(np.asarray(tr.qpos)).max() > 0.05
    np.testing.assert_allclose(np.asarray(tr.qpos), nr.qpos, atol=1e-3)
    assert bool(m.alive[0]) and nr.alive[0]


def test_mjx_matches_native_on_load_ankles_motor_limits_and_flight():
    """Load-limited ankles and 300 N m motors, the hip-height test off: a stander pushing its
    ankles with 200 N m (each limited to its load share) agrees to 1e-3 throughout; a jump
    (crouch, then Kp 5000 to straight legs) saturates the motors, leaves the ground and is
    ended by the flight test at the same step on both."""
    bcfg = model.BipedConfig(ankle="load")
    cfg = EpisodeConfig(duration=0.8, record_every=10, max_hip_height=float("inf"))
    c, p = broadcast(ctl.stack([ankle_pusher(), thrower()]), disturbance.none())
    m, tr = rollout(model.load(bcfg), c, p, cfg)
    nr = native.rollout(model.native_model(bcfg), bcfg, c, p, cfg)
    q, tq = np.asarray(tr.qpos), np.asarray(tr.torque)
    np.testing.assert_allclose(q[0], nr.qpos[0], atol=1e-3)
    np.testing.assert_allclose(tq[0], nr.torque[0], atol=1.0)  # load limits: 0.1 m x float32 forces
    assert bool(m.alive[0]) and nr.alive[0]
    assert not bool(m.alive[1]) and not nr.alive[1]
    assert abs(float(m.fall_time[1]) - nr.fall_time[1]) <= 0.002
    frames = np.asarray(tr.time[1]) > float(m.fall_time[1]) - cfg.max_flight_time + 0.01
    assert not np.asarray(tr.contacts)[1, frames].any() and not nr.contacts[1, frames].any()  # it flew
    assert np.abs(tq[1][:, [1, 2, 4, 5]]).max() == 300.0 and np.abs(nr.torque[1][:, [1, 2, 4, 5]]).max() == 300.0
    np.testing.assert_array_equal(np.asarray(m.touchdowns), nr.touchdowns)
    np.testing.assert_array_equal(np.asarray(m.steps), nr.steps)
