"""What a campaign has done and what is left, read from its work folder: the progress file.

A sweep's status comes from its member folders (summary.json: status, generations_done, wall_s),
so the packed state is the only truth; a figure is measured when figures.json holds it for the
code of now (`plan.code_digest`). Device seconds left: the figures' estimates plus, per sweep, the
generations left times its measured wall per generation (its prior `estimate_s` before any),
divided by the sweeps run at once.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from mjx_biped.run import checkpoint
from mjx_biped.tools.campaign.plan import Plan, SweepPlan

STUDY = "study"  # the sweeps' folders under the work folder: study/<sweep>/m000 ...


def _json(path: Path) -> dict:
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def members(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("m[0-9]*") if p.is_dir()) if folder.is_dir() else []


def checkpoint_bytes(folder: Path) -> int:
    """Bytes of the sweep's checkpoints (what its state weighs in the pack while it is not complete)."""
    return sum(p.stat().st_size for m in members(folder) for p in (m / "checkpoints").glob("gen_*.npz"))


def _resumes_at(member: Path, summary: dict) -> int:
    """Generations a member has done: its newest checkpoint's (what the next piece resumes from), which
    a SIGINT can write a chunk after the last summary.json; its summary's where it has none."""
    names = [checkpoint.NAME_RE.match(p.name) for p in (member / "checkpoints").glob("gen_*.npz")]
    gens = [int(m.group(1)) for m in names if m]
    return max([int(summary.get("generations_done", 0)), *gens])


def sweep_status(work: Path, s: SweepPlan) -> dict:
    """One sweep: members, generations done (the least of its members) of how many, status, walls."""
    folder = work / STUDY / s.name
    folders = members(folder)
    sums = [_json(m / "summary.json") for m in folders]
    record = _json(folder / "run.json")
    total = max((int(x.get("generations", 0)) for x in sums), default=0)
    done = min((_resumes_at(m, x) for m, x in zip(folders, sums, strict=True)), default=0)
    complete = bool(sums) and all(x.get("status") == "complete" for x in sums)
    wall = max((float(x.get("wall_s", 0.0)) for x in sums), default=0.0)
    if complete:
        status, left = "complete", 0.0
    elif record.get("error"):
        status, left = "error", s.estimate_s if not done else (total - done) * wall / done
    elif not done:
        status, left = "not started", s.estimate_s
    else:
        status, left = "running", (total - done) * wall / done
    return {"status": status, "members": len(sums), "generations_done": done, "generations": total,
            "wall_s": round(wall, 1), "left_s": round(left, 1), "checkpoint_bytes": checkpoint_bytes(folder),
            "cards": record.get("cards", []), "error": record.get("error")}  # fmt: skip


def figure_status(plan: Plan, figures: dict, code: str) -> dict:
    out = {}
    for f in plan.figures:
        rec = figures.get(f.name, {})
        if rec.get("code") != code:
            out[f.name] = {"status": "left", "estimate_s": f.estimate_s}
        elif "result" in rec:
            out[f.name] = {"status": "measured", "seconds": rec.get("seconds"), "card": rec.get("card")}
        else:
            state = "timed out" if "timed_out_s" in rec else "failed"
            out[f.name] = {
                "status": state,
                "attempts": rec.get("attempts", 1),
                "estimate_s": estimate(f.estimate_s, rec),
            }
    return out


def estimate(prior: float, rec: dict) -> float:
    """A figure's expected seconds: its prior, or 1.5x the box it ran out of last time."""
    return max(prior, 1.5 * float(rec.get("timed_out_s", 0.0)))


def report(plan: Plan, work: Path, figures: dict, code: str, pieces: list[dict]) -> dict:
    sweeps = {s.name: sweep_status(work, s) for s in plan.sweeps}
    for s in plan.sweeps:  # one whose state alone exceeds the budget never starts: say so
        if sweeps[s.name]["status"] == "not started" and s.state_mib > plan.state_budget_mib:
            sweeps[s.name]["status"] = f"waiting for room (state ~{s.state_mib} MiB > budget {plan.state_budget_mib})"
    figs = figure_status(plan, figures, code)
    left_figs = [n for n, f in figs.items() if f["status"] != "measured"]
    left_sweeps = [n for n, s in sweeps.items() if s["status"] != "complete"]
    device = sum(figs[n].get("estimate_s", 0.0) for n in left_figs if figs[n]["status"] != "failed")
    device += sum(s["left_s"] for s in sweeps.values()) / plan.jobs
    done = [n for n, f in figs.items() if f["status"] == "measured"] + [n for n in sweeps if n not in left_sweeps]
    return {"campaign": plan.name, "code": code, "finished": not left_figs and not left_sweeps, "done": done,
            "left": left_figs + left_sweeps, "device_s_left": round(device, 0), "sweeps": sweeps, "figures": figs,
            "pieces": pieces}  # fmt: skip


def _hms(s: float) -> str:
    s = int(math.ceil(s))
    return f"{s // 3600} h {s % 3600 // 60:02d} min" if s >= 3600 else f"{s // 60} min {s % 60:02d} s"


def markdown(rep: dict, figures: dict) -> str:
    """progress.md: the same as progress.json, for a person."""
    lines = [f"# Campaign `{rep['campaign']}`: {'finished' if rep['finished'] else 'in progress'}", "",
             f"Code {rep['code']}; {len(rep['pieces'])} piece(s) so far; estimated device time left: "
             f"**{_hms(rep['device_s_left'])}** (figures' estimates + sweeps' generations left x wall per "
             "generation / sweeps at once).", "", "| sweep | status | generations | members | wall | left | cards |",
             "|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, s in rep["sweeps"].items():
        err = f" ({s['error']})" if s["error"] else ""
        gens = f"{s['generations_done']}/{s['generations'] or '?'}"
        walls = f"{_hms(s['wall_s'])} | {_hms(s['left_s'])}"
        lines.append(f"| {name} | {s['status']}{err} | {gens} | {s['members']} | {walls} | {', '.join(s['cards'])} |")
    lines += ["", "| figure | status | value | target | met |", "|---|---|---|---|---|"]
    for name, f in rep["figures"].items():
        value = target = met = ""
        res = figures.get(name, {}).get("result", {})
        fig = res.get("figures", {}).get(name, res) if f["status"] == "measured" else {}
        if "value" in fig:
            value, target, met = fig["value"], fig.get("target", ""), fig.get("met", "")
        lines.append(f"| {name} | {f['status']} | {value} | {target} | {met} |")
    lines += ["", "| piece | card | box | figures | sweeps (generations before -> after) |", "|---|---|---|---|---|"]
    for i, p in enumerate(rep["pieces"]):
        moved = ", ".join(f"{k} {a}->{b}" for k, (a, b) in p.get("sweeps", {}).items())
        lines.append(
            f"| {i + 1} | {p.get('card')} | {p.get('box_s')} s | {', '.join(p.get('figures', []))} | {moved} |"
        )
    return "\n".join(lines) + "\n"


def prune_checkpoints(work: Path, plan: Plan) -> None:
    """Keep each member's latest checkpoint only (what a resume reads), none once its sweep is complete."""
    for s in plan.sweeps:
        complete = sweep_status(work, s)["status"] == "complete"
        for m in members(work / STUDY / s.name):
            gens = checkpoint.generations(m / "checkpoints")
            for g in gens if complete else gens[:-1]:
                checkpoint.path_for(m / "checkpoints", g).unlink()
