"""The GA library on known functions: selection and ties, variation, bounds, NaN handling,
elitism without re-evaluation, traced params (one program), diversity, sweeps (vmap)."""

from __future__ import annotations

import functools
import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjx_biped.errors import ConfigError, ShapeError
from mjx_biped.ga import GA, GAOptions, Structure, make_params, operators, ranking, stats, variation
from mjx_biped.ga.hall_of_fame import update as update_hof
from mjx_biped.ga.state import HallOfFame
from mjx_biped.run.generation import Generations

N, G = 16, 8
LO, HI = -5.0, 5.0
OPT = np.linspace(-2.0, 3.0, G).astype(np.float32)  # the sphere's optimum, off-centre
LOWER, UPPER, ONES = np.full(G, LO), np.full(G, HI), np.full(G, 1.0)


def sphere(genomes: jnp.ndarray) -> jnp.ndarray:
    return -jnp.sum((genomes - OPT) ** 2, axis=1)


class Scored:
    """A problem of an `evaluate(context, genomes) -> (fitness, terms, aux)` alone (the runner's part)."""

    draws_per_generation = False  # the Problem protocol's: no key per generation

    def __init__(self, evaluate):
        self.evaluate = evaluate

    def evaluation_shapes(self, context):
        batch = jax.ShapeDtypeStruct((1, G), jnp.float32)
        _, terms, aux = jax.eval_shape(self.evaluate, context, batch)
        return jax.tree_util.tree_map(lambda a: jax.ShapeDtypeStruct(a.shape[1:], a.dtype), (terms, aux))


SPHERE = Scored(lambda context, genomes: (sphere(genomes), {}, None))


@functools.cache
def _gens(static: GAOptions, n: int, host: bool = False) -> Generations:
    """One program per structure (its compiled chunks are shared by the tests of this module)."""
    return Generations(GA(static.structure(n, G), LOWER, UPPER, ONES, host_hall_of_fame=host), SPHERE)


@functools.cache
def _jit(fn):
    return jax.jit(fn)


def population(n: int = N, seed: int = 0) -> jnp.ndarray:
    return jax.random.uniform(jax.random.PRNGKey(seed), (n, G), minval=LO, maxval=HI)


def setup(n: int = N, seed: int = 0, host: bool = False, **opts):
    """(generations, params, generation-0 run state) for GAOptions(**opts) on the sphere."""
    options = GAOptions(**opts)
    gens = _gens(options.static(), n, host)
    return gens, options.params(G), gens.init(jax.random.PRNGKey(1000 + seed), population(n, seed), None)


def ask(gens: Generations, state, params, seed: int = 0):
    """(children, GA state) of one ask."""
    return _jit(gens.ga.ask)(jax.random.PRNGKey(seed), state, params)


def tell(gens: Generations, children, fitness, state, params, seed: int = 0):
    return _jit(gens.ga.tell)(jax.random.PRNGKey(seed), children, jnp.asarray(fitness), state, params)


def pool_of(state, children):
    """The selection pool as tell sees it: the elites first, then the evaluated batch."""
    return np.concatenate([np.asarray(state.elites.genomes), np.asarray(children)])


def assert_trees_equal(a, b) -> None:
    la, lb = jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)
    assert len(la) == len(lb)
    for x, y in zip(la, lb, strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def rows_in(rows: np.ndarray, table: np.ndarray) -> np.ndarray:
    """For each row, whether it equals some row of table."""
    return np.any(np.all(rows[:, None, :] == table[None, :, :], axis=-1), axis=1)


# ---------------------------------------------------------------- the GA as a whole


@pytest.mark.parametrize(
    "opts",
    [
        {},
        {"selection": "truncation", "crossover": "uniform"},
        {"crossover": "none", "self_adaptive": True},
        {"selection": "truncation", "crossover": "blx", "self_adaptive": True, "bounds": "clip"},
        {"mutation": "cauchy", "mutation_scale": 0.3},
    ],
)
def test_improves_on_sphere(opts):
    gens, params, state = setup(n=32, **opts)
    state, rec = gens.run(state, params, None, k=40)
    st_ = rec.ga
    best = np.asarray(st_.best)
    # a random 32-genome start is ~ -30 to -60 at best; 40 generations get close to the optimum
    assert np.isfinite(best[0]) and best[-1] > 0.05 * best[0]
    assert best[-1] > -1.0
    assert np.all(np.diff(np.asarray(st_.best_ever)) >= 0)
    assert float(state.ga.hall_of_fame.fitness[0]) == pytest.approx(best.max())
    np.testing.assert_array_equal(np.asarray(st_.generation), np.arange(40))
    assert int(state.generation) == 40


def test_generation_zero_elites_are_not_evaluated():
    gens, params, state = setup(elitism=3)
    pop = np.asarray(population())
    children, ga = ask(gens, state.ga, params)
    assert children.shape == (N - 3, G)
    # the first N - E are evaluated (a seeded start genome sits at row 0), the last E wait as elites
    np.testing.assert_array_equal(np.asarray(children), pop[: N - 3])
    np.testing.assert_array_equal(np.asarray(ga.elites.genomes), pop[N - 3 :])
    np.testing.assert_array_equal(np.asarray(ga.elites.fitness), -np.inf)
    assert ga.size == N


def test_ask_breeds_from_the_pool_with_its_key_and_params():
    gens, params, state = setup(elitism=2)
    children, ga = ask(gens, state.ga, params)
    ga, _ = tell(gens, children, sphere(children), ga, params)
    a, _ = ask(gens, ga, params, seed=1)
    b, _ = ask(gens, ga, params, seed=2)
    c, _ = ask(gens, ga, GAOptions(mutation_rate=0.0, crossover="blx", crossover_rate=0.0).params(G), seed=1)
    assert not np.array_equal(np.asarray(a), np.asarray(b))  # the key draws the children
    assert not np.array_equal(np.asarray(a), np.asarray(c))  # and the params shape them
    assert np.all(rows_in(np.asarray(c), np.asarray(ga.pool.genomes)))  # no variation: copies of parents


def test_elites_keep_their_evaluation_and_are_not_evaluated_again():
    shapes = []

    def evaluate(offset, genomes):
        shapes.append(genomes.shape)  # at trace time: the batch evaluated per generation
        d = genomes - OPT
        return -jnp.sum(d**2, axis=1) + offset, {"l1": jnp.sum(jnp.abs(d), axis=1)}, {"twice": 2 * genomes}

    e = 3
    gens = Generations(GA(GAOptions(elitism=e).structure(N, G), LOWER, UPPER, ONES), Scored(evaluate))
    params = GAOptions().params(G)
    state = gens.init(jax.random.PRNGKey(0), population(), jnp.float32(0))
    assert state.elites.terms["l1"].shape == (e,) and state.elites.aux["twice"].shape == (e, G)
    shapes.clear()  # init traced one genome's evaluation for those slots' shapes
    step = jax.jit(gens.step)
    s1, r1 = step(state, params, jnp.float32(0))
    assert shapes and set(shapes) == {(N - e, G)}
    assert int(r1.ga.evaluated) == N - e
    # the new elites: the pool's E best (the old ones are -inf), best first, with their terms and aux
    first = np.asarray(state.ga.start)
    f = np.asarray(sphere(first))
    top = np.argsort(-f)[:e]
    np.testing.assert_array_equal(np.asarray(s1.ga.elites.genomes), first[top])
    np.testing.assert_array_equal(np.asarray(s1.ga.elites.fitness), f[top])
    np.testing.assert_allclose(np.asarray(s1.elites.terms["l1"]), np.abs(first[top] - OPT).sum(1), rtol=1e-6)
    np.testing.assert_array_equal(np.asarray(s1.elites.aux["twice"]), 2 * first[top])
    assert float(r1.ga.best) == f.max() and float(r1.terms_champion["l1"]) == pytest.approx(
        float(s1.elites.terms["l1"][0])
    )
    np.testing.assert_array_equal(np.asarray(r1.aux["twice"]), 2 * np.asarray(s1.ga.elites.genomes[0]))
    # a much worse world next generation: evaluated again, the elites' fitness would drop by 1e4 too
    s2, r2 = step(s1, params, jnp.float32(-1e4))
    np.testing.assert_array_equal(np.asarray(s2.ga.elites.fitness), np.asarray(s1.ga.elites.fitness))
    np.testing.assert_array_equal(np.asarray(s2.ga.elites.genomes), np.asarray(s1.ga.elites.genomes))
    assert_trees_equal((s2.elites.terms, s2.elites.aux), (s1.elites.terms, s1.elites.aux))
    assert float(r2.ga.best) == float(s1.ga.elites.fitness[0])


def test_elites_are_the_pools_best_and_best_never_drops():
    gens, params, state = setup(elitism=2)
    ga = state.ga
    for i in range(3):  # a few generations by hand: every tell keeps the pool's top E
        children, ga = ask(gens, ga, params, seed=i)
        f = np.asarray(sphere(children))
        new, st_ = tell(gens, children, f, ga, params, seed=i)
        pool_f = np.concatenate([np.asarray(ga.elites.fitness), f])
        top = np.argsort(-pool_f, kind="stable")[:2]
        np.testing.assert_array_equal(np.asarray(new.elites.fitness), pool_f[top])
        np.testing.assert_array_equal(np.asarray(new.elites.genomes), pool_of(ga, children)[top])
        np.testing.assert_array_equal(np.asarray(st_.elite_index), top)
        assert float(st_.best) == pool_f.max() and int(st_.champion_index) == top[0]
        np.testing.assert_array_equal(np.asarray(st_.champion), pool_of(ga, children)[top[0]])
        ga = new
    # with elitism the best fitness never drops (deterministic problem)
    _, rec = gens.run(state.replace(ga=ga), params, None, k=15)
    assert np.all(np.diff(np.asarray(rec.ga.best)) >= 0)


def test_nan_fitness_ranks_last():
    f = jnp.array([jnp.nan, 1.0, -jnp.inf, 2.0, jnp.nan, 0.5])
    order = np.asarray(ranking.ranking(f))
    assert list(order[:3]) == [3, 1, 5]
    assert set(order[3:]) == {0, 2, 4}
    # a pool in which half the evaluated fitness is NaN: no NaN individual is an elite or the champion
    gens, params, state = setup(elitism=4)
    children, ga = ask(gens, state.ga, params)
    fit = np.asarray(sphere(children)).copy()
    fit[::2] = np.nan
    new, st_ = tell(gens, children, fit, ga, params)
    finite_best = np.argsort(-np.where(np.isnan(fit), -np.inf, fit), kind="stable")[:4]
    np.testing.assert_array_equal(np.asarray(new.elites.genomes), np.asarray(children)[finite_best])
    assert np.all(np.isfinite(np.asarray(new.elites.fitness)))
    assert float(st_.best) == np.nanmax(fit)
    assert int(st_.invalid) == (N - 4) // 2
    assert np.isfinite(float(st_.mean))
    # a tournament with a NaN and a finite entrant picks the finite one (2^-24 odds of all-NaN entrants)
    two = jnp.array([jnp.nan, -1e30])
    picks = operators.selections()["tournament"](jax.random.PRNGKey(3), two, 200, _structure(tournament_size=24))
    assert np.all(np.asarray(picks) == 1)


def test_non_finite_genome_counts_as_worst():
    gens, params, _ = setup(n=5, elitism=1)
    pop = jnp.zeros((5, G)).at[0, 2].set(jnp.nan)  # genome 0: the first evaluated one
    ga = gens.ga.init(jax.random.PRNGKey(0), pop)
    ga = ga.replace(start=pop[:4])  # as given (init puts genomes within bounds: NaN stays NaN)
    fit = jnp.array([100.0, -1.0, -2.0, -3.0])  # an evaluator that claims the NaN genome is best
    new, st_ = tell(gens, pop[:4], fit, ga, params)
    assert float(st_.best) == -1.0 and int(st_.invalid) == 1
    assert float(new.elites.fitness[0]) == -1.0
    assert np.all(np.isfinite(np.asarray(new.elites.genomes)))


# ---------------------------------------------------------------- selection and ties


def _structure(**kw) -> Structure:
    return Structure(population=N, genes=G, options=GAOptions(**kw))


def _tournament(key, f, n, size):
    return operators.selections()["tournament"](key, f, n, _structure(tournament_size=size))


def test_operators_are_found_by_their_files():
    assert set(operators.selections()) >= {"tournament", "truncation"}
    assert set(operators.crossovers()) >= {"uniform", "blx", "none"}
    assert set(operators.mutations()) >= {"gaussian", "cauchy"}
    with pytest.raises(ConfigError, match=r"ga\.selection: must be one of tournament, truncation"):
        GAOptions(selection="roulette")
    with pytest.raises(ConfigError, match=r"ga\.mutation: must be one of cauchy, gaussian, got 'uniform'"):
        GAOptions(mutation="uniform")


def test_tournament_selection_pressure():
    # P(the best of N wins a tournament of size t) = 1 - (1 - 1/N)^t
    n, t, draws = 10, 3, 20_000
    f = jnp.arange(n, dtype=jnp.float32)
    picks = np.asarray(_tournament(jax.random.PRNGKey(0), f, draws, t))
    p = 1 - (1 - 1 / n) ** t
    assert abs(np.mean(picks == n - 1) - p) < 5 * np.sqrt(p * (1 - p) / draws)
    counts = np.bincount(picks, minlength=n)
    assert np.all(np.diff(counts) > 0)  # better individuals win more often


def test_ties_are_ranked_in_a_uniformly_random_order():
    n, draws = 5, 5000
    f = jnp.zeros(n)
    np.testing.assert_array_equal(np.asarray(ranking.ranking(f)), np.arange(n))  # no key: index order
    keys = jax.random.split(jax.random.PRNGKey(0), draws)
    orders = np.asarray(jax.jit(jax.vmap(lambda k: ranking.ranking(f, k)))(keys))
    assert np.all(np.sort(orders, axis=1) == np.arange(n))  # permutations
    assert not np.array_equal(orders[0], orders[1]) or not np.array_equal(orders[0], orders[2])
    # every index is first 1/n of the time (5 sd), and all n! orders occur (each misses w.p. ~e^-41)
    counts = np.bincount(orders[:, 0], minlength=n)
    p = 1 / n
    assert np.all(np.abs(counts / draws - p) < 5 * np.sqrt(p * (1 - p) / draws))
    assert len({tuple(o) for o in orders}) == len(list(itertools.permutations(range(n))))
    # partial ties: only the tied ones are shuffled
    g = jnp.array([1.0, 2.0, 2.0, 2.0, 0.0])
    orders = np.asarray(jax.vmap(lambda k: ranking.ranking(g, k))(keys[:500]))
    assert np.all(np.sort(orders[:, :3], axis=1) == [1, 2, 3]) and np.all(orders[:, 3:] == [0, 4])
    assert set(orders[:, 0]) == {1, 2, 3}


def test_elites_do_not_win_every_tie():
    gens, params, state = setup(n=8, elitism=2)
    children, ga = ask(gens, state.ga, params)
    ga = ga.replace(elites=ga.elites.replace(fitness=jnp.ones(2)))  # the old elites tie with...
    f = jnp.ones(6)  # ...every child
    pool = pool_of(ga, children)
    keys = jax.random.split(jax.random.PRNGKey(7), 400)
    elites = np.asarray(jax.jit(jax.vmap(lambda k: gens.ga.tell(k, children, f, ga, params)[0].elites.genomes))(keys))
    which = np.argmax(np.all(elites[:, :, None, :] == pool[None, None], axis=-1), axis=-1)  # (400, 2) pool indices
    assert np.all(which[:, 0] != which[:, 1])
    np.testing.assert_array_equal(elites, pool[which])
    # an old elite is the new first elite 2/8 of the time (5 sd), both are kept 1/28 of the time
    p = 2 / 8
    assert abs(np.mean(which[:, 0] < 2) - p) < 5 * np.sqrt(p * (1 - p) / len(keys))
    assert np.mean(np.all(which < 2, axis=1)) < 0.1
    assert set(which[:, 0]) == set(range(8))


_truncation = jax.jit(lambda key, f, top: operators.selections()["truncation"](
    key, f, 50, Structure(len(f), G, GAOptions(selection="truncation", truncation_fraction=top / len(f)))),
    static_argnums=2)  # fmt: skip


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
    picks = np.asarray(_truncation(jax.random.PRNGKey(seed), f, top))
    clean = np.where(np.isnan(np.asarray(f)), -np.inf, np.asarray(f))
    kth = np.sort(clean)[::-1][top - 1]
    assert np.all(clean[picks] >= kth)
    assert len(set(picks)) <= top


_ranking = jax.jit(ranking.ranking)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.floats(-1e6, 1e6, width=32, allow_subnormal=False)
        | st.sampled_from([float("nan"), float("inf"), float("-inf"), 0.0, 1.0]),
        min_size=1,
        max_size=24,
    ),
    st.integers(0, 2**31 - 1) | st.none(),
)
def test_ranking_puts_nan_and_minus_inf_last(fit, seed):
    f = np.asarray(fit, np.float32)
    order = np.asarray(ranking.ranking(jnp.asarray(f)) if seed is None else _ranking(f, jax.random.PRNGKey(seed)))
    assert sorted(order) == list(range(len(f)))
    bad = np.isnan(f) | (f == -np.inf)
    n_good = int(np.sum(~bad))
    assert not np.any(bad[order[:n_good]]) and np.all(bad[order[n_good:]])
    ranked = f[order[:n_good]]
    assert np.all(ranked[:-1] >= ranked[1:])  # +inf first, then the finite ones descending
    if seed is None:  # without a key, ties keep index order
        for v in set(ranked.tolist()):
            pos = order[:n_good][ranked == v]
            assert np.all(np.diff(pos) > 0)


# ---------------------------------------------------------------- variation and params


_uniform = jax.jit(operators.crossovers()["uniform"])
_blx = jax.jit(operators.crossovers()["blx"])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 2.0), st.floats(1e-3, 1e3))
def test_crossover_children_lie_where_they_should(seed, alpha, spread):
    k0, k1, k2 = jax.random.split(jax.random.PRNGKey(seed), 3)
    a = jax.random.normal(k0, (16, 8)) * spread
    b = jax.random.normal(k1, (16, 8)) * spread
    sa, sb = jnp.full((16, 8), 2.0), jnp.full((16, 8), 8.0)
    params = GAOptions(blx_alpha=alpha).params(8)
    child, s = _uniform(k2, a, b, sa, sb, params)
    from_a = np.asarray(s) == 2.0  # each gene's multiplier comes with the gene
    np.testing.assert_array_equal(np.asarray(child), np.where(from_a, np.asarray(a), np.asarray(b)))
    assert 0 < from_a.mean() < 1
    blx, s = _blx(k2, a, b, sa, sb, params)
    blx = np.asarray(blx)
    np.testing.assert_allclose(np.asarray(s), 4.0)  # the parents' geometric mean
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    d = hi - lo
    tol = 1e-5 * (np.abs(hi) + np.abs(lo) + d)
    assert np.all(blx >= lo - alpha * d - tol) and np.all(blx <= hi + alpha * d + tol)


def test_crossover_rate_and_none():
    key = jax.random.PRNGKey(1)
    a, b = jnp.zeros((200, 4)), jnp.ones((200, 4))
    s = jnp.ones((200, 4))
    params = GAOptions(crossover_rate=0.0).params(4)
    child, _ = variation.crossover(key, a, b, s, s, _structure(crossover="uniform"), params)
    np.testing.assert_array_equal(np.asarray(child), 0.0)
    child, _ = variation.crossover(key, a, b, s, s, _structure(crossover="none"), GAOptions().params(4))
    np.testing.assert_array_equal(np.asarray(child), 0.0)
    params = GAOptions(crossover_rate=0.5).params(4)
    child, _ = variation.crossover(key, a, b, s, s, _structure(crossover="uniform"), params)
    crossed = np.any(np.asarray(child) != 0, axis=1)
    assert 0.35 < crossed.mean() < 0.65  # ~half the children are crossovers (a copy of a otherwise)


def _mutate(key, x, sigma, scale, mutation="gaussian", **opts) -> np.ndarray:
    params = GAOptions(**opts).params(x.shape[1])
    return np.asarray(variation.mutate(key, x, sigma, scale, _structure(mutation=mutation), params))


def test_mutation_rate_and_scale():
    key = jax.random.PRNGKey(2)
    x = jnp.zeros((4000, 5))
    sigma = jnp.ones_like(x)
    scale = jnp.array([0.1, 1.0, 2.0, 5.0, 0.0])
    y = _mutate(key, x, sigma, scale, mutation_rate=1.0)
    np.testing.assert_allclose(y[:, :4].std(axis=0), np.asarray(scale[:4]), rtol=0.05)
    assert np.all(y[:, 4] == 0)
    y = _mutate(key, x, sigma, jnp.ones(5), mutation_rate=0.25)
    assert abs(np.mean(y != 0) - 0.25) < 0.02
    y = _mutate(key, x, sigma, jnp.ones(5), mutation_rate=1, mutation_scale=3)
    np.testing.assert_allclose(y.std(axis=0), 3.0, rtol=0.05)
    assert np.all(_mutate(key, x, sigma, scale, mutation_rate=0.0) == 0)


def test_cauchy_steps_have_the_scale_as_median_and_heavy_tails():
    """Cauchy: median |step| = sigma x scale x mutation_scale; a share of steps far past it (a Gaussian of that
    median would put 0.0000006 % beyond 8 of them, a Cauchy 8 %); the rate as Gaussian's."""
    key = jax.random.PRNGKey(4)
    x = jnp.zeros((20000, 4))
    scale = jnp.array([0.5, 1.0, 2.0, 0.0])
    y = _mutate(key, x, jnp.ones_like(x), scale, "cauchy", mutation_rate=1.0, mutation_scale=2.0)
    np.testing.assert_allclose(np.median(np.abs(y[:, :3]), axis=0), 2.0 * np.asarray(scale[:3]), rtol=0.05)
    far = np.mean(np.abs(y[:, :3]) > 8 * 2.0 * np.asarray(scale[:3]), axis=0)
    assert np.all((0.06 < far) & (far < 0.10)) and np.all(y[:, 3] == 0) and np.all(np.isfinite(y))
    y = _mutate(key, x, jnp.ones_like(x), jnp.ones(4), "cauchy", mutation_rate=0.25)
    assert abs(np.mean(y != 0) - 0.25) < 0.02
    gauss = _mutate(key, x, jnp.ones_like(x), jnp.ones(4), mutation_rate=0.25)
    np.testing.assert_array_equal(y != 0, gauss != 0)  # the same genes chosen from the same key


def test_self_adaptive_steps_stay_in_range():
    structure = _structure(self_adaptive=True)
    params = GAOptions(sigma_min=0.5, sigma_max=2.0).params(6)
    s = jnp.ones((500, 6))
    for i in range(20):
        s = variation.adapt(jax.random.PRNGKey(i), s, structure, params)
    s = np.asarray(s)
    assert s.min() >= 0.5 and s.max() <= 2.0 and s.std() > 0.05
    off = variation.adapt(jax.random.PRNGKey(0), jnp.ones((2, 3)), _structure(), params)
    np.testing.assert_array_equal(np.asarray(off), 1)


def _bred(gens, state, params, seed: int = 0):
    """(the pool of generation 0, the children asked for after it)."""
    children, ga = ask(gens, state.ga, params)
    ga, _ = tell(gens, children, sphere(children), ga, params)
    return np.asarray(ga.pool.genomes), np.asarray(ask(gens, ga, params, seed=seed + 1)[0])


def test_no_mutation_and_no_crossover_breed_copies_of_the_pool():
    for opts in ({"crossover": "none"}, {"crossover": "blx", "crossover_rate": 0.0}):
        gens, params, state = setup(elitism=2, mutation_rate=0.0, **opts)
        pool, children = _bred(gens, state, params)
        assert np.all(rows_in(children, pool)), opts
    # a mutation rate above 0 does make new genomes
    gens, params, state = setup(elitism=2, crossover="none", mutation_rate=0.5)
    pool, children = _bred(gens, state, params)
    assert not np.any(rows_in(children, pool))


def test_traced_blx_alpha_changes_the_children():
    # wide bounds, so that no child is reflected: with alpha 0 every gene lies within the pool's range
    ga = GA(GAOptions(crossover_rate=1.0).structure(N, G), np.full(G, -1e3), np.full(G, 1e3), ONES)
    gens = Generations(ga, SPHERE)
    state = gens.init(jax.random.PRNGKey(0), population(), None)
    children = {}
    for alpha in (0.0, 2.0):
        params = GAOptions(crossover_rate=1.0, mutation_rate=0.0, blx_alpha=alpha).params(G)
        pool, children[alpha] = _bred(gens, state, params)
    assert np.all(children[0.0] >= pool.min(0)) and np.all(children[0.0] <= pool.max(0))
    assert np.any(children[2.0] < pool.min(0)) or np.any(children[2.0] > pool.max(0))
    assert not np.array_equal(children[0.0], children[2.0])
    assert _jit(ga.ask)._cache_size() == 1  # alpha is traced: one program


def test_traced_params_share_one_compiled_program():
    traces = []

    def evaluate(context, genomes):
        traces.append(genomes.shape)  # runs once per trace (each compile traces the scan body)
        return sphere(genomes), {}, None

    gens = Generations(GA(GAOptions().structure(N, G), LOWER, UPPER, ONES), Scored(evaluate))
    state = gens.init(jax.random.PRNGKey(0), population(), None)
    p1 = GAOptions(mutation_rate=0.1, mutation_scale=0.5, blx_alpha=0.0).params(G)
    p2 = GAOptions(mutation_rate=0.9, mutation_scale=2.0, blx_alpha=1.0).params(G)
    before = len(traces)
    a = gens.run(state, p1, None, k=4)
    once = len(traces)
    assert once > before
    b = gens.run(state, p2, None, k=4)
    assert len(traces) == once and gens.run._cache_size() == 1
    assert not np.array_equal(np.asarray(a[0].ga.pool.genomes), np.asarray(b[0].ga.pool.genomes))
    # a static change (the chunk length) does compile again: the counters count
    gens.run(state, p1, None, k=5)
    assert len(traces) > once and gens.run._cache_size() == 2
    # ahead of time: one executable for both params, giving what run gives
    c1, c2 = gens.compile(state, p1, None, 4), gens.compile(state, p2, None, 4)
    assert c1 is c2
    assert_trees_equal(c1(state, p1, None), a)
    assert_trees_equal(c2(state, p2, None), b)


def test_options_split_into_structure_and_params():
    a = GAOptions(mutation_rate=0.1, blx_alpha=0.2, sigma_max=5.0)
    b = GAOptions(mutation_rate=0.7, blx_alpha=1.5, crossover_rate=0.3)
    assert a.static() == b.static() and a.structure(N, G) == b.structure(N, G)
    assert hash(a.structure(N, G)) == hash(b.structure(N, G))
    assert GAOptions(elitism=3).structure(N, G) != a.structure(N, G)
    p = a.params(G)
    assert float(p.mutation_rate) == pytest.approx(0.1) and float(p.sigma_max) == 5.0
    assert float(p.tau_common) == pytest.approx(1 / np.sqrt(2 * G))
    assert float(p.tau_gene) == pytest.approx(1 / np.sqrt(2 * np.sqrt(G)))
    assert all(leaf.dtype == jnp.float32 and leaf.shape == () for leaf in jax.tree_util.tree_leaves(p))
    s = GAOptions(selection="truncation", truncation_fraction=0.25, elitism=1).structure(20, G)
    assert (s.truncation_count, s.children, s.elitism) == (5, 19, 1)
    # one field list: every option is static or traced, by its own marking
    assert set(GAOptions.traced_names()) == {"crossover_rate", "blx_alpha", "mutation_rate", "mutation_scale",
                                             "sigma_min", "sigma_max"}  # fmt: skip
    assert set(p.values) == {*GAOptions.traced_names(), "tau_common", "tau_gene"}
    with pytest.raises(AttributeError):
        s.mutation_rate  # noqa: B018  a traced option is not part of the structure


# ---------------------------------------------------------------- bounds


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
    np.testing.assert_array_equal(np.asarray(variation.enforce_bounds(xs, hi, hi, "reflect")), 10.0)  # no range


def test_population_stays_in_bounds_under_wild_mutation():
    lower, upper = np.arange(G) * 1.0, np.arange(G) * 1.0 + 0.5
    gens = Generations(GA(GAOptions(elitism=2).structure(N, G), lower, upper, ONES), SPHERE)
    params = GAOptions(mutation_rate=1.0, mutation_scale=50.0, blx_alpha=3.0).params(G)
    state = gens.init(jax.random.PRNGKey(0), jnp.full((N, G), 100.0), None)  # initial population out of bounds
    assert np.all(np.asarray(state.ga.start) <= upper) and np.all(np.asarray(state.ga.elites.genomes) <= upper)
    state, _ = gens.run(state, params, None, k=5)
    children = ask(gens, state.ga, params)[0]
    for pop in (np.asarray(children), np.asarray(state.ga.elites.genomes), np.asarray(state.ga.pool.genomes)):
        assert np.all(pop >= lower) and np.all(pop <= upper)


# ---------------------------------------------------------------- diversity and genes on a bound


def test_diversity_of_a_uniform_pool():
    n = 1000
    lower = np.array([-5.0, 0.0, 2.0, -1e3, 0.0, -1.0, 10.0, 3.0], np.float32)
    upper = np.array([5.0, 1.0, 2.0, 1e3, 0.001, 1.0, 20.0, 3.0], np.float32)  # genes 2 and 7: no range
    u = jax.random.uniform(jax.random.PRNGKey(0), (n, G))
    pool = jnp.asarray(lower + u * (upper - lower))
    spread, on = stats.diversity(pool, jnp.asarray(lower), jnp.asarray(upper))
    # sd / range of a uniform sample: 1/sqrt(12) sqrt((n-1)/n), standard error ~0.129/sqrt(n) per gene
    expect = np.sqrt((n - 1) / n / 12)
    assert abs(float(spread) - expect) < 5 * 0.129 / np.sqrt(n * 6)
    assert float(on) < 0.01  # the two no-range genes (always on their bound) are left out
    # the same through tell's stats: the pool is the elites and the evaluated batch
    ga = GA(GAOptions(elitism=4).structure(n, G), lower, upper, ONES)
    state = ga.init(jax.random.PRNGKey(1), pool)
    _, st_ = jax.jit(ga.tell)(jax.random.PRNGKey(0), state.start, sphere(state.start), state, GAOptions().params(G))
    assert float(st_.diversity) == pytest.approx(float(spread), rel=1e-5)
    assert float(st_.on_bound) == pytest.approx(float(on), abs=1e-6)


def test_diversity_of_identical_and_bounded_pools():
    lower, upper = jnp.full(G, LO).at[3].set(1.0), jnp.full(G, HI).at[3].set(1.0)  # gene 3: no range
    same = jnp.tile(jnp.asarray(OPT).at[3].set(1.0), (N, 1))
    spread, on = stats.diversity(same, lower, upper)
    assert float(spread) == pytest.approx(0.0, abs=1e-6) and float(on) == 0.0
    spread, on = stats.diversity(jnp.tile(upper, (N, 1)), lower, upper)
    assert float(spread) == pytest.approx(0.0, abs=1e-6) and float(on) == 1.0
    # half the pool on the lower bound, half on the upper: sd = range / 2, every gene on a bound
    half = jnp.concatenate([jnp.tile(lower, (N // 2, 1)), jnp.tile(upper, (N // 2, 1))])
    spread, on = stats.diversity(half, lower, upper)
    assert float(spread) == pytest.approx(0.5, rel=1e-6) and float(on) == 1.0
    # one gene of each individual on its bound: 1/7 of the genes with a range
    one = same.at[:, 0].set(LO)
    assert float(stats.diversity(one, lower, upper)[1]) == pytest.approx(1 / 7)
    # no gene with a range at all: nothing to measure
    spread, on = stats.diversity(same, jnp.asarray(OPT), jnp.asarray(OPT))
    assert float(spread) == 0.0 and float(on) == 0.0


# ---------------------------------------------------------------- hall of fame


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


def test_elites_do_not_fill_the_hall_of_fame_with_copies():
    gens, params, state = setup(elitism=4, hall_of_fame=6)
    state, _ = gens.run(state, params, None, k=10)
    g = np.asarray(state.ga.hall_of_fame.genomes)
    f = np.asarray(state.ga.hall_of_fame.fitness)
    assert np.all(np.isfinite(f)) and np.all(np.diff(f) <= 0)
    assert len({tuple(r) for r in g}) == len(g)
    np.testing.assert_allclose(np.asarray(sphere(jnp.asarray(g))), f, rtol=1e-6)


def test_host_hall_of_fame_is_left_to_the_caller():
    scan, params, s0 = setup()
    host, _, h0 = setup(host=True)
    a, ra = scan.run(s0, params, None, k=5)
    b, rb = host.run(h0, params, None, k=5)
    np.testing.assert_array_equal(np.asarray(b.ga.hall_of_fame.fitness), -np.inf)  # untouched
    np.testing.assert_array_equal(np.asarray(rb.ga.best_ever), -np.inf)
    assert np.all(np.isfinite(np.asarray(a.ga.hall_of_fame.fitness)))
    # the hall of fame never feeds selection: the pools are the same
    np.testing.assert_array_equal(np.asarray(a.ga.pool.genomes), np.asarray(b.ga.pool.genomes))
    np.testing.assert_array_equal(np.asarray(a.ga.elites.genomes), np.asarray(b.ga.elites.genomes))
    np.testing.assert_array_equal(np.asarray(ra.ga.best), np.asarray(rb.ga.best))


# ---------------------------------------------------------------- determinism and sweeps


def test_same_key_same_result():
    gens, params, state = setup(self_adaptive=True)
    a = gens.run(state, params, None, k=6)
    _, _, again = setup(self_adaptive=True)
    assert_trees_equal(a, gens.run(again, params, None, k=6))
    _, _, other = setup(self_adaptive=True, seed=1)
    assert not np.array_equal(np.asarray(gens.run(other, params, None, k=6)[0].ga.pool.genomes),
                              np.asarray(a[0].ga.pool.genomes))  # fmt: skip


def _stack(trees):
    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *trees)


def test_vmapped_states_and_params_match_each_alone():
    gens, _, _ = setup(elitism=2, self_adaptive=True)
    states = [setup(elitism=2, self_adaptive=True, seed=s)[2] for s in (1, 2, 3)]
    params = [
        GAOptions(mutation_rate=r, mutation_scale=m, blx_alpha=x, sigma_max=sm).params(G)
        for r, m, x, sm in ((0.1, 0.5, 0.0, 10.0), (0.5, 1.0, 0.5, 2.0), (1.0, 3.0, 2.0, 5.0))
    ]
    # the sweep's ahead-of-time chunk (batched: a vmapped k-generation scan), two generations: one from
    # generation 0 and one more from there (the elites then carry a fitness), member by member the two
    # generations alone (a vmapped single step is no program of the runner's)
    chunk = gens.compile(_stack(states), _stack(params), None, 2, batched=True)
    assert gens.compile(_stack(states), _stack(params), None, 2, batched=True) is chunk
    bs, bstats = chunk(_stack(states), _stack(params), None)
    step = jax.jit(gens.step)
    for i, (s, p) in enumerate(zip(states, params, strict=True)):
        one, st1 = step(s, p, None)
        two, st2 = step(one, p, None)
        pick = lambda t, g=None: jax.tree_util.tree_map(lambda x: x[i] if g is None else x[i, g], t)  # noqa: B023
        assert_trees_equal(pick(bs), two)
        assert_trees_equal((pick(bstats, 0), pick(bstats, 1)), (st1, st2))
    assert not np.array_equal(np.asarray(bs.ga.pool.genomes[0]), np.asarray(bs.ga.pool.genomes[1]))


# ---------------------------------------------------------------- bad options


def test_bad_options_name_the_key():
    with pytest.raises(ConfigError, match=r"ga\.tournament_size: must be >= 2, got 1"):
        GAOptions(tournament_size=1)
    with pytest.raises(ConfigError, match=r"ga\.crossover"):
        GAOptions(crossover="two-point")
    with pytest.raises(ConfigError, match=r"ga\.mutation_rate"):
        GAOptions(mutation_rate=1.5)
    with pytest.raises(ConfigError, match=r"ga\.elitism: must be < run\.population"):
        GAOptions(elitism=8).structure(8, G)
    with pytest.raises(ConfigError, match=r"ga\.truncation_fraction"):
        GAOptions(selection="truncation", truncation_fraction=0.01).structure(8, G)
    with pytest.raises(ConfigError, match="elitism"):
        GA(Structure(4, G, GAOptions(elitism=4)), LOWER, UPPER, ONES)
    with pytest.raises(ConfigError, match="bounds"):
        GA(_structure(), np.full(G, np.inf), np.full(G, 1.0), ONES)
    with pytest.raises(ShapeError):
        GA(_structure(), np.zeros(G - 1), np.ones(G - 1), np.ones(G - 1))
    gens, _, _ = setup()
    with pytest.raises(ShapeError, match="initial population"):
        gens.ga.init(jax.random.PRNGKey(0), jnp.zeros((N + 1, G)))


def test_make_params_are_float32_scalars():
    p = make_params(
        mutation_rate=1, mutation_scale=2, crossover_rate=0.5, blx_alpha=0, sigma_min=1e-3, sigma_max=10,
        tau_common=0.1, tau_gene=0.2,
    )  # fmt: skip
    assert all(leaf.dtype == jnp.float32 for leaf in jax.tree_util.tree_leaves(p))
