"""`mjx-biped plot RUN_DIR_or_MCAP`: fitness per generation and a champion's joints, as PNG.

A run without a champions log (`evolve --no-mcap`) gets the fitness plot from its
history.csv. The PNGs get names of their own (evolve's fitness.png is never touched), and a
file at those names that `plot` did not draw is replaced only with --overwrite.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from mjx_biped.cli.common import out_folder
from mjx_biped.errors import ConfigError

FITNESS_PNG = "fitness_generations.png"  # not evolve's fitness.png


def add_parser(subparsers, name: str) -> argparse.ArgumentParser:
    p = subparsers.add_parser(name, help="plot fitness per generation and a champion's joints from a run",
                              description=__doc__.split("\n")[0])  # fmt: skip
    p.add_argument("log", help="a champions.mcap, or the run directory holding it (or only history.csv)")
    p.add_argument("--generation", type=int, default=None, help="champion to plot (default: the last complete)")
    p.add_argument("--scenario", type=int, default=0, help="scenario of the champion's episodes")
    p.add_argument("--out", default=None, help="output directory, created if needed (default: the run's directory)")
    p.add_argument("--overwrite", action="store_true", help="replace files of the same names that plot did not draw")
    return p


def _check_targets(paths: list[Path], overwrite: bool) -> None:
    """Refuse, before drawing anything, to replace a file that is not one of our plots."""
    from mjx_biped.tools import plot

    for p in paths:
        if p.exists() and not overwrite and not (p.is_file() and plot.made_here(p)):
            raise ConfigError(f"--out: {p} exists and was not drawn by `mjx-biped plot` (--overwrite replaces it)")


def _history_only(args: argparse.Namespace, run_dir: Path) -> int:
    """A --no-mcap run: the fitness plot from history.csv; joints need the champions log."""
    from mjx_biped.tools import plot

    if args.generation is not None:
        raise ConfigError(f"--generation: {run_dir} has no champions log (evolve --no-mcap), only history.csv")
    out = out_folder(args.out) if args.out is not None else run_dir
    fit_png = out / FITNESS_PNG
    _check_targets([fit_png], args.overwrite)
    plot.fitness_plot(plot.history_series(run_dir / "history.csv"), fit_png,
                      f"{run_dir.name}: fitness per generation")  # fmt: skip
    print(f"wrote {fit_png}")
    print(f"note: {run_dir} has no champions log: no joint plot (run evolve without --no-mcap)")
    return 0


def run(args: argparse.Namespace) -> int:
    from mjx_biped.log import LOG_NAME, read_log
    from mjx_biped.tools import plot
    from mjx_biped.tools.pushes import episode_pushes

    given = Path(args.log)
    if given.is_dir() and not (given / LOG_NAME).exists() and (given / "history.csv").is_file():
        return _history_only(args, given)
    log = read_log(args.log)
    gen = log.get(args.generation)
    trajs = log.trajectories(gen.generation)
    if not 0 <= args.scenario < len(trajs):
        raise ConfigError(f"--scenario: {args.scenario} is not one of the {len(trajs)} scenarios")
    out = out_folder(args.out) if args.out is not None else log.path.parent
    fit_png, joints_png = out / FITNESS_PNG, out / f"joints_g{gen.generation}_s{args.scenario}.png"
    _check_targets([fit_png, joints_png], args.overwrite)
    plot.fitness(log, fit_png)
    plot.joints(trajs[args.scenario], joints_png, f"{log.run['name']}: champion of generation {gen.generation}, "
                                                  f"scenario {args.scenario}",
                pushes=episode_pushes(log.spec(), args.scenario))  # fmt: skip
    if log.damage:
        print(f"note: {log.path}: " + "; ".join(log.damage))
    print(f"wrote {fit_png}\nwrote {joints_png}")
    return 0
