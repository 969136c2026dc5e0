"""The biped problem: its cheap output shapes are exactly what its evaluation returns."""

from pathlib import Path

import jax
import jax.numpy as jnp
import pytest

import genomes.base as genome_registry
from mjx_biped.problem import biped as problem
from mjx_biped.problem import experiment
from mjx_biped.run import loop as run_loop

EXPERIMENTS = sorted(p.name for p in (Path(__file__).parent.parent / "experiments").glob("*.toml"))


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_output_shapes_are_the_evaluations(name):
    exp = experiment.load(str(Path(__file__).parent.parent / "experiments" / name))
    enc = genome_registry.get(exp.encoder.name, **exp.encoder_options)
    evaluate = problem.biped_evaluate(enc, exp.objective)
    batch = jax.ShapeDtypeStruct((5, enc.size), jnp.float32)
    context = run_loop.context_for(exp)
    traced = jax.eval_shape(evaluate, context, batch)
    cheap = jax.eval_shape(evaluate.output_shapes, context, batch)
    assert jax.tree_util.tree_structure(cheap) == jax.tree_util.tree_structure(traced)
    assert jax.tree_util.tree_leaves(cheap) == jax.tree_util.tree_leaves(traced)
