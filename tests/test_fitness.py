"""Fitness functions: terms, weights, batch shapes, non-finite metrics, ordering on real episodes."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import sim_programs as sp

import fitness
import genomes
from fitness.base import _load_all
from fitness.walking_cost import COURSE_STEP
from mjx_biped.errors import ConfigError
from mjx_biped.sim import disturbance as D
from mjx_biped.sim import episode as E

_load_all()
NAMES = sorted(fitness.REGISTRY)

# tests/sim_programs.py's `short` program (metrics in early-exit chunks; tests/test_episode.py compares
# it with the plain one test_genomes.py runs).
CFG = sp.SHORT
B = sp.SHORT_BATCH
POP = {  # Kp, Kd for ankle, knee, hip (both legs)
    "manual": [1000, 1000, 1000, 100, 100, 100],
    "zero": [0, 0, 0, 0, 0, 0],
    "stiff": [4000, 4000, 4000, 100, 100, 100],
    "mid": [2000, 2000, 2000, 50, 50, 50],
    "soft": [300, 300, 300, 30, 30, 30],
    "nan": [np.nan] * 6,
    "huge": [1e30] * 6,
    "undamped": [1000, 1000, 1000, 0, 0, 0],
}
ROW = {k: i for i, k in enumerate(POP)}


@pytest.fixture(scope="module")
def metrics(biped) -> E.Metrics:
    """The seed's 20 N s push at 0.1 s on each PD of POP, 0.85 s episodes."""
    enc = genomes.get("pd")
    ctrls = jax.jit(jax.vmap(enc.decode))(jnp.asarray(list(POP.values()), jnp.float32))
    pushes = D.push(np.full((B, 1), D.SEED_FORCE), np.full((B, 1), 0.1), np.full((B, 1), 0.001))
    m, _ = sp.short(biped, ctrls, pushes, cfg=CFG)
    return jax.tree_util.tree_map(jnp.asarray, m)


def scores(name, m, weights=None):
    total, terms = fitness.get(name, weights)(m, CFG)
    return np.asarray(total), {k: np.asarray(v) for k, v in terms.items()}


def test_registry_has_every_fitness():
    assert NAMES == ["standing", "standing_torque", "walking", "walking_cost", "walking_gait", "walking_speed"]


def test_the_episodes_are_what_the_tests_assume(metrics):
    alive, fall = np.asarray(metrics.alive), np.asarray(metrics.fall_time)
    assert alive[ROW["manual"]] and alive[ROW["stiff"]]  # the seed: manual PD survives 20 N s
    assert not alive[ROW["zero"]] and 0.2 < fall[ROW["zero"]] < 0.6  # no torque: falls after the push
    assert np.asarray(metrics.diverged)[ROW["nan"]]


def finite_rows(m: E.Metrics) -> np.ndarray:
    """Episodes whose every metric is finite."""
    leaves = [np.asarray(v, np.float64).reshape(B, -1) for v in jax.tree_util.tree_leaves(m)]
    return np.all([np.isfinite(v).all(axis=1) for v in leaves], axis=0)


@pytest.mark.parametrize("name", NAMES)
def test_every_term_reported_and_finite_unless_worst(name, metrics):
    f = fitness.get(name)
    total, terms = scores(name, metrics)
    assert set(terms) == set(f.default_weights)
    assert all(v.shape == (B,) for v in terms.values())
    all_finite = np.all([np.isfinite(v) for v in terms.values()], axis=0)
    assert np.all(all_finite | (total == -np.inf))
    diverged = np.asarray(metrics.diverged)
    good = finite_rows(metrics) & ~diverged
    assert good[ROW["zero"]] and good[ROW["manual"]]  # a fallen episode's terms are finite too
    assert np.all(all_finite[good]) and np.all(np.isfinite(total[good]))
    assert not np.any(np.isnan(total))
    assert np.all(total[diverged] == -np.inf)


@pytest.mark.parametrize("name", NAMES)
def test_total_is_the_weighted_sum_and_weights_override(name, metrics):
    f = fitness.get(name)
    rng = np.random.default_rng(0)
    weights = {k: float(rng.uniform(0.1, 2.0)) for k in f.default_weights}
    g = fitness.get(name, {list(weights)[0]: 7.0})
    assert g.weights == {**f.default_weights, list(weights)[0]: 7.0}
    total, terms = scores(name, metrics, weights)
    ok = np.isfinite(total)
    expect = sum(w * terms[k] for k, w in weights.items())
    np.testing.assert_allclose(total[ok], expect[ok], rtol=1e-5)
    assert ok[ROW["manual"]] and ok[ROW["zero"]]


@pytest.mark.parametrize("name", NAMES)
def test_unknown_weight_is_config_error(name):
    with pytest.raises(ConfigError, match="fitness.weights"):
        fitness.get(name, {"elegance": 1.0})


@pytest.mark.parametrize("name", NAMES)
def test_any_leading_batch_shape(name, metrics):
    flat, _ = scores(name, metrics)
    grid = jax.tree_util.tree_map(lambda a: a.reshape((2, 4) + a.shape[1:]), metrics)
    total, terms = scores(name, grid)
    assert total.shape == (2, 4) and all(v.shape == (2, 4) for v in terms.values())
    np.testing.assert_array_equal(total.reshape(-1), flat)


@pytest.mark.parametrize("name", NAMES)
def test_nan_metrics_are_worst_never_nan(name, metrics):
    names = [f.name for f in dataclasses.fields(E.Metrics)]
    floats = [k for k in names if jnp.issubdtype(getattr(metrics, k).dtype, jnp.floating)]
    all_nan = metrics.replace(**{k: jnp.full_like(getattr(metrics, k), jnp.nan) for k in floats})
    total, _ = scores(name, all_nan)
    assert np.all(total == -np.inf)
    used = 0
    for k in floats:  # one field at a time: either unused (unchanged) or worst
        total, _ = scores(name, metrics.replace(**{k: jnp.full_like(getattr(metrics, k), jnp.nan)}))
        assert not np.any(np.isnan(total)), k
        used += bool(np.all(total == -np.inf))
    assert used >= 3


def test_standing_ranks_standing_over_falling(metrics):
    total, terms = scores("standing", metrics)
    assert total[ROW["manual"]] > total[ROW["zero"]]
    # standing a fifth of the episode longer always wins, whatever the motion (the saturated p, v)
    fall, ok = np.asarray(metrics.fall_time), ~np.asarray(metrics.diverged)
    for a in range(B):
        for b in range(B):
            if ok[a] and ok[b] and fall[a] > fall[b] + 0.2 * CFG.duration:
                assert total[a] > total[b], (list(POP)[a], list(POP)[b])
    assert np.all((terms["pose"] <= 0) & (terms["pose"] >= -1) & (terms["velocity"] >= -1))


def test_standing_torque_charges_torque(metrics):
    plain, _ = scores("standing", metrics)
    total, terms = scores("standing_torque", metrics)
    m, s = ROW["manual"], ROW["stiff"]
    assert terms["torque"][s] < terms["torque"][m] < 0  # the same push, higher gains: more torque
    np.testing.assert_allclose(
        terms["torque"], -np.asarray(metrics.torque_sq).sum(-1) / np.asarray(metrics.time_alive), rtol=1e-5
    )
    # the seed's finding: a torque-blind fitness prefers the stiffer PD, charging torque reverses it
    assert plain[s] >= plain[m] and total[m] > total[s]
    assert total[m] > total[ROW["zero"]]


def test_walking_cost_charges_crashes_and_effort(metrics):
    total, terms = scores("walking_cost", metrics)
    m, z = ROW["manual"], ROW["zero"]
    assert total[m] > total[z]
    np.testing.assert_allclose(terms["crash"], -(CFG.duration - np.asarray(metrics.fall_time)), atol=1e-6)
    assert terms["crash"][m] == 0 and terms["crash"][z] < 0
    np.testing.assert_allclose(terms["speed"], -np.asarray(metrics.speed_err_sq) / COURSE_STEP, rtol=1e-6)
    assert all(np.all(v[~np.asarray(metrics.diverged)] <= 0) for v in terms.values())


def test_walking_rewards_distance_and_steps(metrics):
    base, _ = scores("walking", metrics)
    com = np.asarray(metrics.com)
    further = metrics.replace(com=jnp.asarray(com + np.array([0.5, 0.0], np.float32)))
    more_steps = metrics.replace(steps=metrics.steps + 2)
    ok = np.isfinite(base)
    assert np.all(scores("walking", further)[0][ok] > base[ok])
    assert np.all(scores("walking", more_steps)[0][ok] > base[ok])
    _, terms = scores("walking", further)
    np.testing.assert_allclose(terms["distance"], np.asarray(further.distance), rtol=1e-6)


def test_walking_speed_caps_what_a_gait_can_gain(metrics):
    """Distance and steps pay up to the target speed and step rate, no further: a throw or a
    run of taps gains nothing over walking; falling loses the time."""
    from fitness.walking_speed import STEP_RATE

    base, terms = scores("walking_speed", metrics)
    ok = np.isfinite(base)
    target = CFG.target_speed * CFG.duration
    com = np.asarray(metrics.com)
    at = lambda d: metrics.replace(com=jnp.asarray(com + np.array([d, 0.0], np.float32)))  # noqa: E731
    beyond, far = scores("walking_speed", at(target + 1.0))[1], scores("walking_speed", at(100 * target))[1]
    np.testing.assert_allclose(far["progress"][ok], 1.0)
    np.testing.assert_array_equal(beyond["progress"][ok], far["progress"][ok])
    cap = int(np.ceil(STEP_RATE * CFG.duration))
    capped, many = (scores("walking_speed", metrics.replace(steps=metrics.steps * 0 + n))[1] for n in (cap, 1000))
    np.testing.assert_allclose(many["steps"], capped["steps"])
    np.testing.assert_allclose(many["steps"][ok], 1.0)
    m, z = ROW["manual"], ROW["zero"]
    assert terms["time"][m] == 1.0 and terms["time"][z] < 1.0 and base[m] > base[z]
    assert np.all(terms["effort"][ok] <= 0) and np.all(terms["effort"][ok] >= -2.0)
    assert np.all(base[np.asarray(metrics.diverged)] == -np.inf)


def test_walking_gait_ranks_a_walk_over_a_hop_and_a_lunge_at_the_same_speed(metrics):
    """The issue-21 champions' motions, as metrics of one surviving episode: a walk (no flight, cost of
    transport 0.5), the speed-fitness lunge (airborne 13 %, cost of transport 1.78) and the hop-skip
    (airborne 30 %) at the same speed and steps. walking_gait ranks the walk first by more than float
    noise; walking_speed, the fitness they were evolved under, could not tell the hop from the walk."""
    from fitness.walking_speed import MAX_COT
    from mjx_biped.sim.gait_metrics import GRAVITY, TOTAL_MASS

    i = ROW["manual"]
    one = jax.tree_util.tree_map(lambda a: a[i : i + 1], metrics)
    d = CFG.target_speed * CFG.duration
    at = lambda cot, flight: one.replace(  # noqa: E731
        com=one.com0 + jnp.array([d, 0.0]),
        steps=jnp.full((1,), 2, jnp.int32),
        work=jnp.full((1,), cot * TOTAL_MASS * GRAVITY * d),
        flight_time=jnp.full((1,), flight * CFG.duration),
    )
    walk, lunge, hop = at(0.5, 0.0), at(1.78, 0.13), at(0.5, 0.30)
    g = {k: float(scores("walking_gait", m)[0][0]) for k, m in (("walk", walk), ("lunge", lunge), ("hop", hop))}
    assert g["walk"] - g["lunge"] > 0.5 and g["walk"] - g["hop"] > 0.5, g
    _, terms = scores("walking_gait", hop)
    np.testing.assert_allclose(terms["flight"], -0.30, rtol=1e-5)
    assert scores("walking_gait", at(5.0, 0.0))[1]["effort"][0] == -MAX_COT
    speed = {k: float(scores("walking_speed", m)[0][0]) for k, m in (("walk", walk), ("hop", hop))}
    assert speed["walk"] == speed["hop"]
