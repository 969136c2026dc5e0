"""A logged champion judged on starts it was not tuned to: each scenario from N perturbed starts
(`sim.perturb`), in MJX and in native MuJoCo from the very same starts.

Steps are counted by the walking rule unless asked otherwise (`episode.steps = "walking"`: no hops,
held 0.3 s), so a champion's published steps face a count of their own. Per scenario and over all:
steps, distance (COM x, to the end or the fall), speed (distance / time up), the share that stands
to the end, and the fall times, each as median and range.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.log.reader import RunLog
from mjx_biped.sim import episode, native, perturb
from mjx_biped.sim.disturbance import SEED_LENGTH
from mjx_biped.tools.pushes import pushes_of
from mjx_biped.tools.replay import champion_controller, rebuild

STEP_RULES = ("walking", "logged")


def _spread(a: np.ndarray) -> dict[str, float]:
    a = np.asarray(a, np.float64)
    return {"median": float(np.median(a)), "min": float(np.min(a)), "max": float(np.max(a))}


def _summary(steps, distance, alive, fall_time, duration: float) -> dict[str, Any]:
    up = np.where(alive, duration, fall_time)
    fell = fall_time[~alive]
    return {
        "steps": _spread(steps), "distance": _spread(distance), "speed": _spread(distance / np.maximum(up, 1e-9)),
        "stands": float(np.mean(alive)), "fall_time": _spread(fell) if fell.size else None,
    }  # fmt: skip


def _tiled(a: np.ndarray, e: int, n: int) -> np.ndarray:
    return np.repeat(np.asarray(a), n, axis=0) if np.ndim(a) and np.shape(a)[0] == e else np.asarray(a)


def push_labels(pushes: Any) -> list[str]:
    """One line per scenario of (E, P) pushes: each push's impulse and start, and its length where it is
    not the seed's 1 ms ("none" where the scenario has no push)."""
    n = int(np.atleast_2d(np.asarray(pushes.force)).shape[0])
    return ["; ".join(f"{p.impulse:+.3g} N s at {p.start:.3g} s"
                      + ("" if np.isclose(p.length, SEED_LENGTH) else f" over {p.length * 1e3:.3g} ms")
                      for p in pushes_of(pushes, e)) or "none" for e in range(n)]  # fmt: skip


def report(log: RunLog, generation: int | None = None, starts: int = 32, seed: int = 0,
           noise: perturb.StartNoise | None = None, steps_rule: str = "walking",
           with_native: bool = True) -> dict[str, Any]:  # fmt: skip
    """The robustness report (JSON-able) of generation `generation`'s champion (default: the last)."""
    noise = noise or perturb.StartNoise()
    gen = log.get(generation)
    spec, biped, nm = rebuild(log)
    ctrl = champion_controller(log, gen.generation)
    cfg = dataclasses.replace(spec.objective.episode, record_every=0)
    if steps_rule == "walking":
        cfg = dataclasses.replace(cfg, steps="walking")
    qpos0, qvel0 = perturb.draw(perturb.start_pose(biped.settled_qpos, cfg.start), noise, starts, seed)
    e = int(spec.scenarios.force.shape[0])
    # scenario-major: episode e * starts + i is scenario e from start i
    pushes = jax.tree_util.tree_map(lambda a: _tiled(a, e, starts), spec.scenarios)
    ctrls = jax.tree_util.tree_map(lambda a: np.repeat(np.asarray(a)[None], e * starts, axis=0), ctrl)
    q, v = np.tile(qpos0, (e, 1)), np.tile(qvel0, (e, 1))
    out: dict[str, Any] = {
        "generation": gen.generation, "starts": starts, "seed": seed, "noise": dataclasses.asdict(noise),
        "steps_rule": cfg.steps, "start": cfg.start, "scenarios": e, "duration": cfg.duration,
        "logged_steps": [int(s) for s in gen.summary["metrics"].get("steps", [])],
        "pushes": push_labels(spec.scenarios),
    }  # fmt: skip
    with jax.default_device(jax.devices("cpu")[0]):
        m = jax.device_get(episode.rollout(biped, ctrls, pushes, cfg, jnp.asarray(q, jnp.float32),
                                           jnp.asarray(v, jnp.float32))[0])  # fmt: skip
    runs = {"mjx": (np.asarray(m.steps), np.asarray(m.distance), np.asarray(m.alive), np.asarray(m.fall_time))}
    if with_native:
        r = native.rollout(nm, spec.biped, ctrls, pushes, cfg, 0, q, v)
        runs["native"] = (r.steps, r.distance, r.alive, r.fall_time)
    for name, (steps, dist, alive, fall) in runs.items():
        per = [
            _summary(*(a[k * starts : (k + 1) * starts] for a in (steps, dist, alive, fall)), cfg.duration)
            for k in range(e)
        ]
        out[name] = {"all": _summary(steps, dist, alive, fall, cfg.duration), "per_scenario": per}
    return out


def lines(rep: dict[str, Any]) -> list[str]:
    """The report as a table: per backend a row over all scenarios, then one per scenario with its pushes
    (a report written before it held them: the scenario's number alone)."""
    s = lambda d, f="{:.3g}": f"{f.format(d['median'])} [{f.format(d['min'])}-{f.format(d['max'])}]"  # noqa: E731
    head = (f"generation {rep['generation']}: {rep['starts']} perturbed starts (seed {rep['seed']}, {rep['start']} "
            f"start, half-widths {rep['noise']}) x {rep['scenarios']} scenario(s) of {rep['duration']:g} s; "
            f"{rep['steps_rule']} steps; logged steps {rep['logged_steps'][:6]}")  # fmt: skip
    w = max(10, *(len(f"{name} s{len(rep[name]['per_scenario']) - 1}") for name in ("mjx", "native") if name in rep))
    out = [
        head,
        f"  {'':{w}} {'stands':>7}  {'steps median [range]':>22}  {'distance m':>22}  {'speed m/s':>22}"
        + ("  pushes" if rep.get("pushes") else ""),
    ]
    labels = rep.get("pushes") or []  # strings where present (the record's schema)
    for name in ("mjx", "native"):
        if name not in rep:
            continue
        per = rep[name]["per_scenario"]
        rows = [("all", rep[name]["all"], "")] + [
            (f"s{k}", p, labels[k] if k < len(labels) else "") for k, p in enumerate(per)
        ]
        for label, a, pushes in rows:
            out.append(f"  {name + ' ' + label:{w}} {a['stands']:7.0%}  {s(a['steps'], '{:.0f}'):>22}  "
                       f"{s(a['distance']):>22}  {s(a['speed']):>22}  {pushes}".rstrip())  # fmt: skip
    return out
