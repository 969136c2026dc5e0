"""Standing experiments: the largest push a controller survives (one batched call),
settling time, peak torques and foot slip under the seed's push."""

from __future__ import annotations

import dataclasses

import numpy as np

from mjx_biped.sim import disturbance
from mjx_biped.sim.controllers import Controller
from mjx_biped.sim.episode import EpisodeConfig, broadcast, rollout
from mjx_biped.sim.model import Biped


@dataclasses.dataclass(frozen=True)
class StandingReport:
    impulses: np.ndarray  # N s swept
    survived: np.ndarray  # bool per impulse
    max_survived: float  # largest impulse with every smaller one survived too
    first_fall: float | None  # smallest impulse that fell
    seed_push: dict  # metrics under the seed's push

    def as_dict(self) -> dict:
        return {
            "max_survived_Ns": self.max_survived,
            "first_fall_Ns": self.first_fall,
            "sweep": {"impulse_Ns": self.impulses.tolist(), "survived": self.survived.tolist()},
            "seed_push": self.seed_push,
        }


def sweep(
    biped: Biped,
    ctrl: Controller,
    impulses: np.ndarray,
    cfg: EpisodeConfig,
    push_time: float = 1.0,
    push_length: float = disturbance.SEED_LENGTH,
    seed_impulse: float = disturbance.SEED_FORCE * disturbance.SEED_LENGTH,
) -> StandingReport:
    """Push `ctrl` with every impulse (plus the seed's) in one batched rollout."""
    imp = np.concatenate([[seed_impulse], np.asarray(impulses, dtype=np.float64)])
    ctrls, pushes = broadcast(ctrl, disturbance.impulse_sweep(imp, push_time, push_length))
    m, _ = rollout(biped, ctrls, pushes, cfg)
    alive = np.asarray(m.alive)
    survived = alive[1:]
    order = np.argsort(imp[1:])
    s_sorted, i_sorted = survived[order], imp[1:][order]
    fell = np.flatnonzero(~s_sorted)
    n_ok = fell[0] if fell.size else len(i_sorted)  # survived every impulse below the first fall
    max_ok = float(i_sorted[n_ok - 1]) if n_ok > 0 else 0.0
    push_end = push_time + push_length
    settle = float(m.last_unsettled[0]) - push_end
    seed = {
        "impulse_Ns": float(imp[0]),
        "survived": bool(alive[0]),
        "fall_time_s": float(m.fall_time[0]),
        "settling_time_s": None if not alive[0] or settle >= cfg.duration - push_end - 1e-6 else max(settle, 0.0),
        "peak_torque_Nm": dict(zip(("ankle_l", "knee_l", "hip_l", "ankle_r", "knee_r", "hip_r"),
                                   np.round(np.asarray(m.torque_peak[0]), 2).tolist(), strict=True)),
        "rms_torque_Nm": np.round(np.sqrt(np.asarray(m.torque_sq[0]) / max(float(m.time_alive[0]), 1e-9)), 3).tolist(),
        "com_max_dev_m": float(m.com_max_dev[0]),
        "foot_slip_m": float(m.foot_slip[0]),
    }  # fmt: skip
    return StandingReport(imp[1:], survived, max_ok, float(i_sorted[fell[0]]) if fell.size else None, seed)
