"""The few MJX programs the simulation tests share, and the helpers that put a test's episodes in them.

Almost all of the suite's time is XLA compiling rollouts (20-60 s each on a 2-core CPU), and a program
is one compile per distinct model config, episode config, batch size, controller stage count and
statics, and qpos0 given or not: jax's own cache reuses it within a module, the session's persistent
cache (tests/conftest.py) in every later module and worker. So the tests run their episodes in these
shapes, a test's rows padded to the batch (copies of its first row, dropped from what it gets back),
its controllers padded to the stage count (hold stages that are never reached; `pad_stages` refuses a
controller it would change) and its start given as qpos0 (zeros when standing). Measured when this was
made, on `short`'s metrics: a one-stage PD padded to 3 stages, and qpos0 zeros against none, give the
same bits as the unpadded controller and the start left out; tests/test_sim_programs.py asserts both
without a rollout (the same start carry; the same torques and stage state, step by step), and
tests/test_episode.py keeps the third check, early exit against the recorded run.

- `stand`: `STAND_BATCH` one-stage controllers, `STAND` (2 s, metrics only): tests/test_episode.py,
  test_lqr.py and test_small_linalg.py on the default model; test_solver_setting.py runs its grid in
  this shape on unlimited motors (the standing experiments'), at 4/8 and at `FAST`: two programs of its own.
- `short`: `SHORT_BATCH` episodes of `SHORT_STAGES` stages, qpos0 given, for `SHORT` (0.85 s, metrics
  in early-exit chunks: tests/test_fitness.py, test_episode.py), `SHORT_PLAIN` (the same, every step:
  test_genomes.py, test_episode.py), `SHORT_TRACE` (the same, every step recorded:
  test_walking_metrics.py's three models, test_native.py, test_ground_measures.py, test_episode.py) or
  `FLIGHT_TRACE` (hip-height test off, every 10th step: test_native.py's load-ankle case,
  test_episode.py's decimation).
- `walk`: a gait controller (the hand-made walker, experiments/hand_walker.json) alone, load-limited
  ankles, for `WALK` (12 s: its ten steps and a stand): tests/test_gait.py and test_solver_setting.py
  (which also runs it at `FAST`, a program of its own); for 20 s walking on (test_gait.py);
  experiments/walk_hand.toml's first 2 s (test_walking_metrics.py: every touchdown a step, which the
  stand at the end is not).
- `forward`: one jitted `mjx.forward` at a given state (tests/test_coords.py, test_ground_measures.py).
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import hashlib
import json
import os
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from mujoco import mjx

from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import disturbance, small_linalg
from mjx_biped.sim.episode import EpisodeConfig, rollout
from mjx_biped.sim.model import BipedConfig

ROOT = Path(__file__).resolve().parents[1]

FAST = BipedConfig(iterations=1, ls_iterations=4)  # the experiments' solver setting
LOAD = BipedConfig(ankle="load")

STAND = EpisodeConfig(duration=2.0)  # 20 chunks of 100 steps
STAND_BATCH = 66  # tests/test_solver_setting.py's grid: 33 impulses x 2 controllers

SHORT = EpisodeConfig(duration=0.85)  # chunks of 100 steps: 8 and a 50-step rest
SHORT_PLAIN = dataclasses.replace(SHORT, exit_chunk=0)  # never stops early
SHORT_TRACE = dataclasses.replace(SHORT, record_every=1)
FLIGHT_TRACE = dataclasses.replace(SHORT, record_every=10, max_hip_height=float("inf"))
SHORT_BATCH, SHORT_STAGES = 8, 3

WALK = EpisodeConfig(duration=12.0)  # = experiments/walk_hand.toml's episode


def pad_stages(c: ctl.Controller, n: int) -> ctl.Controller:
    """`c` (one controller, time-switched, holding its last stage) as n stages that behave the same:
    its last stage never times out and the added ones, copies of it, are never reached."""
    s = c.n_stages
    if s == n:
        return c
    if s > n or (s > 1 and (c.switch != "time" or c.loop_to != -1)):
        raise ValueError(f"cannot pad a {s}-stage {c.switch!r} controller (loop_to {c.loop_to}) to {n} stages")
    grow = lambda a: jnp.concatenate([a, jnp.broadcast_to(a[-1:], (n - s, *a.shape[1:]))])  # noqa: E731
    duration = jnp.full((n,), jnp.inf, jnp.float32).at[: s - 1].set(c.duration[: s - 1])
    return ctl.Controller(grow(c.K), grow(c.target), grow(c.bias), duration, grow(c.ramp), "time", -1)


def pushes_of(pushes: disturbance.Push | None, n: int) -> disturbance.Push:
    """n episodes' single pushes: `pushes` ((n, 1) leaves, e.g. an impulse sweep), or none."""
    if pushes is None:
        z = np.zeros((n, 1))
        return disturbance.push(z, z, z)
    if pushes.force.shape != (n, 1):
        raise ValueError(f"expected one push per episode, shape ({n}, 1), got {pushes.force.shape}")
    return pushes


def _pad_rows(tree, b: int):
    """Leading axis n -> b, with copies of row 0."""
    grow = lambda a: jnp.concatenate([a, jnp.broadcast_to(a[:1], (b - a.shape[0], *a.shape[1:]))])  # noqa: E731
    return jax.tree_util.tree_map(grow, tree)


@contextlib.contextmanager
def _one_at_a_time(biped, cfg: EpisodeConfig, *args):
    """Hold a lock (a file in the session's compile cache, tests/conftest.py) for the program the model
    config, `cfg` and these arguments of `rollout` make, across the xdist workers, while it compiles and runs.
    Not reentrant: `flock` locks per open file, so taking the same program's lock again inside it (in this
    process, or a thread of it) waits for itself for ever; hold it around one `rollout` only."""
    folder = os.environ.get("MJX_BIPED_TEST_SESSION_CACHE")
    if not folder:
        yield
        return
    leaves, tree = jax.tree_util.tree_flatten(args)
    shapes = [(jnp.shape(a), jnp.result_type(a)) for a in leaves]
    key = repr((biped.config, cfg, str(tree), shapes, small_linalg.ENABLED))
    locks = Path(folder) / "sim_programs-locks"  # XLA's cache reads only its own *-cache files there
    locks.mkdir(parents=True, exist_ok=True)  # a preset session folder may not exist yet
    with open(locks / hashlib.sha256(key.encode()).hexdigest()[:24], "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _rollout(biped, ctrls, pushes, cfg, qpos0=None):
    with _one_at_a_time(biped, cfg, ctrls, pushes, qpos0):
        return jax.block_until_ready(rollout(biped, ctrls, pushes, cfg, qpos0=qpos0))


def _real_rows(tree, n: int):
    return jax.tree_util.tree_map(lambda a: np.asarray(a)[:n], jax.device_get(tree))


def _listed(controllers) -> list[ctl.Controller]:
    if isinstance(controllers, ctl.Controller):  # a batch (leading axis) of controllers
        return [jax.tree_util.tree_map(lambda a, i=i: a[i], controllers) for i in range(controllers.K.shape[0])]
    return list(controllers)


def _batch(controllers, pushes, b: int, stages: int):
    controllers = _listed(controllers)
    n = len(controllers)
    if not 0 < n <= b:
        raise ValueError(f"1 to {b} episodes, got {n}")
    ctrls = ctl.stack([pad_stages(c, stages) for c in controllers])
    return _pad_rows(ctrls, b), _pad_rows(pushes_of(pushes, n), b)


def stand_batch(controllers, pushes=None):
    """`stand`'s arguments: (controllers, pushes) padded to `STAND_BATCH` episodes."""
    return _batch(controllers, pushes, STAND_BATCH, 1)


def stand(biped, controllers, pushes=None):
    """Metrics (numpy, one row per controller) of one-stage controllers under one push each, `STAND`
    episodes, as `STAND_BATCH` of them."""
    return _real_rows(_rollout(biped, *stand_batch(controllers, pushes), STAND)[0], len(_listed(controllers)))


def short(biped, controllers, pushes=None, cfg: EpisodeConfig = SHORT_TRACE, qpos0=None):
    """(metrics, trajectory or None), numpy, one row per controller (up to `SHORT_STAGES` stages, time
    switched), as `SHORT_BATCH` episodes; qpos0 (n, 7) defaults to the standing pose (zeros: the same
    start, bit for bit, as none given)."""
    n = len(_listed(controllers))
    ctrls, p = _batch(controllers, pushes, SHORT_BATCH, SHORT_STAGES)
    q = np.zeros((SHORT_BATCH, 7), np.float32)
    if qpos0 is not None:
        q[:n] = qpos0
    return _real_rows(_rollout(biped, ctrls, p, cfg, qpos0=jnp.asarray(q)), n)


def hand_genome() -> jnp.ndarray:
    import genomes

    doc = json.loads((ROOT / "experiments" / "hand_walker.json").read_text())
    assert doc["gene_names"] == list(genomes.get("gait").gene_names)
    return jnp.asarray(doc["genome"], jnp.float32)


def walker(steps: int = 10) -> ctl.Controller:
    """The hand-made walker: `steps` steps, then it stands; 0: it walks on (its step cycles)."""
    import genomes

    return genomes.get("gait", steps=steps).decode(hand_genome())


def walk(biped, controller: ctl.Controller, cfg: EpisodeConfig = WALK):
    """Metrics (numpy, unbatched) of one gait controller, unpushed."""
    ctrls = jax.tree_util.tree_map(lambda a: a[None], controller)
    return jax.tree_util.tree_map(lambda a: a[0], _real_rows(_rollout(biped, ctrls, pushes_of(None, 1), cfg)[0], 1))


@jax.jit
def _forward(biped, qpos, qvel):
    return mjx.forward(biped.mx, mjx.make_data(biped.mx).replace(qpos=qpos, qvel=qvel))


def forward(biped, qpos, qvel=None) -> mjx.Data:
    """MJX data at (qpos, qvel) (qvel default 0) after `mjx.forward`, from a fresh `mjx.make_data`."""
    qvel = np.zeros(7) if qvel is None else qvel
    return _forward(biped, jnp.asarray(qpos, jnp.float32), jnp.asarray(qvel, jnp.float32))
