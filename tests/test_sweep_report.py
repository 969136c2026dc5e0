"""The sweep report, from fake member folders: complete, running, interrupted, not started, another config, damaged."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import sys
from pathlib import Path

import pytest

from mjx_biped.errors import LogError
from mjx_biped.sweep import report, spec

BASE = "[run]\ngenerations = 4\npopulation = 8\n[disturbance]\nscenarios = [[{ force = 20000.0 }]]\n[ga]\nelitism = 1\n"


@pytest.fixture
def sweep(tmp_path) -> spec.Sweep:
    (tmp_path / "base.toml").write_text(BASE)
    p = tmp_path / "sw.toml"
    p.write_text('base = "base.toml"\ntarget = 2.0\nseeds = [0, 1]\n[grid]\n"ga.mutation_scale" = [0.5, 1.0, 2.0]\n')
    return spec.load(p, out=tmp_path / "out")


def fake_run(sweep: spec.Sweep, i: int, best_ever: list[str], status: str = "complete", **summary) -> Path:
    """A member folder as the run loop leaves it: history.csv, then summary.json."""
    member = sweep.members[i]
    folder = sweep.out / member.name
    folder.mkdir(parents=True, exist_ok=True)
    lines = ["generation,fitness_best,best_ever,wall_s"]
    lines += [f"{g},{b},{b},{g + 1.0}" for g, b in enumerate(best_ever)]
    (folder / "history.csv").write_text("\n".join(lines) + "\n")
    doc = {"name": member.experiment.name, "status": status, "generations_done": len(best_ever)}
    doc |= {"best_fitness": 2.5, "best_generation": 2, "wall_s": 12.25, "fingerprint": member.experiment.fingerprint()}
    doc |= summary
    (folder / "summary.json").write_text(json.dumps(doc))
    return folder


def test_rows_from_member_folders(sweep):
    fake_run(sweep, 0, ["-inf", "1.0", "2.0", "2.5"])
    fake_run(sweep, 1, ["0.5", "1.5"], status="running", best_fitness=1.5, best_generation=1)
    fake_run(sweep, 2, ["0.5"], status="interrupted", best_fitness="-inf", best_generation=0, wall_s="nan")
    (sweep.out / "m003").mkdir()  # compiling: a folder, no summary yet
    (sweep.out / "m003" / "config.toml").write_text("")
    fake_run(sweep, 4, ["1.0"], fingerprint="0" * 64)  # the sweep file changed since
    rows = report.rows(sweep)
    assert [r["member"] for r in rows] == [f"m{i:03d}" for i in range(6)]
    assert [r["status"] for r in rows] == ["complete", "running", "interrupted", "not started", "other config",
                                           "not started"]  # fmt: skip
    assert rows[0] == {"member": "m000", "overrides": "run.seed=0, ga.mutation_scale=0.5", "status": "complete",
                       "generations_done": 4, "best_fitness": 2.5, "best_generation": 2, "target_generation": 2,
                       "wall_s": 12.25}  # fmt: skip
    assert rows[1]["target_generation"] is None and rows[1]["generations_done"] == 2
    assert rows[2]["best_fitness"] == float("-inf")
    for r in rows[3:]:
        assert [r[c] for c in report.COLUMNS[3:]] == [None] * 5


def test_no_target_no_target_generation(sweep):
    no_target = dataclasses.replace(sweep, target=None)
    fake_run(no_target, 0, ["1.0", "3.0"])
    assert report.rows(no_target)[0]["target_generation"] is None


def test_an_old_summary_without_fingerprint_counts(sweep):
    folder = fake_run(sweep, 0, ["3.0"])
    doc = json.loads((folder / "summary.json").read_text())
    del doc["fingerprint"]
    (folder / "summary.json").write_text(json.dumps(doc))
    assert report.rows(sweep)[0]["status"] == "complete"


DAMAGED = {
    "summary not json": ("summary.json", "{", "damaged summary.json"),
    "summary not utf-8": ("summary.json", b"\xff\xfe", "damaged summary.json"),
    "summary a list": ("summary.json", "[]", "damaged summary.json: expected a JSON object, got list"),
    "summary status": ("summary.json", '{"status": "done"}', "status: expected one of complete, running, interrupted"),
    "summary field": ("summary.json", None, "best_fitness: expected a number, got None"),
    "history empty": ("history.csv", "", "damaged history.csv: no header with generation and best_ever"),
    "history header": ("history.csv", "a,b\n1,2\n", "no header with generation and best_ever"),
    "history short row": ("history.csv", "generation,best_ever\n0,1.0\n1\n", "line 3 has 1 fields, the header 2"),
    "history number": ("history.csv", "generation,best_ever\n0,x\n", "line 2: could not convert string to float"),
    "history missing": ("history.csv", False, "damaged history.csv"),
}


@pytest.mark.parametrize("name,content,expected", DAMAGED.values(), ids=DAMAGED.keys())
def test_damaged_member_files_are_one_line_log_errors(sweep, name, content, expected):
    folder = fake_run(sweep, 3, ["1.0"])
    path = folder / name
    if content is None:  # a summary without best_fitness
        doc = json.loads(path.read_text())
        del doc["best_fitness"]
        path.write_text(json.dumps(doc))
    elif content is False:
        path.unlink()
    else:
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(LogError) as e:
        report.rows(sweep)
    assert str(e.value).startswith(f"{path}: ") and expected in str(e.value) and "\n" not in str(e.value)


def test_write_table_csv_and_plot(sweep):
    pytest.importorskip("matplotlib")
    fake_run(sweep, 0, ["-inf", "1.0", "2.0", "2.5"])
    fake_run(sweep, 1, ["0.5", "1.5"], status="running", best_fitness=float("nan"))
    paths = report.write(sweep)
    assert paths == [sweep.out / "sweep.md", sweep.out / "sweep.csv", sweep.out / "sweep_fitness.png"]
    md = paths[0].read_text()
    assert f"Sweep file `{sweep.path}`, base experiment `{sweep.base}`, 6 members (1 complete, 1 running, " in md
    assert "4 not started" in md and "the first whose best ever fitness is >= 2." in md
    table = [line for line in md.splitlines() if line.startswith("| m0")]
    assert len(table) == 6
    assert table[0] == "| m000 | run.seed=0, ga.mutation_scale=0.5 | complete | 4/4 | 2.5 | 2 | 2 | 12.25 |"
    assert table[1].split(" | ")[3:5] == ["2/4", "nan"]
    assert table[5] == "| m005 | run.seed=1, ga.mutation_scale=2.0 | not started |  |  |  |  |  |"
    assert "![best ever fitness per generation](sweep_fitness.png)" in md
    got = list(csv.DictReader(io.StringIO(paths[1].read_text())))
    assert list(got[0]) == list(report.COLUMNS) and len(got) == 6
    assert got[0]["best_fitness"] == "2.5" and got[0]["wall_s"] == "12.25" and got[0]["target_generation"] == "2"
    assert got[1]["best_fitness"] == "nan" and got[1]["target_generation"] == ""
    assert got[5]["status"] == "not started" and got[5]["best_fitness"] == ""
    assert paths[2].read_bytes().startswith(b"\x89PNG")
    assert sorted(p.name for p in sweep.out.iterdir() if p.is_file()) == sorted(report.FILES)  # no temp files left


def test_write_before_any_run_and_without_matplotlib(sweep, monkeypatch):
    for name in ("matplotlib.backends.backend_agg", "matplotlib.figure"):  # importing either raises ImportError
        monkeypatch.setitem(sys.modules, name, None)
    notes: list[str] = []
    paths = report.write(sweep, notes)
    assert [p.name for p in paths] == ["sweep.md", "sweep.csv"] and not (sweep.out / "sweep_fitness.png").exists()
    assert len(notes) == 1 and "matplotlib is not installed" in notes[0]
    md = paths[0].read_text()
    assert "6 members (6 not started)" in md and notes[0] in md


def test_markdown_escapes_pipes_in_overrides(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(
        'base = "base.toml"\n[grid]\n"genome.init_file" = ["a|b"]\n"genome.init" = ["random"]'
    )
    s = spec.load(tmp_path / "s.toml", out=tmp_path / "o")
    row = report.markdown(s, report.rows(s)).splitlines()[-1]
    assert row.startswith('| m000 | genome.init_file="a\\|b", genome.init="random" | not started |')


def test_the_plot_ticks_whole_generations(sweep, monkeypatch):
    from matplotlib.figure import Figure

    saved = []
    real = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda fig, *a, **k: (saved.append(fig), real(fig, *a, **k))[1])
    fake_run(sweep, 0, ["1.0", "2.0", "2.5"])  # 3 generations: matplotlib's own ticks would be 0, 0.25, ...
    report.write(sweep)
    (ax,) = saved[0].axes
    ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks)
