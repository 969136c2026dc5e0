"""The settled start: the biped standing straight, at rest, in its contact equilibrium.

At the seed's exact start the feet sit exactly on the floor. In float32 MJX rounds them 2e-8 m
above it (no contact, free fall in the first step); in float64 native MuJoCo puts them 5e-17 m
into it (contact, ~126 N a foot), so the two part within milliseconds. The settled start lowers
the straight pose until the floor carries the whole weight at rest (every acceleration zero),
which both simulators hold to well under a micrometre. Computed in float64 on the native model
(`settled_qpos`, ~1 ms) when a model is built (`model.load` keeps it on the `Biped`), then rounded
to float32 for MJX.
"""

from __future__ import annotations

import mujoco
import numpy as np

START_MODES = ("exact", "settled")
_BISECTIONS = 80  # halvings of a 5 cm bracket: far below float64's resolution of the height
_DEPTH = 0.05  # m: the bracket's depth below the exact start (a floor softer than this is no floor)


def _root_z_acceleration(m: mujoco.MjModel, d: mujoco.MjData, dz: float) -> float:
    d.qpos[:] = 0.0
    d.qpos[1] = dz  # root_z slides from the exact start (the torso body's pos)
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    return float(d.qacc[1])


def settled_qpos(m: mujoco.MjModel) -> np.ndarray:
    """qpos (7,) float64 of the straight standing pose at rest in its contact equilibrium: root_z
    lowered from the exact start until the vertical acceleration is zero (the floor carries the
    weight). In the straight, upright pose gravity turns no joint, so every other coordinate is 0."""
    d = mujoco.MjData(m)
    lo, hi = -_DEPTH, 0.0  # the floor pushes up below the equilibrium, gravity wins above it
    if _root_z_acceleration(m, d, lo) <= 0.0:
        raise ValueError(f"settle: the floor does not carry the biped {_DEPTH} m deep")
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _root_z_acceleration(m, d, mid) > 0.0 else (lo, mid)
    q = np.zeros(m.nq)
    q[1] = 0.5 * (lo + hi)
    return q
