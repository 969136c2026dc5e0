"""`mjx-biped stand`: push-recovery sweep of a standing controller (manual PD or LQR)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mjx_biped.cli.common import non_negative, out_folder, positive, write_json_atomic
from mjx_biped.errors import ConfigError

CONTROLLERS = ("pd", "lqr")


def add_parser(sub, name: str) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help="largest 1 ms push a standing controller survives, settling, torques",
                       description=__doc__.split("\n")[0])  # fmt: skip
    p.add_argument("--controller", default="pd", choices=CONTROLLERS, help="standing controller")
    p.add_argument(
        "--kp",
        type=non_negative("--kp"),
        nargs="+",
        default=[1000.0],
        help="PD Kp: one value for every joint, 3 (ankle knee hip, both legs) or 6 (default 1000)",
    )
    p.add_argument(
        "--kd",
        type=non_negative("--kd"),
        nargs="+",
        default=[100.0],
        help="PD Kd: 1, 3 or 6 values as --kp (default 100)",
    )
    p.add_argument("--gains", help="LQR gains JSON written by `mjx-biped lqr` (default: design it now)")
    p.add_argument("--max-impulse", type=positive("--max-impulse"), default=100.0, help="N s (default 100)")
    p.add_argument("--impulse-step", type=positive("--impulse-step"), default=1.0, help="N s (default 1)")
    p.add_argument("--push-time", type=non_negative("--push-time"), default=1.0, help="s (default 1)")
    p.add_argument("--push-length", type=positive("--push-length"), default=0.001, help="s (default 0.001)")
    p.add_argument("--duration", type=positive("--duration"), default=5.0, help="episode seconds (default 5)")
    p.add_argument("--timestep", type=positive("--timestep"), default=0.001, help="s (default 0.001)")
    p.add_argument("--friction", type=positive("--friction"), default=2.0, help="foot friction (default 2)")
    p.add_argument("--no-ankle-limit", action="store_true", help="unlimited ankle torque (the seed's flipper)")
    p.add_argument("--out", help="write the report as JSON here (its folder is created; default: print only)")
    return p


def controller_for(args: argparse.Namespace, bcfg):
    """The controller the arguments name, for the model config `bcfg`."""
    from mjx_biped.sim import controllers

    if args.controller == "pd":
        one = lambda v: v[0] if len(v) == 1 else v  # noqa: E731
        return controllers.pd(one(args.kp), one(args.kd))
    if args.controller == "lqr":
        from mjx_biped.sim import lqr_design as lqr

        if args.gains:
            return lqr.load_gains(args.gains)
        return lqr.analytic_lqr(bcfg)[0]
    raise ConfigError(f"--controller: unknown controller {args.controller!r}; valid: {', '.join(CONTROLLERS)}")


def _opt(v: float | None, fmt: str, none: str) -> str:
    """A number as `fmt`, or the words `none` for a missing one (never Python's None)."""
    return none if v is None else format(v, fmt)


def report_lines(args: argparse.Namespace, report, impulses) -> list[str]:
    """What `stand` prints: every number rounded, no None."""
    s = report.seed_push
    torques = ", ".join(f"{k} {v:.1f}" for k, v in s["peak_torque_Nm"].items())
    return [
        f"controller {args.controller}, dt {args.timestep * 1e3:g} ms, friction {args.friction:g}",
        f"  largest {args.push_length * 1e3:g} ms push survived: {report.max_survived:g} N s "
        f"({'no fall' if report.first_fall is None else f'first fall at {report.first_fall:g} N s'} "
        f"in {impulses[0]:g}..{impulses[-1]:g} N s)",
        f"  seed push {s['impulse_Ns']:g} N s: {'survived' if s['survived'] else 'fell'}, "
        f"settling {_opt(s['settling_time_s'], '.3f', 'never')}{'' if s['settling_time_s'] is None else ' s'}, "
        f"foot slip {s['foot_slip_m'] * 1e3:.2f} mm, COM deviation {s['com_max_dev_m'] * 1e3:.1f} mm",
        f"  peak torques (N m): {torques}",
    ]


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from mjx_biped.sim import model
    from mjx_biped.sim.episode import EpisodeConfig
    from mjx_biped.tools.push_sweep import sweep

    if args.push_time + args.push_length >= args.duration:
        raise ConfigError(f"--push-time: the push must end before the episode ({args.duration:g} s)")
    if args.out:
        out_folder(Path(args.out).parent)  # before the sweep: a bad path fails now
    bcfg = model.BipedConfig(timestep=args.timestep, friction=args.friction, ankle_limited=not args.no_ankle_limit)
    ctrl = controller_for(args, bcfg)
    biped = model.load(bcfg)
    impulses = np.arange(args.impulse_step, args.max_impulse + 1e-9, args.impulse_step)
    steps = round(args.duration / args.timestep)
    # on stderr, before the silent part: compiling the rollout takes a minute or more on a CPU with an
    # empty compile cache (seconds once cached); stdout stays the report
    print(f"compiling and running {len(impulses) + 1} pushed episodes of {steps} steps as one batched call "
          "(the compile is cached for next time)...", file=sys.stderr, flush=True)  # fmt: skip
    report = sweep(biped, ctrl, impulses, EpisodeConfig(duration=args.duration), args.push_time, args.push_length)
    for line in report_lines(args, report, impulses):
        print(line)
    if args.out:
        out = {"controller": args.controller, "timestep": args.timestep, "friction": args.friction, **report.as_dict()}
        write_json_atomic(args.out, out)
        print(f"wrote {args.out}")
    return 0
