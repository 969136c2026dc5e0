"""`mjx-biped lqr`: design the analytic LQR on the linearised MJX model; print K (and save it with --out)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mjx_biped.cli.common import non_negative, out_folder, positive


def add_parser(sub, name: str) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help="analytic LQR of the standing biped: K (6x12, seed coordinates), JSON with --out",
                       description=__doc__.split("\n")[0])  # fmt: skip
    # defaults (None) come from mjx_biped.sim.lqr_design.LqrWeights, resolved in run(): discovery loads no jax
    weight = lambda flag, kind, what: p.add_argument(  # noqa: E731
        flag,
        type=kind(flag),
        default=None,
        help=f"{what} (default: mjx_biped.sim.lqr_design.LqrWeights; Q and R are printed)",
    )
    weight("--q-angle", non_negative, "Q weight of every seed angle, rad^-2")
    weight("--q-rate", non_negative, "Q weight of every seed rate, (rad/s)^-2")
    weight("--r-ankle", positive, "R weight of the ankle torques, (N m)^-2")
    weight("--r-joint", positive, "R weight of the knee and hip torques, (N m)^-2")
    p.add_argument("--timestep", type=positive("--timestep"), default=0.001, help="s (default 0.001)")
    p.add_argument("--friction", type=positive("--friction"), default=2.0, help="foot friction (default 2)")
    # no default file: results/lqr_gains.json is tracked, and a plain `mjx-biped lqr` must not rewrite it
    p.add_argument("--out", type=Path, default=None,
                   help="gains JSON for `stand --gains` (folder created; default: print only)")  # fmt: skip
    return p


def _table(M: np.ndarray, rows, cols, fmt: str = "{:9.1f}") -> str:
    width = max(len(fmt.format(0.0)), *(len(c) for c in cols)) + 1
    head = " " * 8 + "".join(c.rjust(width) for c in cols)
    lines = [head] + [
        r.ljust(8) + "".join(fmt.format(v).rjust(width) for v in row) for r, row in zip(rows, M, strict=True)
    ]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from mjx_biped.sim import lqr_design as lqr
    from mjx_biped.sim.coords import SEED_NAMES, STATE_NAMES
    from mjx_biped.sim.model import BipedConfig

    given = {k: getattr(args, k) for k in ("q_angle", "q_rate", "r_ankle", "r_joint")}
    weights = lqr.LqrWeights(**{k: v for k, v in given.items() if v is not None})
    if args.out is not None:
        out_folder(args.out.parent)  # before the design: a bad path fails now
    bcfg = BipedConfig(timestep=args.timestep, friction=args.friction)
    _, info = lqr.analytic_lqr(bcfg, weights)
    print(f"linearised mjx.step at the standing equilibrium (root_z = {info['x0'][1]:.6f} m), "
          f"{info['jacobian_dtype']}, dt {args.timestep * 1e3:g} ms")  # fmt: skip
    print(f"  vs native finite differences: |dA|/|A - I| = {info['A_rel_err']:.2e}, "
          f"|dB|/|B| = {info['B_rel_err']:.2e}")  # fmt: skip
    print(f"  open-loop spectral radius {np.max(np.abs(info['eig_open'])):.6f}; closed loop (seed law) "
          f"{info['spectral_radius']:.6f}, (full-state law) {info['spectral_radius_full']:.6f}")  # fmt: skip
    print(f"Q = diag({', '.join(f'{v:g}' for v in np.diag(info['Q']))})")
    print(f"R = diag({', '.join(f'{v:g}' for v in np.diag(info['R']))})")
    print("K (u = -K x, seed coordinates):")
    print(_table(info["K_seed"], SEED_NAMES, STATE_NAMES))
    if args.out is None:
        print("(not saved: --out FILE writes the gains JSON that `stand --gains` reads)")
    else:
        print(f"wrote {lqr.save_gains(args.out, lqr.gains_document(info, bcfg))}")
    return 0
