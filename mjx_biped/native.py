"""The CPU peer: the same controllers on native MuJoCo (`mujoco.batch`, all cores, numpy).

A numpy mirror of `controllers.act`, `coords` and the fall test, so MJX results can be
checked against native MuJoCo on the same MJCF. Native MuJoCo silently resets a diverged
simulation (warning BADQACC): we read `warning` and count that as diverged and fallen.
"""

from __future__ import annotations

import dataclasses

import jax
import mujoco
import numpy as np
from mujoco import batch as mj_batch

from mjx_biped.controllers import Controller
from mjx_biped.disturbance import Push
from mjx_biped.episode import EpisodeConfig
from mjx_biped.feet import min_air_steps
from mjx_biped.model import BipedConfig, site_ids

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
    time: np.ndarray | None = None  # (F,)
    qpos: np.ndarray | None = None  # (B, F, 7)
    qvel: np.ndarray | None = None
    torque: np.ndarray | None = None  # (B, F, 6)
    contacts: np.ndarray | None = None  # (B, F, 2)


def act(ctrl: dict, stage, t0, q_start, x, t, touchdown):
    """Batched numpy `controllers.act`; ctrl holds numpy arrays with a leading B axis."""
    K, target, bias, duration, ramp = (ctrl[k] for k in ("K", "target", "bias", "duration", "ramp"))
    n = K.shape[1]
    rows = np.arange(K.shape[0])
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
    d.update(switch=ctrls.switch, loop_to=ctrls.loop_to)
    return d


def rollout(
    model: mujoco.MjModel,
    bcfg: BipedConfig,
    ctrls: Controller,
    pushes: Push,
    cfg: EpisodeConfig,
    nthread: int = 0,
    qpos0: np.ndarray | None = None,
) -> NativeResult:
    """Run B episodes on native MuJoCo; controllers/pushes batched as for `episode.rollout`."""
    c = to_numpy(ctrls)
    B = c["K"].shape[0]
    force, start, length = (
        np.asarray(getattr(pushes, k), np.float64).reshape(B, -1) for k in ("force", "start", "length")
    )
    sim = mj_batch.Batch(model, nsim=B, nthread=nthread)
    qpos, qvel, ctrl_in = sim.bind("qpos"), sim.bind("qvel"), sim.bind("ctrl")
    xfrc, site = sim.bind("xfrc_applied"), sim.bind("site_xpos")
    if qpos0 is not None:
        qpos[:] = qpos0
    sim.forward()
    s = site_ids(model)
    ankles, knees = [s["ankle_l"], s["ankle_r"]], [s["knee_l"], s["knee_r"]]
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    calves = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("calf_l", "calf_r")]
    dt = model.opt.timestep
    n = cfg.n_steps(dt)
    stage = np.zeros(B, np.int64)
    t0 = np.zeros(B)
    x = np.concatenate([qpos @ _SEED.T, qvel @ _SEED.T], axis=1)
    q_start = x[:, :6].copy()
    alive, diverged = np.ones(B, bool), np.zeros(B, bool)
    fall = np.full(B, cfg.duration)
    prev = site[:, ankles, 2] - bcfg.foot_radius <= bcfg.contact_height
    air = np.zeros((B, 2), np.int64)  # steps each foot has been in the air
    air_steps = min_air_steps(cfg.min_air_time, dt)
    frames: list[tuple] = []
    torque = np.zeros((B, 6))

    def record(t):
        frames.append((t, qpos.copy(), qvel.copy(), torque.copy(), prev.copy()))

    if cfg.record_every:
        record(0.0)
    for i in range(n):
        t = i * dt
        x = np.concatenate([qpos @ _SEED.T, qvel @ _SEED.T], axis=1)
        contacts = site[:, ankles, 2] - bcfg.foot_radius <= bcfg.contact_height
        touchdown = np.any(contacts & ~prev & (air >= air_steps), axis=1)  # as mjx_biped.feet
        air = np.where(contacts, 0, air + 1)
        u, stage, t0, q_start = act(c, stage, t0, q_start, x, t, touchdown)
        ank = np.clip(u[:, [0, 3]], -bcfg.ankle_max, bcfg.ankle_max)
        if bcfg.stance_only_ankle:
            ank = np.where(contacts, ank, 0.0)
        torque = u.copy()
        torque[:, [0, 3]] = ank
        ctrl_in[:] = u[:, [2, 1, 5, 4]]
        xfrc[:] = 0.0
        xfrc[:, calves, 4] = ank
        overlap = np.clip(np.minimum(t + dt, start + length) - np.maximum(t, start), 0.0, dt)
        xfrc[:, torso, 0] = np.sum(force * overlap, axis=1) / dt
        sim.step()
        bad = (sim.warning[:, _BADQACC, 0] > 0) | ~np.all(np.isfinite(qpos), axis=1)
        hip_z = site[:, s["hip"], 2]
        lows = site[:, knees + [s["hip"], s["head"]], 2]
        fell = alive & (bad | (hip_z < cfg.min_hip_height) | (np.abs(qpos[:, 2]) > cfg.max_pitch)
                        | np.any(lows < cfg.min_body_height, axis=1))  # fmt: skip
        diverged |= alive & bad
        fall = np.where(fell, t + dt, fall)
        alive &= ~fell
        prev = contacts
        if cfg.record_every and (i + 1) % cfg.record_every == 0:
            record((i + 1) * dt)
    out = NativeResult(alive=alive, fall_time=fall, diverged=diverged)
    if frames:
        out.time = np.array([f[0] for f in frames])
        out.qpos, out.qvel, out.torque, out.contacts = (np.stack([f[k] for f in frames], axis=1) for k in (1, 2, 3, 4))
    return out


def single(ctrl: Controller) -> Controller:
    """Add a batch axis of 1 to an unbatched controller."""
    return jax.tree_util.tree_map(lambda a: a[None], ctrl) if ctrl.K.ndim == 3 else ctrl
