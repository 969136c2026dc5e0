"""The GA engine on known functions: selection, variation, bounds, NaN handling, elitism, sweeps."""

from __future__ import annotations

from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjx_biped.errors import ConfigError
from mjx_biped.ga import Engine, GAOptions, from_score, selection, variation
from mjx_biped.ga.hall_of_fame import update as update_hof
from mjx_biped.ga.reproduce import ABS_TOL, admit, check_chunk, reproduces, tolerance
from mjx_biped.ga.state import HallOfFame

G = 8
LO, HI = -5.0, 5.0
OPT = np.linspace(-2.0, 3.0, G).astype(np.float32)  # the sphere's optimum, off-centre


def sphere(genomes: jnp.ndarray) -> jnp.ndarray:
    return -jnp.sum((genomes - OPT) ** 2, axis=1)


def engine(**opts) -> Engine:
    return Engine(GAOptions(**opts), np.full(G, LO), np.full(G, HI), np.full(G, 1.0), from_score(sphere))


def start(eng: Engine, n: int = 32, seed: int = 0):
    k0, k1 = jax.random.split(jax.random.PRNGKey(seed))
    return eng.init(k1, jax.random.uniform(k0, (n, G), minval=LO, maxval=HI))


@pytest.mark.parametrize(
    "opts",
    [
        {},
        {"selection": "truncation", "crossover": "uniform"},
        {"crossover": "none", "self_adaptive": True},
        {"selection": "truncation", "crossover": "blx", "self_adaptive": True, "bounds": "clip"},
    ],
)
def test_improves_on_sphere(opts):
    eng = engine(**opts)
    state, stats = eng.run(start(eng), None, k=40)
    best = np.asarray(stats.best)
    # a random 32-genome start is ~ -30 to -60 at best; 40 generations get close to the optimum
    assert best[-1] > 0.05 * best[0]
    assert best[-1] > -1.0
    assert np.all(np.diff(np.asarray(stats.best_ever)) >= 0)
    assert float(state.hall_of_fame.fitness[0]) == pytest.approx(best.max())


def test_elites_survive_unchanged():
    eng = engine(elitism=3)
    state = start(eng)
    f = np.asarray(sphere(state.population))
    new, _ = jax.jit(eng.tell)(state, jnp.asarray(f), {})
    top = np.argsort(-f, kind="stable")[:3]
    np.testing.assert_array_equal(np.asarray(new.population[:3]), np.asarray(state.population)[top])
    # with elitism the best fitness never drops (deterministic problem)
    _, stats = eng.run(state, None, k=15)
    assert np.all(np.diff(np.asarray(stats.best)) >= 0)


def test_nan_fitness_ranks_last():
    f = jnp.array([jnp.nan, 1.0, -jnp.inf, 2.0, jnp.nan, 0.5])
    order = np.asarray(selection.ranking(f))
    assert list(order[:3]) == [3, 1, 5]
    assert set(order[3:]) == {0, 2, 4}
    # a population in which half the fitness is NaN: no NaN individual is an elite or the champion
    eng = engine(elitism=4)
    state = start(eng, n=16)
    fit = np.asarray(sphere(state.population)).copy()
    fit[::2] = np.nan
    new, stats = jax.jit(eng.tell)(state, jnp.asarray(fit), {})
    finite_best = np.argsort(-np.where(np.isnan(fit), -np.inf, fit), kind="stable")[:4]
    np.testing.assert_array_equal(np.asarray(new.population[:4]), np.asarray(state.population)[finite_best])
    assert float(stats.best) == np.nanmax(fit)
    assert int(stats.invalid) == 8
    assert np.isfinite(float(stats.mean))
    # a tournament with a NaN and a finite entrant picks the finite one (2^-24 odds of all-NaN entrants)
    two = jnp.array([jnp.nan, -1e30])
    assert np.all(np.asarray(selection.tournament(jax.random.PRNGKey(3), two, 200, 24)) == 1)


def test_non_finite_genome_counts_as_worst():
    eng = engine(elitism=1)
    pop = jnp.zeros((4, G)).at[0, 2].set(jnp.nan)  # genome 0 is the optimum-closest if NaN were ignored
    state = eng.init(jax.random.PRNGKey(0), pop)
    fit = jnp.array([100.0, -1.0, -2.0, -3.0])  # an evaluator that claims genome 0 is best
    new, stats = jax.jit(eng.tell)(state, fit, {})
    assert float(stats.best) == -1.0
    assert np.all(np.isfinite(np.asarray(new.population[0])))


def test_tournament_selection_pressure():
    # P(the best of N wins a tournament of size t) = 1 - (1 - 1/N)^t
    n, t, draws = 10, 3, 20_000
    f = jnp.arange(n, dtype=jnp.float32)
    picks = np.asarray(selection.tournament(jax.random.PRNGKey(0), f, draws, t))
    p = 1 - (1 - 1 / n) ** t
    assert abs(np.mean(picks == n - 1) - p) < 5 * np.sqrt(p * (1 - p) / draws)
    counts = np.bincount(picks, minlength=n)
    assert np.all(np.diff(counts) > 0)  # better individuals win more often


_truncation = jax.jit(selection.truncation, static_argnums=(2, 3))


@settings(max_examples=30, deadline=None)
@given(
    st.sampled_from([2, 7, 40]).flatmap(
        # no subnormals: XLA on CPU flushes them to zero, so -1e-45 and 0 tie there
        lambda n: st.lists(
            st.floats(-1e6, 1e6, width=32, allow_subnormal=False) | st.just(float("nan")), min_size=n, max_size=n
        )
    ),
    st.sampled_from([0.05, 0.3, 1.0]),
    st.integers(0, 2**31 - 1),
)
def test_truncation_picks_only_the_top(fit, fraction, seed):
    f = jnp.asarray(fit, jnp.float32)
    top = max(1, round(fraction * len(fit)))
    picks = np.asarray(_truncation(jax.random.PRNGKey(seed), f, 50, fraction))
    clean = np.where(np.isnan(np.asarray(f)), -np.inf, np.asarray(f))
    kth = np.sort(clean)[::-1][top - 1]
    assert np.all(clean[picks] >= kth)


_uniform = jax.jit(variation.uniform)
_blx = jax.jit(variation.blx)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 2.0), st.floats(1e-3, 1e3))
def test_crossover_children_lie_where_they_should(seed, alpha, spread):
    k0, k1, k2 = jax.random.split(jax.random.PRNGKey(seed), 3)
    a = jax.random.normal(k0, (16, 8)) * spread
    b = jax.random.normal(k1, (16, 8)) * spread
    child, from_a = _uniform(k2, a, b)
    np.testing.assert_array_equal(np.asarray(child), np.where(np.asarray(from_a), np.asarray(a), np.asarray(b)))
    blx = np.asarray(_blx(k2, a, b, alpha))
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    d = hi - lo
    tol = 1e-5 * (np.abs(hi) + np.abs(lo) + d)
    assert np.all(blx >= lo - alpha * d - tol) and np.all(blx <= hi + alpha * d + tol)


def test_crossover_rate_and_none():
    key = jax.random.PRNGKey(1)
    a, b = jnp.zeros((200, 4)), jnp.ones((200, 4))
    s = jnp.ones((200, 4))
    child, _ = variation.crossover(key, a, b, s, s, GAOptions(crossover="uniform", crossover_rate=0.0))
    np.testing.assert_array_equal(np.asarray(child), 0.0)
    child, _ = variation.crossover(key, a, b, s, s, GAOptions(crossover="none"))
    np.testing.assert_array_equal(np.asarray(child), 0.0)
    child, _ = variation.crossover(key, a, b, s, s, GAOptions(crossover="uniform", crossover_rate=0.5))
    crossed = np.any(np.asarray(child) != 0, axis=1)
    assert 0.35 < crossed.mean() < 0.65  # ~half the children are crossovers (a copy of a otherwise)


def test_mutation_rate_and_scale():
    key = jax.random.PRNGKey(2)
    x = jnp.zeros((4000, 5))
    sigma = jnp.ones_like(x)
    scale = jnp.array([0.1, 1.0, 2.0, 5.0, 0.0])
    y = np.asarray(variation.mutate(key, x, sigma, scale, GAOptions(mutation_rate=1.0)))
    np.testing.assert_allclose(y[:, :4].std(axis=0), np.asarray(scale[:4]), rtol=0.05)
    assert np.all(y[:, 4] == 0)
    y = np.asarray(variation.mutate(key, x, sigma, jnp.ones(5), GAOptions(mutation_rate=0.25)))
    assert abs(np.mean(y != 0) - 0.25) < 0.02
    assert np.all(np.asarray(variation.mutate(key, x, sigma, scale, GAOptions(mutation_rate=0.0))) == 0)


def test_self_adaptive_steps_stay_in_range():
    opts = GAOptions(self_adaptive=True, sigma_min=0.5, sigma_max=2.0)
    s = jnp.ones((500, 6))
    for i in range(20):
        s = variation.adapt(jax.random.PRNGKey(i), s, opts)
    s = np.asarray(s)
    assert s.min() >= 0.5 and s.max() <= 2.0 and s.std() > 0.05
    np.testing.assert_array_equal(np.asarray(variation.adapt(jax.random.PRNGKey(0), jnp.ones(3), GAOptions())), 1)


_bounded = jax.jit(variation.enforce_bounds, static_argnums=3)


@settings(max_examples=60, deadline=None)
@given(  # float32 values, no subnormals (XLA on CPU flushes them to zero)
    st.floats(-1e4, 1e4, width=32, allow_subnormal=False),
    st.floats(-100, 100, width=32, allow_subnormal=False),
    st.floats(0, 50, width=32, allow_subnormal=False),
    st.sampled_from(["reflect", "clip"]),
)
def test_bounds_respected(x, lo, width, mode):
    hi = lo + width
    y = float(_bounded(jnp.float32(x), jnp.float32(lo), jnp.float32(hi), mode))
    assert np.float32(lo) <= y <= np.float32(hi)
    if np.float32(lo) <= np.float32(x) <= np.float32(hi):
        assert y == np.float32(x)  # inside: untouched


def test_reflect_folds_back():
    lo, hi = jnp.float32(0.0), jnp.float32(10.0)
    xs = jnp.array([12.0, -3.0, 25.0, -12.0])
    np.testing.assert_allclose(np.asarray(variation.enforce_bounds(xs, lo, hi, "reflect")), [8.0, 3.0, 5.0, 8.0])
    np.testing.assert_allclose(np.asarray(variation.enforce_bounds(xs, lo, hi, "clip")), [10.0, 0.0, 10.0, 0.0])


def test_population_stays_in_bounds_under_wild_mutation():
    eng = Engine(
        GAOptions(mutation_rate=1.0, mutation_scale=50.0, blx_alpha=3.0),
        np.arange(G) * 1.0,
        np.arange(G) * 1.0 + 0.5,
        np.ones(G),
        from_score(sphere),
    )
    state = eng.init(jax.random.PRNGKey(0), jnp.full((16, G), 100.0))  # initial population out of bounds
    assert np.all(np.asarray(state.population) <= eng.upper)
    state, _ = eng.run(state, None, k=5)
    pop = np.asarray(state.population)
    assert np.all(pop >= eng.lower) and np.all(pop <= eng.upper)


def test_hall_of_fame_is_distinct_and_sorted():
    hof = HallOfFame(jnp.zeros((3, 2)), jnp.full((3,), -jnp.inf))
    g = jnp.array([[1.0, 1.0], [1.0, 1.0], [2.0, 2.0], [3.0, 3.0]])
    hof = update_hof(hof, g, jnp.array([5.0, 5.0, 4.0, jnp.nan]))
    np.testing.assert_array_equal(np.asarray(hof.fitness), [5.0, 4.0, -np.inf])
    np.testing.assert_array_equal(np.asarray(hof.genomes[:2]), [[1, 1], [2, 2]])
    hof = update_hof(hof, g[:1] * 7, jnp.array([4.5]))  # a newcomer between the two members
    np.testing.assert_array_equal(np.asarray(hof.fitness), [5.0, 4.5, 4.0])
    hof = update_hof(hof, g[:1], jnp.array([5.0]))  # the same champion again: no copy
    np.testing.assert_array_equal(np.asarray(hof.fitness), [5.0, 4.5, 4.0])


def test_same_key_same_result_and_vmapped_states():
    eng = engine(self_adaptive=True)
    a, sa = eng.run(start(eng, seed=4), None, k=6)
    b, sb = eng.run(start(eng, seed=4), None, k=6)
    for x, y in zip(jax.tree_util.tree_leaves((a, sa)), jax.tree_util.tree_leaves((b, sb)), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    # a sweep: GA states stacked on a new axis, one vmapped generation
    states = [start(eng, seed=s) for s in (1, 2, 3)]
    stacked = jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *states)
    vs, vstats = jax.jit(jax.vmap(lambda s: eng.step(s, None)))(stacked)
    step = jax.jit(lambda s: eng.step(s, None))
    for i, s in enumerate(states):
        one, stats = step(s)
        np.testing.assert_array_equal(np.asarray(vs.population[i]), np.asarray(one.population))
        assert float(vstats.best[i]) == float(stats.best)


def test_bad_options_name_the_key():
    with pytest.raises(ConfigError, match=r"ga\.tournament_size: must be >= 2, got 1"):
        GAOptions(tournament_size=1)
    with pytest.raises(ConfigError, match=r"ga\.crossover"):
        GAOptions(crossover="two-point")
    with pytest.raises(ConfigError, match=r"ga\.elitism: must be < run\.population"):
        engine(elitism=8).init(jax.random.PRNGKey(0), jnp.zeros((8, G)))
    with pytest.raises(ConfigError, match="bounds"):
        Engine(GAOptions(), np.full(G, np.inf), np.full(G, 1.0), np.ones(G), from_score(sphere))


def test_reproduces_within_one_percent_or_the_floor():
    assert reproduces(10.0, 10.09) and not reproduces(10.0, 10.11)  # 1 % of the GA's score
    assert reproduces(-10.0, -9.91) and not reproduces(-10.0, -9.89)
    assert not reproduces(23.43, 6.95) and not reproduces(23.43, 13.54)  # the chaotic walker
    # near 0 the absolute floor decides: float32 noise passes, a one-step change of fall time does not
    assert reproduces(-0.0038037540, -0.0038039007) and reproduces(0.0, 0.9 * ABS_TOL)
    assert not reproduces(0.0, 1.1 * ABS_TOL) and not reproduces(-0.005, -0.005 - 10 * 1e-3 / 3.0)
    assert tolerance(-0.005) == ABS_TOL and tolerance(50.0) == pytest.approx(0.5)
    inf = float("inf")
    assert reproduces(-inf, -inf)  # diverged both ways: the same result
    assert not reproduces(-inf, -5.0) and not reproduces(5.0, -inf) and not reproduces(5.0, float("nan"))


def test_hall_of_fame_admits_only_reproducing_champions_ranked_by_resimulation():
    hof = HallOfFame(jnp.zeros((3, 2)), jnp.full((3,), -jnp.inf))
    a, b, c = np.array([1.0, 1.0]), np.array([2.0, 2.0]), np.array([3.0, 3.0])
    hof = admit(hof, a, 5.0, 5.01)
    np.testing.assert_array_equal(np.asarray(hof.fitness), np.float32([5.01, -np.inf, -np.inf]))
    hof = admit(hof, b, 9.0, 4.0)  # the GA's best, but alone it scores 4: never a member
    np.testing.assert_array_equal(np.asarray(hof.fitness), np.float32([5.01, -np.inf, -np.inf]))
    hof = admit(hof, c, 4.99, 5.02)  # a lower GA score, a higher re-simulated one: ranked first
    np.testing.assert_array_equal(np.asarray(hof.genomes[:2]), [c, a])
    np.testing.assert_array_equal(np.asarray(hof.fitness[:2]), np.float32([5.02, 5.01]))
    hof = admit(hof, a, 5.0, 5.01)  # the same champion again (an elite): no copy
    np.testing.assert_array_equal(np.asarray(hof.fitness), np.float32([5.02, 5.01, -np.inf]))
    # a chunk: checks per generation, the hall of fame's best after each
    r = lambda f: SimpleNamespace(fitness=f, terms={"t": 2 * f})  # noqa: E731
    empty = HallOfFame(jnp.zeros((3, 2)), jnp.full((3,), -jnp.inf))
    rep, hof = check_chunk(np.float32([9.0, 5.0, 6.0]), np.stack([b, a, c]), [r(4.0), r(5.01), r(6.0)], empty)
    np.testing.assert_array_equal(rep.reproduces, [False, True, True])
    np.testing.assert_array_equal(rep.best_ever, [-np.inf, np.float32(5.01), 6.0])
    np.testing.assert_array_equal(rep.terms["t"], [8.0, 10.02, 12.0])
    np.testing.assert_array_equal(np.asarray(hof.genomes[:2]), [c, a])


def test_host_hall_of_fame_is_left_to_the_caller():
    scan, host = engine(), Engine(GAOptions(), np.full(G, LO), np.full(G, HI), np.full(G, 1.0), from_score(sphere),
                                  host_hall_of_fame=True)  # fmt: skip
    a, sa = scan.run(start(scan), None, k=5)
    b, sb = host.run(start(host), None, k=5)
    np.testing.assert_array_equal(np.asarray(b.hall_of_fame.fitness), -np.inf)  # untouched
    assert np.all(np.isfinite(np.asarray(a.hall_of_fame.fitness)))
    # the hall of fame never feeds selection: the populations are the same
    np.testing.assert_array_equal(np.asarray(a.population), np.asarray(b.population))
    np.testing.assert_array_equal(np.asarray(sa.best), np.asarray(sb.best))
