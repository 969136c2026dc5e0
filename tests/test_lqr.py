"""Analytic LQR: jacfwd vs native finite differences, closed-loop stability, a real MJX
episode under the seed's push, the gains loader and the CLI."""

import json

import numpy as np
import pytest
import sim_programs as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import block_diag

from mjx_biped.cli.main import main
from mjx_biped.errors import BipedError, ConfigError, LogError, ShapeError
from mjx_biped.sim import controllers, disturbance, linearize
from mjx_biped.sim import lqr_design as lqr
from mjx_biped.sim.model import BipedConfig

CFG = BipedConfig()
# jacfwd (float64) vs central differences with eps = 1e-6: we measure ~1e-10 (A) and ~4e-9 (B);
# a warm-started jacfwd (the solver stops at iteration 0) is off by ~10, a wrong column O(1)
JACOBIAN_RTOL = 1e-6


@pytest.fixture(scope="module")
def design():
    return lqr.analytic_lqr(CFG)


@pytest.fixture(scope="module")
def native():
    return linearize.native_linearize(CFG)


def test_equilibrium_is_a_fixed_point_of_mjx_step(design):
    _, info = design
    assert info["jacobian_dtype"] == "float64"
    assert info["x0"][1] < 0  # the feet sink into the soft floor
    assert info["equilibrium_residual"] < 1e-9


def test_jacfwd_matches_native_finite_differences(design, native):
    _, info = design
    eye = np.eye(14)
    assert linearize.relative_error(info["A"] - eye, native.A - eye) < JACOBIAN_RTOL
    assert linearize.relative_error(info["B"], native.B) < JACOBIAN_RTOL
    # every input acts (no zero column, e.g. an ankle torque that never reaches the calf)
    assert np.all(np.linalg.norm(native.B[7:], axis=0) > 1e-4)


def test_linear_closed_loop_is_stable_and_open_loop_is_not(design):
    _, info = design
    keep = list(lqr.KEEP)
    A, B = info["A"][np.ix_(keep, keep)], info["B"][keep]
    S = lqr.seed_map()[:, keep]
    assert np.max(np.abs(np.linalg.eigvals(A))) > 1.01  # standing straight falls without control
    assert np.max(np.abs(np.linalg.eigvals(A - B @ info["K_seed"] @ S))) < 1.0


def test_seed_gains_are_exact_on_the_contact_manifold(design):
    _, info = design
    N = linearize.contact_nullspace(CFG, info["x0"][:7])
    assert N.shape == (7, 4)
    P = block_diag(N, N)
    np.testing.assert_allclose(info["K_seed"] @ lqr.seed_map() @ P, info["K_full"] @ P, atol=1e-8)


def test_stands_and_survives_the_seed_push_in_mjx(design, biped):
    """2 s, the seed's push at 1 s: tests/sim_programs.py's `stand` program (tests/test_episode.py's)."""
    ctrl, _ = design
    zero = controllers.linear(np.zeros((6, 12)))
    seed = disturbance.SEED_FORCE * disturbance.SEED_LENGTH
    pushes = disturbance.impulse_sweep([0.0, seed, seed], start=1.0)
    assert sp.STAND.duration == 2.0
    m = sp.stand(biped, [ctrl, ctrl, zero], pushes)
    alive = np.asarray(m.alive)
    assert alive[0] and alive[1], np.asarray(m.fall_time)
    assert not alive[2]  # the push is real: without torques it knocks the biped over
    assert np.max(np.abs(np.asarray(m.final_state[0]))) < 1e-3  # unpushed: stays at the pose
    assert np.max(np.asarray(m.torque_peak[1])[[0, 3]]) < CFG.ankle_limit  # ankles not saturated


def test_weights_are_validated():
    with pytest.raises(ConfigError, match="lqr.r_ankle"):
        lqr.LqrWeights(r_ankle=0.0)
    with pytest.raises(ConfigError, match="lqr.q_angle"):
        lqr.LqrWeights(q_angle=float("nan"))


def _write_doc(path, **changes):
    doc = {"format": lqr.GAINS_FORMAT, "version": 1, "K": np.ones((6, 12)).tolist()}
    doc.update(changes)
    path.write_text(json.dumps(doc))
    return path


def test_loader_round_trip(tmp_path, design):
    _, info = design
    path = lqr.save_gains(tmp_path / "g.json", lqr.gains_document(info, CFG))
    ctrl = lqr.load_gains(path)
    np.testing.assert_allclose(np.asarray(ctrl.K[0]), info["K_seed"], rtol=1e-6)
    assert [p.name for p in tmp_path.iterdir()] == ["g.json"]  # no temp file left behind


def test_loader_rejects_bad_files(tmp_path):
    bad = tmp_path / "not.json"
    bad.write_text("K = [[1, 2]]")
    with pytest.raises(LogError, match="not.json.*JSON"):
        lqr.load_gains(bad)
    nan = tmp_path / "nan.json"
    nan.write_text(json.dumps({"format": lqr.GAINS_FORMAT, "K": [[float("nan")] * 12] * 6}))
    with pytest.raises(LogError, match="nan.json.*non-finite"):
        lqr.load_gains(nan)
    with pytest.raises(ShapeError, match=r"K: expected shape \(6, 12\), got \(12, 6\)"):
        lqr.load_gains(_write_doc(tmp_path / "t.json", K=np.ones((12, 6)).tolist()))
    with pytest.raises(LogError, match="not a gains file"):
        lqr.load_gains(_write_doc(tmp_path / "f.json", format="something-else"))
    with pytest.raises(ShapeError, match="target"):
        lqr.load_gains(_write_doc(tmp_path / "g.json", target=[0.0] * 6))
    binary = tmp_path / "b.json"
    binary.write_bytes(b"\x80\x81\xff")
    with pytest.raises(LogError, match="b.json"):
        lqr.load_gains(binary)


def test_loader_rejects_unreadable_paths(tmp_path):
    (tmp_path / "dir.json").mkdir()
    with pytest.raises(LogError, match=r"dir\.json: cannot read the gains file"):
        lqr.load_gains(tmp_path / "dir.json")
    with pytest.raises(LogError, match=r"missing\.json: no such gains file"):
        lqr.load_gains(tmp_path / "missing.json")


@settings(max_examples=25, deadline=None)
@given(rows=st.integers(0, 8), cols=st.integers(0, 14))
def test_loader_rejects_every_wrong_shape(tmp_path_factory, rows, cols):
    path = _write_doc(tmp_path_factory.mktemp("k") / "k.json", K=np.zeros((rows, cols)).tolist())
    if (rows, cols) == (6, 12):
        assert lqr.load_gains(path).K.shape == (1, 6, 12)
    else:
        with pytest.raises(BipedError):
            lqr.load_gains(path)


def test_cli_writes_a_valid_gains_file(tmp_path, design, capsys):
    _, info = design
    out = tmp_path / "gains.json"
    assert main(["lqr", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "dankle_l" in printed and "hip_r" in printed and f"wrote {out}" in printed
    doc = json.loads(out.read_text())
    assert doc["rows"][0] == "ankle_l" and doc["columns"][-1] == "dhip_r"
    assert doc["R_diag"] == np.diag(info["R"]).tolist()
    np.testing.assert_allclose(np.asarray(lqr.load_gains(out).K[0]), info["K_seed"], rtol=1e-6)
    missing = tmp_path / "no" / "such" / "gains.json"
    assert main(["lqr", "--out", str(missing)]) == 0  # --out folders are created, as evolve's are
    assert lqr.load_gains(missing).K.shape == lqr.load_gains(out).K.shape
