"""Batched episodes: standing, pushes, falls, divergence, torque signs, validation."""

import dataclasses

import jax
import numpy as np
import pytest

from mjx_biped.errors import ConfigError
from mjx_biped.problem import spec_io
from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import disturbance
from mjx_biped.sim.episode import EpisodeConfig, broadcast, rollout
from mjx_biped.sim.model import BipedConfig

CFG = EpisodeConfig(duration=2.5)


@pytest.fixture(scope="module")
def manual_pd_sweep(biped):
    """The manual PD under 0, the seed's 20 N s, and 60 N s pushes (1 ms at 0.5 s)."""
    c, p = broadcast(ctl.manual_pd(), disturbance.impulse_sweep([0.0, 20.0, 60.0], start=0.5))
    m, _ = rollout(biped, c, p, CFG)
    return jax.tree_util.tree_map(np.asarray, m)


def test_manual_pd_stands(manual_pd_sweep):
    m = manual_pd_sweep
    assert m.alive[0] and m.fall_time[0] == pytest.approx(CFG.duration)
    assert m.com_max_dev[0] < 1e-3 and np.all(m.contact_time[0] > CFG.duration - 0.01)


def test_manual_pd_survives_seed_push_and_falls_at_a_larger_one(manual_pd_sweep):
    m = manual_pd_sweep
    assert m.alive[1], "manual PD must survive the seed's 20 N s push"
    assert m.com_max_dev[1] > 0.01  # the push really moved it
    assert not m.alive[2] and 0.5 < m.fall_time[2] < CFG.duration
    assert not m.diverged[2]


def test_nan_state_ends_episode_as_fallen(biped):
    c, p = broadcast(ctl.stack([ctl.manual_pd()] * 2), disturbance.none())
    qpos0 = np.zeros((2, 7), np.float32)
    qpos0[1, 3] = np.nan
    m, _ = rollout(biped, c, p, CFG, qpos0=qpos0)
    assert bool(m.alive[0]) and not bool(m.alive[1])
    assert bool(m.diverged[1]) and float(m.fall_time[1]) <= 2 * biped.config.timestep
    assert all(np.all(np.isfinite(np.asarray(x))) for x in jax.tree_util.tree_leaves(m) if x.dtype.kind == "f")


def test_huge_and_nan_gains_fall_without_crashing(biped):
    """Huge gains saturate the 300 N m motors and 74 N m ankles (no divergence: with
    unlimited motors they diverge, tests/test_native.py); NaN gains diverge at once."""
    nan_pd = ctl.manual_pd().replace(K=ctl.manual_pd().K.at[0, 1, 1].set(np.nan))
    c, p = broadcast(ctl.stack([ctl.pd(1e9, 1e7), ctl.manual_pd(), nan_pd]), disturbance.impulse_sweep([20.0] * 3, 0.5))
    m, _ = rollout(biped, c, p, CFG)
    assert list(np.asarray(m.diverged)) == [False, False, True] and list(np.asarray(m.alive))[1:] == [True, False]
    np.testing.assert_array_equal(np.asarray(m.torque_peak[0]), [74.0, 300.0, 300.0, 74.0, 300.0, 300.0])
    assert float(m.fall_time[2]) <= 2 * biped.config.timestep
    assert all(np.all(np.isfinite(np.asarray(x))) for x in jax.tree_util.tree_leaves(m) if x.dtype.kind == "f")


def test_torque_signs_and_stance_only_ankle(biped):
    """+hip torque opens the hip; +ankle torque tips the body forward on the ground and does
    nothing in the air (ankle torque only exists while the foot is on the ground)."""
    cfg = EpisodeConfig(duration=0.1, record_every=100, min_hip_height=0.0, min_body_height=-1.0,
                        max_hip_height=float("inf"))  # fmt: skip
    hip = ctl.pd(0.0, 0.0, bias=[0, 0, 5.0, 0, 0, 0])
    ankle = ctl.pd(0.0, 0.0, bias=[30.0, 0, 0, 30.0, 0, 0])
    qpos0 = np.zeros((3, 7), np.float32)
    qpos0[2, 1] = 0.5  # lifted: feet in the air
    c, p = broadcast(ctl.stack([hip, ankle, ankle]), disturbance.none())
    _, tr = rollout(biped, c, p, cfg, qpos0=qpos0)
    final = np.asarray(tr.state[:, -1])
    assert final[0, 2] > 1e-3  # hip_l opened
    assert final[1, 0] > 1e-3 and final[1, 3] > 1e-3  # both calves tipped forward
    np.testing.assert_allclose(final[2, :6], 0.0, atol=1e-6)  # in the air: no ankle torque
    assert np.all(np.asarray(tr.torque[2, -1, [0, 3]]) == 0)


def test_early_exit_gives_the_same_metrics(biped):
    """Chunks of 70 steps while any episode is alive (1.23 s: 17 chunks and a 40-step rest)
    against one scan over every step: bit-identical metrics. All three fall, so the chunked
    run stops early."""
    c, p = broadcast(ctl.stack([ctl.manual_pd()] * 3), disturbance.impulse_sweep([60.0, 80.0, 100.0], start=0.1))
    cfg = EpisodeConfig(duration=1.23, exit_chunk=70)
    chunked, _ = rollout(biped, c, p, cfg)
    plain, _ = rollout(biped, c, p, dataclasses.replace(cfg, exit_chunk=0))
    assert not np.any(np.asarray(chunked.alive)) and np.all(np.asarray(chunked.fall_time) < cfg.duration - 0.1)
    for f in dataclasses.fields(chunked):
        np.testing.assert_array_equal(np.asarray(getattr(chunked, f.name)), np.asarray(getattr(plain, f.name)), f.name)


def test_trajectory_is_decimated(biped):
    cfg = EpisodeConfig(duration=0.2, record_every=50)
    c, p = broadcast(ctl.stack([ctl.manual_pd()]), disturbance.none())
    _, tr = rollout(biped, c, p, cfg)
    assert tr.qpos.shape == (1, 5, 7)
    np.testing.assert_allclose(np.asarray(tr.time[0]), [0, 0.05, 0.1, 0.15, 0.2], atol=1e-5)


@pytest.mark.parametrize(
    "make",
    [
        lambda: EpisodeConfig(duration=-1.0),
        lambda: EpisodeConfig(duration=float("nan")),
        lambda: EpisodeConfig(record_every=-1),
        lambda: EpisodeConfig(exit_chunk=-1),
        lambda: EpisodeConfig(max_flight_time=0.0),
        lambda: EpisodeConfig(max_hip_height=0.4),
        lambda: disturbance.push(20000.0, 1.0, -0.001),
        lambda: disturbance.push(float("nan")),
    ],
)
def test_bad_episode_input(make):
    with pytest.raises(ConfigError):
        make()


# the [model] and [episode] of a log written before ankle modes, motor limits, force contact and flight falls
OLD_BIPED = {"timestep": 0.001, "friction": 2.0, "foot_radius": 0.01, "ankle_limit": 74.0, "ankle_limited": False,
             "stance_only_ankle": True, "contact_height": 0.002, "solver": "newton", "iterations": 4,
             "ls_iterations": 8, "solref_timeconst": 0.02, "cone": "pyramidal"}  # fmt: skip
OLD_EPISODE = {"duration": 3.0, "record_every": 0, "min_hip_height": 0.45, "max_pitch": 1.0, "min_body_height": 0.03,
               "settle_angle": 0.01, "settle_rate": 0.05, "min_step_length": 0.05, "min_air_time": 0.02,
               "swing_clearance": 0.02, "target_speed": 1.0, "unroll": 1}  # fmt: skip


def test_old_logged_configs_load_as_the_old_behaviour():
    b = spec_io.dataclass_from_dict(BipedConfig, OLD_BIPED, "spec.biped")
    assert (b.ankle, b.ankle_limited, b.motor_limit, b.contact) == ("off", False, float("inf"), "height")
    assert spec_io.dataclass_from_dict(BipedConfig, {**OLD_BIPED, "ankle_limited": True}, "b").ankle == "fixed"
    e = spec_io.dataclass_from_dict(EpisodeConfig, OLD_EPISODE, "spec.objective.episode")
    assert e.max_flight_time == float("inf") and e.max_hip_height == float("inf")
    # a new log round-trips its own values, not the legacy ones
    new = BipedConfig(ankle="load")
    written = spec_io.loads(spec_io.dumps(dataclasses.asdict(new)), "spec")
    assert spec_io.dataclass_from_dict(BipedConfig, written, "spec.biped") == new
    e = EpisodeConfig()
    written = spec_io.loads(spec_io.dumps(dataclasses.asdict(e)), "spec")
    assert spec_io.dataclass_from_dict(EpisodeConfig, written, "e") == e
