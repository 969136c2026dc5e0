"""MJX against native MuJoCo on the same MJCF and the same controller."""

import jax
import numpy as np

from mjx_biped import controllers as ctl
from mjx_biped import disturbance, native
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


def test_native_flags_divergence(native_model, biped):
    cfg = EpisodeConfig(duration=0.3)
    c, p = broadcast(ctl.stack([ctl.pd(1e9, 1e7)]), disturbance.impulse_sweep([20.0], start=0.05))
    nr = native.rollout(native_model, biped.config, c, p, cfg, nthread=1)
    m, _ = rollout(biped, c, p, cfg)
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
