"""The robustness table of the committed walking runs (results/walking.md): `mjx-biped robust` on
each run's last champion (32 perturbed starts, walking steps, MJX and native), from the
robustness.json files it writes.

    for r in results/walking/walk_*/; do mjx-biped robust "$r"; done   # writes each robustness.json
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
    print("| run | logged steps (seed rule) | MJX: walking steps median [range], stands | native: the same |")
    print("|---|---|---|---|")
    for f in sorted(WALKING.glob("*/robustness.json")):
        r = json.loads(f.read_text())
        logged = sorted(set(r["logged_steps"]))
        print(f"| {f.parent.name} | {'/'.join(map(str, logged))} | {cell(r['mjx']['all'])} | "
              f"{cell(r['native']['all']) if 'native' in r else '-'} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
