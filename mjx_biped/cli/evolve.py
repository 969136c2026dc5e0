"""`mjx-biped evolve EXPERIMENT.toml`: run an experiment's GA and write its run directory."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from mjx_biped.cli.common import LOG_NAME
from mjx_biped.errors import ConfigError
from mjx_biped.run.progress import Progress, duration

if TYPE_CHECKING:  # imported in `run`: `--help` imports neither JAX nor MuJoCo
    from mjx_biped.problem.champion import GenerationSink
    from mjx_biped.run.folder import RunDir
    from mjx_biped.run.member import RunResult

DEFAULT_ROOT = "results/runs"


def add_parser(sub, name: str) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help="evolve controllers: run an experiment file's genetic algorithm")
    p.add_argument("experiment", help="experiment TOML file (see experiments/ and docs/experiments.md)")
    p.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help="override a config key, e.g. --set ga.elitism=4 --set run.population=256 (value parsed as TOML)",
    )  # fmt: skip
    p.add_argument("--resume", action="store_true", help="continue the run from its latest checkpoint")
    p.add_argument("--overwrite", action="store_true", help="replace an existing run in the output directory")
    p.add_argument(
        "--allow-code-change", action="store_true",
        help="with --resume: continue even if the simulation or fitness code changed since the checkpoint "
        "(or the checkpoint predates code digests); the run then mixes two programs",
    )  # fmt: skip
    p.add_argument(
        "--allow-setting-change", action="store_true",
        help="with --resume: continue even if the checkpoint was made under another bit-deciding setting "
        "(device, XLA:CPU code generation, jax/mujoco versions: its config.toml's header); the run then mixes both",
    )  # fmt: skip
    p.add_argument("--out", help=f"run directory (default {DEFAULT_ROOT}/<run.name>)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--no-mcap", action="store_true", help=f"do not log champions to <run>/{LOG_NAME}")
    p.add_argument(
        "--scene-scenarios", type=int, default=4, metavar="N",
        help="scenarios drawn as Foxglove scenes per champion (default 4; 0: exact trajectories only)",
    )  # fmt: skip
    return p


def command(args: argparse.Namespace, resume: bool | None = None) -> str:
    """The command line that makes this run (for the logs' metadata); with `resume`, the one that
    continues (True) or restarts (False) it, as the hints print it."""
    flags = ("resume", "overwrite", "allow_code_change", "allow_setting_change", "quiet", "no_mcap")
    on = {f for f in flags if getattr(args, f, False)}
    if resume is not None:
        on = (on - {"resume", "overwrite", "allow_code_change", "allow_setting_change"}) | (
            {"resume"} if resume else set()
        )
    parts = ["mjx-biped", "evolve", args.experiment, *(f"--set {o}" for o in args.overrides)]
    parts += [f"--{f.replace('_', '-')}" for f in flags if f in on]
    return " ".join(parts + ([f"--out {args.out}"] if args.out else []))


def _occupied(run_dir: RunDir, exp, args: argparse.Namespace) -> str:
    """Why a plain run refuses the directory, and the commands that get out."""
    same = run_dir.config_text() == exp.toml()
    way_out = "replace it: add --overwrite; or write elsewhere: --out DIR"
    if same and run_dir.status() != "complete":
        return f"{run_dir.path} holds this run, unfinished; continue it: {command(args, resume=True)}; {way_out}"
    if same:
        return (
            f"{run_dir.path} holds this run, complete, but written by other simulation or fitness code or under "
            f"another bit-deciding setting (its config.toml's header); {way_out}"
        )
    return f"{run_dir.path} already holds a run of another config; {way_out}"


def _span(gens: list[int], most: int = 8) -> str:
    shown = ", ".join(str(g) for g in gens[:most])
    return shown + (f", ... ({len(gens) - most} more)" if len(gens) > most else "")


def run(args: argparse.Namespace, sinks: Sequence[GenerationSink] = ()) -> int:
    from mjx_biped.log import ChampionLogger
    from mjx_biped.problem import experiment
    from mjx_biped.run import checkpoint
    from mjx_biped.run.folder import RunDir
    from mjx_biped.run.loop import run_evolution

    exp = experiment.load(args.experiment, args.overrides)
    settings, problem = exp.settings(), exp.problem()
    out = args.out or f"{DEFAULT_ROOT}/{exp.name}"
    progress = Progress(exp.generations, quiet=args.quiet)
    if args.scene_scenarios < 0:
        raise ConfigError(f"--scene-scenarios: must be >= 0, got {args.scene_scenarios}")
    if args.resume and not Path(out).exists():
        raise ConfigError(f"--resume: {out} does not exist, so there is no run to continue; start it with: "
                          f"{command(args, resume=False)}")  # fmt: skip
    run_dir = RunDir(out)
    if not (args.resume or args.overwrite) and run_dir.holds_run():
        if run_dir.finished(settings.toml, problem.code_digest()):
            # same resolved config, seed, code and setting: a rerun would write the same bits again
            print(f"{out} already holds this run, complete (same config, code and setting): results in "
                  f"{out}/summary.json, champion.json, history.csv; --overwrite runs it again, --out DIR writes "
                  "elsewhere")  # fmt: skip
            return 0
        raise ConfigError(_occupied(run_dir, exp, args))
    resumes = run_dir.plan(args.resume, args.overwrite)
    if args.resume and not resumes:
        progress.message(f"--resume: {out} holds no checkpoint (stopped before its first generation): starting afresh")
    if not args.no_mcap and problem.timestep is not None:
        # the champion of every generation, with its re-simulated trajectory, in one crash-safe MCAP
        logger = ChampionLogger(
            Path(out) / LOG_NAME,
            record_dt=settings.log.record_every * problem.timestep,
            scene_scenarios=args.scene_scenarios,
            overwrite=args.overwrite,
            resume=resumes,
        )
        sinks = [logger, *sinks]
    progress.message(
        f"{exp.name}: {problem.headline()}, population {exp.population}, {exp.generations} generations -> {out}"
    )
    try:
        result = run_evolution(
            exp, out, sinks=sinks, resume=resumes, overwrite=args.overwrite, progress=progress,
            metadata={"command": command(args)}, allow_code_change=args.allow_code_change,
            allow_setting_change=args.allow_setting_change,
        )  # fmt: skip
    except KeyboardInterrupt:
        if checkpoint.generations(run_dir.checkpoints):
            print(f"continue with: {command(args, resume=True)}", file=sys.stderr)
        else:
            print(f"interrupted before the first generation: nothing saved; start again with: "
                  f"{command(args, resume=False)}", file=sys.stderr)  # fmt: skip
        return 130
    s = result.summary
    show = lambda v: f"{v:.6g}" if isinstance(v, float) and math.isfinite(v) else str(v)  # noqa: E731
    if not args.quiet:
        terms = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in s["best_terms"].items())
        how = "re-simulated alone" + ("" if s["best_reproduces"] else "; no champion reproduced its GA score")
        print(f"best fitness {show(s['best_fitness'])} (generation {s['best_generation']}, {how}; "
              f"GA score {show(s['best_ga_fitness'])}): {terms}")  # fmt: skip
        bad = s["reproduction"]["not_reproducing"]
        if bad:
            print(f"{len(bad)} generation(s) whose champion did not reproduce alone: {_span(bad)} "
                  "(history.csv: reproduces)")  # fmt: skip
        print(f"{ran_line(result)}; wrote {result.out_dir}")
    return 0


def ran_line(result: RunResult) -> str:
    """What ran in this process, and in how long: after a resume, its generations, not the run's."""
    s = result.summary
    whole = f"{s['generations_done']} generations in {duration(s['wall_s'])}"
    sps = list(result.history.columns.get("steps_per_s", ()))[len(result.history) - result.ran :]
    speed = f"compile {duration(s['compile_s'])}, {sum(sps) / len(sps) if sps else math.nan:.3g} steps/s"
    start = s.get("resumed_from")
    if start is None:
        return f"{whole} ({speed})"
    if not result.ran:
        return f"resumed at generation {start}: nothing left to run; the run: {whole}"
    return (f"resumed at generation {start}: {result.ran} generations ({start}..{start + result.ran - 1}) in "
            f"{duration(result.ran_s)} in this process ({speed}); the run: {whole}")  # fmt: skip
