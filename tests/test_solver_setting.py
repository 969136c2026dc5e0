"""The experiments' solver (1 Newton iteration, 4 line-search iterations) keeps the outcomes of the
default (4, 8): push survival and settling of standing controllers, steps and distance of a walker.
(docs/perf-notes.md: on a GPU it is ~2x the speed; the experiment files set it.)

The standing grid runs in `stand`'s batch shape (tests/sim_programs.py) on unlimited motors, as the
standing experiments (experiments/stand_ga_pd.toml) and the stand_ga_pd champion under test do: two
programs of its own (no other test stands on unlimited motors for 2 s). The walker is test_gait.py's
ten-step walk (4/8, shared); its 12 s walk at 1/4 compiles alone (tests/test_walking_metrics.py runs
experiments/walk_hand.toml for 2 s only)."""

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import sim_programs as sp

import genomes
from mjx_biped.problem import experiment
from mjx_biped.sim import controllers, disturbance, model
from mjx_biped.sim.gait_metrics import gait_metrics

ROOT = sp.ROOT
FAST, DEFAULT = (1, 4), (4, 8)
IMPULSES = np.linspace(-80.0, 80.0, 33)  # N s, 1 ms pushes at 0.5 s, both directions, 5 N s apart
assert 2 * len(IMPULSES) == sp.STAND_BATCH


UNLIMITED = model.BipedConfig(motor_limit=float("inf"))  # the standing experiments' motors


def _config(solver, base):
    return dataclasses.replace(base, iterations=solver[0], ls_iterations=solver[1])


def _champion():
    doc = json.loads((ROOT / "results/runs/stand_ga_pd_h100/champion.json").read_text())
    return genomes.get(doc["encoder"], **doc["encoder_options"]).decode(jnp.asarray(doc["genome"], jnp.float32))


def _standing(solver):
    """The manual PD (first half of the batch) and the stand_ga_pd champion under the impulse grid."""
    ctrls = [controllers.manual_pd()] * len(IMPULSES) + [_champion()] * len(IMPULSES)
    pushes = disturbance.impulse_sweep(np.concatenate([IMPULSES, IMPULSES]), start=0.5)
    return sp.stand(model.load(_config(solver, UNLIMITED)), ctrls, pushes)


@pytest.fixture(scope="module")
def standing_default():
    return _standing(DEFAULT)


@pytest.fixture(scope="module")
def standing_fast():
    return _standing(FAST)


PARTS = pytest.mark.parametrize("who", [0, 1], ids=["manual_pd", "stand_ga_pd_champion"])


def _part(m, who):
    part = slice(who * len(IMPULSES), (who + 1) * len(IMPULSES))
    return jax.tree_util.tree_map(lambda a: a[part], m)


@PARTS
def test_the_grid_crosses_the_fall_boundary(standing_default, who):
    assert 0 < _part(standing_default, who).alive.sum() < len(IMPULSES)


@PARTS
def test_standing_survival_and_settling_are_unchanged(standing_default, standing_fast, who):
    fast, default = _part(standing_fast, who), _part(standing_default, who)
    assert 0 < default.alive.sum() < len(IMPULSES)  # the grid crosses the fall boundary
    assert np.array_equal(fast.alive, default.alive), "a push survived at one setting falls at the other"
    both = fast.alive & default.alive
    # settling is a threshold crossing of a decaying state: the settings' ~1e-4 state differences move
    # it by up to 16 ms (the champion after a 5 N s push, which barely crosses the threshold)
    assert np.abs(fast.last_unsettled - default.last_unsettled)[both].max() <= 0.02
    fell = ~fast.alive
    assert np.abs(fast.fall_time - default.fall_time)[fell].max() <= 0.005


def _walk(solver):
    m = sp.walk(model.load(_config(solver, sp.LOAD)), sp.walker(10))
    return {k: float(v) for k, v in gait_metrics(m, sp.WALK.duration).items()} | {"alive": bool(m.alive)}


@pytest.fixture(scope="module")
def walk_default():
    return _walk(DEFAULT)


def test_the_walker_takes_its_ten_steps(walk_default):
    assert walk_default["alive"] and walk_default["steps"] == 10


def test_walker_steps_and_distance_are_unchanged(walk_default):
    default, fast = walk_default, _walk(FAST)
    assert default["alive"] and fast["alive"] and default["steps"] == 10
    assert fast["steps"] == default["steps"]
    assert fast["distance"] == pytest.approx(default["distance"], rel=0.01)


def test_the_experiments_use_the_fast_setting():
    for path in sorted((ROOT / "experiments").glob("*.toml")):
        b = experiment.load(str(path)).biped
        assert (b.iterations, b.ls_iterations) == FAST, path.name
