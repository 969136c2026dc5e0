"""The seed-coordinate map against hand-computed poses and link geometry."""

import math

import mujoco
import numpy as np
import pytest

from mjx_biped import coords, model


def _link_angles(m, d):
    """Absolute link angles from vertical (+ = top ahead of bottom), from site positions."""
    s = model.site_ids(m)
    p = {k: d.site_xpos[v] for k, v in s.items()}
    ang = lambda top, bottom: math.atan2(top[0] - bottom[0], top[2] - bottom[2])  # noqa: E731
    torso = ang(p["head"], p["hip"])
    out = {"torso": torso}
    for side in "lr":
        out[f"thigh_{side}"] = ang(p["hip"] + [0, 0, 0], p[f"knee_{side}"])
        out[f"calf_{side}"] = ang(p[f"knee_{side}"], p[f"ankle_{side}"])
    return out


@pytest.mark.parametrize(
    "qpos, expected",
    [
        # standing: the seed's "90 degrees" ankles are calves perpendicular to the ground = 0 here
        ([0, 0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]),
        # torso pitched 0.1 forward, legs kept vertical by hips -0.1
        ([0, 0, 0.1, -0.1, 0, -0.1, 0], [0, 0, -0.1, 0, 0, -0.1]),
        # left knee bent 0.4 with the thigh 0.2 forward: calf 0.6 from vertical
        ([0, 0, 0, 0.2, 0.4, -0.3, 0], [0.6, 0.4, 0.2, -0.3, 0, -0.3]),
    ],
)
def test_seed_angles_hand_computed(qpos, expected):
    np.testing.assert_allclose(np.asarray(coords.seed_angles(np.asarray(qpos, np.float32))), expected, atol=1e-6)


def test_seed_angles_match_link_geometry(native_model):
    rng = np.random.default_rng(0)
    d = mujoco.MjData(native_model)
    for _ in range(20):
        d.qpos[:] = rng.uniform(-1, 1, 7)
        mujoco.mj_kinematics(native_model, d)
        a = _link_angles(native_model, d)
        seed = np.asarray(coords.seed_angles(d.qpos.astype(np.float32)))
        want = [
            a["calf_l"], a["calf_l"] - a["thigh_l"], a["thigh_l"] - a["torso"],
            a["calf_r"], a["calf_r"] - a["thigh_r"], a["thigh_r"] - a["torso"],
        ]  # fmt: skip
        wrap = lambda v: (np.asarray(v) + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
        np.testing.assert_allclose(wrap(seed - np.asarray(want)), 0, atol=1e-5)


def test_state_names():
    assert len(coords.STATE_NAMES) == 12 and coords.STATE_NAMES[6] == "dankle_l"
