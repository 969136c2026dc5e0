"""Perturbed training starts (issue 21): K starts every scenario is scored from, fixed per run or
fresh each generation; the runner re-scores elites on a generation's fresh draws; specs carry the
draws so logs replay them."""

import dataclasses
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_biped.errors import ConfigError
from mjx_biped.ga import GA, GAOptions
from mjx_biped.problem import experiment, spec_io
from mjx_biped.problem.evaluate import with_starts
from mjx_biped.problem.toy import ToyProblem
from mjx_biped.run.generation import EVAL_STREAM, Generations
from mjx_biped.sim import disturbance, perturb

G, N, E = 3, 10, 2


class NoisyToy(ToyProblem):
    """The sphere plus one offset per generation drawn from the key: a score that depends on the draws."""

    draws_per_generation = True

    def evaluate(self, context, genomes, key=None):
        fit, terms, aux = super().evaluate(context, genomes)
        return fit + jax.random.normal(key, ()), terms, aux


def _engine(problem):
    ga = GA(GAOptions(elitism=E).structure(N, G), np.full(G, -2.0), np.full(G, 2.0), np.ones(G))
    return Generations(ga, problem)


def test_fresh_draws_rescore_the_elites_on_the_generations_draws():
    problem = NoisyToy(G)
    engine = _engine(problem)
    ctx = problem.context()
    rs = engine.init(jax.random.PRNGKey(1), jax.random.uniform(jax.random.PRNGKey(2), (N, G)), ctx)
    params = GAOptions(elitism=E).params(G)
    for _ in range(3):
        before = rs
        rs, _ = engine.step(rs, params, ctx)
        # this generation's offset, from the evaluation's own stream of the key it started with
        offset = jax.random.normal(jax.random.fold_in(before.key, EVAL_STREAM), ())
        clean, _, _ = ToyProblem(G).evaluate(ctx, rs.ga.elites.genomes)
        np.testing.assert_allclose(np.asarray(rs.ga.elites.fitness), np.asarray(clean + offset), rtol=1e-6)


class ZeroNoiseToy(ToyProblem):
    """Draws from the key, but the draws move nothing: the same scores as the plain toy."""

    draws_per_generation = True

    def evaluate(self, context, genomes, key=None):
        fit, terms, aux = super().evaluate(context, genomes)
        return fit + 0.0 * jax.random.normal(key, ()), terms, aux


def test_drawing_takes_no_key_from_ask_and_tell():
    # from one state with evaluated elites, a problem whose draws change nothing breeds exactly what
    # the plain one does: the evaluation's key is a stream of its own, and re-scored elites keep
    # their scores (so every run that draws nothing keeps its bits)
    plain, drawing = _engine(ToyProblem(G)), _engine(ZeroNoiseToy(G))
    ctx, params = ToyProblem(G).context(), GAOptions(elitism=E).params(G)
    rs = plain.init(jax.random.PRNGKey(1), jax.random.uniform(jax.random.PRNGKey(2), (N, G)), ctx)
    a = b = plain.step(rs, params, ctx)[0]
    for _ in range(3):
        a, b = plain.step(a, params, ctx)[0], drawing.step(b, params, ctx)[0]
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_training_starts_are_seeded_bounded_and_not_the_robustness_draws():
    noise = perturb.StartNoise()
    base = np.zeros(7)
    a = perturb.training_starts(base, noise, 8, 3)
    b = perturb.training_starts(base, noise, 8, 3)
    np.testing.assert_array_equal(np.asarray(a.qpos), np.asarray(b.qpos))
    assert a.count == 8 and a.qpos.dtype == jnp.float32
    assert not np.array_equal(np.asarray(a.qpos), np.asarray(perturb.training_starts(base, noise, 8, 4).qpos))
    report_q, _ = perturb.draw(base, noise, 8, 3)  # what `robust --seed 3` judges a champion on
    assert not np.allclose(np.asarray(a.qpos), report_q)
    q, v = np.asarray(a.qpos), np.asarray(a.qvel)
    assert np.all(np.abs(q[:, list(perturb.JOINTS)]) <= noise.angles + 1e-7)
    assert np.all(np.abs(q[:, 1]) <= noise.height + 1e-7) and np.all(np.abs(v) <= noise.rates + 1e-7)
    assert np.all(q[:, 0] == 0.0)  # the torso's x is not perturbed


def test_traced_starts_follow_the_key_and_the_widths():
    noise = perturb.StartNoise(angles=0.02, pitch=0.0, height=0.001, rates=0.1)
    base = jnp.asarray(np.linspace(0, 0.6, 7), jnp.float32)
    f = jax.jit(lambda k: perturb.traced_starts(k, base, jnp.asarray(noise.widths()), 16))
    s1, s2, s3 = f(jax.random.PRNGKey(0)), f(jax.random.PRNGKey(0)), f(jax.random.PRNGKey(1))
    np.testing.assert_array_equal(np.asarray(s1.qpos), np.asarray(s2.qpos))
    assert not np.array_equal(np.asarray(s1.qpos), np.asarray(s3.qpos))
    d = np.asarray(s1.qpos) - np.asarray(base)
    assert np.all(np.abs(d[:, list(perturb.JOINTS)]) <= 0.02 + 1e-6) and np.any(np.abs(d[:, 3]) > 0.01)
    assert np.all(d[:, 2] == 0.0) and np.all(np.abs(d[:, 1]) <= 0.001 + 1e-7) and np.all(d[:, 0] == 0.0)
    assert np.all(np.abs(np.asarray(s1.qvel)) <= 0.1 + 1e-6)


def test_with_starts_is_scenario_major():
    pushes = disturbance.push(np.array([[1.0], [2.0], [3.0]]), np.full((3, 1), 0.5), np.full((3, 1), 0.001))
    starts = perturb.Starts(jnp.arange(14, dtype=jnp.float32).reshape(2, 7), jnp.zeros((2, 7)))
    p, (q, v) = with_starts(pushes, starts)
    np.testing.assert_array_equal(np.asarray(p.force[:, 0]), [1, 1, 2, 2, 3, 3])
    np.testing.assert_array_equal(np.asarray(q[:, 0]), [0, 7, 0, 7, 0, 7])
    assert with_starts(pushes, None) == (pushes, None)


def test_pictures_label_each_episode_with_its_scenarios_push():
    # episode e of a run with K starts is scenario e // K: a video or joints plot of episode 4 of
    # stand_robust_pd (8 scenarios x 4 starts) shows scenario 1's -30 N s push, not scenario 4's 60 N s
    from mjx_biped.tools.pushes import episode_pushes

    spec = experiment.load(str(Path(__file__).parent.parent / "experiments" / "stand_robust_pd.toml")).spec()
    (push,) = episode_pushes(spec, 4)
    assert push.impulse == pytest.approx(-30.0)
    assert [p.impulse for p in episode_pushes(spec, 31)] == pytest.approx([-70.0])
    no_starts = dataclasses.replace(spec, starts=None)
    assert [p.impulse for p in episode_pushes(no_starts, 4)] == pytest.approx([60.0])


def _exp(**starts):
    sets = [f"starts.{k}={v!r}" if not isinstance(v, str) else f'starts.{k}="{v}"' for k, v in starts.items()]
    raw = experiment.apply_overrides({"run": {"population": 8}}, experiment.parse_overrides(sets))
    return experiment.resolve(raw)


def test_the_spec_carries_the_draws_and_an_old_spec_has_none():
    exp = _exp(count=3)
    spec = exp.spec()
    assert spec.starts.count == 3 and spec.episodes == 3 * int(exp.scenarios.force.shape[0])
    back = spec_io.spec_from_dict(spec_io.loads(spec_io.dumps(spec_io.spec_to_dict(spec)), "spec"))
    np.testing.assert_array_equal(np.asarray(back.starts.qpos), np.asarray(spec.starts.qpos))
    np.testing.assert_array_equal(np.asarray(back.starts.qvel), np.asarray(spec.starts.qvel))
    old = spec_io.spec_to_dict(_exp().spec())
    assert "starts" not in old and spec_io.spec_from_dict(spec_io.loads(spec_io.dumps(old), "spec")).starts is None
    problem = exp.problem()
    assert problem.steps_per_genome == spec.episodes * exp.objective.episode.n_steps(exp.biped.timestep)
    assert not problem.draws_per_generation and _exp(count=2, draws="generation").problem().draws_per_generation


@pytest.mark.parametrize(
    ("starts", "key"),
    [({"count": -1}, "starts.count"), ({"draws": "sometimes"}, "starts.draws"),
     ({"angles": math.inf}, "starts.angles"), ({"rates": -0.1}, "starts.rates")],
)  # fmt: skip
def test_bad_starts_name_the_key(starts, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        _exp(**starts)


def test_damaged_starts_in_a_spec_name_the_field():
    spec_dict = lambda: spec_io.loads(spec_io.dumps(spec_io.spec_to_dict(_exp(count=2).spec())), "spec")  # noqa: E731
    d = spec_dict()
    d["starts"]["qvel"] = d["starts"]["qvel"][:1]
    with pytest.raises(ConfigError, match=r"spec\.starts\.qvel"):
        spec_io.spec_from_dict(spec_io.loads(spec_io.dumps(d), "spec"))
    d = spec_dict()
    d["starts"]["qpos"][0][0] = "nan"
    with pytest.raises(ConfigError, match=r"spec\.starts"):
        spec_io.spec_from_dict(spec_io.loads(spec_io.dumps(d), "spec"))


def test_a_run_from_fixed_starts_logs_and_replays_them():
    # the shared end-to-end run (data/e2e_stand.toml: 2 drawn starts): every scenario's episodes start
    # where the spec says, the champion's GA score reproduces alone, and replay gets the same bits
    import e2e_configs

    from mjx_biped.log import LOG_NAME, read_log
    from mjx_biped.tools import replay

    result, _ = e2e_configs.stand_run()
    exp = e2e_configs.stand()
    assert exp.starts.count == 2 and result.champion["reproduces"] is True
    log = read_log(result.out_dir / LOG_NAME)
    spec = log.spec()
    assert spec.starts.count == 2 and spec.episodes == 4
    np.testing.assert_array_equal(np.asarray(spec.starts.qpos), np.asarray(exp.starts.qpos))
    r = replay.replay(log)
    assert r.exact and r.ok, r.checks
    first = np.array([t["qpos"][0] for t in r.trajectories])
    q0 = np.tile(np.asarray(exp.starts.qpos), (2, 1))
    np.testing.assert_allclose(first[:, 1:], q0[:, 1:], atol=1e-6)  # frame 0 is the drawn start
    assert not np.allclose(first[0], first[1])
