"""A sweep's report, read only from its members' run folders (`<out>/<member>/summary.json`, history.csv):
sweep.md (a Markdown table), sweep.csv and sweep_fitness.png (every member's best ever per generation).

A member with no folder or no summary.json yet is "not started"; a running or interrupted one is reported
as far as it got; one whose summary names another experiment (the sweep file changed since it ran) is
"other config", its numbers left out. A damaged summary.json or history.csv is a one-line LogError.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

from mjx_biped.errors import LogError
from mjx_biped.run.folder import write_atomic
from mjx_biped.sweep.spec import Member, Sweep, describe

STATUSES = ("complete", "running", "interrupted")  # as the run loop writes them in summary.json
NOT_STARTED = "not started"
OTHER_CONFIG = "other config"
COLUMNS = ("member", "overrides", "status", "generations_done", "best_fitness", "best_generation",
           "target_generation", "wall_s")  # fmt: skip
HEADINGS = ("member", "overrides", "status", "generations", "best fitness", "best generation",
            "target generation", "wall (s)")  # fmt: skip
FILES = ("sweep.md", "sweep.csv", "sweep_fitness.png")


def _number(doc: dict, key: str, where: Path, integer: bool = False) -> float | int:
    """doc[key] as a number; summary.json writes non-finite floats as "inf", "-inf", "nan"."""
    v = doc.get(key)
    if integer and isinstance(v, int) and not isinstance(v, bool):
        return v
    if not integer and v in ("inf", "-inf", "nan"):
        return float(v)
    if not integer and isinstance(v, (int, float)) and not isinstance(v, bool):
        return float(v)
    raise LogError(f"{where}: {key}: expected {'an integer' if integer else 'a number'}, got {v!r}")


def _summary(path: Path) -> dict:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise LogError(f"{path}: damaged summary.json: {e}".replace("\n", " ")) from None
    if not isinstance(doc, dict):
        raise LogError(f"{path}: damaged summary.json: expected a JSON object, got {type(doc).__name__}")
    if doc.get("status") not in STATUSES:
        raise LogError(f"{path}: status: expected one of {', '.join(STATUSES)}, got {doc.get('status')!r}")
    return doc


def _history(path: Path) -> tuple[list[int], list[float]]:
    """(generation, best_ever) columns of a history.csv."""
    try:
        lines = list(csv.reader(io.StringIO(path.read_text(encoding="utf-8"))))
    except (OSError, ValueError, csv.Error) as e:
        raise LogError(f"{path}: damaged history.csv: {e}".replace("\n", " ")) from None
    if not lines or "generation" not in lines[0] or "best_ever" not in lines[0]:
        raise LogError(f"{path}: damaged history.csv: no header with generation and best_ever")
    head = lines[0]
    g, b = head.index("generation"), head.index("best_ever")
    gens, best = [], []
    for n, row in enumerate(lines[1:], start=2):
        if len(row) != len(head):
            raise LogError(f"{path}: damaged history.csv: line {n} has {len(row)} fields, the header {len(head)}")
        try:
            gens.append(int(row[g]))
            best.append(float(row[b]))
        except ValueError as e:
            raise LogError(f"{path}: damaged history.csv: line {n}: {e}") from None
    return gens, best


def _member(sweep: Sweep, member: Member) -> tuple[dict[str, Any], tuple[list[int], list[float]] | None]:
    """One member's row, and its (generation, best_ever) history if it has results."""
    row: dict[str, Any] = dict.fromkeys(COLUMNS)
    row.update(member=member.name, overrides=describe(member.overrides), status=NOT_STARTED)
    folder = sweep.out / member.name
    # the run loop writes history.csv before summary.json: no summary, no results yet
    if not (folder / "summary.json").is_file():
        return row, None
    where = folder / "summary.json"
    doc = _summary(where)
    fingerprint = doc.get("fingerprint")
    if isinstance(fingerprint, str) and fingerprint != member.experiment.fingerprint():
        row["status"] = OTHER_CONFIG
        return row, None
    history = _history(folder / "history.csv")
    row.update(
        status=doc["status"],
        generations_done=_number(doc, "generations_done", where, integer=True),
        best_fitness=_number(doc, "best_fitness", where),
        best_generation=_number(doc, "best_generation", where, integer=True),
        wall_s=_number(doc, "wall_s", where),
    )
    if sweep.target is not None:
        row["target_generation"] = next((g for g, b in zip(*history, strict=True) if b >= sweep.target), None)
    return row, history


def rows(sweep: Sweep) -> list[dict[str, Any]]:
    """Per member, in order: the `COLUMNS` (None where a member has no such result)."""
    return [_member(sweep, m)[0] for m in sweep.members]


def _cell(v: Any, digits: int = 6) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if not math.isfinite(v):
            return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
        return f"{v:.{digits}g}"
    return str(v)


def markdown(sweep: Sweep, table: list[dict[str, Any]]) -> str:
    """sweep.md: a header naming the sweep file, base experiment and members, then one table row each."""
    counts = {s: sum(r["status"] == s for r in table) for s in (*STATUSES, OTHER_CONFIG, NOT_STARTED)}
    tally = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
    lines = [
        f"# Sweep {sweep.name}",
        "",
        f"Sweep file `{sweep.path}`, base experiment `{sweep.base}`, {len(table)} members ({tally}).",
        "",
    ]
    if sweep.fixed:
        lines += [f"Set for every member: {describe(sweep.fixed)}.", ""]
    if sweep.target is not None:
        lines += [f"Target generation: the first whose best ever fitness is >= {_cell(sweep.target)}.", ""]
    lines += ["| " + " | ".join(HEADINGS) + " |", "|" + "---|" * len(HEADINGS)]
    for m, r in zip(sweep.members, table, strict=True):
        cells = [_cell(r[c], 4 if c == "wall_s" else 6).replace("|", "\\|") for c in COLUMNS]
        if r["generations_done"] is not None:  # of how many the sweep asks for
            cells[COLUMNS.index("generations_done")] += f"/{m.experiment.generations}"
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def csv_text(table: list[dict[str, Any]]) -> str:
    """sweep.csv: the `COLUMNS`; empty where None, floats exact (repr), non-finite as inf, -inf, nan."""
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(COLUMNS)
    for r in table:
        out.writerow(_cell(r[c]) if r[c] is None or not isinstance(r[c], float) or not math.isfinite(r[c])
                     else repr(r[c]) for c in COLUMNS)  # fmt: skip
    return buf.getvalue()


def plot(sweep: Sweep, table: list[dict[str, Any]], histories: list, path: Path) -> str | None:
    """sweep_fitness.png: each member's best ever per generation on one axes; a note if it could not."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.ticker import MaxNLocator
    except ImportError:
        return f"matplotlib is not installed: {path.name} skipped (pip install 'mjx-biped[plot]')"
    fig = Figure(figsize=(9, 5), dpi=110)
    FigureCanvasAgg(fig)  # the Agg backend, without pyplot's global state
    ax = fig.subplots()
    for i, (r, h) in enumerate(zip(table, histories, strict=True)):
        if h is None:
            continue
        best = [b if math.isfinite(b) else math.nan for b in h[1]]  # -inf before a first reproducing champion
        style = ("-", "--", ":", "-.")[i // 10 % 4]  # ten colours, then the next line style
        ax.plot(h[0], best, style, color=f"C{i % 10}", label=f"{r['member']} {r['overrides']}".strip())
    if sweep.target is not None:
        ax.axhline(sweep.target, color="grey", lw=0.8, ls=":", label=f"target {_cell(sweep.target)}")
    if not any(h is not None for h in histories):
        ax.text(0.5, 0.5, "no member has results yet", ha="center", va="center", transform=ax.transAxes)
    ax.set(xlabel="generation", ylabel="best ever fitness", title=f"sweep {sweep.name}: best ever per generation")
    ax.grid(alpha=0.3)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # whole generations
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")  # the legend sits outside the axes
    write_atomic(path, buf.getvalue())
    return None


def write(sweep: Sweep, notes: list[str] | None = None) -> list[Path]:
    """Write sweep.md, sweep.csv and sweep_fitness.png into `sweep.out` (each via temp + rename); returns
    the paths written. Why the PNG was skipped (no matplotlib) goes to `notes` and into sweep.md."""
    both = [_member(sweep, m) for m in sweep.members]
    table, histories = [r for r, _ in both], [h for _, h in both]
    sweep.out.mkdir(parents=True, exist_ok=True)
    md, csv_path, png = (sweep.out / f for f in FILES)
    note = plot(sweep, table, histories, png)
    text = markdown(sweep, table)
    text += f"\n{note}\n" if note else f"\n![best ever fitness per generation]({png.name})\n"
    write_atomic(md, text.encode())
    write_atomic(csv_path, csv_text(table).encode())
    if note and notes is not None:
        notes.append(note)
    return [md, csv_path] if note else [md, csv_path, png]
