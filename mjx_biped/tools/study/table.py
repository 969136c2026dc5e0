"""The seed study's table, read from its files alone: each row's evaluation log (what `mjx-biped
replay` reproduces) and, for a GA row, its sweep's member folders (config, summary, history).

`outcomes(root)` gives every number the table prints; `markdown(root)` the table itself, which
results/README.md carries between its study markers (tests/test_study_table.py checks it).
"""

from __future__ import annotations

import dataclasses
import json
import statistics
from pathlib import Path

import numpy as np
import tomllib

from mjx_biped.log import read_log
from mjx_biped.tools.study.rows import FIXED_SEED, PUSH_START, ROWS, SEED_IMPULSE, Row, sweep_file

JOINTS = ("ankle", "knee", "hip")
NOT_REPRODUCING = (
    "† In its evaluation the champion's score in the batch of two differs from its re-simulation alone by more "
    "than the tolerance: a motion so sensitive that the last bits of a batched step change it (in its GA run, "
    "under its training scenarios, it may have reproduced, with another outcome). The numbers shown are the "
    "evaluation's re-simulation alone, which `mjx-biped replay` reproduces bit for bit."
)
BEGIN, END = "<!-- study table: begin (python experiments/study.py table) -->", "<!-- study table: end -->"


@dataclasses.dataclass(frozen=True)
class Member:
    """One GA run of a row: a sweep member's folder."""

    path: Path
    seed: int
    status: str
    generations_done: int
    generations: int
    population: int
    best_fitness: float
    best_reproduces: bool  # False: no champion of the run reproduced its GA score alone
    best_terms: dict
    wall_s: float
    device: str


def _matches(config: dict, key: str, value: object) -> bool:
    node: object = config
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node == value


def members(root: Path, row: Row) -> list[Member]:
    """The row's sweep members present under root (seed order), picked by the row's config keys."""
    out = []
    for d in sorted((root / row.sweep).glob("m[0-9][0-9][0-9]")):
        if not (d / "summary.json").is_file():
            continue
        config = tomllib.loads((d / "config.toml").read_text())
        if not all(_matches(config, k, v) for k, v in row.members):
            continue
        s = json.loads((d / "summary.json").read_text())
        out.append(Member(d, int(config["run"]["seed"]), s["status"], s["generations_done"], s["generations"],
                          s["population"], float(s["best_fitness"]), bool(s["best_reproduces"]), s["best_terms"],
                          float(s["wall_s"]),
                          s["device"]))  # fmt: skip
    return sorted(out, key=lambda m: m.seed)


def _fixed(ms: list[Member]) -> Member | None:
    return next((m for m in ms if m.seed == FIXED_SEED), None)


def fixed_member(root: Path, row: Row) -> Member | None:
    return _fixed(members(root, row))


def provenance(root: Path, row: Row, fixed: Member | None) -> tuple[str, str]:
    """The card that ran the row's sweep and the command, from its run.json (written by
    experiments/study.py); else the fixed-seed member's device and the sweep file's plain command."""
    f = root / row.sweep / "run.json"
    if f.is_file():
        d = json.loads(f.read_text())
        return d["card"], d["command"]
    return (fixed.device if fixed else ""), f"mjx-biped sweep {sweep_file(row.sweep)}"


def _impulses(log) -> tuple[np.ndarray, np.ndarray]:
    """Each scenario's impulse (N s, signed) and push start; 0 for the scenario without a push."""
    sc = log.spec().scenarios
    force, start, length = (np.asarray(a, float) for a in (sc.force, sc.start, sc.length))
    return (force * length).sum(axis=1), start.max(axis=1)


def _largest(impulse: np.ndarray, alive: np.ndarray, sign: float) -> float:
    """The largest |J| pushed this way such that every push of this way up to it was survived."""
    best = 0.0
    for j in sorted(abs(impulse[(np.sign(impulse) == sign)])):
        if not alive[np.isclose(impulse, sign * j)].all():
            break
        best = float(j)
    return best


def stand_outcome(log_path: Path) -> dict:
    """Stands unpushed and under the seed's push; largest push survived each way; settling after the
    seed's push; peak and RMS torques under it."""
    log = read_log(log_path)
    g = log.get()
    met, gait = g.summary["metrics"], g.summary["gait"]
    alive = np.asarray(met["alive"], bool)
    impulse, start = _impulses(log)
    seed = int(np.flatnonzero(np.isclose(impulse, SEED_IMPULSE) & np.isclose(start, PUSH_START))[0])
    duration = float(log.run["duration"])
    # last_unsettled is float32 time, which drifts by ~1e-4 s over 5 s: "never settled" is within 10 steps of the end
    end = duration - 10 * float(log.run["timestep"])
    unsettled = float(met["last_unsettled"][seed])
    return {
        "stands": bool(alive[0]),
        "stands_seed_push": bool(alive[seed]),
        "push_forward": _largest(impulse[1:], alive[1:], 1.0),
        "push_backward": _largest(impulse[1:], alive[1:], -1.0),
        "settling_s": max(unsettled - PUSH_START, 0.0) if alive[seed] else None,
        "settled": bool(alive[seed] and unsettled < end),
        "push_max": float(np.abs(impulse).max()),
        "torque_peak": [float(gait[f"torque_peak_{j}"][seed]) for j in JOINTS],
        "torque_rms": [float(gait[f"torque_rms_{j}"][seed]) for j in JOINTS],
        "fitness": float(g.summary["fitness"]),
        "reproduces": bool(g.summary["reproduces"]),
        "duration": duration,
        "curve": {"impulse": impulse.tolist(), "alive": alive.tolist(),
                  "fall_time": [float(t) for t in met["fall_time"]]},
    }  # fmt: skip


def walk_outcome(log_path: Path) -> dict:
    """Gait metrics unpushed (scenario 0), and how many of the pushes at gait phases it survives."""
    log = read_log(log_path)
    g = log.get()
    met, gait = g.summary["metrics"], g.summary["gait"]
    alive = np.asarray(met["alive"], bool)
    impulse, start = _impulses(log)
    fall = float(gait["time_to_fall"][0])
    return {
        "falls": not bool(alive[0]),
        "time_to_fall": fall,
        "steps": int(round(float(gait["steps"][0]))),
        "distance": float(gait["distance"][0]),
        "speed": float(gait["speed"][0]),
        "cost_of_transport": float(gait["cost_of_transport"][0]),
        "torque_peak": [float(gait[f"torque_peak_{j}"][0]) for j in JOINTS],
        "torque_rms": [float(gait[f"torque_rms_{j}"][0]) for j in JOINTS],
        "pushes": int(alive.size - 1),
        "pushes_survived": int(alive[1:].sum()),
        # a walker that falls unpushed falls pushed too: its pushes say nothing, and are not scored
        "walking_at_pushes": bool(alive[0]),
        "fitness": float(g.summary["fitness"]),
        "reproduces": bool(g.summary["reproduces"]),
        "duration": float(log.run["duration"]),
        "curve": {"impulse": impulse.tolist(), "start": start.tolist(), "alive": alive.tolist()},
    }


def outcomes(root: str | Path) -> dict[str, dict]:
    """Every row's numbers: its evaluation (None if not made yet) and its GA runs."""
    root = Path(root)
    out = {}
    for row in ROWS:
        log = root / "eval" / row.key / "champions.mcap"
        ev = None
        if log.is_file():
            ev = stand_outcome(log) if row.kind == "stand" else walk_outcome(log)
        ms = members(root, row) if row.ga else []
        card, command = provenance(root, row, _fixed(ms)) if row.ga else ("", "")
        out[row.key] = {"eval": ev, "members": ms, "card": card, "command": command}
    return out


def _g(x: float) -> str:
    return f"{x:.3g}"


def _ours(row: Row, ev: dict | None) -> str:
    if ev is None:
        return "not evaluated yet"
    return _outcome(row, ev) + ("" if ev["reproduces"] else " †")


def _outcome(row: Row, ev: dict) -> str:
    peak, rms = ("/".join(f"{t:.0f}" for t in ev[k]) for k in ("torque_peak", "torque_rms"))
    torques = f"torque a/k/h peak {peak}, RMS {rms} N m"
    if row.kind == "stand":
        if not ev["stands"]:
            return f"**falls** unpushed at {ev['curve']['fall_time'][0]:.2f} s"
        settle = (f"settles in {ev['settling_s']:.2f} s" if ev["settled"] else "never settles") \
            if ev["stands_seed_push"] else "falls under 20 N s"  # fmt: skip
        fwd, back = (f"{'>= ' if ev[k] >= ev['push_max'] else ''}{ev[k]:g}" for k in ("push_forward", "push_backward"))
        return (f"stands; survives up to **{fwd} N s forward, {back} N s back**; "
                f"20 N s: {settle}, {torques}")  # fmt: skip
    fall = f"falls at {ev['time_to_fall']:.2f} s" if ev["falls"] else f"no fall in {ev['duration']:g} s"
    pushed = (f"; survives {ev['pushes_survived']}/{ev['pushes']} pushes of 10 N s" if ev["walking_at_pushes"]
              else "; pushes not scored (falls unpushed)")  # fmt: skip
    cot = f"CoT {ev['cost_of_transport']:.2f}, " if np.isfinite(ev["cost_of_transport"]) else ""
    steps = f"{ev['steps']} step{'' if ev['steps'] == 1 else 's'}"
    return (f"**{steps}**, {ev['distance']:.2f} m, {ev['speed']:.2f} m/s, {fall}{pushed}; "
            f"{cot}{torques}")  # fmt: skip


def _spread(row: Row, ms: list[Member]) -> str:
    if not ms:
        return "-"
    f = [m.best_fitness for m in ms]
    text = f"fitness {_g(statistics.median(f))} [{_g(min(f))}, {_g(max(f))}]"
    if row.kind == "stand":
        stood = sum(1 for m in ms if m.best_terms.get("time", -1.0) == 0.0)
        text += f"; {stood}/{len(ms)} stand through the push"
    elif "distance" in ms[0].best_terms:
        d = [m.best_terms["distance"] for m in ms]
        text += f"; distance term {_g(statistics.median(d))} [{_g(min(d))}, {_g(max(d))}]"
    never = sum(1 for m in ms if not m.best_reproduces)
    if never:
        text += f"; in {never} of them no champion reproduced its GA score alone"
    return f"{len(ms)} seeds: {text}"


def _run(row: Row, ms: list[Member], card: str) -> str:
    if not row.ga:
        return "hand-made, evaluated once"
    m = _fixed(ms)
    if m is None:
        return "not run yet"
    done = f"{m.generations_done}/{m.generations}" if m.generations_done < m.generations else f"{m.generations}"
    return f"{m.population} x {done}, {card or m.device}, sweep {m.wall_s / 60:.1f} min"


def markdown(root: str | Path) -> str:
    """The study table (markdown), from the files under root alone."""
    root = Path(root)
    res = outcomes(root)
    head = ("experiment", "seed (2008)", "ours: fixed-seed champion", "spread: median [range]",
            "run: genomes x generations, card, wall", "reproduce")  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for row in ROWS:
        r = res[row.key]
        reproduce = f"`mjx-biped replay {root.as_posix()}/eval/{row.key}`"
        if row.ga:
            reproduce = f"`{r['command']}`; " + reproduce
        lines.append(f"| {row.title} | {row.seed} | {_ours(row, r['eval'])} | {_spread(row, r['members'])} | "
                     f"{_run(row, r['members'], r['card'])} | {reproduce} |")  # fmt: skip
    if any(r["eval"] and not r["eval"]["reproduces"] for r in res.values()):
        lines += ["", NOT_REPRODUCING]
    return "\n".join(lines) + "\n"


def replace_section(text: str, table: str) -> str:
    """`text` with the part between the study markers replaced by `table` (markers appended if absent)."""
    if BEGIN not in text or END not in text:
        return f"{text.rstrip()}\n\n{BEGIN}\n{table}{END}\n"
    head, rest = text.split(BEGIN, 1)
    return f"{head}{BEGIN}\n{table}{END}{rest.split(END, 1)[1]}"


def section(text: str) -> str:
    """The table between the study markers of `text` ('' without them)."""
    if BEGIN not in text or END not in text:
        return ""
    return text.split(BEGIN, 1)[1].split(END, 1)[0].lstrip("\n")
