"""Linear model of the standing biped: x' = A x + B u about the double-support equilibrium.

State x = (qpos, qvel) (14, `model.QPOS_NAMES` twice), input u = the 6 seed torques
[ankle_l, knee_l, hip_l, ankle_r, knee_r, hip_r] acting as `coords.apply_torques` applies
them with both feet on the ground and no push (knee/hip through ctrl, ankles as calf
torques about +y). A, B come from forward-mode autodiff (vmapped JVPs) through `mjx.step` in float64; the native
peer (`mujoco.mjd_transitionFD` plus central differences of `mj_step` for the ankle
columns) is the cross-check. Standing straight needs no torque (every COM lies on the
vertical through the ankles), so the equilibrium is qpos = 0 except root_z, which sinks
to the soft contacts' static penetration.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx
from scipy.optimize import brentq

from mjx_biped.errors import ConfigError
from mjx_biped.sim import coords
from mjx_biped.sim.model import QPOS_NAMES, Biped, BipedConfig, load, native_model

NQ = len(QPOS_NAMES)
NS, NU = 2 * NQ, 6
ROOT_Z = QPOS_NAMES.index("root_z")
CTRL_COLUMNS = (2, 1, 5, 4)  # seed torque index of each motor (hip_l, knee_l, hip_r, knee_r)
ANKLE_COLUMNS = (0, 3)


@dataclasses.dataclass(frozen=True)
class Linearization:
    """x' - x0 = A (x - x0) + B (u - u0) for x = (qpos, qvel), u = seed torques."""

    A: np.ndarray  # (14, 14)
    B: np.ndarray  # (14, 6)
    x0: np.ndarray  # (14,) the equilibrium
    u0: np.ndarray  # (6,) torques that hold it (zero standing straight)
    residual: float  # max |step(x0, u0) - x0| of the simulator used
    dtype: str  # float dtype the Jacobians were computed in


def equilibrium(bcfg: BipedConfig) -> np.ndarray:
    """qpos of the standing pose at rest: straight, root_z at the static contact penetration.

    Solves vertical acceleration = 0 at zero velocity and torque (native MuJoCo, float64).
    """
    m = native_model(bcfg)
    d = mujoco.MjData(m)

    def vertical_acc(z: float) -> float:
        d.qpos[:] = 0.0
        d.qpos[ROOT_Z] = z
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        return float(d.qacc[ROOT_Z])

    lo, hi = -0.1, -1e-9  # deep enough to push the body up; barely touching it falls
    if not (vertical_acc(lo) > 0 > vertical_acc(hi)):
        raise ConfigError("model: no static contact penetration found for the standing pose")
    qpos = np.zeros(NQ)
    qpos[ROOT_Z] = brentq(vertical_acc, lo, hi, xtol=1e-15, rtol=1e-15, maxiter=200)
    return qpos


def _mjx_step(biped: Biped, data: mjx.Data, z: jnp.ndarray) -> jnp.ndarray:
    """One MJX step from state z[:14] under seed torques z[14:], both feet on, no push."""
    x, u = z[:NS], z[NS:]
    d = data.replace(qpos=x[:NQ], qvel=x[NQ:])
    d, _ = coords.apply_torques(biped, d, u, jnp.array([True, True]), jnp.zeros((), z.dtype))
    d = mjx.step(biped.mx, d)
    return jnp.concatenate([d.qpos, d.qvel])


def _cold_start(biped: Biped) -> Biped:
    """The biped with the solver's warm start off.

    Warm-started at the exact equilibrium, MJX's Newton solver stops before its first
    iteration (gradient below tolerance), so forward-mode derivatives would be those of
    the warm start, not of the constraint solve (A - I off by ~10x). Started from the
    unconstrained acceleration it iterates, and the tangents are those of the solve.
    """
    opt = biped.mx.opt
    return biped.replace(mx=biped.mx.replace(opt=opt.replace(disableflags=opt.disableflags | mjx.DisableBit.WARMSTART)))


@jax.jit
def _jacobian_and_step(biped: Biped, data: mjx.Data, z: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    """(d step / d z, step(z)): one JVP per basis direction, vmapped, the step's value from the same JVPs.
    `jacfwd` beside a call of the step held a second copy of it (compile on one core 42 -> 34 s, the same
    bits: experiments/linearize_compile.py)."""
    step = lambda z: _mjx_step(biped, data, z)  # noqa: E731
    basis = jnp.eye(z.size, dtype=z.dtype)
    nxt, columns = jax.vmap(lambda t: jax.jvp(step, (z,), (t,)), out_axes=(None, 0))(basis)
    return columns.T, nxt


def linearize(bcfg: BipedConfig, qpos0: np.ndarray | None = None) -> Linearization:
    """A, B by forward-mode autodiff through `mjx.step` (float64) at the standing equilibrium."""
    qpos0 = equilibrium(bcfg) if qpos0 is None else np.asarray(qpos0, np.float64)
    x0, u0 = np.concatenate([qpos0, np.zeros(NQ)]), np.zeros(NU)
    with jax.enable_x64(True):
        biped = _cold_start(load(bcfg))  # built in this scope so the model's arrays are float64
        data = mjx.make_data(biped.mx)
        z0 = jnp.asarray(np.concatenate([x0, u0]))
        J, nxt = (np.asarray(a) for a in _jacobian_and_step(biped, data, z0))
        dtype = str(J.dtype)
    if not np.all(np.isfinite(J)):
        # e.g. the elliptic cone: its Hessian divides by the tangential force, zero at rest
        raise ConfigError(
            f"model.cone={bcfg.cone!r}: jacfwd through mjx.step is not finite at the standing equilibrium; "
            "linearise with cone='pyramidal' (or use native_linearize)"
        )
    return Linearization(J[:, :NS], J[:, NS:], x0, u0, float(np.max(np.abs(nxt - x0))), dtype)


def _native_state(m: mujoco.MjModel, d: mujoco.MjData, x: np.ndarray) -> None:
    mujoco.mj_resetData(m, d)
    d.qpos[:], d.qvel[:] = x[:NQ], x[NQ:]
    mujoco.mj_forward(m, d)
    d.qacc_warmstart[:] = d.qacc  # warm start from the equilibrium's (zero) qacc, as a running sim


def native_linearize(bcfg: BipedConfig, qpos0: np.ndarray | None = None, eps: float = 1e-6) -> Linearization:
    """The native finite-difference peer of `linearize`.

    A and the knee/hip columns of B from `mujoco.mjd_transitionFD` (centred); the ankle
    columns by central differences of `mj_step` with the calf torque in `xfrc_applied`.
    """
    qpos0 = equilibrium(bcfg) if qpos0 is None else np.asarray(qpos0, np.float64)
    x0, u0 = np.concatenate([qpos0, np.zeros(NQ)]), np.zeros(NU)
    m = native_model(bcfg)
    # an eps-sized perturbation moves the solution less than the solver's tolerance: warm
    # started at the equilibrium it would return the warm start; tolerance 0 runs every iteration
    m.opt.tolerance = 0.0
    d = mujoco.MjData(m)
    calves = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in ("calf_l", "calf_r")]
    _native_state(m, d, x0)
    A = np.zeros((NS, NS))
    Bc = np.zeros((NS, m.nu))
    mujoco.mjd_transitionFD(m, d, eps, True, A, Bc, None, None)
    B = np.zeros((NS, NU))
    B[:, list(CTRL_COLUMNS)] = Bc

    def step_with_ankle(body: int, tau: float) -> np.ndarray:
        _native_state(m, d, x0)
        d.xfrc_applied[body, 4] = tau
        mujoco.mj_step(m, d)
        return np.concatenate([d.qpos, d.qvel])

    for col, body in zip(ANKLE_COLUMNS, calves, strict=True):
        B[:, col] = (step_with_ankle(body, eps) - step_with_ankle(body, -eps)) / (2 * eps)
    _native_state(m, d, x0)
    mujoco.mj_step(m, d)
    residual = float(np.max(np.abs(np.concatenate([d.qpos, d.qvel]) - x0)))
    return Linearization(A, B, x0, u0, residual, "float64")


def contact_nullspace(bcfg: BipedConfig, qpos0: np.ndarray) -> np.ndarray:
    """N (7, k): an orthonormal basis of the qvel that keep both contact points still.

    The rows are the x and z velocity of each foot's contact point on its calf (the planar
    span of the pyramidal cone's constraint rows); standing straight the two vertical rows coincide (straight knees are
    singular: leg length changes only to second order), so k = 7 - 3 = 4.
    """
    m = native_model(bcfg)
    d = mujoco.MjData(m)
    d.qpos[:] = qpos0
    mujoco.mj_forward(m, d)
    if d.ncon != 2:
        raise ConfigError(f"model: expected both feet in contact at the equilibrium, found {d.ncon} contacts")
    rows = []
    for i in range(d.ncon):
        body = int(m.geom_bodyid[d.contact.geom[i]].max())  # the calf (the floor is body 0)
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jac(m, d, jacp, None, d.contact.pos[i], body)
        rows += [jacp[0], jacp[2]]
    Jc = np.array(rows)
    _, s, vt = np.linalg.svd(Jc)
    rank = int(np.sum(s > 1e-9 * s[0]))
    return vt[rank:].T


def relative_error(a: np.ndarray, b: np.ndarray) -> float:
    """||a - b||_F / ||b||_F."""
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))
