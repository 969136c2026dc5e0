"""The CPU peer: the same controllers on native MuJoCo (numpy, one MjData per simulation).

A numpy mirror of `controllers.act`, `coords` (motor and ankle limits, contact from the
feet's normal forces), `feet` (the same `feet.events`) and the fall tests, so MJX results
can be checked against native MuJoCo on the same MJCF. Native MuJoCo silently resets a
diverged simulation (warning BADQACC): we read `warning` and count that as diverged and
fallen. Each simulation is its own MjData, stepped in turn (`mujoco.batch` cannot expose
the constraint forces the contact and ankle rules need): correctness over speed.
"""

from __future__ import annotations

import dataclasses

import jax
import mujoco
import numpy as np

from mjx_biped import feet
from mjx_biped.controllers import Controller
from mjx_biped.disturbance import Push
from mjx_biped.episode import EpisodeConfig
from mjx_biped.model import BipedConfig, foot_geom_ids, site_ids

_SEED = np.array(
    [[0, 0, 1, 1, 1, 0, 0], [0, 0, 0, 0, 1, 0, 0], [0, 0, 0, 1, 0, 0, 0],
     [0, 0, 1, 0, 0, 1, 1], [0, 0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 0, 1, 0]], dtype=np.float64,
)  # fmt: skip
_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)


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
        nxt = np.where(stage == n - 1, loop_to if loop_to >= 0 else stage, stage + 1)
        go = due & (nxt != stage)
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
        limit = bcfg.ankle_limit if bcfg.ankle == "fixed" else np.maximum(forces, 0.0) * bcfg.ankle_lever
        tau = np.clip(tau, -limit, limit)
    return np.where(contacts, tau, 0.0) if bcfg.stance_only_ankle else tau


def rollout(
    model: mujoco.MjModel,
    bcfg: BipedConfig,
    ctrls: Controller,
    pushes: Push,
    cfg: EpisodeConfig,
    nthread: int = 0,
    qpos0: np.ndarray | None = None,
) -> NativeResult:
    """Run B episodes on native MuJoCo; controllers/pushes batched as for `episode.rollout`.

    `nthread` is accepted for callers of the `mujoco.batch` version and ignored."""
    del nthread
    c = to_numpy(ctrls)
    B = c["K"].shape[0]
    force, start, length = (
        np.asarray(getattr(pushes, k), np.float64).reshape(B, -1) for k in ("force", "start", "length")
    )
    sims = [mujoco.MjData(model) for _ in range(B)]
    for b, d in enumerate(sims):
        if qpos0 is not None:
            d.qpos[:] = np.asarray(qpos0)[b] if np.ndim(qpos0) == 2 else qpos0
        mujoco.mj_forward(model, d)
    s = site_ids(model)
    ankles, knees = [s["ankle_l"], s["ankle_r"]], [s["knee_l"], s["knee_r"]]
    geoms = foot_geom_ids(model)
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    calves = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("calf_l", "calf_r")]
    dt = model.opt.timestep
    n = cfg.n_steps(dt)
    get = lambda name: np.stack([getattr(d, name) for d in sims])  # noqa: E731

    def on_ground():
        forces = np.stack([foot_forces(model, d, geoms) for d in sims])
        if bcfg.contact == "height":
            return forces, get("site_xpos")[:, ankles, 2] - bcfg.foot_radius <= bcfg.contact_height
        return forces, forces > bcfg.contact_force

    qpos, qvel = get("qpos"), get("qvel")
    stage = np.zeros(B, np.int64)
    t0 = np.zeros(B)
    q_start = (qpos @ _SEED.T).copy()
    alive, diverged = np.ones(B, bool), np.zeros(B, bool)
    fall = np.full(B, cfg.duration)
    steps, touchdowns = np.zeros(B, np.int64), np.zeros((B, 2), np.int64)
    forces, contacts = on_ground()
    prev = contacts
    fs = feet.initial(get("site_xpos")[:, ankles, 0])
    flight = np.zeros(B, np.int64)
    air_steps = feet.min_air_steps(cfg.min_air_time, dt)
    max_flight = cfg.max_flight_steps(dt)
    frames: list[tuple] = []
    torque = np.zeros((B, 6))

    def record(t):
        frames.append((t, qpos.copy(), qvel.copy(), torque.copy(), contacts.copy()))

    if cfg.record_every:
        record(0.0)
    for i in range(n):
        t = i * dt
        x = np.concatenate([qpos @ _SEED.T, qvel @ _SEED.T], axis=1)
        feet_x = get("site_xpos")[:, ankles, 0]
        touchdown, stepped, fs = feet.events(fs, prev, contacts, feet_x, air_steps, cfg.min_step_length)
        u, stage, t0, q_start = act(c, stage, t0, q_start, x, t, touchdown)
        torque = u.copy()
        torque[:, [1, 2, 4, 5]] = np.clip(u[:, [1, 2, 4, 5]], -bcfg.motor_limit, bcfg.motor_limit)
        torque[:, [0, 3]] = ankle_torques(bcfg, u, contacts, forces)
        overlap = np.clip(np.minimum(t + dt, start + length) - np.maximum(t, start), 0.0, dt)
        push = np.sum(force * overlap, axis=1) / dt
        for d, tb, pb in zip(sims, torque.tolist(), push.tolist(), strict=True):
            d.ctrl[:] = (tb[2], tb[1], tb[5], tb[4])
            xf = d.xfrc_applied
            xf[:] = 0.0
            xf[calves[0], 4], xf[calves[1], 4], xf[torso, 0] = tb[0], tb[3], pb
            mujoco.mj_step(model, d)
        qpos, qvel, site = get("qpos"), get("qvel"), get("site_xpos")
        bad = np.array([d.warning[_BADQACC].number > 0 for d in sims]) | ~np.all(np.isfinite(qpos), axis=1)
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
    out = NativeResult(alive=alive, fall_time=fall, diverged=diverged, steps=steps, touchdowns=touchdowns)
    if frames:
        out.time = np.array([f[0] for f in frames])
        out.qpos, out.qvel, out.torque, out.contacts = (np.stack([f[k] for f in frames], axis=1) for k in (1, 2, 3, 4))
    return out


def single(ctrl: Controller) -> Controller:
    """Add a batch axis of 1 to an unbatched controller."""
    return jax.tree_util.tree_map(lambda a: a[None], ctrl) if ctrl.K.ndim == 3 else ctrl
