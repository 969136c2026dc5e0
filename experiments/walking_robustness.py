"""The robustness table of the committed walking runs (results/walking.md): `mjx-biped robust` on
each run's last champion (32 perturbed starts per scenario, 8 for the 20 s pushed runs' 33 scenarios;
walking steps, MJX and native), from the robustness.json files it writes.

    for r in results/walking/walk_*/; do mjx-biped robust "$r"; done   # writes each robustness.json
    for r in results/walking/walk_*_20s_pushes/; do mjx-biped robust "$r" --starts 8; done
    python3 experiments/walking_robustness.py                              # prints the table
    python3 experiments/walking_robustness.py --rules                      # the *_rules_cpu rows

The table lists every results/walking/*/robustness.json, the runs re-evolved under issue 21's rules
(`experiments/walking_rules_cpu.sh`: results/walking/*_rules_cpu) among them. `--rules` prints those
alone, with each GA run's fitness, size, training episodes per genome and wall time (its
results/runs/<run>/summary.json and config.toml) and the median distance and speed of the starts.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
WALKING = ROOT / "results" / "walking"
RUNS = ROOT / "results" / "runs"


def cell(a: dict) -> str:
    s = a["steps"]
    return f"{s['median']:g} [{s['min']:g}-{s['max']:g}], {a['stands']:.0%}"


def logged(r: dict) -> str:
    """The logged step counts of a report, each distinct one (per scenario and start), as 6/7."""
    return "/".join(map(str, sorted(set(r["logged_steps"]))))


def rules() -> int:
    """The runs of experiments/walking_rules_cpu.sh: what was trained, and how its champion fares."""
    print("| experiment | fitness | population x generations | training episodes per genome (scenarios x starts) | "
          "GA wall | logged walking steps | MJX: walking steps median [range], stands | MJX distance, speed (median) | "
          "native: walking steps median [range], stands | native distance, speed (median) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for f in sorted(WALKING.glob("*_rules_cpu/robustness.json")):
        r, name = json.loads(f.read_text()), f.parent.name
        run = json.loads((RUNS / name / "summary.json").read_text())
        fitness = tomllib.loads((RUNS / name / "config.toml").read_text())["fitness"]["name"]
        cells = [name.removesuffix("_rules_cpu"), f"`{fitness}`", f"{run['population']} x {run['generations']}",
                 f"{run['scenarios'] * run['starts']} ({run['scenarios']} x {run['starts']})",
                 f"{run['wall_s'] / 60:.1f} min", logged(r)]  # fmt: skip
        for backend in ("mjx", "native"):
            a = r[backend]["all"] if backend in r else None
            cells += [cell(a), f"{a['distance']['median']:.2f} m, {a['speed']['median']:.2f} m/s"] if a else ["-", "-"]
        print("| " + " | ".join(cells) + " |")
    return 0


def main() -> int:
    if sys.argv[1:] == ["--rules"]:
        return rules()
    print("| run | starts x scenarios | logged steps (the run's rule) | MJX: walking steps median [range], stands | "
          "native: the same |")  # fmt: skip
    print("|---|---|---|---|---|")
    for f in sorted(WALKING.glob("*/robustness.json")):
        r = json.loads(f.read_text())
        native = cell(r["native"]["all"]) if "native" in r else "-"
        print(f"| {f.parent.name} | {r['starts']} x {r['scenarios']} | {logged(r)} | "
              f"{cell(r['mjx']['all'])} | {native} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
