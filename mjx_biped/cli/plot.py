"""`mjx-biped plot RUN_DIR_or_MCAP`: fitness curves and a champion's joint angles, as PNG."""

from __future__ import annotations

import argparse
from pathlib import Path

from mjx_biped.errors import ConfigError


def add_parser(subparsers, name: str) -> argparse.ArgumentParser:
    p = subparsers.add_parser(name, help="plot fitness per generation and a champion's joints from a log",
                              description=__doc__.split("\n")[0])  # fmt: skip
    p.add_argument("log", help="a champions.mcap, or the run directory holding one")
    p.add_argument("--generation", type=int, default=None, help="champion to plot (default: the last complete)")
    p.add_argument("--scenario", type=int, default=0, help="scenario of the champion's episodes (default 0)")
    p.add_argument("--out", default=None, help="output directory (default: the log's directory)")
    return p


def run(args: argparse.Namespace) -> int:
    from mjx_biped import plot
    from mjx_biped.log import read_log

    log = read_log(args.log)
    out = Path(args.out) if args.out is not None else log.path.parent
    if not out.is_dir():
        raise ConfigError(f"--out: directory {str(out)!r} does not exist")
    gen = log.get(args.generation)
    trajs = log.trajectories(gen.generation)
    if not 0 <= args.scenario < len(trajs):
        raise ConfigError(f"--scenario: {args.scenario} is not one of the {len(trajs)} scenarios")
    fit_png, joints_png = out / "fitness.png", out / f"joints_g{gen.generation}_s{args.scenario}.png"
    plot.fitness(log, fit_png)
    plot.joints(trajs[args.scenario], joints_png, f"{log.run['name']}: champion of generation {gen.generation}, "
                                                  f"scenario {args.scenario}")  # fmt: skip
    if log.damage:
        print(f"note: {log.path}: " + "; ".join(log.damage))
    print(f"wrote {fit_png}\nwrote {joints_png}")
    return 0
