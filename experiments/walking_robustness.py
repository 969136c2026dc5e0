"""The robustness table of the committed walking runs (results/walking.md): `mjx-biped robust` on
each run's last champion (32 perturbed starts per scenario, 8 for the 20 s pushed runs' 33 scenarios;
walking steps, MJX and native), from the robustness.json files it writes.

    for r in results/walking/walk_*/; do mjx-biped robust "$r"; done   # writes each robustness.json
    for r in results/walking/walk_*_20s_pushes/; do mjx-biped robust "$r" --starts 8; done
    python3 experiments/walking_robustness.py                              # prints the table
"""

from __future__ import annotations

import json
from pathlib import Path

WALKING = Path(__file__).resolve().parents[1] / "results" / "walking"


def cell(a: dict) -> str:
    s = a["steps"]
    return f"{s['median']:g} [{s['min']:g}-{s['max']:g}], {a['stands']:.0%}"


def main() -> int:
    print("| run | starts x scenarios | logged steps (seed rule) | MJX: walking steps median [range], stands | "
          "native: the same |")  # fmt: skip
    print("|---|---|---|---|---|")
    for f in sorted(WALKING.glob("*/robustness.json")):
        r = json.loads(f.read_text())
        logged = sorted(set(r["logged_steps"]))
        native = cell(r["native"]["all"]) if "native" in r else "-"
        print(f"| {f.parent.name} | {r['starts']} x {r['scenarios']} | {'/'.join(map(str, logged))} | "
              f"{cell(r['mjx']['all'])} | {native} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
