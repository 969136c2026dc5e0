"""`mjx-biped sweep SWEEP.toml`: run a sweep's members, those sharing a program as one, and report them."""

from __future__ import annotations

import argparse
import shlex
import sys
import time

from mjx_biped.cli.common import LOG_NAME
from mjx_biped.errors import ConfigError
from mjx_biped.run.progress import Progress, duration


def add_parser(sub, name: str) -> argparse.ArgumentParser:
    p = sub.add_parser(
        name,
        help="run a sweep file: a base experiment x a grid of overrides and seeds, members of one shape as one program",
    )
    p.add_argument("sweep", help="sweep TOML file (see experiments/sweeps/*.toml and docs/sweeps.md)")
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help="add to the file's [set] for every member, e.g. --set run.population=64 (value parsed as TOML)",
    )  # fmt: skip
    p.add_argument("--out", help="sweep directory (default: the file's `out`, else results/sweeps/<name>)")
    p.add_argument(
        "--overwrite", action="store_true",
        help="run every member afresh (default: keep complete members, continue interrupted ones)",
    )  # fmt: skip
    p.add_argument(
        "--allow-code-change", action="store_true",
        help="continue members checkpointed by other simulation or fitness code",
    )  # fmt: skip
    p.add_argument(
        "--allow-setting-change", action="store_true",
        help="continue members checkpointed under another bit-deciding setting (device, XLA:CPU code generation, "
        "versions)",
    )  # fmt: skip
    p.add_argument("--devices", type=int, metavar="N", help="split members over N devices (default: all)")
    p.add_argument("--dry-run", action="store_true", help="list the members and their groups, run nothing")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--no-mcap", action="store_true", help=f"members do not log champions to <member>/{LOG_NAME}")
    p.add_argument(
        "--scene-scenarios", type=int, default=4, metavar="N",
        help="scenarios drawn as Foxglove scenes per champion (0: exact trajectories only)",
    )  # fmt: skip
    return p


def run(args: argparse.Namespace) -> int:
    from mjx_biped.problem import experiment  # here, not at the top: `--help` imports neither JAX nor MuJoCo
    from mjx_biped.run.loop import program_key
    from mjx_biped.sweep import spec
    from mjx_biped.sweep.progress import SweepProgress
    from mjx_biped.sweep.runner import SweepOptions, run_sweep

    sweep = spec.load(args.sweep, out=args.out, sets=experiment.parse_overrides(args.overrides))
    if args.scene_scenarios < 0:
        raise ConfigError(f"--scene-scenarios: must be >= 0, got {args.scene_scenarios}")
    if args.devices is not None and args.devices < 1:
        raise ConfigError(f"--devices: must be >= 1, got {args.devices}")
    if args.dry_run:
        shapes: dict = {}
        for m in sweep.members:
            key = program_key(m.experiment.settings(), m.experiment.problem())
            shapes.setdefault(key, []).append(m.name)
        print(
            f"{sweep.name}: {len(sweep.members)} member(s) of {sweep.base} in {len(shapes)} program(s) -> {sweep.out}"
        )
        for m in sweep.members:
            print(f"  {m.name}: {spec.describe(m.overrides) or '(the base)'}")
        for i, names in enumerate(shapes.values()):
            print(f"  program {i + 1}: {', '.join(names)}")
        return 0
    display = Progress(0, quiet=args.quiet)
    progress = SweepProgress(display)
    exp0 = sweep.members[0].experiment
    progress.message(
        f"{sweep.name}: {len(sweep.members)} member(s) of {sweep.base.name} ({exp0.population} genomes, "
        f"{exp0.generations} generations each) -> {sweep.out}"
    )
    opts = SweepOptions(
        overwrite=args.overwrite, mcap=not args.no_mcap, scene_scenarios=args.scene_scenarios, devices=args.devices,
        allow_code_change=args.allow_code_change, allow_setting_change=args.allow_setting_change,
    )  # fmt: skip
    t0 = time.perf_counter()
    try:
        result = run_sweep(sweep, opts, progress)
    except KeyboardInterrupt:
        again = shlex.join(["mjx-biped", "sweep", args.sweep, *(a for o in args.overrides for a in ("--set", o)),
                            *(["--out", args.out] if args.out else [])])  # fmt: skip
        print(f"interrupted: finished members and checkpoints kept; continue with: {again}", file=sys.stderr)
        return 130
    if not args.quiet:
        ran = sum(len(g) for g in result.groups)
        print(
            f"{ran} member(s) run in {len(result.groups)} group(s), {len(result.kept)} kept, in "
            f"{duration(time.perf_counter() - t0)}; wrote {', '.join(str(p) for p in result.written)}"
        )
    return 0
