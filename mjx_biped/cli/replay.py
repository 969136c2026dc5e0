"""`mjx-biped replay RUN.mcap`: re-simulate a logged champion from the log alone and check it.

Exit 0: the replay matches the log (bit-identical on MJX on the writing backend, within
tolerance on native MuJoCo) and reproduces the GA's own score (`mjx_biped.problem.reproduce`); 1: it does not;
2: the log is missing, damaged or not ours.
"""

from __future__ import annotations

import argparse
import sys

from mjx_biped.errors import ConfigError


def add_parser(subparsers, name: str) -> argparse.ArgumentParser:
    p = subparsers.add_parser(name, help="replay a logged champion and check it against the log",
                              description=__doc__.split("\n")[0])  # fmt: skip
    p.add_argument("log", help="a champions.mcap, or the run directory holding one")
    p.add_argument("--generation", type=int, default=None, help="generation to replay (default: the last complete)")
    p.add_argument("--backend", choices=("mjx", "native"), default="mjx")
    p.add_argument(
        "--allow-not-reproducing", action="store_true",
        help="accept a champion the run flagged as not reproducing its GA score alone (its result is the "
        "re-simulation); without it, replay fails on one",
    )  # fmt: skip
    p.add_argument("--render", metavar="OUT", default=None, help="write a video of the replay (.gif or .mp4)")
    p.add_argument("--plot", metavar="OUT.png", default=None, help="plot joint angles and torques of the replay")
    p.add_argument(
        "--details",
        action="store_true",
        help="also print every scenario's outcome, steps, touchdowns and gait (default: a table by outcome)",
    )
    p.add_argument("--scenario", type=int, default=0, help="scenario to render/plot (default 0)")
    p.add_argument("--fps", type=int, default=20, help="video frames per second (default 20)")
    p.add_argument(
        "--renderer",
        choices=("auto", "mujoco", "stick"),
        default="auto",
        help="auto: MuJoCo's renderer if OpenGL is available (MUJOCO_GL=egl), else a stick figure",
    )
    p.add_argument(
        "--layout", metavar="OUT.json", default=None,
        help="write the Foxglove layout that shows this log (3D scene following the torso, fitness, joints, "
        "terms), check it against the log, say how to open it, and exit without replaying",
    )  # fmt: skip
    return p


def write_layout(log_path: str, out: str) -> int:
    """`--layout`: the shipped Foxglove layout written to `out`, checked against the log first."""
    from pathlib import Path

    from mjx_biped.log import read_log, viewer_layout

    target = Path(out)
    if target.suffix.lower() != ".json":
        raise ConfigError(f"--layout: expected a .json path, got {out!r}")
    if not target.parent.is_dir():
        raise ConfigError(f"--layout: directory {str(target.parent)!r} does not exist")
    log = read_log(log_path)
    bad = viewer_layout.problems(viewer_layout.load(), log)
    target.write_text(viewer_layout.text())
    print(f"wrote {target} (Foxglove layout)")
    for b in bad:
        print(f"note: this log lacks what the layout shows: {b}")
    print(f"open it: Foxglove (app.foxglove.dev or the desktop app) > Open local file > {log.path}, then "
          f"Layouts > Import from file > {target}; the log plays every generation's champion in turn "
          "(docs/foxglove.md)")  # fmt: skip
    return 0


def _fall(scenario: dict) -> float | None:
    """The replayed episode's exact fall time (metrics, not the nearest recorded frame); None if it stood."""
    return None if scenario["alive"] else scenario["fall_time"]


def run(args: argparse.Namespace) -> int:
    from mjx_biped.log import read_log
    from mjx_biped.tools import plot, render, replay
    from mjx_biped.tools.replay_summary import summary_lines

    if args.layout is not None:
        return write_layout(args.log, args.layout)
    if args.render is not None:
        render.check_output(args.render)  # fail before simulating: bad suffix, no ffmpeg for .mp4
        render.check_renderer(args.renderer)  # and --renderer mujoco without OpenGL
    if args.plot is not None and not args.plot.endswith(".png"):
        raise ConfigError(f"--plot: expected a .png path, got {args.plot!r}")
    log = read_log(args.log)
    result = replay.replay(log, args.generation, args.backend, args.allow_not_reproducing)
    for line in summary_lines(log, result, details=args.details):
        print(line)
    n = len(result.trajectories)
    if not 0 <= args.scenario < n:
        raise ConfigError(f"--scenario: {args.scenario} is not one of the {n} scenarios (0..{n - 1})")
    traj = result.trajectories[args.scenario]
    if args.render is not None:
        spec, _, nm = replay.rebuild(log)
        used = render.video(nm, traj["qpos"], traj["time"], args.render, fps=args.fps, renderer=args.renderer,
                            title=f"generation {result.generation}, scenario {args.scenario}",
                            fall=_fall(result.scenarios[args.scenario]),
                            pushes=render.episode_pushes(spec, args.scenario))  # fmt: skip
        print(f"wrote {args.render} ({used})")
    if args.plot is not None:
        plot.joints(traj, args.plot, title=f"{log.path.name}: generation {result.generation}, "
                                            f"scenario {args.scenario} ({args.backend})",
                    pushes=render.episode_pushes(log.spec(), args.scenario))  # fmt: skip
        print(f"wrote {args.plot}")
    if not result.ok:
        failed = ", ".join(c.name for c in result.checks if not c.ok)
        print(f"error: replay does not match the log ({failed})", file=sys.stderr)
        return 1
    return 0
