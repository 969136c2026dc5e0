"""The seed study's published table (results/README.md) against the committed files it is read from."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import suite_codegen
import tomllib

from mjx_biped.tools.study import rows, table

ROOT = Path(__file__).resolve().parents[1]
STUDY = Path("results/study")


@pytest.fixture
def in_repo(monkeypatch):
    monkeypatch.chdir(ROOT)


def test_readme_table_is_the_files_table(in_repo):
    """Every number of the published table comes from the committed logs and member folders."""
    readme = Path("results/README.md").read_text()
    published = table.section(readme)
    assert published, "results/README.md has no study table between the markers"
    assert published == table.markdown(STUDY)


def test_every_row_is_evaluated(in_repo):
    res = table.outcomes(STUDY)
    for row in rows.ROWS:
        assert res[row.key]["eval"] is not None, f"{row.key}: no evaluation log under {STUDY}/eval/{row.key}"
        if row.ga:
            assert res[row.key]["members"], f"{row.key}: no sweep members under {STUDY}/{row.sweep}"
            assert table.fixed_member(STUDY, row) is not None, f"{row.key}: no fixed-seed member"


_REPLAY_EVAL = """
import json
import jax
from mjx_biped.log import read_log
from mjx_biped.tools import replay
from mjx_biped.tools.study import table
path = "results/study/eval/manual_pd/champions.mcap"
log = read_log(path)
r = replay.replay(log, None, "mjx")
same = replay.setting_differences(log, jax.devices("cpu")[0]) == []
print("RESULT " + json.dumps({"ok": bool(r.ok), "checks": str(r.checks), "exact": bool(r.exact), "same": same,
      "why": r.why, "alive": [bool(s["alive"]) for s in r.scenarios],
      "curve": [bool(a) for a in table.stand_outcome(path)["curve"]["alive"]]}))
"""


def test_an_evaluation_log_replays_bit_identically():
    """The table's standing numbers are the log's re-simulation, and replay rebuilds them from the log alone:
    bit for bit on any x86-64 CPU with AVX2 under the log's versions (docs/reproducibility.md), within
    tolerance and with the same outcomes under others (then replay says which). Under the shipped code
    generation, in a child process (the suite's own: tests/suite_codegen.py)."""
    r = suite_codegen.run_shipped(_REPLAY_EVAL)
    assert r["ok"], r["checks"]
    assert r["exact"] == r["same"] and (r["same"] or r["why"]), r["why"]
    assert r["alive"] == r["curve"]


def test_largest_push_stops_at_the_first_fall():
    j = np.array([2.0, -2.0, 4.0, -4.0, 6.0, -6.0, 8.0, -8.0])
    alive = np.array([1, 1, 1, 0, 0, 1, 1, 1], bool)  # survives 8 forward after falling at 6
    assert table._largest(j, alive, 1.0) == 4.0
    assert table._largest(j, alive, -1.0) == 2.0
    assert table._largest(j, np.zeros(8, bool), 1.0) == 0.0


@pytest.mark.parametrize("kind", ["stand", "walk"])
def test_scenarios_are_toml_with_the_pushes(kind):
    sc = tomllib.loads(f"v = {rows.scenarios(kind)}")["v"]
    assert sc[0] == []
    impulses = [p[0]["force"] * p[0]["length"] for p in sc[1:]]
    if kind == "stand":
        assert len(sc) == 2 + 2 * len(rows.STAND_IMPULSES)
        assert impulses[0] == pytest.approx(rows.SEED_IMPULSE)
        assert max(impulses) == pytest.approx(max(rows.STAND_IMPULSES))
        assert min(impulses) == pytest.approx(-max(rows.STAND_IMPULSES))
    else:
        assert len(sc) == 1 + 2 * len(rows.WALK_PUSH_TIMES)
        assert sorted({abs(round(i, 6)) for i in impulses}) == [rows.WALK_IMPULSE]


def test_replace_section_round_trip():
    text = "# x\n\nintro\n"
    once = table.replace_section(text, "| a |\n")
    assert table.section(once) == "| a |\n"
    twice = table.replace_section(once + "\nafter\n", "| b |\n")
    assert table.section(twice) == "| b |\n" and twice.startswith("# x") and twice.rstrip().endswith("after")


def test_rows_name_existing_files(in_repo):
    for row in rows.ROWS:
        assert Path(rows.sweep_file(row.sweep) if row.ga else row.experiment).is_file(), row.key
    assert len({r.key for r in rows.ROWS}) == len(rows.ROWS)


def _walker(alive0: bool) -> dict:
    return {"falls": not alive0, "time_to_fall": 10.0 if alive0 else 4.4, "steps": 7, "distance": 2.0, "speed": 0.5,
            "cost_of_transport": 1.0, "torque_peak": [1, 2, 3], "torque_rms": [1, 2, 3], "pushes": 32,
            "pushes_survived": 0, "walking_at_pushes": alive0, "duration": 10.0, "reproduces": True}  # fmt: skip


def test_a_walker_that_falls_unpushed_is_not_scored_on_its_pushes():
    row = next(r for r in rows.ROWS if r.kind == "walk")
    assert "pushes not scored (falls unpushed)" in table._ours(row, _walker(False))
    assert "survives 0/32 pushes" in table._ours(row, _walker(True))


def test_a_push_at_the_top_of_the_grid_is_a_lower_bound():
    row = next(r for r in rows.ROWS if r.kind == "stand")
    ev = {"stands": True, "stands_seed_push": True, "settled": True, "settling_s": 0.5, "push_forward": 80.0,
          "push_backward": 44.0, "push_max": 80.0, "torque_peak": [1, 2, 3], "torque_rms": [1, 2, 3],
          "reproduces": False}  # fmt: skip
    text = table._ours(row, ev)
    assert "**>= 80 N s forward, 44 N s back**" in text and text.endswith(" †")
