"""One piece of device time: unpack the state, measure figures not yet measured, advance the sweeps
until the box nearly ends, pack; what the device hands back goes to `out` (`OUT_FILES`).

The sweeps run as `mjx-biped sweep` child processes (`plan.jobs` at once, as experiments/study_gpu.sh
does), each into <work>/study/<name>; at the deadline (box - grace - pack) each gets SIGINT, which
makes it checkpoint every member's last finished chunk and exit 130 (`mjx_biped.cli.sweep`); one
still running `grace_s` later is killed (its members keep their last periodic checkpoint). A sweep
starts only with `min_start_s` of box left and while the packed state stays within its budget.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from mjx_biped.tools.campaign import pack, progress
from mjx_biped.tools.campaign.plan import REPO, Plan, code_digest

# what a piece writes into `out` (besides state/: the manifest and at most MAX_PARTS parts)
OUT_FILES = ("progress.json", "progress.md", "figures.json", "piece.log")
MAX_PARTS = pack.MAX_FILES - len(OUT_FILES) - 1
PACKED = 0.4  # packed (xz) bytes per checkpoint byte: 0.31 measured on a walking checkpoint of 64 genomes
LOG_TAIL = 200_000  # bytes of each child's log kept in piece.log


@dataclasses.dataclass
class Piece:
    plan: Plan
    state: Path  # results/campaign: progress.json, figures.json, state/
    out: Path
    work: Path
    box_s: float
    fresh: bool = False
    python: str = sys.executable

    def __post_init__(self) -> None:
        self.t0 = time.monotonic()
        self.deadline = self.t0 + self.box_s - self.plan.grace_s - self.plan.pack_s
        self.logs: list[tuple[str, Path]] = []
        self.log_dir = self.work.with_name(self.work.name + "-logs")

    def left(self) -> float:
        return self.deadline - time.monotonic()


def card() -> str:
    """The GPU's name (nvidia-smi), else the CPU and its core count (as experiments/study.py records)."""
    try:
        done = subprocess.run(["nvidia-smi", "--query-gpu=name", "--format=csv,noheader"], capture_output=True,
                              text=True, timeout=30)  # fmt: skip
        if done.returncode == 0 and done.stdout.strip():
            return done.stdout.strip().splitlines()[0]
    except (OSError, subprocess.SubprocessError):
        pass
    return f"CPU ({os.cpu_count()} cores)"


def _read(path: Path) -> dict:
    if not path.exists():
        return {}
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        raise pack.StateError(f"{path}: not readable JSON") from None
    if not isinstance(doc, dict):
        raise pack.StateError(f"{path}: not a JSON object")
    return doc


def figures_stage(p: Piece, figures: dict, code: str, who: str) -> list[str]:
    """Measure the plan's figures not yet measured on `code`, cheap ones first, within the figures' share."""
    end = min(p.deadline, p.t0 + p.box_s * p.plan.figure_share)
    ran = []
    for f in p.plan.figures:
        rec = figures.get(f.name, {})
        if rec.get("code") == code and ("result" in rec or rec.get("attempts", 1) >= 2 and "error" in rec):
            continue  # measured (or failed twice) on this code
        if time.monotonic() + progress.estimate(f.estimate_s, rec) > end:
            continue  # does not fit this piece: a later, longer one
        folder = Path(tempfile.mkdtemp(prefix=f"fig-{f.name}-"))
        argv = [
            a.replace("{python}", p.python).replace("{dir}", str(folder)).replace("{repo}", str(REPO)) for a in f.argv
        ]
        log = p.log_dir / f"{f.name}.txt"
        p.logs.append((f.name, log))
        t = time.monotonic()
        with open(log, "ab") as out:
            out.write(f"$ {shlex.join(argv)}\n".encode())
            out.flush()
            try:
                rc = subprocess.run(argv, stdout=out, stderr=subprocess.STDOUT, timeout=max(end - t, 1)).returncode
            except subprocess.TimeoutExpired:
                rc = None
        secs = round(time.monotonic() - t, 1)
        attempts = rec.get("attempts", 0) + 1 if rec.get("code") == code else 1
        new = {"code": code, "card": who, "seconds": secs, "attempts": attempts, "command": shlex.join(argv)}
        result = folder / f.result
        if rc is None:
            new["timed_out_s"] = secs
        elif rc != 0 or not result.is_file():
            new["error"] = f"exited {rc}" + ("" if result.is_file() else f", no {f.result}")
        else:
            try:
                new["result"] = json.loads(result.read_text())
            except ValueError:
                new["error"] = f"{f.result} is not JSON"
        figures[f.name] = new
        ran.append(f.name)
    return ran


def _start(p: Piece, s, who: str, record: dict) -> subprocess.Popen:
    folder = p.work / progress.STUDY / s.name
    folder.mkdir(parents=True, exist_ok=True)
    argv = [p.python, "-m", "mjx_biped.cli.main", "sweep", str(s.file), "--out", str(folder), "--no-mcap", "--quiet"]
    argv += [a for x in p.plan.sets for a in ("--set", x)]
    argv += ["--allow-setting-change"] if p.plan.allow_setting_change else []
    cards = record.get("cards", [])
    record.update(command=shlex.join(["mjx-biped", *argv[3:]]).replace(str(p.work) + "/", ""), error=None,
                  cards=cards if who in cards else [*cards, who])  # fmt: skip
    log = p.log_dir / f"{s.name}.txt"
    p.logs.append((s.name, log))
    out = open(log, "ab")  # noqa: SIM115 (closed when the child is reaped)
    out.write(f"$ {shlex.join(argv)}\n".encode())
    out.flush()
    with _sigint_not_ignored():
        child = subprocess.Popen(
            argv, stdout=out, stderr=subprocess.STDOUT, env={**os.environ, "PYTHONUNBUFFERED": "1"}
        )
    child.log_file = out  # type: ignore[attr-defined]
    return child


@contextlib.contextmanager
def _sigint_not_ignored() -> Iterator[None]:
    """SIGINT caught (by a no-op) instead of ignored while a child starts, so that the child starts with
    SIGINT's default action (exec resets caught signals, and keeps ignored ones). A piece started in the
    background by a shell without job control (`nohup ... &`, a batch job) ignores SIGINT; a sweep that
    inherited that ran on past the deadline's SIGINT until it was killed, losing every generation since
    its last checkpoint (tests/test_campaign.py)."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) != signal.SIG_IGN:
        yield
        return
    signal.signal(signal.SIGINT, lambda signum, frame: None)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def _reap(child: subprocess.Popen, record: dict, rc: int) -> None:
    child.log_file.close()  # type: ignore[attr-defined]
    if rc not in (0, 130, -signal.SIGINT):
        lines = Path(child.log_file.name).read_text(errors="replace").strip().splitlines()  # type: ignore[attr-defined]
        last = f": {lines[-1][:300]}" if lines and lines[-1].startswith("error") else ""
        record["error"] = (f"exited {rc}" if rc != -9 else "killed after the grace period") + last


def sweeps_stage(p: Piece, who: str) -> None:
    """Advance the plan's sweeps that are not complete, `jobs` at once, until the deadline."""
    plan = p.plan
    todo = [s for s in plan.sweeps if progress.sweep_status(p.work, s)["status"] != "complete"]
    unfinished = list(todo)
    running: dict[str, tuple[subprocess.Popen, dict]] = {}

    def can_start() -> bool:
        if not todo or len(running) >= plan.jobs or p.left() < plan.min_start_s:
            return False
        if progress.checkpoint_bytes(p.work / progress.STUDY / todo[0].name):
            return True  # its state is in the pack already
        held = sum(progress.checkpoint_bytes(p.work / progress.STUDY / s.name) for s in unfinished) * PACKED
        return held + todo[0].state_mib * 2**20 <= plan.state_budget_mib * 2**20  # else wait for one to finish

    stop_at = None
    while True:
        for name, (child, record) in list(running.items()):
            rc = child.poll()
            if rc is not None:
                _reap(child, record, rc)
                _write_record(p, name, record)
                del running[name]
                unfinished = [s for s in unfinished if progress.sweep_status(p.work, s)["status"] != "complete"]
        if stop_at is None and p.left() <= 0:
            stop_at = time.monotonic()
            for child, _ in running.values():
                child.send_signal(signal.SIGINT)
        if stop_at is not None and time.monotonic() - stop_at > plan.grace_s:
            for child, _ in running.values():
                child.kill()
        while stop_at is None and can_start():
            s = todo.pop(0)
            record = progress._json(p.work / progress.STUDY / s.name / "run.json")
            running[s.name] = (_start(p, s, who, record), record)
        if not running and (stop_at is not None or not can_start()):
            return
        time.sleep(0.2)


def _write_record(p: Piece, name: str, record: dict) -> None:
    path = p.work / progress.STUDY / name / "run.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1) + "\n")


WORK_MARK = ".campaign-work"


def _clear(work: Path) -> None:
    """Empty the work folder (one a piece made: it holds `WORK_MARK`), so a warm machine starts clean."""
    if work.exists():
        if not (work / WORK_MARK).is_file():
            raise pack.StateError(f"--work {work} exists and is no campaign's work folder (no {WORK_MARK})")
        shutil.rmtree(work)
    work.mkdir(parents=True)
    (work / WORK_MARK).write_text("made by mjx_biped.tools.campaign: emptied by each piece\n")


def run(p: Piece) -> int:
    """The piece: unpack, figures, sweeps, pack into `p.out`. 0 when every child ended well, else 1."""
    src = p.state / "state"
    _clear(p.work)
    p.log_dir.mkdir(parents=True, exist_ok=True)
    if (src / pack.MANIFEST).exists() or not p.fresh:
        pack.unpack(src, p.work)  # a missing or damaged state is a StateError: nothing is run
    prev = _read(p.state / "progress.json")
    figures = _read(p.state / "figures.json")
    code, who = code_digest(), card()
    before = {s.name: progress.sweep_status(p.work, s)["generations_done"] for s in p.plan.sweeps}
    ran = figures_stage(p, figures, code, who)
    sweeps_stage(p, who)
    after = {s.name: progress.sweep_status(p.work, s)["generations_done"] for s in p.plan.sweeps}
    progress.prune_checkpoints(p.work, p.plan)
    p.out.mkdir(parents=True, exist_ok=True)
    pack.pack(p.work, p.out / "state", max_parts=MAX_PARTS)
    piece = {"card": who, "box_s": p.box_s, "wall_s": round(time.monotonic() - p.t0, 1), "code": code,
             "figures": ran, "sweeps": {k: (before[k], after[k]) for k in before if after[k] != before[k]}}  # fmt: skip
    rep = progress.report(p.plan, p.work, figures, code, [*prev.get("pieces", []), piece])
    (p.out / "figures.json").write_text(json.dumps(figures, indent=1, default=str) + "\n")
    (p.out / "progress.json").write_text(json.dumps(rep, indent=1) + "\n")
    (p.out / "progress.md").write_text(progress.markdown(rep, figures))
    with open(p.out / "piece.log", "wb") as log:
        for name, path in dict(p.logs).items():
            data = path.read_bytes() if path.is_file() else b""
            log.write(f"==> {name} (last {LOG_TAIL} bytes)\n".encode() + data[-LOG_TAIL:] + b"\n")
    pack.check_limits(p.out)
    bad = [n for n, s in rep["sweeps"].items() if s["status"] == "error"]
    bad += [n for n in ran if "result" not in figures[n]]
    return 1 if bad else 0
