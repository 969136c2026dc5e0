"""Seed coordinates and how seed torques act on the MJX model.

The seed state is the 12-vector
    x = [ankle_l, knee_l, hip_l, ankle_r, knee_r, hip_r, and the same 6 rates]
with (all angles in radians, positive = rotation about +y, i.e. tipping forward):
    ankle = absolute calf angle from vertical = pitch + hip + knee  (0 standing;
            the seed's "90 degrees" is the calf perpendicular to the ground)
    knee  = calf angle relative to the thigh
    hip   = thigh angle relative to the torso
The seed torque vector u has the same order [ankle_l, knee_l, hip_l, ankle_r, knee_r, hip_r].
Knee and hip torques drive the hinge motors, clipped to +-motor_limit; an ankle torque acts
on the calf about +y with its reaction in the ground, only while that foot is on the ground,
clipped to the ankle limit (fixed, proportional to that foot's normal force, or none).

Foot loads come from the contact solver: the normal force of each foot's contact in the
latest constraint solution held by the data (after `mjx.step`, the force that acted in the
step just taken; after `mjx.forward`, the one it computed).
"""

from __future__ import annotations

import jax.numpy as jnp
from mujoco import mjx

from mjx_biped.sim.model import CONDIM, Biped

SEED_NAMES = ("ankle_l", "knee_l", "hip_l", "ankle_r", "knee_r", "hip_r")
STATE_NAMES = SEED_NAMES + tuple(f"d{n}" for n in SEED_NAMES)
# Rows of the 6x7 map from qpos [x, z, pitch, hip_l, knee_l, hip_r, knee_r] to seed angles.
_SEED_FROM_QPOS = jnp.array(
    [
        [0, 0, 1, 1, 1, 0, 0],  # ankle_l = pitch + hip_l + knee_l
        [0, 0, 0, 0, 1, 0, 0],  # knee_l
        [0, 0, 0, 1, 0, 0, 0],  # hip_l
        [0, 0, 1, 0, 0, 1, 1],  # ankle_r
        [0, 0, 0, 0, 0, 0, 1],  # knee_r
        [0, 0, 0, 0, 0, 1, 0],  # hip_r
    ],
    dtype=jnp.float32,
)


def seed_angles(qpos: jnp.ndarray) -> jnp.ndarray:
    """The 6 seed angles from a qpos vector (or a batch of them on the last axis)."""
    return qpos @ _SEED_FROM_QPOS.T.astype(qpos.dtype)


def seed_state(data: mjx.Data) -> jnp.ndarray:
    """The seed's 12-vector (angles then rates) of an MJX (or native) state."""
    return jnp.concatenate([seed_angles(data.qpos), seed_angles(data.qvel)], axis=-1)


def seed_from_qpos_matrix() -> jnp.ndarray:
    """The linear map (6x7) from qpos to seed angles; qvel maps the same way."""
    return _SEED_FROM_QPOS


def foot_heights(biped: Biped, data: mjx.Data) -> jnp.ndarray:
    """Height of each foot sphere's bottom above the floor, [left, right]."""
    ankles = data.site_xpos[jnp.array(biped.ankle_sites), 2]
    return ankles - biped.config.foot_radius


def foot_forces(biped: Biped, data: mjx.Data) -> jnp.ndarray:
    """Normal force (N) of each foot's floor contact, [left, right], from data's efc_force.

    Pyramidal cone: the normal force is the sum of the 2 (condim - 1) pyramid edge forces
    (as `mujoco.mj_contactForce`); elliptic: the contact's first row."""
    impl = getattr(data, "_impl", data)
    con = impl.contact
    rows = 1 if biped.config.cone == "elliptic" else 2 * (CONDIM - 1)
    per_contact = jnp.sum(impl.efc_force[con.efc_address[:, None] + jnp.arange(rows)], axis=-1)
    is_foot = jnp.any(con.geom[:, :, None] == jnp.array(biped.foot_geoms), axis=1)  # (ncon, 2)
    return jnp.sum(jnp.where(is_foot, per_contact[:, None], 0.0), axis=0)


def ground_force(biped: Biped, data: mjx.Data) -> jnp.ndarray:
    """Total force (N) the floor exerts on the feet, [horizontal x, vertical z], world frame.

    From the same constraint solution as `foot_forces`: each foot contact's force decoded to
    its contact frame as `mujoco.mj_contactForce` does (pyramidal: normal = sum of the edge
    forces, tangent i = mu_i (f_2i - f_2i+1)), rotated to the world and signed as acting on the
    foot. This is the exact ground reaction of the step, not an estimate from accelerations."""
    impl = getattr(data, "_impl", data)
    con = impl.contact
    if biped.config.cone == "elliptic":
        local = impl.efc_force[con.efc_address[:, None] + jnp.arange(CONDIM)]
    else:
        edges = impl.efc_force[con.efc_address[:, None] + jnp.arange(2 * (CONDIM - 1))]
        tangent = (edges[:, 0::2] - edges[:, 1::2]) * con.friction[:, : CONDIM - 1]
        local = jnp.concatenate([jnp.sum(edges, axis=-1, keepdims=True), tangent], axis=-1)
    world = jnp.einsum("cij,ci->cj", con.frame, local)  # frame rows: normal, tangent 1, tangent 2
    feet = jnp.array(biped.foot_geoms)
    # the frame's normal points from geom1 to geom2, and the force pushes geom2 along it
    sign = jnp.where(jnp.any(con.geom[:, 1:2] == feet, axis=1), 1.0, -1.0)
    on_foot = jnp.any(con.geom[:, :, None] == feet, axis=(1, 2))
    total = jnp.sum(jnp.where(on_foot[:, None], sign[:, None] * world, 0.0), axis=0)
    return total[jnp.array([0, 2])]


def foot_contacts(biped: Biped, data: mjx.Data) -> jnp.ndarray:
    """Boolean [left, right]: is that foot on the ground (normal force above contact_force)."""
    cfg = biped.config
    if cfg.contact == "height":
        return foot_heights(biped, data) <= cfg.contact_height
    return foot_forces(biped, data) > cfg.contact_force


def ankle_torques(
    biped: Biped, u: jnp.ndarray, contacts: jnp.ndarray, forces: jnp.ndarray | None = None
) -> jnp.ndarray:
    """The ankle torques [left, right] that actually act: clipped, and zero in swing.

    "load" mode limits each to min(forces * ankle_lever, ankle_limit): the foot's support
    polygon under its load, and never more than the fully loaded foot's 74 N m (a landing's
    force spike of several kN must not buy an 800 N m ankle: a GA stomped for it). forces
    None takes each foot as carrying the whole weight (what the linearisation uses)."""
    cfg = biped.config
    tau = u[jnp.array([0, 3])]
    if cfg.ankle == "fixed" or (cfg.ankle == "load" and forces is None):
        tau = jnp.clip(tau, -cfg.ankle_limit, cfg.ankle_limit)
    elif cfg.ankle == "load":
        limit = jnp.minimum(jnp.maximum(forces, 0.0) * cfg.ankle_lever, cfg.ankle_limit)
        tau = jnp.clip(tau, -limit, limit)
    if cfg.stance_only_ankle:
        tau = jnp.where(contacts, tau, 0.0)
    return tau


def motor_torques(biped: Biped, u: jnp.ndarray) -> jnp.ndarray:
    """Seed torques with the knees and hips clipped to +-motor_limit (ankles untouched)."""
    lim = biped.config.motor_limit
    u = jnp.asarray(u)
    if lim == float("inf"):
        return u
    return u.at[jnp.array([1, 2, 4, 5])].set(jnp.clip(u[jnp.array([1, 2, 4, 5])], -lim, lim))


def apply_torques(
    biped: Biped,
    data: mjx.Data,
    u: jnp.ndarray,
    contacts: jnp.ndarray,
    push: jnp.ndarray,
    forces: jnp.ndarray | None = None,
) -> tuple[mjx.Data, jnp.ndarray]:
    """Write seed torques `u` (6,) and a horizontal torso force `push` into `data`.

    `forces`: the feet's normal forces, for ankle = "load" (see `ankle_torques`).
    Returns the new data and the 6 torques that act (ankles clipped/zeroed, motors clipped).
    """
    ankles = ankle_torques(biped, u, contacts, forces)
    acting = motor_torques(biped, u).at[0].set(ankles[0]).at[3].set(ankles[1])
    # motors are ordered hip_l, knee_l, hip_r, knee_r
    ctrl = acting[jnp.array([2, 1, 5, 4])]
    xfrc = jnp.zeros_like(data.xfrc_applied)
    xfrc = xfrc.at[biped.calves[0], 4].set(ankles[0])
    xfrc = xfrc.at[biped.calves[1], 4].set(ankles[1])
    xfrc = xfrc.at[biped.torso, 0].set(push)
    return data.replace(ctrl=ctrl, xfrc_applied=xfrc), acting
