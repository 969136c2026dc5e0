"""The seed-coordinate map against hand-computed poses and link geometry."""

import math

import mujoco
import numpy as np
import pytest

from mjx_biped.sim import coords, model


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


def _biped_cfg(**kw):
    """A Biped with only its config set: enough for the torque maps, no MJX model."""
    return model.Biped(mx=None, config=model.BipedConfig(**kw))


def test_ankle_torque_limits_fixed_load_off():
    u = np.array([200.0, 0, 0, -200.0, 0, 0], np.float32)
    on, forces = np.array([True, True]), np.array([5.0, 700.0], np.float32)
    lever = 74.0 / (model.TOTAL_MASS * model.GRAVITY)
    tau = lambda **kw: np.asarray(coords.ankle_torques(_biped_cfg(**kw), u, on, forces))  # noqa: E731
    np.testing.assert_allclose(tau(ankle="fixed"), [74.0, -74.0])
    np.testing.assert_allclose(tau(ankle="load"), [5.0 * lever, -700.0 * lever], rtol=1e-6)
    np.testing.assert_allclose(tau(ankle="off"), [200.0, -200.0])
    # the whole weight on one foot is exactly the old limit; an unloaded foot gets nothing
    full = coords.ankle_torques(_biped_cfg(ankle="load", stance_only_ankle=False), u, np.array([False, False]),
                                np.array([model.TOTAL_MASS * model.GRAVITY, 0.0], np.float32))  # fmt: skip
    np.testing.assert_allclose(np.asarray(full), [74.0, 0.0], rtol=1e-6)
    assert np.all(np.asarray(coords.ankle_torques(_biped_cfg(), u, np.array([False, False]), forces)) == 0)


def test_motor_limit_clips_knees_and_hips_only():
    u = np.array([100.0, 500.0, -400.0, -100.0, 250.0, -301.0], np.float32)
    np.testing.assert_allclose(np.asarray(coords.motor_torques(_biped_cfg(), u)), [100, 300, -300, -100, 250, -300])
    assert np.array_equal(np.asarray(coords.motor_torques(_biped_cfg(motor_limit=float("inf")), u)), u)


def test_motor_limit_is_the_mjcf_ctrlrange():
    limited = model.native_model(model.BipedConfig(motor_limit=250.0))
    assert limited.nu == 4 and np.all(limited.actuator_ctrllimited == 1)
    np.testing.assert_array_equal(limited.actuator_ctrlrange, [[-250.0, 250.0]] * 4)
    assert np.all(model.native_model(model.BipedConfig(motor_limit=float("inf"))).actuator_ctrllimited == 0)


def test_ankle_limited_is_an_alias_of_ankle():
    assert model.BipedConfig(ankle_limited=False).ankle == "off"
    assert model.BipedConfig(ankle="off").ankle_limited is False
    assert model.BipedConfig(ankle_limited=False) == model.BipedConfig(ankle="off")
    assert model.BipedConfig(ankle="load").ankle_limited is True
    with pytest.raises(model.ConfigError, match="model.ankle_limited"):
        model.BipedConfig(ankle="load", ankle_limited=False)
    for bad in ({"ankle": "soft"}, {"contact": "touch"}, {"motor_limit": 0.0}, {"contact_force": -1.0}):
        with pytest.raises(model.ConfigError, match=f"model.{next(iter(bad))}"):
            model.BipedConfig(**bad)


def test_pyramid_edge_forces_sum_to_the_normal_force(native_model):
    """mj_contactForce's normal force is the sum of a pyramidal contact's 2 (condim - 1) rows."""
    d = mujoco.MjData(native_model)
    d.qpos[:] = [0.05, -0.01, 0.1, -0.3, 0.2, 0.1, 0.0]
    for _ in range(50):
        mujoco.mj_step(native_model, d)
    assert d.ncon == 2
    f = np.zeros(6)
    for i in range(d.ncon):
        mujoco.mj_contactForce(native_model, d, i, f)
        a = d.contact.efc_address[i]
        assert f[0] > 10.0 and f[0] == pytest.approx(d.efc_force[a : a + 2 * (model.CONDIM - 1)].sum(), rel=1e-12)


def test_mjx_foot_forces_match_native(biped, native_model):
    """The same loaded, asymmetric state: MJX's foot normal forces (float32 efc_force) match
    native mj_contactForce per foot to float32 precision (measured 1e-6 relative). (MJX's forward is
    tests/sim_programs.py's jitted one, which test_ground_measures.py also runs.)"""
    import sim_programs as sp

    d = mujoco.MjData(native_model)
    d.qpos[:] = [0.0, -0.009, 0.0, 0.15, -0.05, -0.1, 0.0]  # feet apart, pressed in unevenly
    mujoco.mj_forward(native_model, d)
    f, want = np.zeros(6), np.zeros(2)
    for i in range(d.ncon):
        mujoco.mj_contactForce(native_model, d, i, f)
        want[list(model.foot_geom_ids(native_model)).index(next(g for g in d.contact.geom[i] if g != 0))] += f[0]
    dx = sp.forward(biped, d.qpos)
    got = np.asarray(coords.foot_forces(biped, dx))
    assert want.min() > 20.0 and abs(want[0] - want[1]) > 20.0  # both loaded, unequally
    np.testing.assert_allclose(got, want, rtol=1e-5)
    np.testing.assert_array_equal(np.asarray(coords.foot_contacts(biped, dx)), [True, True])
