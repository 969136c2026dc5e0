"""Replay a logged champion from the log alone and check it against the log.

The model comes from the attached MJCF, the episode, fitness and scenarios from the
attached RunSpec, the controller from the generation's `/champion` message. On MJX on
the backend that wrote the log (the logger re-simulates on CPU) fitness, every term and
metric, the gait metrics derived from them (`gait.gait_metrics`, recomputed and compared
with the logged `/summary` gait), and every trajectory frame must be bit-identical; on another backend, or on
native MuJoCo (float64, `native.rollout`), the trajectory must agree within
`native_compare.NATIVE_TOLERANCE` over each scenario's `window` (until a fall or the feet's contacts differ;
measured on standing and walking logs in results/replay.md). On every backend the GA's own
score must reproduce (`ga_check`).
"""

from __future__ import annotations

import dataclasses
import math

import jax
import mujoco
import numpy as np

from mjx_biped.errors import BipedError, LogError
from mjx_biped.log.frames import TRAJECTORY_FIELDS, gait_dict
from mjx_biped.log.reader import RunLog
from mjx_biped.problem import evaluate
from mjx_biped.problem.champion import RunSpec
from mjx_biped.problem.reproduce import ABS_TOL, REL_TOL, reproduces, tolerance
from mjx_biped.problem.spec_io import controller_from_dict, number
from mjx_biped.provenance import bits, code_digest, differences, package_versions, recorded_bits
from mjx_biped.sim import model, native
from mjx_biped.sim.controllers import Controller
from mjx_biped.sim.episode import broadcast
from mjx_biped.tools.native_compare import NATIVE_TOLERANCE, PARTING, compare, first_parting

BACKENDS = ("mjx", "native")


@dataclasses.dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str


@dataclasses.dataclass(frozen=True)
class ReplayResult:
    generation: int
    backend: str  # mjx | native
    exact: bool  # checked bit for bit (else within NATIVE_TOLERANCE, and on MJX the same outcomes)
    why: list[str]  # why not bit for bit: the bit-deciding settings that differ from the log's
    logged: dict  # the generation's /summary
    fitness: float | None  # replayed (None on native: the metrics are MJX's)
    terms: dict[str, float]
    scenarios: list[dict]  # per scenario: alive, fall_time, steps, touchdowns, gait (MJX: {name: value})
    trajectories: list[dict[str, np.ndarray]]  # replayed, per scenario
    checks: list[Check]

    @property
    def ok(self) -> bool:
        return all(c.ok for c in self.checks)


def rebuild(log: RunLog) -> tuple[RunSpec, model.Biped, mujoco.MjModel]:
    """The run's spec, MJX biped and native model, from the log's attachments only."""
    spec = log.spec()
    try:
        return spec, model.load(spec.biped, xml=log.mjcf), model.native_model(spec.biped, xml=log.mjcf)
    except (ValueError, mujoco.FatalError) as e:
        raise LogError(f"{log.path}: the attached MJCF does not load ({e})") from None


def champion_controller(log: RunLog, generation: int) -> Controller:
    try:
        return controller_from_dict(log.get(generation).champion["controller"], "champion.controller")
    except BipedError as e:
        raise LogError(f"{log.path}: generation {generation}: {e}") from None


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and bool(np.array_equal(a, b, equal_nan=a.dtype.kind == "f"))


def _equal(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def _scenarios(alive, fall_time, steps=None, touchdowns=None, gait: dict | None = None) -> list[dict]:
    out = []
    for e in range(len(alive)):
        s = {"alive": bool(alive[e]), "fall_time": float(fall_time[e])}
        if steps is not None:
            s.update(steps=int(steps[e]), touchdowns=[int(v) for v in touchdowns[e]])
        if gait is not None:
            s["gait"] = {k: v[e] for k, v in gait.items()}
        out.append(s)
    return out


def _mjx(log: RunLog, spec, biped, ctrl, g: int, logged_traj) -> tuple:
    s = log.get(g).summary
    platform = s["backend"]
    try:
        device = jax.devices(platform)[0]
    except RuntimeError:
        device = jax.devices("cpu")[0]
    why = setting_differences(log, device)
    exact = device.platform == platform and device.device_kind == s["device"] and not why
    with jax.default_device(device):
        out = evaluate.champion_episodes(biped, ctrl, spec.scenarios, spec.objective, s["record_every"], spec.starts)
        fit, terms, m, traj = jax.device_get(out)
        gait = gait_dict(m, spec.objective.episode.duration)
    trajs = [{k: np.asarray(getattr(traj, k))[e] for k in TRAJECTORY_FIELDS} for e in range(len(logged_traj))]
    checks = []
    logged_fit = number(s["fitness"], "summary.fitness")
    if exact:
        checks.append(
            Check("fitness", _equal(float(fit), logged_fit), f"replayed {float(fit)!r}, logged {logged_fit!r}")
        )
        logged_terms = {k: number(v, f"summary.terms.{k}") for k, v in s["terms"].items()}
        bad = sorted(set(terms) ^ set(logged_terms))
        bad += [k for k, v in terms.items() if k in logged_terms and not _equal(float(v), logged_terms[k])]
        checks.append(Check("terms", not bad, f"differ: {bad}" if bad else "equal"))
        logged_m, fields = s["metrics"], type(m).__dataclass_fields__
        bad = sorted(set(logged_m) - set(fields))  # a logged metric this code no longer has
        bad += [k for k in fields if k in logged_m and not _same(getattr(m, k), _metric(logged_m[k], getattr(m, k)))]
        newer = sorted(set(fields) - set(logged_m))  # metrics added after the log was written: nothing to compare
        note = f"; not in the log (written before them): {newer}" if newer else ""
        checks.append(Check("metrics", not bad, (f"differ: {bad}" if bad else "equal") + note))
        checks.append(_gait_check(gait, s.get("gait")))
        bad = [f"s{e}.{k}" for e, (a, b) in enumerate(zip(trajs, logged_traj, strict=True)) for k in TRAJECTORY_FIELDS
               if not _same(a[k], b[k])]  # fmt: skip
        checks.append(Check("trajectory", not bad, f"differ: {bad[:6]}" if bad else "bit-identical"))
    else:  # another setting rounds otherwise: the same outcomes, and close numbers
        checks.append(_fitness_close(float(fit), logged_fit))
        checks.append(_outcomes(s["metrics"], np.asarray(m.alive), np.asarray(m.fall_time), np.asarray(m.steps)))
        checks += _close(trajs, logged_traj, np.asarray(m.alive), np.asarray(m.fall_time), log, g)
    scen = _scenarios(np.asarray(m.alive), np.asarray(m.fall_time), np.asarray(m.steps), np.asarray(m.touchdowns), gait)
    return exact, why, float(fit), {k: float(v) for k, v in terms.items()}, scen, trajs, checks


def setting_differences(log: RunLog, device) -> list[str]:
    """The bit-deciding settings (`provenance.bits`) under which replaying on `device` differs from
    what wrote the log; a log written before they were recorded differs in all."""
    logged = recorded_bits(log.metadata)
    if not logged:
        return ["the log records no bit-deciding setting (written before mjx-biped recorded them)"]
    return differences(logged, bits(device))


def _fitness_close(replayed: float, logged: float) -> Check:
    ok = reproduces(logged, replayed)
    return Check("fitness", ok, f"replayed {replayed!r}, logged {logged!r} (tolerance {tolerance(logged):.3g}: "
                 f"max({REL_TOL:g} |logged|, {ABS_TOL:g}))")  # fmt: skip


def _outcomes(logged_m: dict, alive: np.ndarray, fall_time: np.ndarray, steps: np.ndarray) -> Check:
    """Every scenario's outcome as logged: stood or fell (within NATIVE_TOLERANCE's fall time), steps."""
    la = np.array([bool(v) for v in logged_m["alive"]])
    lf = np.array([number(v, "summary.metrics.fall_time") for v in logged_m["fall_time"]])
    ls = np.asarray(_numbers(logged_m["steps"]), np.int64) if "steps" in logged_m else steps
    bad = [f"s{e}: {_outcome(la[e], lf[e], ls[e])} logged, {_outcome(alive[e], fall_time[e], steps[e])} replayed"
           for e in range(len(la))
           if la[e] != alive[e] or ls[e] != steps[e]
           or (not la[e] and abs(lf[e] - fall_time[e]) > NATIVE_TOLERANCE["fall_time"])]  # fmt: skip
    detail = f"{len(la)} scenario(s): stood or fell (fall time within {NATIVE_TOLERANCE['fall_time']} s), steps"
    return Check("outcomes", not bad, f"differ: {'; '.join(bad[:4])}" if bad else f"the same in {detail}")


def _outcome(alive, fall_time, steps) -> str:
    return f"{'stands' if alive else f'falls at {float(fall_time):.3f} s'}, {int(steps)} steps"


def _gait_check(gait: dict[str, list[float]], logged) -> Check:
    """The replayed gait metrics against the logged ones, bit for bit (float32 values in JSON)."""
    if logged is None:  # a log written before gait metrics: they derive from the metrics checked above
        return Check("gait", True, "not in the log (written before them)")
    bad = sorted(set(gait) ^ set(logged))
    bad += [k for k, v in gait.items() if k in logged and not _same(np.float32(v), np.asarray(logged[k], np.float32))]
    return Check("gait", not bad, f"differ: {bad}" if bad else "equal")


def _metric(value, like) -> np.ndarray:
    """A logged metrics field (JSON lists) as an array of the replayed field's dtype."""
    like = np.asarray(like)
    try:
        a = np.asarray(_numbers(value), dtype=np.float64)
        return a.astype(like.dtype) if a.shape == like.shape else a
    except (TypeError, ValueError):
        return np.zeros(0)


def _numbers(v):
    if isinstance(v, list):
        return [_numbers(x) for x in v]
    return {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}.get(v, v) if isinstance(v, str) else v


def _close(trajs, logged_traj, alive, fall_time, log: RunLog, g: int) -> list[Check]:
    s = log.get(g).summary
    logged_alive = np.array([bool(v) for v in s["metrics"]["alive"]])
    logged_fall = np.array([number(v, "summary.metrics.fall_time") for v in s["metrics"]["fall_time"]])
    return [Check(*c) for c in compare(trajs, logged_traj, alive, fall_time, logged_alive, logged_fall)]


def _native(log: RunLog, spec, nm, ctrl, g: int, logged_traj) -> tuple:
    s = log.get(g).summary
    k = s["record_every"]
    # every step from t = 0 (the log's frames are every k-th of them)
    cfg = dataclasses.replace(spec.objective.episode, record_every=1)
    pushes, q = evaluate.with_starts(spec.scenarios, spec.starts)
    ctrls, pushes = broadcast(ctrl, pushes)
    q = (None, None) if q is None else tuple(np.asarray(a, np.float64) for a in q)
    r = native.rollout(nm, spec.biped, ctrls, pushes, cfg, 1, *q)
    if r.qpos is None or r.qpos[:, ::k].shape[1] != logged_traj[0]["qpos"].shape[0]:
        raise LogError(f"{log.path}: native replay recorded a different number of frames than the log")
    trajs = []
    for e in range(len(logged_traj)):
        t = r.time[::k]
        fell_at = r.fall_time[e] if not r.alive[e] else math.inf
        alive = t < fell_at  # the native peer records no per-frame alive flag
        trajs.append({"time": t, "qpos": r.qpos[e, ::k], "qvel": r.qvel[e, ::k], "torque": r.torque[e, ::k],
                      "contacts": r.contacts[e, ::k], "alive": alive})  # fmt: skip
    checks = _close(trajs, logged_traj, r.alive, r.fall_time, log, g)
    checks.append(_parting(log, spec, nm, ctrl, r))
    return False, ["native MuJoCo (float64)"], None, {}, _scenarios(r.alive, r.fall_time), trajs, checks


def _parting(log: RunLog, spec, nm, ctrl, r) -> Check:
    """Where MJX (re-simulated on the CPU, every step) and native first part by more than 1 mm, per
    scenario, from t = 0: a report, not a pass/fail (the window checks above judge the agreement)."""
    biped = model.load(spec.biped, xml=log.mjcf)
    with jax.default_device(jax.devices("cpu")[0]):
        out = evaluate.champion_episodes(biped, ctrl, spec.scenarios, spec.objective, 1, spec.starts)
        _, _, m, traj = jax.device_get(out)
    dt = float(spec.biped.timestep)
    parts = []
    for e in range(r.qpos.shape[0]):
        f, worst = first_parting(nm, np.asarray(traj.qpos[e], np.float64), r.qpos[e])
        parts.append((math.inf if f is None else f * dt, e, worst))
    first = min(parts)
    where = "never" if first[0] == math.inf else f"at {first[0]:.3f} s in s{first[1]}"
    each = ", ".join("-" if t == math.inf else f"{t:.3f}" for t, _, _ in parts[:8]) + (" ..." if len(parts) > 8 else "")
    return Check("parting", True, f"MJX and native first part by more than {PARTING * 1e3:g} mm (any body point, "
                 f"every step from t = 0): {where}; per scenario (s): {each}")  # fmt: skip


def ga_check(log: RunLog, g: int, replayed: float | None, allow_not_reproducing: bool = False) -> Check:
    """The GA's own score of the champion (`/champion`) against its replayed fitness (on native, which
    gives none, the logged re-simulation), by `mjx_biped.problem.reproduce`'s rule. A champion the run flagged as
    not reproducing fails unless `allow_not_reproducing`; a flag the numbers contradict always fails."""
    gen = log.get(g)
    ga = number(gen.champion["fitness"], "champion.fitness")
    resim = number(gen.summary["fitness"], "summary.fitness") if replayed is None else replayed
    ok, flagged_ok = reproduces(ga, resim), bool(gen.champion.get("reproduces", logged_reproduces(gen.summary)))
    what = "replayed" if replayed is not None else "logged re-simulation"
    detail = (f"generation {g}: GA score {ga!r}, {what} {resim!r} (tolerance {tolerance(ga):.3g}: "
              f"max({REL_TOL:g} |GA|, {ABS_TOL:g}))")  # fmt: skip
    if log.spec().fresh_starts:
        return Check("GA score", True, f"generation {g}: GA score {ga!r} on that generation's fresh starts, "
                     f"{what} {resim!r} on the run's evaluation starts: not comparable")  # fmt: skip
    if ok != flagged_ok:
        return Check("GA score", False, f"{detail}: {'reproduces' if ok else 'does not reproduce'}, but the log "
                     f"says it {'does' if flagged_ok else 'does not'}")  # fmt: skip
    if ok:
        return Check("GA score", True, f"{detail}: reproduces")
    if allow_not_reproducing:
        return Check("GA score", True, f"{detail}: does not reproduce, as flagged at run time "
                     "(accepted: --allow-not-reproducing)")  # fmt: skip
    return Check("GA score", False, f"{detail}: does not reproduce (flagged at run time; its result is the "
                 "re-simulation; --allow-not-reproducing accepts it)")  # fmt: skip


def replay(
    log: RunLog, generation: int | None = None, backend: str = "mjx", allow_not_reproducing: bool = False
) -> ReplayResult:
    """Re-simulate generation `generation` (default: the last complete one) and check it, the GA's
    score included (`ga_check`)."""
    if backend not in BACKENDS:
        raise LogError(f"--backend: {backend!r}; valid: {', '.join(BACKENDS)}")
    gen = log.get(generation)
    g = gen.generation
    spec, biped, nm = rebuild(log)
    ctrl = champion_controller(log, g)
    logged_traj = log.trajectories(g)
    if len(logged_traj) != spec.episodes:
        raise LogError(f"{log.path}: generation {g} logs {len(logged_traj)} episodes, the spec has "
                       f"{spec.episodes} (scenarios x starts)")  # fmt: skip
    run = _mjx if backend == "mjx" else _native
    exact, why, fit, terms, scen, trajs, checks = run(
        log, spec, biped if backend == "mjx" else nm, ctrl, g, logged_traj
    )
    checks.append(ga_check(log, g, fit, allow_not_reproducing))
    return ReplayResult(g, backend, exact, why, gen.summary, fit, terms, scen, trajs, checks)


def version_notes(log: RunLog) -> list[str]:
    """What differs from the code that wrote the log (then bit-identity may not hold)."""
    now = package_versions()
    notes = [f"log written with {k} {log.metadata[k]}, replaying with {v}" for k, v in now.items()
             if k in log.metadata and log.metadata[k] != v and k != "mjx-biped"]  # fmt: skip
    written = log.metadata.get("code_sha256")
    try:
        module = type(log.spec().objective.fitness).__module__
    except LogError:
        return notes
    if written and written != code_digest(module):
        notes.append(f"the simulation or fitness code changed since the log was written (code_sha256 {written}, "
                     f"now {code_digest(module)})")  # fmt: skip
    return notes


def logged_reproduces(summary: dict) -> bool:
    """Whether a generation's re-simulation reproduced the GA's score (as logged, or as
    `mjx_biped.problem.reproduce` judges the logged numbers in a log written before the check)."""
    if "reproduces" in summary:
        return bool(summary["reproduces"])
    ga, resim = number(summary["ga_fitness"], "summary.ga_fitness"), number(summary["fitness"], "summary.fitness")
    return reproduces(ga, resim)
