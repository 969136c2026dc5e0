"""Perturbed starts (`sim.perturb`) and the robustness report (`mjx-biped robust`) on a committed log (a
temporary copy where it is recorded in the log: `log.annotate`).

The report's MJX program (the log's model and episode with walking steps, its starts x scenarios batch,
qpos0 and qvel0 given) is a program of its own: no test of tests/sim_programs.py runs that model (ankles
off, 1/4 solver) or episode, so none can share it; the report and the CLI calls in this test share it (the
same number of starts in each: the batch size makes the program)."""

from __future__ import annotations

import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mjx_biped.cli.main import main
from mjx_biped.errors import ConfigError, LogError
from mjx_biped.log import annotate, layout
from mjx_biped.log import mcap_records as mr
from mjx_biped.log.reader import read_log
from mjx_biped.sim import perturb
from mjx_biped.sim.disturbance import Push
from mjx_biped.tools import robustness

FLIPPER = Path(__file__).resolve().parents[1] / "results" / "walking" / "walk_flipper_cpu" / "champions.mcap"


@given(st.integers(0, 2**31 - 1), st.integers(1, 40))
def test_draws_are_seeded_and_within_their_half_widths(seed, n):
    noise = perturb.StartNoise(angles=0.02, pitch=0.01, height=0.001, rates=0.1)
    base = np.array([0.0, -0.003, 0.0, 0.0, 0.0, 0.0, 0.0])
    q, v = perturb.draw(base, noise, n, seed)
    q2, v2 = perturb.draw(base, noise, n, seed)
    assert np.array_equal(q, q2) and np.array_equal(v, v2) and q.shape == v.shape == (n, 7)
    d = q - base
    assert np.all(np.abs(d[:, 3:]) <= 0.02) and np.all(np.abs(d[:, 2]) <= 0.01) and np.all(np.abs(d[:, 1]) <= 0.001)
    assert np.all(d[:, 0] == 0.0) and np.all(np.abs(v) <= 0.1)
    zero = perturb.draw(base, perturb.StartNoise(0.0, 0.0, 0.0, 0.0), n, seed)
    assert np.all(zero[0] == base) and np.all(zero[1] == 0.0)


@pytest.mark.parametrize("bad", [{"angles": -0.1}, {"rates": float("inf")}, {"height": float("nan")}])
def test_a_bad_half_width_is_a_config_error(bad):
    with pytest.raises(ConfigError, match=f"perturbation.{next(iter(bad))}"):
        perturb.StartNoise(**bad)


def test_the_report_runs_both_simulators_from_the_same_seeded_starts(tmp_path, capsys):
    log = read_log(FLIPPER)
    rep = robustness.report(log, starts=3, seed=7)
    assert rep["starts"] == 3 and rep["steps_rule"] == "walking" and rep["scenarios"] == 1
    assert rep["pushes"] == robustness.push_labels(log.spec().scenarios) and len(rep["pushes"]) == 1
    for name in ("mjx", "native"):
        a = rep[name]["all"]
        assert 0.0 <= a["stands"] <= 1.0 and a["steps"]["min"] <= a["steps"]["median"] <= a["steps"]["max"]
        assert rep[name]["per_scenario"][0] == a  # one scenario: the same numbers
    run = tmp_path / "run"
    run.mkdir()
    path = shutil.copy(FLIPPER, run / layout.LOG_NAME)
    assert main(["robust", str(run), "--starts", "3", "--seed", "7", "--no-native"]) == 0
    again = json.loads((run / "robustness.json").read_text())
    assert again["mjx"] == rep["mjx"] and "native" not in again  # seeded: the same draws, the same episodes
    assert "mjx all" in capsys.readouterr().out
    # recorded in the log: what robustness.json holds; the rest of the log as it was, message for message
    new, old = read_log(path), read_log(FLIPPER)
    assert new.robustness == again and old.robustness is None
    _same_log(old, new)
    # a second run replaces the record (one attachment, the new report), as it replaces robustness.json
    # (3 starts in every call: one MJX program, the batch size fixes it)
    assert main(["robust", str(path), "--starts", "3", "--seed", "8", "--no-native"]) == 0
    third = json.loads((run / "robustness.json").read_text())
    assert read_log(path).robustness == third and (third["starts"], third["seed"]) == (3, 8)
    assert _attachment_names(path) == [*layout.ATTACHMENTS, layout.ROBUSTNESS]
    _same_log(old, read_log(path))
    assert sorted(p.name for p in run.iterdir()) == [layout.LOG_NAME, "robustness.json"]  # no temp file left
    # --no-log and --out: the log untouched
    before = path.read_bytes()
    assert (
        main(["robust", str(path), "--starts", "3", "--no-native", "--no-log", "--out", str(tmp_path / "o.json")]) == 0
    )
    assert path.read_bytes() == before
    assert main(["robust", str(FLIPPER), "--starts", "0", "--out", str(tmp_path / "no.json")]) == 2
    assert not (tmp_path / "no.json").exists()


def test_the_table_has_a_row_per_scenario_with_its_pushes():
    """Every scenario gets its row (the CLI printed the first four), labelled with its pushes; a report
    written before it held them (the committed one) prints its rows unlabelled."""
    pushes = Push(force=np.array([[0.0, 0.0], [20000.0, 0.0], [-300.0, 50.0]]),
                  start=np.array([[1.0, 1.0], [1.0, 2.0], [0.5, 2.0]]),
                  length=np.array([[0.001, 0.001], [0.001, 0.001], [0.2, 0.001]]))  # fmt: skip
    labels = robustness.push_labels(pushes)
    assert labels == ["none", "+20 N s at 1 s", "-60 N s at 0.5 s over 200 ms; +0.05 N s at 2 s"]
    a = REPORT["mjx"]["all"]
    many = {**REPORT, "scenarios": 6, "pushes": labels * 2, "mjx": {"all": a, "per_scenario": [a] * 6}}
    many.pop("native", None)
    rows = [ln for ln in robustness.lines(many) if ln.startswith("  mjx s")]
    assert [ln.split()[1] for ln in rows] == [f"s{k}" for k in range(6)]
    assert [ln.endswith(lb) for ln, lb in zip(rows, labels * 2, strict=True)] == [True] * 6
    before = {k: v for k, v in REPORT.items() if k != "pushes"}
    old = robustness.lines(before)
    assert not old[1].endswith("pushes") and robustness.lines(many)[1].endswith("pushes")
    rows = [ln for ln in old if " s0 " in ln]
    assert rows and all(ln == ln.rstrip() and "N s" not in ln for ln in rows)
    wide = {**many, "scenarios": 120, "pushes": ["none"] * 120, "mjx": {"all": a, "per_scenario": [a] * 120}}
    table = robustness.lines(wide)
    assert len({ln.index("%") for ln in table[2:]}) == 1  # "mjx s119" widens the label column for every row


def _same_log(old, new) -> None:
    assert (new.run, new.metadata, new.mjcf, new.config_toml, new.spec_json, new.complete, new.damage) == (
        old.run, old.metadata, old.mjcf, old.config_toml, old.spec_json, True, [])  # fmt: skip
    assert sorted(new.generations) == sorted(old.generations)
    for g in old.generations:
        assert new.raw_messages(g) == old.raw_messages(g) and new.get(g).summary == old.get(g).summary


def _attachment_names(path: Path) -> list[str]:
    out = []
    for r in mr.frames(path.read_bytes(), len(mr.MAGIC)):
        if r.op == mr.DATA_END:
            return out
        if r.op == mr.ATTACHMENT:
            out.append(mr.attachment(r)[0])
    raise AssertionError("no data end")


REPORT = json.loads((FLIPPER.parent / "robustness.json").read_text())  # the committed report of that log


def test_an_interrupted_record_leaves_the_log_as_it_was(tmp_path, monkeypatch):
    path = shutil.copy(FLIPPER, tmp_path / layout.LOG_NAME)
    before = path.read_bytes()
    calls = []

    def crash(*a, **k):
        calls.append(1)
        if len(calls) == 200:  # mid-write: some chunks written, not all
            raise OSError("disk full")
        return real(*a, **k)

    real = annotate.Writer.add_message
    monkeypatch.setattr(annotate.Writer, "add_message", crash)
    with pytest.raises(OSError, match="disk full"):
        annotate.record_robustness(read_log(path), REPORT)
    assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == [layout.LOG_NAME]
    monkeypatch.undo()
    # a rewrite that would not read back the same is not put in place either
    monkeypatch.setattr(annotate, "_check", lambda *a: (_ for _ in ()).throw(LogError("differs")))
    with pytest.raises(LogError, match="differs"):
        annotate.record_robustness(read_log(path), REPORT)
    assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == [layout.LOG_NAME]


def test_a_log_not_closed_is_not_rewritten(tmp_path, capsys):
    path = tmp_path / layout.LOG_NAME
    data = FLIPPER.read_bytes()
    cut = next(r.offset for r in mr.frames(data, len(mr.MAGIC)) if r.op == mr.DATA_END)
    path.write_bytes(data[:cut])  # as a crash (or a run still writing) leaves it
    log = read_log(path)
    assert "not closed" in annotate.why_not(log)
    with pytest.raises(LogError, match="not closed"):
        annotate.record_robustness(log, REPORT)
    assert path.read_bytes() == data[:cut]


def _recorded(path: Path, report: bytes) -> Path:
    """The flipper's log at `path` with `report` as its robustness attachment, unchecked."""
    buf = io.BytesIO()
    w = annotate.Writer(buf, chunk_size=1 << 30, compression=annotate.CompressionType.ZSTD)
    annotate._copy(read_log(FLIPPER), w, report)
    w.finish()
    path.write_bytes(buf.getvalue())
    return path


@pytest.mark.parametrize(
    "damage, match",
    [
        ("flip", "attachment 'robustness.json' fails its CRC"),
        ("json", "attachment robustness.json: not valid JSON"),
        ("shape", "attachment robustness.json: not a robustness report"),
        ("generation", "attachment robustness.json: about generation 99"),
    ],
)
def test_a_damaged_robustness_record_is_a_one_line_log_error(tmp_path, damage, match):
    good = annotate.robust_record.encode(REPORT)
    bad = {
        "flip": good.replace(b'"starts"', b'"stArts"'),
        "json": good[:-3],
        "shape": json.dumps({**REPORT, "starts": "many"}).encode(),
        "generation": json.dumps({**REPORT, "generation": 99}).encode(),
    }[damage]
    path = _recorded(tmp_path / layout.LOG_NAME, good if damage == "flip" else bad)
    if damage == "flip":  # a byte changed on disk, under the attachment's CRC
        path.write_bytes(path.read_bytes().replace(good, bad))
    else:
        assert read_log(_recorded(tmp_path / "good.mcap", good)).robustness == REPORT
    with pytest.raises(LogError, match=match) as e:
        read_log(path)
    assert str(e.value).startswith(f"{path}: ") and "\n" not in str(e.value)
