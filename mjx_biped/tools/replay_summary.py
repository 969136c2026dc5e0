"""What `mjx-biped replay` prints: the verdict first, then a table of the scenarios' outcomes, then
the checks; each scenario's own outcome and gait only on request (`details`), so that a log of 82
scenarios does not bury its verdict under 82 blocks."""

from __future__ import annotations

from mjx_biped.log import robust_record
from mjx_biped.log.reader import RunLog
from mjx_biped.problem.reproduce import tolerance
from mjx_biped.problem.spec_io import number
from mjx_biped.provenance import recorded_bits
from mjx_biped.tools.replay import ReplayResult, logged_reproduces, version_notes

MAX_RUNS = 6  # scenario index ranges listed in a table row before "..."


def verdict(r: ReplayResult) -> str:
    """One line: whether the replay matches the log and reproduces the GA's score (replay's exit 0)."""
    if r.ok:
        kind = "bit for bit" if r.exact else "within tolerance"
        ga = " ".join(c.detail for c in r.checks if c.name == "GA score")
        score = ("its GA score is not comparable (fresh starts each generation)" if "not comparable" in ga
                 else "its GA score does not reproduce (accepted)" if "does not reproduce" in ga
                 else "reproduces the GA's score")  # fmt: skip
        return f"  verdict: ok: the replay matches the log ({kind}, {r.backend}) and {score}"
    failed = ", ".join(c.name for c in r.checks if not c.ok)
    return f"  verdict: FAILED: {failed} (the checks below)"


def index_ranges(indices: list[int], most: int = MAX_RUNS) -> str:
    """Sorted indices as ranges: `0-2, 4, 7-81`; past `most` ranges, `...`."""
    runs: list[list[int]] = []
    for i in indices:
        if runs and i == runs[-1][1] + 1:
            runs[-1][1] = i
        else:
            runs.append([i, i])
    shown = [f"{a}" if a == b else f"{a}-{b}" for a, b in runs[:most]]
    return ", ".join(shown) + (", ..." if len(runs) > most else "")


def _span(values: list[float], fmt: str) -> str:
    lo, hi = min(values), max(values)
    return format(lo, fmt) if lo == hi else f"{lo:{fmt}}..{hi:{fmt}}"


def outcome_table(scenarios: list[dict]) -> list[str]:
    """The scenarios grouped by outcome (stands to the end / falls): how many, which, when they fall,
    their steps and distance (where the replay has them), as aligned text rows."""
    head = ["outcome", "count", "scenarios", "falls at (s)"]
    has_steps, has_gait = "steps" in scenarios[0], "gait" in scenarios[0]
    head += ["steps"] * has_steps + ["distance (m)"] * has_gait
    rows = []
    for label, alive in (("stands to the end", True), ("falls", False)):
        group = [e for e, sc in enumerate(scenarios) if sc["alive"] is alive]
        if not group:
            continue
        row = [label, str(len(group)), index_ranges(group)]
        row.append("" if alive else _span([scenarios[e]["fall_time"] for e in group], ".3f"))
        if has_steps:
            row.append(_span([scenarios[e]["steps"] for e in group], "d"))
        if has_gait:
            row.append(_span([float(scenarios[e]["gait"]["distance"]) for e in group], ".3g"))
        rows.append(row)
    widths = [max(len(r[c]) for r in [head, *rows]) for c in range(len(head))]
    return ["    " + "  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)).rstrip() for r in [head, *rows]]


def gait_line(g: dict[str, float]) -> str:
    """One scenario's gait metrics (`gait_metrics.gait_metrics`) as a detail line; its fall time is on
    the scenario's own line (a gait's `time_to_fall` is the episode's length when it stands)."""
    t = lambda kind: "/".join(f"{g[f'torque_{kind}_{j}']:.4g}" for j in ("ankle", "knee", "hip"))  # noqa: E731
    return (f"    gait: {g['steps']:.0f} steps, distance {g['distance']:.4g} m, speed {g['speed']:.4g} m/s, "
            f"step length {g['step_length']:.4g} m, step period {g['step_period']:.4g} s, cost of transport "
            f"{g['cost_of_transport']:.4g}, torque peak ankle/knee/hip {t('peak')} N m, "
            f"rms {t('rms')} N m")  # fmt: skip


def scenario_lines(scenarios: list[dict]) -> list[str]:
    """Every scenario's outcome, steps and touchdowns, and its gait: the details."""
    lines = []
    for e, sc in enumerate(scenarios):
        fell = "stands to the end" if sc["alive"] else f"falls at {sc['fall_time']:.3f} s"
        extra = f", {sc['steps']} steps, touchdowns L/R {sc['touchdowns']}" if "steps" in sc else ""
        lines.append(f"  scenario {e}: {fell}{extra}")
        if "gait" in sc:
            lines.append(gait_line(sc["gait"]))
    return lines


def summary_lines(log: RunLog, r: ReplayResult, details: bool = False) -> list[str]:
    """A human summary of a replay: the generation, the verdict, fitness and terms, the outcome table,
    the checks; with `details`, every scenario's outcome and gait (else a line saying how to get them)."""
    s = r.logged
    have = sorted(log.generations)
    lines = [f"{log.path}: generation {r.generation} ({len(have)} complete generations, {have[0]}..{have[-1]})"
             + ("" if log.complete else "; the file was not closed: a run in progress or cut short")]  # fmt: skip
    lines.append(verdict(r))
    lines += [f"  note: {n}" for n in version_notes(log)]
    if log.robustness is not None:
        lines.append(robust_record.summary_line(log.robustness))
    lines.append(f"  fitness: GA {s['ga_fitness']}, logged re-simulation {s['fitness']}, "
                 f"replayed {'n/a on native' if r.fitness is None else repr(r.fitness)} ({r.backend})")  # fmt: skip
    if not logged_reproduces(s):
        lines.append(f"  note: the champion alone does not reproduce the GA's score (tolerance "
                     f"{tolerance(number(s['ga_fitness'], 'summary.ga_fitness')):.3g}); its result is the "
                     "re-simulation")  # fmt: skip
    if r.terms:
        lines.append("  terms: " + ", ".join(f"{k}={v:.6g}" for k, v in sorted(r.terms.items())))
    steps = round(log.run["duration"] / log.run["timestep"])
    lines.append(f"  episode: {steps} steps of {log.run['timestep']} s, {s['frames']} frames every {s['record_every']}")
    lines.append(f"  scenarios: {len(r.scenarios)}")
    lines += outcome_table(r.scenarios)
    kind = "bit-identical" if r.exact else "within tolerance"
    if r.exact:
        b = recorded_bits(log.metadata)
        lines.append(f"  compared bit for bit: replayed under the log's own setting ({b['platform']}, XLA:CPU "
                     f"{b['cpu_machine']} {b['cpu_isa']}, jax {b['jax']}, mujoco {b['mujoco']})")  # fmt: skip
    else:
        lines.append(f"  compared within tolerance, not bit for bit: {'; '.join(r.why)}")
    for c in r.checks:
        how = "mjx_biped.problem.reproduce" if c.name == "GA score" else kind
        lines.append(f"  check {c.name} ({how}): {'ok' if c.ok else 'FAILED'}: {c.detail}")
    if details:
        lines += scenario_lines(r.scenarios)
    else:
        lines.append("  each scenario's outcome, steps, touchdowns and gait: --details")
    return lines
