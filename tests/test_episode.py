"""Batched episodes: standing, pushes, falls, divergence, torque signs, validation."""

import dataclasses

import jax
import numpy as np
import pytest
import sim_programs as sp

from mjx_biped.errors import ConfigError
from mjx_biped.problem import spec_io
from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import disturbance, model
from mjx_biped.sim.episode import EpisodeConfig
from mjx_biped.sim.model import BipedConfig

# The episodes are tests/sim_programs.py's shared programs: `stand` (2 s, the default model; the program
# test_lqr.py, test_small_linalg.py and test_solver_setting.py run) and `short` (0.85 s, qpos0 given:
# metrics only, plainly or in early-exit chunks, or every step recorded).
CFG = sp.STAND
SWEEP = [0.0, 20.0, 60.0]  # N s, 1 ms at 0.5 s on the manual PD
NAN_PD = ctl.manual_pd().replace(K=ctl.manual_pd().K.at[0, 1, 1].set(np.nan))
HUGE = [ctl.pd(1e9, 1e7), ctl.manual_pd(), NAN_PD]  # under the seed's push at 0.5 s


@pytest.fixture(scope="module")
def standing(biped):
    """The manual PD under 0, the seed's 20 N s, and 60 N s pushes (1 ms at 0.5 s), then huge, manual
    and NaN gains under the seed's push: one batch."""
    pushes = disturbance.impulse_sweep(SWEEP + [20.0] * 3, start=0.5)
    return sp.stand(biped, [ctl.manual_pd()] * 3 + HUGE, pushes)


@pytest.fixture
def manual_pd_sweep(standing):
    return jax.tree_util.tree_map(lambda a: a[:3], standing)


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


def test_huge_and_nan_gains_fall_without_crashing(biped, standing):
    """Huge gains saturate the 300 N m motors and 74 N m ankles (no divergence: with
    unlimited motors they diverge, tests/test_native.py); NaN gains diverge at once."""
    m = jax.tree_util.tree_map(lambda a: a[3:], standing)
    assert list(np.asarray(m.diverged)) == [False, False, True] and list(np.asarray(m.alive))[1:] == [True, False]
    np.testing.assert_array_equal(np.asarray(m.torque_peak[0]), [74.0, 300.0, 300.0, 74.0, 300.0, 300.0])
    assert float(m.fall_time[2]) <= 2 * biped.config.timestep
    assert all(np.all(np.isfinite(np.asarray(x))) for x in jax.tree_util.tree_leaves(m) if x.dtype.kind == "f")


@pytest.fixture(scope="module")
def started(biped):
    """(metrics, trajectory) from given initial poses, every step recorded: +hip and +ankle bias
    torques on zero gains (standing, and the ankle one lifted 0.5 m: feet in the air), then the manual
    PD from standing and from a NaN pose."""
    hip = ctl.pd(0.0, 0.0, bias=[0, 0, 5.0, 0, 0, 0])
    ankle = ctl.pd(0.0, 0.0, bias=[30.0, 0, 0, 30.0, 0, 0])
    qpos0 = np.zeros((5, 7), np.float32)
    qpos0[2, 1] = 0.5  # lifted: feet in the air
    qpos0[4, 3] = np.nan
    return sp.short(biped, [hip, ankle, ankle, ctl.manual_pd(), ctl.manual_pd()], cfg=sp.SHORT_TRACE, qpos0=qpos0)


def test_nan_state_ends_episode_as_fallen(biped, started):
    m, tr = (jax.tree_util.tree_map(lambda a: a[3:], r) for r in started)
    assert bool(m.alive[0]) and not bool(m.alive[1])
    assert bool(m.diverged[1]) and float(m.fall_time[1]) <= 2 * biped.config.timestep
    assert all(np.all(np.isfinite(np.asarray(x))) for x in jax.tree_util.tree_leaves(m) if x.dtype.kind == "f")
    # simulated from standing instead: its frames are finite too
    assert all(np.all(np.isfinite(np.asarray(x))) for x in jax.tree_util.tree_leaves(tr) if x.dtype.kind == "f")


def test_torque_signs_and_stance_only_ankle(biped, started):
    """+hip torque opens the hip; +ankle torque tips the body forward on the ground and does
    nothing in the air (ankle torque only exists while the foot is on the ground). At 0.1 s (the
    lifted body is still falling; a fall ends only the metrics, not the recorded motion)."""
    _, tr = started
    k = round(0.1 / biped.config.timestep)  # every step is a frame
    np.testing.assert_allclose(np.asarray(tr.time)[:3, k], 0.1, atol=1e-6)
    final = np.asarray(tr.state[:, k])
    assert final[0, 2] > 1e-3  # hip_l opened
    assert final[1, 0] > 1e-3 and final[1, 3] > 1e-3  # both calves tipped forward
    np.testing.assert_allclose(final[2, :6], 0.0, atol=1e-6)  # in the air: no ankle torque
    assert np.all(np.asarray(tr.torque[2, k, [0, 3]]) == 0)


# the manual PD under 1 ms pushes at 0.1 s: all fall, or some stand to the end
EARLY_EXIT = {"all_fall": [120.0, 130.0, 140.0, 150.0, 160.0, 170.0, 180.0, 200.0],
              "some_stand": [0.0, 20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 150.0]}  # fmt: skip


def _early_exit_runs(biped, cfg):
    return {k: sp.short(biped, [ctl.manual_pd()] * len(v), disturbance.impulse_sweep(v, start=0.1), cfg=cfg)[0]
            for k, v in EARLY_EXIT.items()}  # fmt: skip


@pytest.fixture(scope="module")
def chunked(biped):
    return _early_exit_runs(biped, sp.SHORT)


@pytest.fixture(scope="module")
def unchunked(biped):
    """The same episodes in one scan over every step (exit_chunk 0) and recorded (which never exits early)."""
    return {"plain": _early_exit_runs(biped, sp.SHORT_PLAIN), "recorded": _early_exit_runs(biped, sp.SHORT_TRACE)}


def test_early_exit_batches_fall_as_intended(biped, chunked):
    """Chunks of 100 steps while any episode is alive (0.85 s: 8 chunks and a 50-step rest). When all
    fall the chunked run stops early."""
    cfg = sp.SHORT
    assert cfg.exit_chunk == 100 and cfg.n_steps(biped.config.timestep) == 850
    assert sp.SHORT_PLAIN == dataclasses.replace(cfg, exit_chunk=0)
    assert sp.SHORT_TRACE == dataclasses.replace(cfg, record_every=1)
    m = chunked["all_fall"]
    assert not np.any(m.alive) and np.all(m.fall_time < cfg.duration - 0.1)
    m = chunked["some_stand"]
    assert m.alive[0] and not m.alive[-1]


@pytest.mark.parametrize("reference", ["plain", "recorded"])
@pytest.mark.parametrize("batch", list(EARLY_EXIT))
def test_early_exit_gives_the_same_metrics(chunked, unchunked, batch, reference):
    """The chunked run against one scan over every step, and against the recorded run: bit-identical metrics."""
    got, want = chunked[batch], unchunked[reference][batch]
    for f in dataclasses.fields(got):
        np.testing.assert_array_equal(getattr(got, f.name), getattr(want, f.name), f.name)


def test_trajectory_is_decimated():
    """Every 10th step of 0.85 s: frame 0 and 85 more (tests/sim_programs.py's `FLIGHT_TRACE` program,
    load-limited ankles, the one test_native.py compares with native MuJoCo)."""
    cfg = sp.FLIGHT_TRACE
    assert cfg.record_every == 10
    _, tr = sp.short(model.load(sp.LOAD), [ctl.manual_pd()], cfg=cfg)
    assert tr.qpos.shape == (1, 86, 7)
    np.testing.assert_allclose(np.asarray(tr.time[0]), np.arange(86) * 0.01, atol=1e-5)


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
