"""Walking steps (`episode.steps = "walking"`): the other foot stays on the ground through the swing
(a hop is no step), and the body is still up `step_hold` after the landing (a step during a fall is
no step); flight time is a metric of its own. The same counts in MJX and native MuJoCo.

The MJX flipper episode is a program of its own, not one of tests/sim_programs.py's: the flipper's model
(ankles off, the experiments' 1/4 solver) and its walking-steps episode are in no other test, and either
makes another program (tests/test_robustness.py's flipper, another log, runs 5 s episodes without a
trajectory from perturbed starts: no program in common either)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.log.reader import read_log
from mjx_biped.sim import episode, feet, native, step_hold
from mjx_biped.tools.replay import champion_controller, rebuild

ROOT = Path(__file__).resolve().parents[1]
FLIPPER = ROOT / "results" / "study" / "eval" / "flipper" / "champions.mcap"  # 2 seed "steps", then falls


def _count(contacts: np.ndarray, xs: np.ndarray, stance: bool, xp=np) -> int:
    """Steps `feet.events` counts over a contact sequence (T, 2) with foot positions (T, 2), on numpy
    (native's path) or jax (MJX's, jitted)."""
    events = feet.events if xp is np else jax.jit(feet.events, static_argnums=(4, 5, 6))
    fs = feet.initial(xp.asarray(xs[0][None]))
    prev, steps = xp.asarray(contacts[0][None]), 0
    for c, x in zip(contacts[1:], xs[1:], strict=True):
        _, stepped, fs = events(fs, prev, xp.asarray(c[None]), xp.asarray(x[None]), 20, 0.05, stance)
        steps += int(stepped.sum())
        prev = xp.asarray(c[None])
    return steps


def _gait(flight: int) -> tuple[np.ndarray, np.ndarray]:
    """Left stands, right swings 0.3 m ahead in 100 steps and lands; the left lifts for `flight`
    steps in the middle of the swing (0: a walk)."""
    contacts = np.ones((120, 2), bool)
    contacts[10:110, 1] = False
    contacts[50 : 50 + flight, 0] = False
    xs = np.zeros((120, 2))
    xs[:, 1] = np.clip((np.arange(120) - 10) * 0.003, 0.0, 0.3)
    return contacts, xs


def test_a_hop_is_a_seed_step_but_no_walking_step():
    walk, hop, skip = _gait(0), _gait(30), _gait(10)  # skip: both feet off 10 ms, under min_air_time
    for xp in (np, jnp):
        assert _count(*walk, stance=False, xp=xp) == _count(*walk, stance=True, xp=xp) == 1
        assert _count(*hop, stance=False, xp=xp) == 1 and _count(*hop, stance=True, xp=xp) == 0
        assert _count(*skip, stance=True, xp=xp) == 1  # contact chatter shorter than a flight breaks nothing


def test_a_landing_counts_only_once_held_or_at_the_end():
    """Landings at steps 100 and 500; a fall at step 550 (hold 300): the first is held at 400, the
    second never is. Alive to the end at 550: both count, the second by the flush."""

    def run(fall: bool):
        def body(p, n):
            live = ~fall | (n <= 550)
            p, held = step_hold.update(p, n, live, (n == 100) | (n == 500), n * 1e-3, jnp.float32(0.4), 300)
            return p, held.count

        p, counts = jax.lax.scan(body, step_hold.initial(), jnp.arange(551, dtype=jnp.int32))
        return int(counts.sum()), int(step_hold.flush(p, jnp.bool_(not fall)).count), np.nonzero(counts)[0]

    held, flushed, when = run(fall=True)
    assert (held, flushed) == (1, 0) and when.tolist() == [400]
    held, flushed, _ = run(fall=False)
    assert (held, flushed) == (1, 1)


def test_the_flipper_hops_one_of_its_two_steps_and_falls_during_the_other():
    """The study's flipper (native MuJoCo): 2 seed-rule steps before its fall at 0.81 s, one of them
    landing from a flight of both feet: 1 walking step, and none if a step must survive the 0.8 s the
    flipper has left after its landing."""
    log = read_log(FLIPPER)
    spec, _, nm = rebuild(log)
    ctrl = jax.tree_util.tree_map(lambda a: a[None], champion_controller(log, max(log.generations)))
    push = jax.tree_util.tree_map(lambda a: a[:1], spec.scenarios)
    base = dataclasses.replace(spec.objective.episode, duration=1.0, record_every=0)
    walking = dataclasses.replace(base, steps="walking")
    steps = lambda cfg: int(native.rollout(nm, spec.biped, ctrl, push, cfg, nthread=1).steps[0])  # noqa: E731
    assert steps(base) == 2 and steps(walking) == 1
    assert steps(dataclasses.replace(walking, step_hold=0.8)) == 0


def test_mjx_flight_time_is_the_time_with_both_feet_off_the_ground():
    """The flipper in MJX (chaotic: its outcome moves with the program's rounding, so only what the
    trajectory itself shows is asserted): its flight time is its steps with both feet off the ground."""
    log = read_log(FLIPPER)
    spec, biped, _ = rebuild(log)
    ctrl = jax.tree_util.tree_map(lambda a: a[None], champion_controller(log, max(log.generations)))
    push = jax.tree_util.tree_map(lambda a: a[:1], spec.scenarios)
    cfg = dataclasses.replace(spec.objective.episode, duration=1.0, record_every=1, steps="walking")
    m, traj = episode.rollout(biped, ctrl, push, cfg)
    contacts, alive = np.asarray(traj.contacts[0]), np.asarray(traj.alive[0])
    # frame f holds the contacts that step f acted on
    both_off = ~contacts[:-1].any(axis=1) & alive[:-1]
    np.testing.assert_allclose(float(m.flight_time[0]), both_off.sum() * spec.biped.timestep, atol=1e-5)
    assert 0.0 < float(m.flight_time[0]) < float(m.time_alive[0])
