"""The CPU peer: the same controllers on native MuJoCo (numpy, `mujoco.batch` on all cores).

A numpy mirror of `controllers.act`, `coords` (motor and ankle limits, contact from the
feet's normal forces), `feet` (the same `feet.events`) and the fall tests, so MJX results
can be checked against native MuJoCo on the same MJCF. Native MuJoCo silently resets a
diverged simulation (warning BADQACC): we read `warning` and count that as diverged and
fallen. The simulations run on one `mujoco.batch.Batch` (`nthread` threads, 0: all CPUs),
which cannot expose constraint forces; each foot's contact normal force comes instead from a
touch sensor on a site around its sphere, added by `with_touch` to the model's MJCF for this
peer only (sensors leave the dynamics alone; the sum equals `foot_forces`, whose
mj_contactForce normal sum tests/test_native.py checks it against bit for bit).
"""

from __future__ import annotations

import dataclasses

import jax
import mujoco
import mujoco.batch
import numpy as np

from mjx_biped.errors import ConfigError
from mjx_biped.sim import feet
from mjx_biped.sim.controllers import Controller
from mjx_biped.sim.disturbance import Push
from mjx_biped.sim.episode import EpisodeConfig
from mjx_biped.sim.episode_types import link_floor_heights
from mjx_biped.sim.model import BipedConfig, site_ids, source_mjcf
from mjx_biped.sim.settle import settled_qpos

_SEED = np.array(
    [[0, 0, 1, 1, 1, 0, 0], [0, 0, 0, 0, 1, 0, 0], [0, 0, 0, 1, 0, 0, 0],
     [0, 0, 1, 0, 0, 1, 1], [0, 0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 1, 0]], dtype=np.float64,
)  # fmt: skip
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)
TOUCH = ("touch_l", "touch_r")  # the sites and sensors `with_touch` adds, [left, right]
_TOUCH_SCALE = 3.0  # site radius / foot radius: holds the contact point (within a radius of the centre)
# model fields the rebuilt model must share with the given one (sites and sensors aside)
_PHYSICS = ("body_", "jnt_", "dof_", "geom_", "pair_", "actuator_", "qpos0", "qpos_spring")


@dataclasses.dataclass
class NativeResult:
    alive: np.ndarray  # (B,)
    fall_time: np.ndarray  # (B,)
    diverged: np.ndarray  # (B,)
    steps: np.ndarray | None = None  # (B,) as Metrics.steps
    touchdowns: np.ndarray | None = None  # (B, 2)
    time: np.ndarray | None = None  # (F,)
    qpos: np.ndarray | None = None  # (B, F, 7)
    qvel: np.ndarray | None = None
    torque: np.ndarray | None = None  # (B, F, 6)
    contacts: np.ndarray | None = None  # (B, F, 2) feet on the ground (after each frame's last step)
    distance: np.ndarray | None = None  # (B,) as Metrics.distance: COM x travelled, to the end or the fall


def act(ctrl: dict, stage, t0, q_start, x, t, touchdown):
    """Batched numpy `controllers.act`; ctrl holds numpy arrays with a leading B axis."""
    K, target, bias, duration, ramp = (ctrl[k] for k in ("K", "target", "bias", "duration", "ramp"))
    n = K.shape[1]
    rows = np.arange(K.shape[0])
    if touchdown.ndim == 2:  # per foot [left, right], as controllers.act
        feet_ = np.asarray(ctrl["switch_foot"], np.int64)[stage] if ctrl["switch_foot"] else np.full(len(rows), -1)
        touchdown = np.where(feet_ < 0, np.any(touchdown, axis=1), touchdown[rows, np.clip(feet_, 0, 1)])
    if n > 1:
        elapsed = t - t0
        time_up = elapsed >= duration[rows, stage]
        due = {"time": time_up, "touchdown": touchdown, "either": time_up | touchdown}[ctrl["switch"]]
        loop_to = ctrl["loop_to"]
        if ctrl["trigger"] is not None and ctrl["successor"]:
            nxt = np.asarray(ctrl["successor"], np.int64)[stage]
        else:
            nxt = np.where(stage == n - 1, loop_to if loop_to >= 0 else stage, stage + 1)
        go = due & (nxt != stage)
        if ctrl["trigger"] is not None:
            w = np.einsum("bj,bj->b", ctrl["trigger"][rows, stage], x)
            up = np.asarray(ctrl["trigger_up"], np.int64)[stage]
            down = np.asarray(ctrl["trigger_down"], np.int64)[stage]
            rise, fall = (w >= 1.0) & (up >= 0), (w <= -1.0) & (down >= 0)
            nxt = np.where(rise, up, np.where(fall, down, nxt))
            go = go | rise | fall
        stage = np.where(go, nxt, stage)
        t0 = np.where(go, t, t0)
        q_start = np.where(go[:, None], x[:, :6], q_start)
    tgt = target[rows, stage]
    r = ramp[rows, stage]
    alpha = np.where(r > 0, np.clip((t - t0) / np.where(r > 0, r, 1.0), 0, 1), 1.0)
    angles = q_start + alpha[:, None] * (tgt[:, :6] - q_start)
    x_star = np.concatenate([angles, tgt[:, 6:]], axis=1)
    u = bias[rows, stage] - np.einsum("bij,bj->bi", K[rows, stage], x - x_star)
    return u, stage, t0, q_start


def to_numpy(ctrls: Controller) -> dict:
    d = {k: np.asarray(getattr(ctrls, k), dtype=np.float64) for k in ("K", "target", "bias", "duration", "ramp")}
    if d["K"].ndim == 3:
        d = {k: v[None] for k, v in d.items()}
    d.update(switch=ctrls.switch, loop_to=ctrls.loop_to, switch_foot=tuple(getattr(ctrls, "switch_foot", ())))
    trig = np.asarray(ctrls.trigger, np.float64) if ctrls.triggered else None
    d.update(trigger=None if trig is None else (trig[None] if trig.ndim == 2 else trig),
             successor=ctrls.successor, trigger_up=ctrls.trigger_up, trigger_down=ctrls.trigger_down)  # fmt: skip
    return d


def foot_forces(model: mujoco.MjModel, data: mujoco.MjData, foot_geoms: tuple[int, int]) -> np.ndarray:
    """Normal force (N) of each foot's floor contacts, [left, right] (`mujoco.mj_contactForce`)."""
    out, f6 = np.zeros(2), np.zeros(6)
    if data.ncon:
        geoms = data.contact.geom.tolist()  # one read: each `data.contact` access builds a view
        for i, pair in enumerate(geoms):
            mujoco.mj_contactForce(model, data, i, f6)
            for k, g in enumerate(foot_geoms):
                if g in pair:
                    out[k] += f6[0]
    return out


def ankle_torques(bcfg: BipedConfig, u: np.ndarray, contacts: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """(B, 2) acting ankle torques, as `coords.ankle_torques`."""
    tau = u[:, [0, 3]]
    if bcfg.ankle != "off":
        limit = bcfg.ankle_limit
        if bcfg.ankle == "load":
            limit = np.minimum(np.maximum(forces, 0.0) * bcfg.ankle_lever, bcfg.ankle_limit)
        tau = np.clip(tau, -limit, limit)
    return np.where(contacts, tau, 0.0) if bcfg.stance_only_ankle else tau


def _physics_differs(a: mujoco.MjModel, b: mujoco.MjModel) -> str | None:
    """The first field of the dynamics (options, bodies, joints, geoms, pairs, actuators) where
    `a` and `b` differ, or None."""
    for k in dir(a.opt):
        if not k.startswith("_") and not np.array_equal(getattr(a.opt, k), getattr(b.opt, k)):
            return f"opt.{k}"
    for k in dir(a):
        if k.startswith(_PHYSICS) and isinstance(getattr(a, k), np.ndarray):
            if not np.array_equal(getattr(a, k), getattr(b, k)):
                return k
    return None


def with_touch(model: mujoco.MjModel | str) -> tuple[mujoco.MjModel, np.ndarray]:
    """The model with a touch sensor per foot, and the sensors' `sensordata` indices [l, r].

    `model`: MJCF text, or a model with those sensors (returned as is), or one built by
    `model.native_model` (its MJCF text is recompiled with them, and must give the same
    dynamics). Each site `touch_<side>` sits on `foot_<side>`'s body at the sphere's centre,
    `_TOUCH_SCALE` radii wide; only that body's contacts (the foot's) count."""
    if isinstance(model, mujoco.MjModel) and all(
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, n) >= 0 for n in TOUCH
    ):
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, n) for n in TOUCH]
        if any(model.sensor_type[i] != mujoco.mjtSensor.mjSENS_TOUCH for i in ids):
            raise ConfigError(f"native: sensors {TOUCH} must be touch sensors")
        return model, model.sensor_adr[ids]
    xml = model if isinstance(model, str) else source_mjcf(model)
    if xml is None:
        raise ConfigError(
            "native: the peer reads the feet's contact forces from touch sensors, so it needs the "
            "model's MJCF: pass a model from model.native_model(cfg, xml), the MJCF text, or a model "
            f"with touch sensors named {TOUCH}"
        )
    try:
        spec = mujoco.MjSpec.from_string(xml)
        for side, name in zip("lr", TOUCH, strict=True):
            foot = spec.geom(f"foot_{side}")
            if foot is None or foot.type != mujoco.mjtGeom.mjGEOM_SPHERE:
                raise ConfigError(f"native: the MJCF has no sphere geom foot_{side} for touch sensor {name}")
            foot.parent.add_site(name=name, pos=foot.pos, size=[_TOUCH_SCALE * foot.size[0], 0, 0])
            spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=mujoco.mjtObj.mjOBJ_SITE,
                            objname=name)  # fmt: skip
        touched = spec.compile()
    except ValueError as e:  # MjSpec's parse and compile errors
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(f"native: could not add touch sensors {TOUCH} to the MJCF: {e}") from e
    if isinstance(model, mujoco.MjModel) and (field := _physics_differs(model, touched)) is not None:
        raise ConfigError(f"native: the model's {field} differs from its MJCF text (edited after compiling?)")
    return touched, touched.sensor_adr[[mujoco.mj_name2id(touched, mujoco.mjtObj.mjOBJ_SENSOR, n) for n in TOUCH]]


def rollout(
    model: mujoco.MjModel | str,
    bcfg: BipedConfig,
    ctrls: Controller,
    pushes: Push,
    cfg: EpisodeConfig,
    nthread: int = 0,
    qpos0: np.ndarray | None = None,
    qvel0: np.ndarray | None = None,
) -> NativeResult:
    """Run B episodes on native MuJoCo; controllers/pushes batched as for `episode.rollout`.

    `model`: as for `with_touch`; `nthread`: the batch's threads (0: all CPUs). Results do not
    depend on it (`mujoco.batch` is bit-identical to one MjData per simulation)."""
    model, touch = with_touch(model)
    c = to_numpy(ctrls)
    B = c["K"].shape[0]
    force, start, length = (
        np.asarray(getattr(pushes, k), np.float64).reshape(B, -1) for k in ("force", "start", "length")
    )
    sim = mujoco.batch.Batch(model, nsim=B, nthread=nthread)
    qpos, qvel, ctrl_in = sim.bind("qpos"), sim.bind("qvel"), sim.bind("ctrl")
    xfrc, site, sensors = sim.bind("xfrc_applied"), sim.bind("site_xpos"), sim.bind("sensordata")
    subtree_com = sim.bind("subtree_com")
    if qpos0 is None and cfg.start == "settled":  # the model's own equilibrium, float64
        qpos0 = settled_qpos(model)
    if qpos0 is not None:
        qpos[:] = qpos0
    if qvel0 is not None:
        qvel[:] = qvel0
    sim.forward()
    s = site_ids(model)
    ankles, knees = [s["ankle_l"], s["ankle_r"]], [s["knee_l"], s["knee_r"]]
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    calves = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("calf_l", "calf_r")]
    dt = model.opt.timestep
    n = cfg.n_steps(dt)

    def on_ground():  # after a step: the forces and kinematics of the state before it, as mj_step
        forces = sensors[:, touch]
        if bcfg.contact == "height":
            return forces, site[:, ankles, 2] - bcfg.foot_radius <= bcfg.contact_height
        return forces, forces > bcfg.contact_force

    com0 = subtree_com[:, 1, 0].copy()  # the torso's subtree: the whole body
    com = com0.copy()
    stage = np.zeros(B, np.int64)
    t0 = np.zeros(B)
    q_start = qpos @ _SEED.T
    alive, diverged = np.ones(B, bool), np.zeros(B, bool)
    fall = np.full(B, cfg.duration)
    steps, touchdowns = np.zeros(B, np.int64), np.zeros((B, 2), np.int64)
    forces, contacts = on_ground()
    prev = contacts
    fs = feet.initial(site[:, ankles, 0])
    flight = np.zeros(B, np.int64)
    air_steps = feet.min_air_steps(cfg.min_air_time, dt)
    max_flight = cfg.max_flight_steps(dt)
    frames: list[tuple] = []
    walking = cfg.steps == "walking"
    landed = np.zeros((B, n), bool)  # a step landed in step i, alive
    torque = np.zeros((B, 6))

    def record(t):
        frames.append((t, qpos.copy(), qvel.copy(), torque.copy(), contacts.copy()))

    if cfg.record_every:
        record(0.0)
    for i in range(n):
        t = i * dt
        x = np.concatenate([qpos @ _SEED.T, qvel @ _SEED.T], axis=1)
        touchdown, stepped, fs = feet.events(fs, prev, contacts, site[:, ankles, 0], air_steps, cfg.min_step_length,
                                             stance=walking)  # fmt: skip
        u, stage, t0, q_start = act(c, stage, t0, q_start, x, t, touchdown)
        torque = u.copy()
        torque[:, [1, 2, 4, 5]] = np.clip(u[:, [1, 2, 4, 5]], -bcfg.motor_limit, bcfg.motor_limit)
        torque[:, [0, 3]] = ankle_torques(bcfg, u, contacts, forces)
        overlap = np.clip(np.minimum(t + dt, start + length) - np.maximum(t, start), 0.0, dt)
        ctrl_in[:] = torque[:, [2, 1, 5, 4]]
        xfrc[:] = 0.0
        xfrc[:, calves, 4] = torque[:, [0, 3]]
        xfrc[:, torso, 0] = np.sum(force * overlap, axis=1) / dt
        sim.step()
        bad = (sim.warning[:, _BADQACC, 1] > 0) | ~np.all(np.isfinite(qpos), axis=1)
        prev = contacts
        forces, contacts = on_ground()
        flight = np.where(np.any(contacts, axis=1), 0, flight + 1)
        hip_z = site[:, s["hip"], 2]
        lows = site[:, knees + [s["hip"], s["head"]], 2]
        fell = alive & (bad | (hip_z < cfg.min_hip_height) | (np.abs(qpos[:, 2]) > cfg.max_pitch)
                        | np.any(lows < cfg.min_body_height, axis=1) | (hip_z > cfg.max_hip_height)
                        | (flight > max_flight))  # fmt: skip
        if cfg.link_fall:
            mid = 0.5 * (site[:, knees, 2] + site[:, ankles, 2])
            links = np.concatenate([site[:, knees, 2], mid, lows[:, 2:]], axis=1)
            fell |= alive & np.any(links < np.asarray(link_floor_heights()), axis=1)
        steps += np.where(alive, np.sum(stepped, axis=1), 0)
        landed[:, i] = alive & np.any(stepped, axis=1)
        touchdowns += np.where(alive[:, None], touchdown, 0)
        diverged |= alive & bad
        fall = np.where(fell, t + dt, fall)
        com = np.where(alive, subtree_com[:, 1, 0], com)  # alive at the step's start: its end state counts
        alive &= ~fell
        if cfg.record_every and (i + 1) % cfg.record_every == 0:
            record((i + 1) * dt)
    if walking:  # `step_hold`: a landing counts if the episode is alive hold steps later, or at its end
        last = np.where(alive, n - 1, np.round(fall / dt).astype(np.int64) - 1 - cfg.hold_steps(dt))
        steps = np.array([int(np.sum(landed[b, : max(last[b] + 1, 0)])) for b in range(B)], np.int64)
    out = NativeResult(alive=alive, fall_time=fall, diverged=diverged, steps=steps, touchdowns=touchdowns,
                       distance=com - com0)  # fmt: skip
    if frames:
        out.time = np.array([f[0] for f in frames])
        out.qpos, out.qvel, out.torque, out.contacts = (np.stack([f[k] for f in frames], axis=1) for k in (1, 2, 3, 4))
    return out


def single(ctrl: Controller) -> Controller:
    """Add a batch axis of 1 to an unbatched controller."""
    return jax.tree_util.tree_map(lambda a: a[None], ctrl) if ctrl.K.ndim == 3 else ctrl
