"""Ground measurements say what they measure: the floor's force is the contact solver's, and
foot slip is sliding at the contact, not the foot sphere's rolling."""

import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
import sim_programs as sp

from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import coords, disturbance, model
from mjx_biped.sim.episode import _rolled_x

LOW_MU = 0.02  # 15 N of friction: the seed push must slide the feet (40 N to stop the body in 0.5 s)
# the frames compared with native MuJoCo: every 60th step from step 20 (not frame 0: its feet touch
# at dist 2e-8 in float32, 0 in float64)
FRAMES = slice(20, None, 60)


@pytest.fixture(scope="module")
def slippery():
    """The manual PD on a slippery floor, unpushed and under the seed's 20 N s push, every step recorded:
    tests/sim_programs.py's `short` program (friction is an array of the model, not part of the
    program: the one test_walking_metrics.py and test_native.py run on the default model)."""
    biped = model.load(model.BipedConfig(friction=LOW_MU))
    m, tr = sp.short(biped, [ctl.manual_pd()] * 2, disturbance.impulse_sweep([0.0, 20.0], start=0.2))
    return biped, m, tr


def _native_ground_force(mm: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    d = mujoco.MjData(mm)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(mm, d)
    total = np.zeros(3)
    for i in range(d.ncon):
        f6 = np.zeros(6)
        mujoco.mj_contactForce(mm, d, i, f6)
        # mj_contactForce: in the contact frame, the force geom1 exerts on geom2 (here the foot)
        assert d.contact[i].geom2 != 0
        total += d.contact[i].frame.reshape(3, 3).T @ f6[:3]
    return total[[0, 2]]


def test_ground_force_is_mj_contact_force_of_native_mujoco(slippery):
    biped, _, tr = slippery
    mm = model.native_model(biped.config)

    def forward(q, v):
        return coords.ground_force(biped, sp.forward(biped, q, v))

    weight = model.TOTAL_MASS * model.GRAVITY
    n_frames = tr.qpos.shape[1]
    checked = 0
    for e in range(2):
        for k in range(n_frames)[FRAMES]:
            q, v = tr.qpos[e, k], tr.qvel[e, k]
            ours = np.asarray(forward(q, v))
            ref = _native_ground_force(mm, q.astype(np.float64), v.astype(np.float64))
            # float32 MJX vs float64 native, each 4 Newton iterations: within 0.5 % of the weight
            np.testing.assert_allclose(ours, ref, atol=5e-3 * weight)
            checked += 1
    assert checked >= 8
    # standing still, the floor carries the weight and pushes no way
    still = np.asarray(forward(tr.qpos[0, -1], tr.qvel[0, -1]))
    assert still[1] == pytest.approx(weight, rel=2e-3) and abs(still[0]) < 1.0


def test_ground_force_terms_are_small_standing_and_grow_with_a_push(slippery):
    _, m, _ = slippery
    # unpushed: the vertical force settles to the weight; the horizontal one stays ~0
    assert m.grf_h_sq[0] < 1.0 and m.grf_h_sq[1] > 100 * max(m.grf_h_sq[0], 1e-3)


def test_foot_slip_excludes_rolling():
    """Tilting the standing biped about a foot's contact point (what rolling does to first order)
    moves the ankle by r sin(a) but the rolling-free x by only ~r a^3 / 6."""
    biped = model.load(model.BipedConfig())
    mm = model.native_model(biped.config)
    d = mujoco.MjData(mm)
    mujoco.mj_forward(mm, d)
    sites = np.array(biped.ankle_sites)
    r = biped.config.foot_radius
    a = 0.05
    ankle0 = d.site_xpos[sites].copy()
    # rotate the whole body about the left foot's contact point by a about +y: the root slides so
    # that the ankle goes to contact + r (sin a, cos a)
    # pitch the rigid body by a, then slide the root so that the left ankle sits at its contact
    # point + r (sin a, cos a): the sphere turned by a about the point it touches
    target = ankle0[0] + r * np.array([np.sin(a), 0.0, np.cos(a) - 1.0])
    d.qpos[2] = a
    mujoco.mj_forward(mm, d)
    shift = target - d.site_xpos[sites[0]]
    d.qpos[0], d.qpos[1] = shift[0], shift[2]
    mujoco.mj_forward(mm, d)
    ankle = d.site_xpos[sites]
    np.testing.assert_allclose(ankle[0], target, atol=1e-12)
    x = np.asarray(coords.seed_angles(jnp.asarray(d.qpos, jnp.float32)))
    x0 = np.zeros(6)
    moved = _rolled_x(biped, jnp.asarray(ankle[:, 0]), jnp.asarray(np.r_[x, np.zeros(6)]))
    still = _rolled_x(biped, jnp.asarray(ankle0[:, 0]), jnp.asarray(np.r_[x0, np.zeros(6)]))
    assert abs(float(moved[0] - still[0])) < r * a**3  # the old measure read r sin(a) = 0.5 mm here


def test_foot_slip_reads_sliding_on_a_slippery_floor(slippery):
    _, m, _ = slippery
    assert m.foot_slip[0] < 1e-4  # unpushed: no sliding
    assert m.foot_slip[1] > 5e-3  # the seed push slides the feet (7.8 mm measured; 1.6 mm on mu = 2)
