"""The settled start (`sim/settle.py`): at rest in the contact equilibrium, where float32 MJX and
float64 native MuJoCo take the same first steps; the seed's exact start is where they part."""

from __future__ import annotations

import dataclasses

import jax
import mujoco
import numpy as np
import pytest
import sim_programs as sp

from mjx_biped.problem.spec_io import dataclass_from_dict
from mjx_biped.sim import controllers, episode, model, native
from mjx_biped.sim import disturbance as D
from mjx_biped.sim.settle import settled_qpos

# the default solver (4 Newton iterations, 8 line-search): the experiments' 1/4 is not converged on
# a start this violent, and MJX's and native's unconverged iterates part within milliseconds anyway
CFG = model.BipedConfig()


def _violent() -> controllers.Controller:
    """A PD whose targets are far from standing: every hip and knee motor saturates at once."""
    target = np.zeros(12)
    target[[1, 2, 4, 5]] = [-0.8, 0.6, 0.2, -0.4]
    return controllers.pd(np.full(6, 3000.0), np.full(6, 100.0), target=target)


def test_the_settled_pose_is_at_rest_with_the_feet_loaded():
    m = model.native_model(CFG)
    q = settled_qpos(m)
    d = mujoco.MjData(m)
    d.qpos[:] = q
    mujoco.mj_forward(m, d)
    assert np.max(np.abs(d.qacc)) < 1e-6  # every acceleration zero: the floor carries the weight
    assert -0.01 < q[1] < 0.0 and np.all(q[[0, 2, 3, 4, 5, 6]] == 0.0)  # lowered by mm, straight and upright
    assert np.all(model.load(CFG).settled_qpos == q)
    stiff = settled_qpos(model.native_model(dataclasses.replace(CFG, solref_timeconst=0.005)))
    assert q[1] < stiff[1] < 0.0  # a stiffer floor sinks less


def test_an_episode_configured_settled_starts_there(biped):
    cfg = episode.EpisodeConfig(duration=0.1, start="settled")
    c = jax.jit(lambda b: episode._start(b, cfg, None, None))(biped)
    assert np.array_equal(np.asarray(c.data.qpos), np.asarray(biped.settled_qpos, np.float32))
    assert np.all(np.asarray(c.contact))  # both feet loaded from t = 0
    bcfg = biped.config
    one = jax.tree_util.tree_map(lambda a: a[None], controllers.manual_pd())
    none = D.push(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)))
    r = native.rollout(model.native_model(bcfg), bcfg, one, none, dataclasses.replace(cfg, record_every=1), 1)
    assert np.array_equal(r.qpos[0, 0], settled_qpos(model.native_model(bcfg)))


def test_settled_mjx_and_native_agree_for_100_ms_where_the_exact_start_parts():
    """Every step of the first 100 ms: from the exact start the saturating controller's MJX and native
    episodes part by more than 1 mm within a few steps (MJX free-falls its first step, native stands on
    the floor); from the settled start they stay within 1e-5 and their feet's contacts agree."""
    q0 = np.stack([np.zeros(7), settled_qpos(model.native_model(CFG))])  # exact, settled
    cfg = episode.EpisodeConfig(duration=0.1, record_every=1)
    # MJX: tests/sim_programs.py's shared `short` program on the default model (every step recorded, for
    # 0.85 s: its first 101 frames are these 100 ms; a fall ends no simulation, only its metrics)
    _, traj = sp.short(model.load(CFG), [_violent()] * 2, cfg=sp.SHORT_TRACE, qpos0=q0)
    assert sp.SHORT_TRACE.record_every == 1 and dataclasses.replace(sp.SHORT_TRACE, duration=0.1) == cfg
    frames = cfg.n_steps(CFG.timestep) + 1
    ctrls = controllers.stack([_violent()] * 2)
    none = D.push(np.zeros((2, 1)), np.zeros((2, 1)), np.zeros((2, 1)))
    r = native.rollout(model.native_model(CFG), CFG, ctrls, none, cfg, 1, q0)
    assert r.qpos.shape[1] == frames
    diff = np.max(np.abs(np.asarray(traj.qpos[:, :frames], np.float64) - r.qpos), axis=-1)  # (2, 101): m and rad
    assert np.max(diff[0]) > 1e-3
    assert np.max(diff[1]) < 1e-5
    contacts = np.asarray(traj.contacts[:, :frames])
    assert np.array_equal(contacts[1, 1:], r.contacts[1, 1:])  # MJX frame 0 is before the first step
    assert np.all(contacts[1, 0])


def test_a_log_without_a_start_mode_replays_from_the_exact_start():
    fields = dataclasses.asdict(episode.EpisodeConfig(duration=1.0))
    del fields["start"]  # a log written before the settled start
    assert dataclass_from_dict(episode.EpisodeConfig, fields, "episode").start == "exact"
    with pytest.raises(Exception, match="episode.start"):
        episode.EpisodeConfig(start="upright")
