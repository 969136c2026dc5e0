"""The experiments' solver (1 Newton iteration, 4 line-search iterations) keeps the outcomes of the
default (4, 8): push survival and settling of standing controllers, steps and distance of a walker.
(docs/perf-notes.md: on a GPU it is ~2x the speed; the experiment files set it.)"""

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import genomes
from mjx_biped.problem import experiment
from mjx_biped.sim import controllers, disturbance, model
from mjx_biped.sim.episode import EpisodeConfig, rollout
from mjx_biped.sim.gait_metrics import gait_metrics

ROOT = Path(__file__).parent.parent
FAST, DEFAULT = (1, 4), (4, 8)
IMPULSES = np.linspace(-80.0, 80.0, 33)  # N s, 1 ms pushes at 0.5 s, both directions, 5 N s apart


def _biped(solver, **kw):
    return model.load(model.BipedConfig(iterations=solver[0], ls_iterations=solver[1], **kw))


def _standing(solver):
    """The manual PD (first half of the batch) and the stand_ga_pd champion under the impulse grid."""
    ctrls = jax.tree_util.tree_map(lambda a, b: jnp.stack([a] * len(IMPULSES) + [b] * len(IMPULSES)),
                                   controllers.manual_pd(), _champion())  # fmt: skip
    pushes = disturbance.impulse_sweep(np.concatenate([IMPULSES, IMPULSES]), start=0.5)
    m, _ = rollout(_biped(solver, motor_limit=float("inf")), ctrls, pushes, EpisodeConfig(duration=2.0))
    return jax.tree_util.tree_map(np.asarray, m)


def _champion():
    doc = json.loads((ROOT / "results/runs/stand_ga_pd_h100/champion.json").read_text())
    return genomes.get(doc["encoder"], **doc["encoder_options"]).decode(jnp.asarray(doc["genome"], jnp.float32))


@pytest.fixture(scope="module")
def standing():
    return {s: _standing(s) for s in (FAST, DEFAULT)}


@pytest.mark.parametrize("who", [0, 1], ids=["manual_pd", "stand_ga_pd_champion"])
def test_standing_survival_and_settling_are_unchanged(standing, who):
    part = slice(who * len(IMPULSES), (who + 1) * len(IMPULSES))
    fast, default = (jax.tree_util.tree_map(lambda a: a[part], standing[s]) for s in (FAST, DEFAULT))
    assert 0 < default.alive.sum() < len(IMPULSES)  # the grid crosses the fall boundary
    assert np.array_equal(fast.alive, default.alive), "a push survived at one setting falls at the other"
    both = fast.alive & default.alive
    # settling is a threshold crossing of a decaying state: the settings' ~1e-4 state differences move
    # it by up to 16 ms (the champion after a 5 N s push, which barely crosses the threshold)
    assert np.abs(fast.last_unsettled - default.last_unsettled)[both].max() <= 0.02
    fell = ~fast.alive
    assert np.abs(fast.fall_time - default.fall_time)[fell].max() <= 0.005


def test_walker_steps_and_distance_are_unchanged():
    genome = jnp.asarray(json.loads((ROOT / "experiments/hand_walker.json").read_text())["genome"], jnp.float32)
    ctrl = jax.tree_util.tree_map(lambda a: a[None], genomes.get("gait", steps=6).decode(genome))
    none = disturbance.push(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)))
    out = []
    for s in (FAST, DEFAULT):
        m, _ = rollout(_biped(s, ankle="load"), ctrl, none, EpisodeConfig(duration=6.0))
        out.append({k: float(v[0]) for k, v in gait_metrics(m, 6.0).items()} | {"alive": bool(m.alive[0])})
    fast, default = out
    assert default["alive"] and fast["alive"] and default["steps"] == 6
    assert fast["steps"] == default["steps"]
    assert fast["distance"] == pytest.approx(default["distance"], rel=0.01)


def test_the_experiments_use_the_fast_setting():
    for path in sorted((ROOT / "experiments").glob("*.toml")):
        b = experiment.load(str(path)).biped
        assert (b.iterations, b.ls_iterations) == FAST, path.name
