"""The walking table of results/walking.md, read from the champions' MCAP logs alone.

    python experiments/walking_table.py results/walking/walk_hand results/walking/... > table.md

Each log's last generation: its re-simulated gait metrics (what `mjx-biped replay`
reproduces) for scenario 0 (no push), and for logs with several scenarios how many it
survives. Prints a markdown table and the command that made each log.
"""

from __future__ import annotations

import sys

import numpy as np

from mjx_biped.log import read_log

COLUMNS = (
    ("steps", "steps", "{:.0f}"),
    ("distance", "distance (m)", "{:.2f}"),
    ("speed", "speed (m/s)", "{:.2f}"),
    ("time_to_fall", "time to fall (s)", "{:.2f}"),
    ("step_length", "step length (m)", "{:.2f}"),
    ("step_period", "step period (s)", "{:.2f}"),
    ("cost_of_transport", "cost of transport", "{:.2f}"),
)
TORQUES = ("ankle", "knee", "hip")


def row(path: str) -> tuple[list[str], str]:
    log = read_log(path)
    g = log.get()
    gait, metrics = g.summary["gait"], g.summary["metrics"]
    cells = [f"`{log.run['name']}`", f"{log.spec().objective.episode.duration:g}"]
    cells += [fmt.format(gait[k][0]) for k, _, fmt in COLUMNS]
    cells.append("/".join(f"{gait[f'torque_peak_{j}'][0]:.0f}" for j in TORQUES))
    cells.append("/".join(f"{gait[f'torque_rms_{j}'][0]:.0f}" for j in TORQUES))
    alive = np.asarray(metrics["alive"], bool)
    cells.append(f"{alive[1:].sum()}/{alive.size - 1}" if alive.size > 1 else "-")
    cells.append(f"{float(g.summary['fitness']):.4g} ({'reproduces' if g.summary['reproduces'] else 'DIFFERS'})")
    return cells, log.metadata.get("command", "")


def main(paths: list[str]) -> None:
    head = ["log", "episode (s)", *[h for _, h, _ in COLUMNS], "peak torque a/k/h (N m)", "RMS torque a/k/h (N m)",
            "pushes survived", "fitness (re-simulated)"]  # fmt: skip
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    commands = []
    for p in paths:
        cells, cmd = row(p)
        print("| " + " | ".join(cells) + " |")
        commands.append((cells[0], cmd))
    print()
    for name, cmd in commands:
        print(f"- {name}: `{cmd}`" if len(cmd) < 300 else f"- {name}: `{cmd[:120]} ...` (in the log's metadata)")


if __name__ == "__main__":
    main(sys.argv[1:])
