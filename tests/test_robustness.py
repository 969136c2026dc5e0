"""Perturbed starts (`sim.perturb`) and the robustness report (`mjx-biped robust`) on a committed log.

The report's MJX program (the log's model and episode with walking steps, its starts x scenarios batch,
qpos0 and qvel0 given) is a program of its own: no test of tests/sim_programs.py runs that model (ankles
off, 1/4 solver) or episode, so none can share it; the report and the CLI run in this test share it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mjx_biped.cli.main import main
from mjx_biped.errors import ConfigError
from mjx_biped.log.reader import read_log
from mjx_biped.sim import perturb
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
    for name in ("mjx", "native"):
        a = rep[name]["all"]
        assert 0.0 <= a["stands"] <= 1.0 and a["steps"]["min"] <= a["steps"]["median"] <= a["steps"]["max"]
        assert rep[name]["per_scenario"][0] == a  # one scenario: the same numbers
    out = tmp_path / "r.json"
    assert main(["robust", str(FLIPPER), "--starts", "3", "--seed", "7", "--no-native", "--out", str(out)]) == 0
    again = json.loads(out.read_text())
    assert again["mjx"] == rep["mjx"] and "native" not in again  # seeded: the same draws, the same episodes
    assert "mjx all" in capsys.readouterr().out
    assert main(["robust", str(FLIPPER), "--starts", "0", "--out", str(tmp_path / "no.json")]) == 2
    assert not (tmp_path / "no.json").exists()
