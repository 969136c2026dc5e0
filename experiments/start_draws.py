"""Which perturbed training starts give champions that hold on fresh draws (issue 21): one
experiment evolved three ways, each champion then judged by `mjx-biped robust` on 32 fresh
perturbed starts (a seed none of the arms trained on), in MJX and native MuJoCo.

  exact  starts.count = 0: every genome from the one unperturbed start (what every run did before)
  fixed  starts.count = K, starts.draws = "run": K starts drawn once from the run seed
  fresh  starts.count = K, starts.draws = "generation": K new starts each generation, elites re-scored

    python3 experiments/start_draws.py --exp experiments/walk_gait_hand.toml --out /tmp/draws \\
        --starts 4 --set run.population=32 --set run.generations=6 --set episode.duration=4.0
writes OUT/<arm>/ (run folders with their champions.mcap and robustness.json) and OUT/start_draws.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ARMS = {"exact": ["starts.count=0"], "fixed": ["starts.count={k}", 'starts.draws="run"'],
        "fresh": ["starts.count={k}", 'starts.draws="generation"']}  # fmt: skip


def _cli(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "mjx_biped.cli.main", *args], check=True)


def cell(a: dict) -> str:
    s, d = a["steps"], a["distance"]
    return f"{s['median']:g} [{s['min']:g}-{s['max']:g}] | {d['median']:.2f} m | {a['stands']:.0%}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--exp", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--starts", type=int, default=4, help="K training starts of the fixed and fresh arms")
    p.add_argument("--judge", type=int, default=32, help="fresh starts each champion is judged on")
    p.add_argument("--judge-seed", type=int, default=101)
    p.add_argument("--arms", default="exact,fixed,fresh")
    p.add_argument("--set", action="append", default=[], help="KEY=VALUE for every arm")
    a = p.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for arm in a.arms.split(","):
        sets = [s.format(k=a.starts) for s in ARMS[arm]] + a.set
        t0 = time.monotonic()
        _cli("evolve", a.exp, "--overwrite", "--out", str(out / arm), *[x for s in sets for x in ("--set", s)])
        wall = time.monotonic() - t0
        report = out / arm / "robustness.json"
        _cli("robust", str(out / arm), "--starts", str(a.judge), "--seed", str(a.judge_seed), "--out", str(report))
        r = json.loads(report.read_text())
        rows.append(f"| {arm} | {cell(r['mjx']['all'])} | {cell(r['native']['all'])} | {wall:.0f} s |")
    head = (f"{a.exp}, K = {a.starts}, {' '.join(a.set)}; each champion on {a.judge} fresh starts "
            f"(seed {a.judge_seed}), walking steps\n\n"
            "| arm | MJX steps median [range] | distance | stands | native steps | distance | stands | wall |\n"
            "|---|---|---|---|---|---|---|---|")  # fmt: skip
    text = head + "\n" + "\n".join(rows) + "\n"
    (out / "start_draws.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
