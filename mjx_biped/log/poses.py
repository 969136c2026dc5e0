"""World poses of every body, geom and site along a trajectory, from its qpos frames.

Native MuJoCo forward kinematics (`mj_kinematics`) on the logged model: exact for the
logged positions, independent of how (MJX or native) the trajectory was simulated.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np


@dataclasses.dataclass(frozen=True)
class Poses:
    """(F, ...) arrays; quaternions are MuJoCo's (w, x, y, z)."""

    body_pos: np.ndarray  # (F, nbody, 3)
    body_quat: np.ndarray  # (F, nbody, 4)
    geom_pos: np.ndarray  # (F, ngeom, 3)
    geom_quat: np.ndarray  # (F, ngeom, 4)
    site_pos: np.ndarray  # (F, nsite, 3)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) quaternions (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def link_poses(model: mujoco.MjModel, qpos: np.ndarray) -> Poses:
    """Forward kinematics of every frame of `qpos` (F, nq)."""
    qpos = np.asarray(qpos, dtype=np.float64)
    d = mujoco.MjData(model)
    n = qpos.shape[0]
    body_pos, body_quat = np.empty((n, model.nbody, 3)), np.empty((n, model.nbody, 4))
    geom_pos, site_pos = np.empty((n, model.ngeom, 3)), np.empty((n, model.nsite, 3))
    for f in range(n):
        d.qpos[:] = qpos[f]
        mujoco.mj_kinematics(model, d)
        body_pos[f], body_quat[f], geom_pos[f], site_pos[f] = d.xpos, d.xquat, d.geom_xpos, d.site_xpos
    # a geom's world orientation: its body's, then its own local one (fixed at compile time)
    geom_quat = quat_mul(body_quat[:, model.geom_bodyid], np.asarray(model.geom_quat)[None])
    return Poses(body_pos, body_quat, geom_pos, geom_quat, site_pos)


def name(model: mujoco.MjModel, kind: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, kind, i) or f"{kind.name.removeprefix('mjOBJ_').lower()}{i}"
