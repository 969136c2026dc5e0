"""Champions re-simulated in a worker process: the same bits and program id as in the run's process."""

from __future__ import annotations

import jax
import numpy as np

from mjx_biped.problem import experiment
from mjx_biped.problem.biped import BipedProblem
from mjx_biped.problem.resimulate import Resimulator, controller_json
from mjx_biped.run.resim_workers import ResimPool
from mjx_biped.sim import controllers, model


def test_a_worker_process_re_simulates_bit_for_bit():
    exp = experiment.load("experiments/default.toml", ["episode.duration=0.3"])
    here = Resimulator(exp.spec(), model.mjcf(exp.biped), exp.log.record_every)
    ctrls = [controllers.manual_pd(), controllers.pd([1500.0, 700.0, 400.0], [60.0, 40.0, 20.0])]
    pool = ResimPool(1)
    try:
        # what a member run hands its worker: the problem's builder and its re-simulator's recipe
        there = pool.submit(BipedProblem.from_recipe, here.recipe, [controller_json(c) for c in ctrls]).result()
    finally:
        pool.close()
    assert len(there) == 2
    for c, r in zip(ctrls, there, strict=True):
        mine = here(c)
        assert r.program == mine.program and r.fitness == mine.fitness and r.terms == mine.terms
        for a, b in zip(jax.tree_util.tree_leaves((mine.metrics, mine.trajectory)),
                        jax.tree_util.tree_leaves((r.metrics, r.trajectory)), strict=True):  # fmt: skip
            np.testing.assert_array_equal(a, b)
