"""The seed study's rows: each evaluation is a valid experiment with the row kind's pushes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import e2e_configs
import numpy as np
import pytest

from mjx_biped.problem import experiment
from mjx_biped.tools.study import rows, table

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("row", rows.ROWS, ids=lambda r: r.key)
def test_each_evaluation_is_a_valid_experiment(row, monkeypatch):
    """What experiments/study.py eval runs: the row's experiment (a GA row: its fixed-seed member's
    config.toml and champion) with every genome the controller, under the pushes of its kind."""
    monkeypatch.chdir(ROOT)
    if row.ga:
        m = table.fixed_member(Path("results/study"), row)
        file, sets = rows.evaluation(row, str(m.path / "config.toml"), str(m.path / "champion.json"))
    else:
        file, sets = rows.evaluation(row, row.experiment, None)
    with e2e_configs.compiling("lqr_study"):  # the analytic LQR of the study's model: tests/test_sweep_spec.py's too
        exp = experiment.load(file, sets)
    assert (exp.population, exp.generations, exp.ga.elitism, exp.init_scale) == (2, 1, 1, 0.0)
    assert exp.log.record_every == rows.RECORD_EVERY and exp.log.checkpoint_every == 0
    impulse = (np.asarray(exp.scenarios.force) * np.asarray(exp.scenarios.length)).sum(axis=1)
    if row.kind == "stand":
        assert exp.objective.episode.duration == rows.STAND_DURATION
        assert impulse.size == 2 + 2 * len(rows.STAND_IMPULSES)
        assert np.isclose(impulse[1], rows.SEED_IMPULSE) and np.isclose(abs(impulse).max(), 80.0)
    else:
        assert exp.objective.episode.duration == rows.WALK_DURATION
        assert impulse.size == 1 + 2 * len(rows.WALK_PUSH_TIMES)
        assert np.allclose(abs(impulse[1:]), rows.WALK_IMPULSE)
    start = exp.start_genome()
    assert start is not None and np.isfinite(start).all()


def test_study_runner_refuses_an_unknown_sweep(capsys):
    """experiments/study.py ga --only NAME: a name that is no GA row's sweep is one line, exit 2, nothing run."""
    spec_ = importlib.util.spec_from_file_location("study_runner", ROOT / "experiments" / "study.py")
    runner = importlib.util.module_from_spec(spec_)
    spec_.loader.exec_module(runner)
    assert runner.main(["ga", "--only", "stand_ga_pd", "nope", "--root", "/nonexistent/study"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--only: unknown sweep(s) nope" in err, err
    assert not Path("/nonexistent/study").exists()
