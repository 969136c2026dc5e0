"""The seed study (issue 11) in one command: every experiment of the 2008 report, published.

    python experiments/study.py all                 # ga, eval, media, table: the whole study
    python experiments/study.py ga [--only stand_ga_pd ...] [--jobs 3] [--scale cpu]
    python experiments/study.py eval [--only ga_pd ...]   # each row's champion under the pushes (CPU)
    python experiments/study.py media               # GIFs, fitness and push-survival curves
    python experiments/study.py table               # results/README.md's table, from the files

`ga` runs each GA row's sweep (experiments/sweeps/study_*.toml: 5 seeds of 1000 x 200 as one
program) into <root>/<sweep>; a finished member is kept and an interrupted one resumes, so the
stage can be run again (or on a GPU in pieces: experiments/study_gpu.sh). `--scale cpu` runs
them at 64 genomes x 12 generations (8 for the gait). `eval` makes each row's evaluation log:
a one-generation `mjx-biped evolve` whose every genome is the row's controller (the fixed-seed
champion of a GA row), under the standing or walking pushes of mjx_biped/tools/study/rows.py;
`mjx-biped replay <root>/eval/<row>` reproduces every number the table takes from it.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mjx_biped.tools.study import figures, table  # noqa: E402
from mjx_biped.tools.study.rows import ROWS, SWEEP_NAMES, evaluation, sweep_file  # noqa: E402

CPU_SCALE = {"population": 64, "generations": 12, "walk_gait_hand": 8}


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "mjx_biped.cli.main", *args]


def _shown(cmd: list[str]) -> str:
    return shlex.join(["mjx-biped", *cmd[3:]])


def card() -> str:
    """The GPU's name (nvidia-smi), else the CPU and its core count."""
    try:
        out = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"], capture_output=True,
                             text=True, check=True).stdout.strip().splitlines()  # fmt: skip
        if out:
            return out[0]
    except (OSError, subprocess.CalledProcessError):
        pass
    return f"CPU ({os.cpu_count()} cores)"


def _unknown(what: str, names: list[str], known: tuple[str, ...]) -> bool:
    unknown = sorted(set(names) - set(known))
    if unknown:
        print(
            f"error: --only: unknown {what}(s) {', '.join(unknown)}; the study's: {', '.join(known)}", file=sys.stderr
        )
    return bool(unknown)


def ga(root: Path, names: list[str], jobs: int, scale: str, overwrite: bool) -> int:
    """Each GA row's sweep; run.json (the command and the card) is written once its sweep ends with
    its members complete or checkpointed (exit 0 or 130), so a failed start keeps the old one."""
    running: list[tuple[subprocess.Popen, Path, dict]] = []
    failed = 0

    def reap(p: subprocess.Popen, folder: Path, record: dict) -> None:
        nonlocal failed
        rc = p.wait()
        if rc in (0, 130):
            (folder / "run.json").write_text(json.dumps(record, indent=1) + "\n")
        if rc != 0:
            failed += 1
            print(f"error: {record['command']} exited {rc}", file=sys.stderr)

    for name in names:
        sets = []
        if scale == "cpu":
            gens = CPU_SCALE.get(name, CPU_SCALE["generations"])
            sets = ["--set", f"run.population={CPU_SCALE['population']}", "--set", f"run.generations={gens}"]
        cmd = _cli("sweep", sweep_file(name), "--out", str(root / name), "--no-mcap", *sets)
        cmd += ["--overwrite"] if overwrite else []
        print(f"$ {_shown(cmd)}", flush=True)
        running.append((subprocess.Popen(cmd), root / name, {"command": _shown(cmd), "card": card()}))
        while len(running) >= jobs:
            reap(*running.pop(0))
    for r in running:
        reap(*r)
    return 1 if failed else 0


def evaluate(root: Path, keys: list[str]) -> int:
    for row in [r for r in ROWS if r.key in keys]:
        out = root / "eval" / row.key
        if row.ga:
            m = table.fixed_member(root, row)
            if m is None:
                print(f"error: {row.key}: no fixed-seed member under {root / row.sweep}", file=sys.stderr)
                return 1
            base, sets = evaluation(row, str(m.path / "config.toml"), str(m.path / "champion.json"))
        else:
            base, sets = evaluation(row, row.experiment, None)
        cmd = _cli("evolve", base, "--out", str(out), "--overwrite", "--scene-scenarios", "2")
        cmd += [a for s in sets for a in ("--set", s)]
        print(f"$ {_shown(cmd)}", flush=True)
        rc = subprocess.run(cmd).returncode
        if rc:
            return rc
        shutil.rmtree(out / "checkpoints", ignore_errors=True)
        (out / "fitness.png").unlink(missing_ok=True)  # one generation: nothing to plot
    return 0


def media(root: Path) -> int:
    res = table.outcomes(root)
    for row in ROWS:
        log = root / "eval" / row.key / "champions.mcap"
        if not log.is_file():
            continue
        scenario = "1" if row.kind == "stand" else "0"  # the seed's push; the walker unpushed
        cmd = _cli("replay", str(log), "--render", str(root / "eval" / row.key / f"{row.key}.gif"),
                   "--scenario", scenario, "--fps", "10")  # fmt: skip
        if not res[row.key]["eval"]["reproduces"]:  # the table marks it; the replay itself is still checked
            cmd.append("--allow-not-reproducing")
        print(f"$ {_shown(cmd)}", flush=True)
        if subprocess.run(cmd).returncode:
            return 1
    for f in figures.write(root):
        print(f"wrote {f}")
    return 0


def write_table(root: Path, readme: Path) -> int:
    text = readme.read_text() if readme.is_file() else "# The seed study\n"
    readme.write_text(table.replace_section(text, table.markdown(root)))
    print(f"wrote the table in {readme}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("stage", choices=("all", "ga", "eval", "media", "table"))
    p.add_argument("--root", default="results/study", help="the study's folder (default results/study)")
    p.add_argument("--readme", default="results/README.md", help="table: the page whose table it rewrites")
    p.add_argument("--only", nargs="*", default=[], help="sweeps (ga) and rows (eval) to run (default: all)")
    p.add_argument("--jobs", type=int, default=1, help="ga: sweeps run at once (on one GPU they overlap)")
    p.add_argument("--scale", choices=("seed", "cpu"), default="seed", help="ga: the seed's 1000 x 200, or 64 x 12")
    p.add_argument("--overwrite", action="store_true", help="ga: rerun members that hold other runs (another "
                   "scale, or other code: the committed ones keep no checkpoint)")  # fmt: skip
    a = p.parse_args(argv)
    root = Path(a.root)
    stages = ("ga", "eval", "media", "table") if a.stage == "all" else (a.stage,)
    rows = tuple(r.key for r in ROWS)
    if a.stage == "ga" and _unknown("sweep", a.only, SWEEP_NAMES):
        return 2
    if a.stage == "eval" and _unknown("row", a.only, rows):
        return 2
    if a.stage == "all" and _unknown("sweep or row", a.only, SWEEP_NAMES + rows):
        return 2
    walls = {}
    for stage in stages:
        t0 = time.perf_counter()
        if stage == "ga":
            rc = ga(root, [n for n in SWEEP_NAMES if not a.only or n in a.only], max(a.jobs, 1), a.scale, a.overwrite)
        elif stage == "eval":
            rc = evaluate(root, [k for k in rows if not a.only or k in a.only])
        elif stage == "media":
            rc = media(root)
        else:
            rc = write_table(root, Path(a.readme))
        walls[stage] = round(time.perf_counter() - t0, 1)
        print(f"stage {stage}: {walls[stage]:.0f} s", flush=True)
        if rc:
            return rc
    if a.stage == "all":
        record = {"command": shlex.join(["python", "experiments/study.py", *(argv or sys.argv[1:])]), "card": card(),
                  "stages_s": walls, "total_s": round(sum(walls.values()), 1)}  # fmt: skip
        (root / "wall.json").write_text(json.dumps(record, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
