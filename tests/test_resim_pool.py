"""Champions re-simulated in a worker process, which compiles its own program: the same bits and program
id as in the run's process."""

from __future__ import annotations

import e2e_configs
import jax
import numpy as np

from mjx_biped.problem.biped import BipedProblem
from mjx_biped.problem.resimulate import Resimulator, controller_json
from mjx_biped.run.resim_workers import ResimPool
from mjx_biped.sim import controllers, model


def test_a_worker_process_re_simulates_bit_for_bit(monkeypatch):
    exp = e2e_configs.stand()  # the MJX end-to-end tests' experiment
    here = Resimulator(exp.spec(), model.mjcf(exp.biped), exp.log.record_every)
    ctrls = [controllers.manual_pd(), controllers.pd([1500.0, 700.0, 400.0], [60.0, 40.0, 20.0])]
    with e2e_configs.compiling("stand"):  # the other MJX end-to-end tests' re-simulation
        mine = e2e_configs.fresh_thread(lambda: [here(c) for c in ctrls])
    # the worker compiles its program itself (no compile cache: the session's would hand it the program
    # compiled here), so the check is that a fresh process compiles the same bits, as a run with the
    # compile cache off needs
    monkeypatch.delenv("JAX_COMPILATION_CACHE_DIR", raising=False)
    pool = ResimPool(1)
    try:
        # what a member run hands its worker: the problem's builder and its re-simulator's recipe
        there = pool.submit(BipedProblem.from_recipe, here.recipe, [controller_json(c) for c in ctrls]).result()
    finally:
        pool.close()
    assert len(there) == 2
    for m, r in zip(mine, there, strict=True):
        assert r.program == m.program and r.fitness == m.fitness and r.terms == m.terms
        for a, b in zip(jax.tree_util.tree_leaves((m.metrics, m.trajectory)),
                        jax.tree_util.tree_leaves((r.metrics, r.trajectory)), strict=True):  # fmt: skip
            np.testing.assert_array_equal(a, b)
