"""MJX against native MuJoCo on the same MJCF and the same controller; the `mujoco.batch` peer
against its per-MjData predecessor, bit for bit."""

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
import sim_programs as sp
from test_walking_metrics import ankle_pusher, thrower

from mjx_biped.errors import ConfigError
from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import disturbance, feet, model, native
from mjx_biped.sim.episode import EpisodeConfig, broadcast

# MJX's side of the comparisons: tests/sim_programs.py's `short` batch, every step recorded (0.85 s; the
# program test_walking_metrics.py, test_ground_measures.py and test_episode.py also run); native records
# the same steps.
PUSHED_PDS = [ctl.manual_pd(), ctl.pd([800, 600, 400], [60, 50, 40])]
PD_PUSHES = disturbance.impulse_sweep([20.0, 10.0], start=0.2)
BEND = np.array([0.0, 0.3, -0.15, 0.0, 0.3, -0.15])
SHIFT = np.array([0.05, 0.2, -0.2, 0.05, 0.2, -0.2])
STAGED = ctl.trajectory_pd([800, 800, 600], [60, 60, 50], targets=[BEND, SHIFT, np.zeros(6)],
                           durations=[0.3, 0.3, 10.0], loop_to=-1)  # fmt: skip


@pytest.fixture(scope="module")
def default_model_runs(biped):
    """(metrics, trajectory) of [manual PD, softer PD] under the seed's push and a 10 N s one at 0.2 s,
    and of the 3-stage trajectory PD unpushed: one batch."""
    none = disturbance.impulse_sweep([0.0], start=0.0)
    pushes = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a, b]), PD_PUSHES, none)
    return sp.short(biped, [*PUSHED_PDS, STAGED], pushes, cfg=sp.SHORT_TRACE)


def _rows(result, rows):
    return tuple(jax.tree_util.tree_map(lambda a: a[rows], r) for r in result)


def test_mjx_matches_native_on_pd_standing_with_push(biped, native_model, default_model_runs):
    """0.85 s of manual-PD standing with the seed's push at 0.2 s (and a softer PD under 10 N s):
    float32 MJX vs float64 native agree to 1e-3 (rad, m) over the whole trajectory, every step."""
    cfg = sp.SHORT_TRACE
    m, tr = _rows(default_model_runs, slice(0, 2))
    c, p = broadcast(ctl.stack(PUSHED_PDS), PD_PUSHES)
    nr = native.rollout(native_model, biped.config, c, p, cfg, nthread=1)
    q = np.asarray(tr.qpos)
    assert q.shape == nr.qpos.shape
    assert np.abs(q).max() > 0.01  # the push moved it: the comparison is not of two still poses
    np.testing.assert_allclose(q, nr.qpos, atol=1e-3)
    np.testing.assert_allclose(np.asarray(tr.torque)[:, :, [0, 3]], nr.torque[:, :, [0, 3]], atol=1.0)
    assert np.all(nr.alive) and np.all(np.asarray(m.alive))


def test_native_flags_divergence():
    """Huge gains on unlimited motors blow up both simulations (with the 300 N m default they
    only saturate: tests/test_episode.py). MJX's run is test_walking_metrics.py's unlimited-motor program."""
    bcfg = model.BipedConfig(motor_limit=float("inf"))
    cfg = sp.SHORT_TRACE
    huge, p = ctl.pd(1e9, 1e7), disturbance.impulse_sweep([20.0], start=0.05)
    c, _ = broadcast(ctl.stack([huge]), p)
    nr = native.rollout(model.native_model(bcfg), bcfg, c, p, cfg, nthread=1)
    m, _ = sp.short(model.load(bcfg), [huge], p, cfg=cfg)
    assert not nr.alive[0] and not bool(m.alive[0])


def test_mjx_matches_native_on_a_staged_trajectory_controller(biped, native_model, default_model_runs):
    """A 3-stage PD with ramped targets switched on time (the walking controllers' machinery):
    bend the knees, shift the hips, come back; MJX and native agree to 1e-3 throughout."""
    cfg = sp.SHORT_TRACE
    m, tr = _rows(default_model_runs, slice(2, 3))
    c, p = broadcast(ctl.stack([STAGED]), disturbance.none())
    nr = native.rollout(native_model, biped.config, c, p, cfg, nthread=1)
    assert int(np.asarray(tr.stage)[0, -1]) == 2  # it went through every stage
    assert np.abs(np.asarray(tr.qpos)).max() > 0.05
    np.testing.assert_allclose(np.asarray(tr.qpos), nr.qpos, atol=1e-3)
    assert bool(m.alive[0]) and nr.alive[0]


def test_mjx_matches_native_on_load_ankles_motor_limits_and_flight():
    """Load-limited ankles and 300 N m motors, the hip-height test off: a stander pushing its
    ankles with 200 N m (each limited to its load share) agrees to 1e-3 throughout; a jump
    (crouch, then Kp 5000 to straight legs) saturates the motors, leaves the ground and is
    ended by the flight test at the same step on both. (tests/sim_programs.py's `FLIGHT_TRACE`
    program, which test_episode.py's decimation test also runs.)"""
    bcfg = model.BipedConfig(ankle="load")
    cfg = sp.FLIGHT_TRACE
    c, p = broadcast(ctl.stack([ankle_pusher(), thrower()]), disturbance.none())
    m, tr = sp.short(model.load(bcfg), [ankle_pusher(), thrower()], cfg=cfg)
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


def _per_mjdata_rollout(mm, bcfg, ctrls, pushes, cfg, qpos0=None) -> native.NativeResult:
    """The peer as it was before `mujoco.batch` (ef3099a): one MjData per simulation, stepped
    in turn, each foot's normal force from mj_contactForce (`native.foot_forces`). Kept here
    only as the reference the batch version must reproduce bit for bit."""
    c = native.to_numpy(ctrls)
    B = c["K"].shape[0]
    force, start, length = (
        np.asarray(getattr(pushes, k), np.float64).reshape(B, -1) for k in ("force", "start", "length")
    )
    sims = [mujoco.MjData(mm) for _ in range(B)]
    for b, d in enumerate(sims):
        if qpos0 is not None:
            d.qpos[:] = np.asarray(qpos0)[b] if np.ndim(qpos0) == 2 else qpos0
        mujoco.mj_forward(mm, d)
    s = model.site_ids(mm)
    ankles, knees = [s["ankle_l"], s["ankle_r"]], [s["knee_l"], s["knee_r"]]
    geoms = model.foot_geom_ids(mm)
    torso = mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_BODY, "torso")
    calves = [mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("calf_l", "calf_r")]
    dt = mm.opt.timestep
    n = cfg.n_steps(dt)
    get = lambda name: np.stack([getattr(d, name) for d in sims])  # noqa: E731

    def on_ground():
        forces = np.stack([native.foot_forces(mm, d, geoms) for d in sims])
        if bcfg.contact == "height":
            return forces, get("site_xpos")[:, ankles, 2] - bcfg.foot_radius <= bcfg.contact_height
        return forces, forces > bcfg.contact_force

    qpos, qvel = get("qpos"), get("qvel")
    stage, t0, q_start = np.zeros(B, np.int64), np.zeros(B), (qpos @ native._SEED.T).copy()
    alive, diverged, fall = np.ones(B, bool), np.zeros(B, bool), np.full(B, cfg.duration)
    steps, touchdowns = np.zeros(B, np.int64), np.zeros((B, 2), np.int64)
    forces, contacts = on_ground()
    prev = contacts
    fs = feet.initial(get("site_xpos")[:, ankles, 0])
    flight = np.zeros(B, np.int64)
    air_steps, max_flight = feet.min_air_steps(cfg.min_air_time, dt), cfg.max_flight_steps(dt)
    frames, torque = [], np.zeros((B, 6))

    def record(t):
        frames.append((t, qpos.copy(), qvel.copy(), torque.copy(), contacts.copy()))

    if cfg.record_every:
        record(0.0)
    for i in range(n):
        t = i * dt
        x = np.concatenate([qpos @ native._SEED.T, qvel @ native._SEED.T], axis=1)
        feet_x = get("site_xpos")[:, ankles, 0]
        touchdown, stepped, fs = feet.events(fs, prev, contacts, feet_x, air_steps, cfg.min_step_length)
        u, stage, t0, q_start = native.act(c, stage, t0, q_start, x, t, touchdown)
        torque = u.copy()
        torque[:, [1, 2, 4, 5]] = np.clip(u[:, [1, 2, 4, 5]], -bcfg.motor_limit, bcfg.motor_limit)
        torque[:, [0, 3]] = native.ankle_torques(bcfg, u, contacts, forces)
        overlap = np.clip(np.minimum(t + dt, start + length) - np.maximum(t, start), 0.0, dt)
        push = np.sum(force * overlap, axis=1) / dt
        for d, tb, pb in zip(sims, torque.tolist(), push.tolist(), strict=True):
            d.ctrl[:] = (tb[2], tb[1], tb[5], tb[4])
            xf = d.xfrc_applied
            xf[:] = 0.0
            xf[calves[0], 4], xf[calves[1], 4], xf[torso, 0] = tb[0], tb[3], pb
            mujoco.mj_step(mm, d)
        qpos, qvel, site = get("qpos"), get("qvel"), get("site_xpos")
        bad = np.array([d.warning[native._BADQACC].number > 0 for d in sims]) | ~np.all(np.isfinite(qpos), axis=1)
        prev = contacts
        forces, contacts = on_ground()
        flight = np.where(np.any(contacts, axis=1), 0, flight + 1)
        hip_z = site[:, s["hip"], 2]
        lows = site[:, knees + [s["hip"], s["head"]], 2]
        fell = alive & (bad | (hip_z < cfg.min_hip_height) | (np.abs(qpos[:, 2]) > cfg.max_pitch)
                        | np.any(lows < cfg.min_body_height, axis=1) | (hip_z > cfg.max_hip_height)
                        | (flight > max_flight))  # fmt: skip
        steps += np.where(alive, np.sum(stepped, axis=1), 0)
        touchdowns += np.where(alive[:, None], touchdown, 0)
        diverged |= alive & bad
        fall = np.where(fell, t + dt, fall)
        alive &= ~fell
        if cfg.record_every and (i + 1) % cfg.record_every == 0:
            record((i + 1) * dt)
    out = native.NativeResult(alive=alive, fall_time=fall, diverged=diverged, steps=steps, touchdowns=touchdowns)
    if frames:
        out.time = np.array([f[0] for f in frames])
        out.qpos, out.qvel, out.torque, out.contacts = (np.stack([f[k] for f in frames], axis=1) for k in (1, 2, 3, 4))
    return out


def _hand_walker() -> ctl.Controller:
    import genomes

    doc = json.loads((Path(__file__).resolve().parents[1] / "experiments" / "hand_walker.json").read_text())
    return genomes.get("gait").decode(jnp.asarray(doc["genome"], jnp.float32))


def _case(name: str):
    """(bcfg, controllers, pushes, cfg, qpos0, what the case must show) for each bit-for-bit case."""
    every = dict(record_every=1)  # every step's state, torque and contacts are compared
    if name == "load_saturation_flight":  # load ankles; the thrower saturates and falls in flight
        bcfg = model.BipedConfig(ankle="load")
        c, p = broadcast(ctl.stack([ankle_pusher(), thrower()]), disturbance.none())
        cfg = EpisodeConfig(duration=0.8, max_hip_height=float("inf"), **every)
        return bcfg, c, p, cfg, None, lambda r: (r.alive[0] and not r.alive[1]
                                                 and np.abs(r.torque[1][:, [1, 2, 4, 5]]).max() == 300.0
                                                 and not r.contacts[1, -50:].any())  # fmt: skip
    if name == "push_fall_height_contact":  # the seed's push survived, 120 N s falls; old contact test
        bcfg = model.BipedConfig(contact="height")
        c, p = broadcast(ctl.stack([ctl.manual_pd()] * 2), disturbance.impulse_sweep([20.0, 120.0], start=0.05))
        q0 = np.zeros((2, 7))
        q0[1, 3:] = [0.05, 0.1, -0.05, 0.1]
        return bcfg, c, p, EpisodeConfig(duration=0.6, **every), q0, lambda r: r.alive[0] and not r.alive[1]
    if name == "walker_touchdowns":  # the hand-made walker: touchdowns, steps, switch_foot
        bcfg = model.BipedConfig(ankle="load")
        c, p = broadcast(native.single(_hand_walker()), disturbance.none())
        return bcfg, c, p, EpisodeConfig(duration=1.5, **every), None, lambda r: r.touchdowns.sum() >= 2
    if name == "divergence":  # unlimited motors and huge gains: BADQACC
        bcfg = model.BipedConfig(motor_limit=float("inf"))
        c, p = broadcast(ctl.stack([ctl.pd(1e9, 1e7)]), disturbance.impulse_sweep([20.0], start=0.05))
        off = dict(
            min_hip_height=-np.inf,
            max_hip_height=np.inf,
            max_pitch=np.inf,
            min_body_height=-np.inf,
            max_flight_time=np.inf,
        )
        cfg = EpisodeConfig(duration=0.1, **off, **every)  # only divergence ends it
        return bcfg, c, p, cfg, None, lambda r: r.diverged[0] and not r.alive[0]
    raise KeyError(name)


@pytest.mark.parametrize("name", ["load_saturation_flight", "push_fall_height_contact", "walker_touchdowns",
                                  "divergence"])  # fmt: skip
def test_batch_rollout_is_bit_identical_to_one_mjdata_per_simulation(name):
    """`mujoco.batch` with touch sensors reproduces the per-MjData, mj_contactForce peer exactly:
    every flag, count and every step's qpos, qvel, torque and contacts, at 1 and 2 threads."""
    bcfg, c, p, cfg, q0, shows = _case(name)
    xml = model.mjcf(bcfg)
    want = _per_mjdata_rollout(model.native_model(bcfg, xml), bcfg, c, p, cfg, q0)
    assert shows(want)  # the case exercises what it is named for
    for nthread in (1, 2):
        got = native.rollout(model.native_model(bcfg, xml), bcfg, c, p, cfg, nthread=nthread, qpos0=q0)
        for k in ("alive", "fall_time", "diverged", "steps", "touchdowns", "time", "qpos", "qvel", "torque",
                  "contacts"):  # fmt: skip
            np.testing.assert_array_equal(getattr(got, k), getattr(want, k), err_msg=f"{name} {k} nthread={nthread}")


def test_touch_sensors_equal_the_contact_normal_sums(native_model):
    """On the sensorized model the touch sensors read exactly `foot_forces` (mj_contactForce
    normal sum per foot), step by step through a push, a lifted foot and a landing."""
    tm, adr = native.with_touch(native_model)
    assert tm.nsensor == 2 and tm.nsite == native_model.nsite + 2
    d = mujoco.MjData(tm)
    d.qpos[:] = [0.0, -0.005, 0.0, 0.15, -0.05, -0.1, 0.0]
    geoms, seen = model.foot_geom_ids(tm), []
    for i in range(400):
        d.ctrl[:] = [0.0, 0.0, 0.0, 0.0] if i < 100 else [-150.0, 200.0, 0.0, 0.0]
        mujoco.mj_step(tm, d)
        f = native.foot_forces(tm, d, geoms)
        np.testing.assert_array_equal(d.sensordata[adr], f)
        seen.append(f)
    seen = np.array(seen)
    assert seen.max() > 100 and (seen == 0).any()  # loaded and unloaded feet both occur


def test_with_touch_takes_mjcf_and_refuses_models_it_cannot_rebuild(native_model):
    tm, adr = native.with_touch(model.mjcf())
    assert native.with_touch(tm)[0] is tm and list(native.with_touch(tm)[1]) == list(adr)
    bare = mujoco.MjModel.from_xml_string(model.mjcf())  # not from model.native_model: no MJCF text
    with pytest.raises(ConfigError, match="needs the model's MJCF"):
        native.with_touch(bare)
    edited = model.native_model()
    edited.opt.timestep = 0.002
    with pytest.raises(ConfigError, match="opt.timestep differs"):
        native.with_touch(edited)
    with pytest.raises(ConfigError, match="no sphere geom foot_l"):
        native.with_touch(model.mjcf().replace('name="foot_l"', 'name="paw_l"'))


def test_native_act_follows_the_triggers_as_controllers_act():
    """The numpy mirror of a triggered controller (genomes/stand_step.py: trigger either way, per-stage
    successors, one swing foot's touchdown) switches and acts as `controllers.act`, state for state."""
    from genomes import base as genomes

    enc = genomes.get("stand_step")
    rng = np.random.default_rng(3)
    g = rng.uniform(enc.lower, enc.upper, (16, enc.size)).astype(np.float32)
    ctrls = jax.vmap(enc.decode)(jnp.asarray(g))
    c = native.to_numpy(ctrls)
    stage, t0, q0 = np.zeros(16, np.int64), np.zeros(16), np.zeros((16, 6))
    js = jax.vmap(ctl.init_state, in_axes=(0, None))(jnp.zeros((16, 12)), 0.0)
    act = jax.jit(jax.vmap(ctl.act, in_axes=(0, 0, 0, None, 0)))
    seen = set()
    for i in range(60):
        x = rng.normal(0.0, 0.15, (16, 12)).astype(np.float32)
        td = rng.random((16, 2)) < 0.2
        t = np.float32(0.05 * i)
        u, stage, t0, q0 = native.act(c, stage, t0, q0, x.astype(np.float64), np.float64(t), td)
        ju, js = act(ctrls, js, jnp.asarray(x), t, jnp.asarray(td))
        np.testing.assert_array_equal(stage, np.asarray(js.stage))
        np.testing.assert_allclose(u, np.asarray(ju), rtol=1e-4, atol=1e-2)
        seen |= set(stage.tolist())
    assert seen == {0, 1, 2, 3, 4}  # both steps and both stances were reached
