"""The unrolled 7 x 7 Cholesky MJX uses on GPUs: the same function as the library, inert elsewhere."""

import threading

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mjx_biped import bench, controllers, disturbance, small_linalg
from mjx_biped.episode import EpisodeConfig, rollout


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


def test_inert_outside_its_context_and_on_the_cpu(monkeypatch):
    def solve_a(a, b):
        return jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(a), b)

    def solve_b(a, b):  # a second function: JAX caches traces per function
        with small_linalg.unrolled():
            return jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(a), b)

    assert "lapack_spotrf" in _lowered(solve_a)
    assert "lapack_spotrf" in _lowered(solve_b)  # on the CPU the library, inside the context too

    def solve_c(a, b):
        with small_linalg.unrolled():
            return jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(a), b)

    monkeypatch.setattr(small_linalg, "PLATFORMS", ("cpu",))
    assert "lapack_spotrf" not in _lowered(solve_c)

    seen = []

    def other_thread():
        def solve_d(a, b):
            return jax.scipy.linalg.cho_solve(jax.scipy.linalg.cho_factor(a), b)

        seen.append("lapack_spotrf" in _lowered(solve_d))

    with small_linalg.unrolled():  # a trace in another thread is not inside this context
        t = threading.Thread(target=other_thread)
        t.start()
        t.join()
    assert seen == [True]


def test_rollout_unrolled_has_the_library_outcomes(biped, monkeypatch):
    """The manual PD under an impulse sweep (1 ms pushes, 0-150 N s): the unrolled form (forced on the
    CPU) gives the same falls and fall times as the library, final states to float32 rounding."""
    cfg = EpisodeConfig(duration=1.5)
    n = 48
    ctrls = bench._batched(controllers.manual_pd(), n)
    pushes = disturbance.impulse_sweep(np.linspace(0.0, 150.0, n), start=0.3)
    lib = jax.tree_util.tree_map(np.asarray, rollout(biped, ctrls, pushes, cfg)[0])
    monkeypatch.setattr(small_linalg, "PLATFORMS", ("cpu",))
    jax.clear_caches()  # the choice is made while tracing
    unr = jax.tree_util.tree_map(np.asarray, rollout(biped, ctrls, pushes, cfg)[0])
    jax.clear_caches()
    assert (~lib.alive).sum() > 0 and lib.alive.sum() > 0  # the sweep crosses the fall boundary
    cmp = bench.compare_sweeps(lib, unr)
    assert cmp["alive_agree"] == 1.0
    assert cmp["fall_time_max_abs_diff"] <= 1e-3
    assert cmp["final_state_rms_diff"] < 1e-3
    assert not np.array_equal(lib.final_state, unr.final_state)  # it did run the other arithmetic
