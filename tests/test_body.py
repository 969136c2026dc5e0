"""A body that moves like a body (model.joint_ranges, episode.link_fall): a knee that bends one way,
no leg that spins, and a shin on the floor is a fall; in native MuJoCo and in MJX alike.

Its MJX program is its own, not one of tests/sim_programs.py's: its model (joint ranges on) and its
episode (link falls, the other fall tests off) are in no other test, and either makes another program
whatever the batch shape."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from mjx_biped.sim import controllers, episode, model, native
from mjx_biped.sim import disturbance as D
from mjx_biped.sim.model import HIP_HEIGHT, KNEE_RANGE, THIGH_LEN

# falls that would end these episodes before the joints show anything: off
LOOSE = dict(min_hip_height=-1.0, max_hip_height=10.0, max_pitch=10.0, min_body_height=-1.0, max_flight_time=10.0)


def _hyperextend() -> controllers.Controller:
    target = np.zeros(12)
    target[[1, 4]] = -1.0  # both knees bent the wrong way
    return controllers.pd(np.full(6, 3000.0), np.full(6, 100.0), target=target)


def _propeller() -> controllers.Controller:
    knees_round = np.array([0.0, 300.0, 0.0, 0.0, 300.0, 0.0])  # the knee motors at full torque, always
    return controllers.linear(np.zeros((6, 12)), bias=knees_round)


def _crouch_qpos() -> np.ndarray:
    """Hip 0.455 m up (above the 0.45 m fall line), thighs vertical, each shin folded back nearly flat
    with its foot on the floor: the calves' middles 3.7 cm up, inside their 4 cm capsules."""
    hip_z, r = 0.455, model.BipedConfig.foot_radius
    knee_z = hip_z - THIGH_LEN
    knee = float(np.arccos((knee_z - r) / model.CALF_LEN))
    return np.array([0.0, hip_z - (HIP_HEIGHT + r), 0.0, 0.0, knee, 0.0, knee])


def _native(cfg: model.BipedConfig, ctrls, ecfg, qpos0=None) -> native.NativeResult:
    b = ctrls.K.shape[0]
    none = D.push(np.zeros((b, 1)), np.zeros((b, 1)), np.zeros((b, 1)))
    return native.rollout(model.native_model(cfg), cfg, ctrls, none, ecfg, 1, qpos0)


def test_joint_ranges_stop_a_hyperextended_knee_and_a_spinning_leg():
    ctrls = controllers.stack([_hyperextend(), _propeller()])
    ecfg = episode.EpisodeConfig(duration=0.5, record_every=1, **LOOSE)
    free = _native(model.BipedConfig(), ctrls, ecfg).qpos[:, :, [4, 6]]
    held = _native(model.BipedConfig(joint_ranges=True), ctrls, ecfg).qpos[:, :, [4, 6]]
    assert free[0].min() < -0.9 and free[1].max() > 2 * np.pi  # the seed's free joints: both happen
    assert held[0].min() > KNEE_RANGE[0] - 0.1 and held[1].max() < KNEE_RANGE[1] + 0.15  # stiff limits


def test_a_shin_on_the_floor_is_a_fall_only_with_link_fall():
    crouch = _crouch_qpos()[None]
    pd = controllers.stack([controllers.manual_pd()])
    ecfg = episode.EpisodeConfig(duration=0.01)
    assert _native(model.BipedConfig(), pd, ecfg, crouch).alive[0]  # knee, hip and head sites all high enough
    r = _native(model.BipedConfig(), pd, dataclasses.replace(ecfg, link_fall=True), crouch)
    assert not r.alive[0] and r.fall_time[0] == model.BipedConfig.timestep


def test_mjx_has_the_limits_and_the_link_fall_of_native():
    """One MJX program: the hyperextending and spinning controllers from standing and a crouch with its
    shins on the floor, against native MuJoCo: the same falls at the same steps, the same knees."""
    cfg = model.BipedConfig(joint_ranges=True)
    ctrls = controllers.stack([_hyperextend(), _propeller(), controllers.manual_pd()])
    q0 = np.stack([np.zeros(7), np.zeros(7), _crouch_qpos()])
    ecfg = episode.EpisodeConfig(duration=0.3, link_fall=True, **LOOSE)
    none = D.push(np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)))
    m, _ = episode.rollout(model.load(cfg), ctrls, none, ecfg, jnp.asarray(q0, jnp.float32))
    r = _native(cfg, ctrls, dataclasses.replace(ecfg, record_every=1), q0)
    assert np.array_equal(np.asarray(m.alive), r.alive) and list(r.alive) == [True, True, False]
    np.testing.assert_allclose(np.asarray(m.fall_time), r.fall_time, atol=1e-6)
    knees = np.asarray(m.final_state)[:2, [1, 4]]  # seed angles: knee_l, knee_r
    np.testing.assert_allclose(knees, r.qpos[:2, -1][:, [4, 6]], atol=0.02)
    assert knees[0].min() > KNEE_RANGE[0] - 0.1 and knees[1].max() < KNEE_RANGE[1] + 0.15
