"""The unrolled 7 x 7 Cholesky every MJX trace uses: the same function as the library, and no library call left."""

import jax
import jax.numpy as jnp
import numpy as np
import sim_programs as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from mjx_biped.sim import controllers, disturbance, small_linalg
from mjx_biped.sim.episode import rollout
from mjx_biped.tools import bench


def _spd(seed: int, n: int = 7, cond: float = 1e3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (q * np.geomspace(1.0, cond, n)) @ q.T


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.sampled_from([1, 2, 7]), st.floats(1.0, 1e4))
def test_factor_and_solve_match_float64(seed, n, cond):
    a = _spd(seed, n, cond)
    b = np.random.default_rng(seed + 1).normal(size=(n, 3))
    u = np.asarray(small_linalg.cholesky_upper(jnp.asarray(a, jnp.float32)), np.float64)
    ref = np.linalg.cholesky(a).T
    assert np.all(u[np.tril_indices(n, -1)] == 0.0)
    assert np.linalg.norm(u - ref) / np.linalg.norm(ref) < 1e-5
    for rhs in (b[:, 0], b):
        x = np.asarray(small_linalg.cho_solve_upper(jnp.asarray(u, jnp.float32), jnp.asarray(rhs, jnp.float32)))
        want = np.linalg.solve(a, rhs)
        assert np.linalg.norm(x - want) / np.linalg.norm(want) < 1e-5 * cond


def test_not_positive_definite_is_nan():
    a = -np.eye(7, dtype=np.float32)
    assert np.isnan(np.asarray(small_linalg.cholesky_upper(jnp.asarray(a)))).any()
    u = small_linalg.cholesky_upper(jnp.asarray(np.full((7, 7), np.nan, np.float32)))
    assert np.isnan(np.asarray(u)[np.triu_indices(7)]).all()


def _lowered(fn) -> str:
    a, b = jnp.asarray(_spd(0), jnp.float32), jnp.ones(7, jnp.float32)
    return jax.jit(fn).lower(a, b).as_text()


def test_every_trace_of_a_small_matrix_is_unrolled_and_nothing_else(monkeypatch):
    """No LAPACK call for MJX's 7 x 7 systems, in any trace (its OpenBLAS kernels differ per CPU);
    larger or batched matrices keep the library."""

    def solve(a, b):
        return jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(a), b)

    assert "lapack_spotrf" not in _lowered(solve) and "lapack_strsm" not in _lowered(solve)
    big = jnp.asarray(np.eye(small_linalg.MAX_N + 1), jnp.float32)
    assert "lapack_spotrf" in jax.jit(jax.scipy.linalg.cho_factor).lower(big).as_text()
    monkeypatch.setattr(small_linalg, "ENABLED", False)

    def solve_off(a, b):  # another function: JAX caches traces per function
        return jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(a), b)

    assert "lapack_spotrf" in _lowered(solve_off)


N = sp.STAND_BATCH
SWEEP = disturbance.impulse_sweep(np.linspace(0.0, 150.0, N), start=0.3)  # 1 ms pushes, 0-150 N s


def test_the_simulation_programs_call_no_library(biped):
    """An episode, its start (mjx.forward) included: no custom call at all, so XLA's code generation
    alone decides its bits (`cpu_codegen`). The program is tests/sim_programs.py's `stand`, the one
    below and tests/test_episode.py, test_lqr.py and test_solver_setting.py run."""
    ctrls, pushes = sp.stand_batch([controllers.manual_pd()] * N, SWEEP)
    text = rollout.lower(biped, ctrls, pushes, sp.STAND)
    assert "custom_call" not in text.as_text()


def test_rollout_unrolled_has_the_library_outcomes(biped, monkeypatch):
    """The manual PD under an impulse sweep (1 ms pushes at 0.3 s, 0-150 N s, 2 s episodes): the unrolled
    form gives the same falls and fall times as the library (LAPACK here), final states to float32 rounding."""
    ctrls = [controllers.manual_pd()] * N
    unr = sp.stand(biped, ctrls, SWEEP)
    monkeypatch.setattr(small_linalg, "ENABLED", False)
    jax.clear_caches()  # the choice is made while tracing
    lib = sp.stand(biped, ctrls, SWEEP)
    jax.clear_caches()
    assert (~lib.alive).sum() > 0 and lib.alive.sum() > 0  # the sweep crosses the fall boundary
    cmp = bench.compare_sweeps(lib, unr)
    assert cmp["alive_agree"] == 1.0
    assert cmp["fall_time_max_abs_diff"] <= 1e-3
    assert cmp["final_state_rms_diff"] < 1e-3
    assert not np.array_equal(lib.final_state, unr.final_state)  # it did run the other arithmetic
