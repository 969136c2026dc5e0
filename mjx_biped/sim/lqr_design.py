"""The analytic LQR of the standing biped, on the real MJX model, in seed coordinates.

1. Linearise `mjx.step` at the double-support equilibrium (`linearize.py`): 14 states
   (qpos, qvel), 6 seed torques.
2. Drop root_x: the floor is translation invariant, so x is an uncontrollable integrator
   (eigenvalue 1) that no torque can stabilise and the DARE would not solve. The other
   13 states go to `scipy.linalg.solve_discrete_are` with Q = S' Q_seed S (Q_seed weighs
   the seed angles and rates) and R = diag(r_ankle, r_joint, r_joint) per leg.
3. Seed gains: the seed state sees neither x nor z, and its angles are redundant. With
   both feet on the ground the motion lies (to first order) in N = null(contact Jacobian);
   on that manifold the full law K_full x = K_full P xi (P = blkdiag(N, N)) must equal
   K_seed S P xi, so K_seed = K_full P (S P)^+: exact on the manifold (S P has full column
   rank). The seed directions off that image that S sees (the feet sliding apart) get the
   joint-space lift S^+ instead of zero gain: see `seed_gains`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np
from scipy.linalg import block_diag, solve_discrete_are

from mjx_biped.errors import ConfigError, LogError, ShapeError
from mjx_biped.sim import controllers
from mjx_biped.sim.coords import SEED_NAMES, STATE_NAMES, seed_from_qpos_matrix
from mjx_biped.sim.linearize import (
    NQ,
    Linearization,
    contact_nullspace,
    equilibrium,
    linearize,
    native_linearize,
    relative_error,
)
from mjx_biped.sim.model import QPOS_NAMES, BipedConfig

GAINS_FORMAT = "mjx-biped-lqr-gains"
ROOT_X = QPOS_NAMES.index("root_x")
KEEP = tuple(i for i in range(2 * NQ) if i != ROOT_X)  # the 13 states of the LQR


@dataclasses.dataclass(frozen=True)
class LqrWeights:
    """Q = diag(q_angle x 6, q_rate x 6) on the seed state, R = diag(r_ankle, r_joint, r_joint) x 2."""

    # rad^-2, (rad/s)^-2, (N m)^-2 per step: at the seed's 20 N s push this keeps the
    # ankle torques under the 74 N m limit (R_ankle 100x the knees' and hips')
    q_angle: float = 1.0e4
    q_rate: float = 1.0e2
    r_ankle: float = 1.0
    r_joint: float = 1.0e-2

    def __post_init__(self) -> None:
        for key in ("q_angle", "q_rate", "r_ankle", "r_joint"):
            v = getattr(self, key)
            low_ok = v >= 0 if key.startswith("q") else v > 0
            if not (isinstance(v, (int, float)) and math.isfinite(v) and low_ok):
                bound = ">= 0" if key.startswith("q") else "> 0"
                raise ConfigError(f"lqr.{key}: must be a finite number {bound}, got {v!r}")

    def q_seed(self) -> np.ndarray:
        return np.diag([self.q_angle] * 6 + [self.q_rate] * 6)

    def r(self) -> np.ndarray:
        return np.diag([self.r_ankle, self.r_joint, self.r_joint] * 2)


def seed_map() -> np.ndarray:
    """S (12, 14): (qpos, qvel) -> the seed state (angles, rates)."""
    s = np.asarray(seed_from_qpos_matrix(), np.float64)
    return block_diag(s, s)


def dlqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """K of the infinite-horizon discrete LQR, u = -K x."""
    try:
        P = solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise ConfigError(f"lqr: the Riccati equation has no stabilising solution for these Q, R ({e})") from e
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def seed_gains(K_full: np.ndarray, N: np.ndarray) -> np.ndarray:
    """K_seed (6, 12) = K_full T for a lift T (14, 12) from seed to full state.

    On the seed image of the contact manifold (range S P, P = blkdiag(N, N)) T is the
    manifold lift P (S P)^+, so K_seed S P = K_full P exactly (x, z and their rates follow
    from the angles). On the seed directions that break the contacts (the feet sliding
    apart: a scissor of the hips) T is the joint-space lift S^+ (x, z, their rates zero):
    the manifold lift alone gives those zero gain and leaves the slow split mode unstable.
    """
    S = seed_map()
    P = block_diag(N, N)
    SP = S @ P
    if np.linalg.matrix_rank(SP) < SP.shape[1]:
        raise ConfigError("lqr: the seed state does not determine the state on the contact manifold")
    SP_pinv = np.linalg.pinv(SP)
    T = P @ SP_pinv + np.linalg.pinv(S) @ (np.eye(S.shape[0]) - SP @ SP_pinv)
    return K_full @ T


def manifold_seed_gains(K_full: np.ndarray, N: np.ndarray) -> np.ndarray:
    """K_full P (S P)^+: exact on the manifold, zero on the contact-breaking directions."""
    P = block_diag(N, N)
    return K_full @ P @ np.linalg.pinv(seed_map() @ P)


def spectral_radius(M: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def analytic_lqr(
    bcfg: BipedConfig | None = None,
    weights: LqrWeights | None = None,
    lin: Linearization | None = None,
) -> tuple[controllers.Controller, dict]:
    """The LQR controller (one linear stage, target: standing) and everything behind it.

    info: A, B (14x14, 14x6, float64 jacfwd), A_native, B_native and their relative
    errors, K_full (6x14, zero on root_x), K_seed (6x12), Q (12x12 seed), R (6x6),
    open/closed-loop eigenvalues of the 13-state model and the closed loop's spectral
    radius under the seed law.
    """
    bcfg = BipedConfig() if bcfg is None else bcfg
    weights = LqrWeights() if weights is None else weights
    qpos0 = equilibrium(bcfg) if lin is None else lin.x0[:NQ]
    lin = linearize(bcfg, qpos0) if lin is None else lin
    nat = native_linearize(bcfg, qpos0)
    A, B = lin.A, lin.B
    if np.max(np.abs(A[list(KEEP), ROOT_X])) > 1e-8:
        raise ConfigError("lqr: the linear model is not translation invariant in root_x; cannot drop it")
    S = seed_map()
    keep = list(KEEP)
    Ar, Br = A[np.ix_(keep, keep)], B[keep]
    Q_seed, R = weights.q_seed(), weights.r()
    K_red = dlqr(Ar, Br, (S.T @ Q_seed @ S)[np.ix_(keep, keep)], R)
    K_full = np.zeros((6, 2 * NQ))
    K_full[:, keep] = K_red
    N = contact_nullspace(bcfg, qpos0)
    K_seed = seed_gains(K_full, N)
    closed_full = Ar - Br @ K_red
    closed_seed = Ar - Br @ K_seed @ S[:, keep]
    closed_manifold = Ar - Br @ manifold_seed_gains(K_full, N) @ S[:, keep]
    identity = np.eye(2 * NQ)
    info = {
        "A": A,
        "B": B,
        "A_native": nat.A,
        "B_native": nat.B,
        "A_rel_err": relative_error(A - identity, nat.A - identity),
        "B_rel_err": relative_error(B, nat.B),
        "x0": lin.x0,
        "jacobian_dtype": lin.dtype,
        "equilibrium_residual": lin.residual,
        "K_full": K_full,
        "K_seed": K_seed,
        "Q": Q_seed,
        "R": R,
        "weights": dataclasses.asdict(weights),
        "eig_open": np.linalg.eigvals(Ar),
        "eig_closed_full": np.linalg.eigvals(closed_full),
        "eigenvalues": np.linalg.eigvals(closed_seed),
        "spectral_radius": spectral_radius(closed_seed),
        "spectral_radius_full": spectral_radius(closed_full),
        "spectral_radius_manifold_only": spectral_radius(closed_manifold),
    }
    return controllers.linear(K_seed), info


def gains_document(info: dict, bcfg: BipedConfig) -> dict:
    """The JSON document of a gains file (K, Q, R, the model and the checks behind them)."""
    return {
        "format": GAINS_FORMAT,
        "version": 1,
        "rows": list(SEED_NAMES),
        "columns": list(STATE_NAMES),
        "K": np.asarray(info["K_seed"]).tolist(),
        "target": [0.0] * 12,
        "bias": [0.0] * 6,
        "Q_diag": np.diag(info["Q"]).tolist(),
        "R_diag": np.diag(info["R"]).tolist(),
        "weights": info["weights"],
        "model": dataclasses.asdict(bcfg),
        "spectral_radius": info["spectral_radius"],
        "A_rel_err": info["A_rel_err"],
        "B_rel_err": info["B_rel_err"],
    }


def save_gains(path: str | os.PathLike, document: dict) -> Path:
    """Write `document` as JSON atomically: a temp file in the same folder, then rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(document, f, indent=1, allow_nan=False)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _reject_constant(name: str) -> None:
    raise ValueError(f"non-finite number {name}")


def _array(doc: dict, key: str, shape: tuple[int, ...], path: Path, default=None) -> np.ndarray:
    if key not in doc and default is None:
        raise LogError(f"{path}: missing key {key!r}")
    try:
        a = np.asarray(doc.get(key, default), dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ShapeError(f"{path}: {key} is not a numeric array ({e})") from e
    if a.shape != shape:
        raise ShapeError(f"{path}: {key}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{path}: {key}: every entry must be finite")
    return a


def load_gains(path: str | os.PathLike) -> controllers.Controller:
    """A linear controller from a gains file written by `save_gains` (JSON only, validated)."""
    path = Path(path)
    try:
        text = path.read_text()
    except UnicodeDecodeError as e:
        raise LogError(f"{path}: not a text (JSON) gains file") from e
    except FileNotFoundError as e:
        raise LogError(f"{path}: no such gains file") from e
    except OSError as e:  # a directory, no permission, an I/O error
        raise LogError(f"{path}: cannot read the gains file ({e.strerror or e})") from e
    try:
        doc = json.loads(text, parse_constant=_reject_constant)
    except ValueError as e:  # JSONDecodeError, or NaN / Infinity
        raise LogError(f"{path}: not a valid JSON gains file ({e})") from e
    if not isinstance(doc, dict) or doc.get("format") != GAINS_FORMAT:
        raise LogError(f'{path}: not a gains file (expected "format": "{GAINS_FORMAT}")')
    K = _array(doc, "K", (6, 12), path)
    target = _array(doc, "target", (12,), path, default=[0.0] * 12)
    bias = _array(doc, "bias", (6,), path, default=[0.0] * 6)
    return controllers.linear(K, target, bias)
