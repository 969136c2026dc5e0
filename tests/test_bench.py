"""`mjx-biped bench`: runs, reports positive finite rates, writes valid JSON, rejects bad input."""

import json
import math
import types

import numpy as np
import pytest

from mjx_biped.cli.main import main
from mjx_biped.errors import ConfigError
from mjx_biped.tools import bench


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One MJX compile: B=4, 0.05 s episodes, native on at B=4; solver 1/2 compiles fastest."""
    out = tmp_path_factory.mktemp("bench") / "new" / "bench.json"  # --out folders are created
    argv = ["bench", "--batch", "4", "--duration", "0.05", "--native-batch", "4", "--repeats", "2"]
    rc = main(argv + ["--native-repeats", "1", "--iterations", "1", "--ls-iterations", "2", "--out", str(out)])
    return rc, out


def test_bench_runs_and_writes_json(tiny_run, capsys):
    rc, out = tiny_run
    assert rc == 0
    result = json.loads(out.read_text())
    assert result["complete"] and result["environment"]["device"]
    assert result["environment"]["cpu_count"] >= 1 and result["environment"]["mujoco"]
    (row,) = result["rows"]
    assert row["batch"] == 4 and row["n_steps"] == 50 and len(row["seconds"]) == 2
    for key in ("steps_per_s", "native_steps_per_s", "ratio", "compile_s"):
        assert math.isfinite(row[key]) and row[key] > 0, key
    assert row["steps_per_s"] == pytest.approx(4 * 50 / row["median_s"])
    assert row["ratio"] == pytest.approx(row["steps_per_s"] / row["native_steps_per_s"])
    assert row["sweep"]["n"] == 4 and 0 <= row["sweep"]["fell"] <= 4
    (native,) = result["native"]["1/2"]
    assert native["batch"] == 4 and native["steps_per_s"] == row["native_steps_per_s"]


@pytest.mark.parametrize(
    "argv",
    [
        ["--batch", "0"],
        ["--batch", "4", "-3"],
        ["--duration", "0"],
        ["--repeats", "0"],
        ["--native-batch", "0"],
        ["--scan-solver", "0:4"],
        ["--iterations", "0"],
    ],
)
def test_bad_arguments_exit_2(argv, tmp_path, capsys):
    out = tmp_path / "x.json"
    assert main(["bench", *argv, "--out", str(out)]) == 2
    assert "error: --" in capsys.readouterr().err
    assert not out.exists()  # nothing half-written


def test_malformed_solver_pair_is_a_usage_error():
    with pytest.raises(SystemExit) as e:
        main(["bench", "--scan-solver", "four"])
    assert e.value.code == 2


def test_settings_vary_one_lever_at_the_scan_batch():
    spec = bench.BenchSpec(batches=(8, 32), scan_unroll=(1, 4), scan_solver=((4, 8), (1, 4)))
    rows = spec.settings()
    assert [(r.batch, r.lever) for r in rows] == [(8, "baseline"), (32, "baseline"), (32, "solver"), (32, "unroll")]
    assert rows[2].unroll == 1 and rows[2].solver == (1, 4)
    assert rows[3].unroll == 4 and rows[3].solver == (4, 8)
    with pytest.raises(ConfigError, match="--scan-unroll"):
        bench.BenchSpec(scan_unroll=(0,))


def test_compare_sweeps_counts_disagreements():
    def metrics(alive, fall, state):
        return types.SimpleNamespace(alive=np.array(alive), fall_time=np.array(fall), final_state=np.array(state))

    ref = metrics([True, True, False, False], [2.0, 2.0, 1.5, 1.2], np.zeros((4, 12)))
    alt = metrics([True, False, False, False], [2.0, 1.8, 1.4, 1.2], np.full((4, 12), 0.1))
    c = bench.compare_sweeps(ref, alt)
    assert c["alive_agree"] == 0.75
    assert c["fall_time_max_abs_diff"] == pytest.approx(0.1)
    assert c["final_state_rms_diff"] == pytest.approx(0.1)
    assert bench.compare_sweeps(ref, ref)["fall_time_max_abs_diff"] == 0.0
