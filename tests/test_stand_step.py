"""The stander that steps (genomes/stand_step.py) on the body of experiments/stand_step.toml, in native
MuJoCo (cheap; tests/test_native.py holds native's triggers to MJX's): its seed genome and the committed
CPU champion (results/standing.md) step the way each push went, only after the push, and stand;
unpushed they never step."""

import dataclasses
import json
from pathlib import Path

import jax
import numpy as np
import pytest

from mjx_biped.problem import experiment
from mjx_biped.sim import disturbance, native, perturb
from mjx_biped.sim.model import native_model
from mjx_biped.sim.settle import settled_qpos

ROOT = Path(__file__).resolve().parents[1]


GENOMES = {"seed": "experiments/stand_step_seed.json", "cpu_champion": "results/standing/stand_step_cpu/champion.json"}


@pytest.fixture(scope="module", params=sorted(GENOMES))
def pushed(request):
    """The genome from 2 perturbed starts under 0, +60 and -60 N s (1 ms at 1 s), 3 s."""
    exp = experiment.load(ROOT / "experiments" / "stand_step.toml")
    genome = np.asarray(json.loads((ROOT / GENOMES[request.param]).read_text())["genome"])
    model = native_model(exp.biped)
    q, v = perturb.draw(settled_qpos(model), exp.start_noise, 2, (5, 5))
    impulses = np.repeat([0.0, 60.0, -60.0], 2)
    ctrls = jax.vmap(exp.encoder.decode)(np.repeat(genome[None], 6, axis=0).astype(np.float32))
    cfg = dataclasses.replace(exp.objective.episode, duration=3.0, record_every=5)
    res = native.rollout(model, exp.biped, ctrls, disturbance.impulse_sweep(impulses, start=1.0), cfg,
                         qpos0=np.tile(q, (3, 1)), qvel0=np.tile(v, (3, 1)))  # fmt: skip
    return res


def test_it_stands_60_n_s_both_ways_by_a_step_the_push_way(pushed):
    res = pushed
    assert res.alive.all() and not res.diverged.any()
    off = ~np.all(res.contacts, axis=2)  # (B, F) a foot off the ground
    assert not off[:2].any(), "unpushed, it must not step"
    assert not off[:, res.time < 1.0].any(), "no step before the push"
    assert off[2:].any(axis=1).all(), "a 60 N s push is taken by a step"
    moved = res.qpos[:, -1, 0] - res.qpos[:, 0, 0]  # the torso's x at the end
    assert np.all(moved[2:4] > 0.1) and np.all(moved[4:] < -0.1), moved
    assert np.all(np.linalg.norm(res.qvel[:, -1], axis=1) < 0.1)  # and it ends still
