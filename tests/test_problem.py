"""The problems: the biped's cheap evaluation shapes are exactly what its evaluation returns, for
every shipped experiment; the toy's are traced; both keep the protocol's contract."""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_biped.problem import experiment
from mjx_biped.problem.protocol import Problem
from mjx_biped.problem.toy import ToyProblem

EXPERIMENTS = sorted(p.name for p in (Path(__file__).parent.parent / "experiments").glob("*.toml"))


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_biped_evaluation_shapes_are_the_evaluations(name):
    exp = experiment.load(str(Path(__file__).parent.parent / "experiments" / name))
    problem = exp.problem()
    context = problem.context()
    key = (jax.random.PRNGKey(0),) if problem.draws_per_generation else ()  # fresh starts are drawn from it
    traced = jax.eval_shape(problem.evaluate, context, jax.ShapeDtypeStruct((5, problem.size), jnp.float32), *key)
    one = jax.tree_util.tree_map(lambda a: jax.ShapeDtypeStruct(a.shape[1:], a.dtype), traced[1:])
    cheap = problem.evaluation_shapes(context)
    assert jax.tree_util.tree_structure(cheap) == jax.tree_util.tree_structure(one)
    assert jax.tree_util.tree_leaves(cheap) == jax.tree_util.tree_leaves(one)
    episodes = exp.scenarios.force.shape[0] * (1 if exp.starts is None else exp.starts.count)
    assert problem.steps_per_genome == episodes * exp.objective.episode.n_steps(exp.biped.timestep)
    assert one[1].alive.shape == (episodes,)  # metrics: every scenario from every start


@pytest.mark.parametrize("function", ["sphere", "rastrigin"])
def test_the_toy_keeps_the_contract(function):
    toy = ToyProblem(3, function, target=0.25)
    assert isinstance(toy, Problem) and toy.size == 3 and toy.timestep is None
    genomes = jnp.asarray([[0.25, 0.25, 0.25], [1.0, -1.0, 0.0]])
    fit, terms, aux = toy.evaluate(toy.context(), genomes)
    assert float(fit[0]) == 0.0 and float(fit[1]) < 0 and aux is None
    np.testing.assert_allclose(np.asarray(terms["distance"]), [0.0, np.linalg.norm([0.75, 1.25, 0.25])], rtol=1e-6)
    r = toy.resimulator(1)(np.asarray(genomes[1]))
    assert r.fitness == float(fit[1]) and r.terms == {k: float(v[1]) for k, v in terms.items()}
    assert type(toy).from_recipe(toy.resimulator(1).recipe).program == toy.resimulator(1).program
    shapes = toy.evaluation_shapes(toy.context())
    assert shapes == ({"distance": jax.ShapeDtypeStruct((), jnp.float32), "f": jax.ShapeDtypeStruct((), jnp.float32)},
                      None)  # fmt: skip
