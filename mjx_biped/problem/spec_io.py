"""RunSpec, BipedConfig, EpisodeConfig, Push and Controller as strict JSON, and back.

Logs hold these as data: decoding checks every key, type and shape and raises a
ConfigError naming the field (`spec.biped.timestep: ...`); nothing is evaluated.
Non-finite floats (a controller's `duration = inf`, a diverged fitness) are written as
the strings "inf", "-inf", "nan", so every document is standard JSON (log messages are
written as `wire` maps them: numbers, with a `non_finite` list). float32 values
go through float64 exactly, so a decoded controller is bit-identical to the logged one.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from fitness import base as fitness_base
from mjx_biped.errors import BipedError, ConfigError
from mjx_biped.problem.champion import RunSpec
from mjx_biped.problem.evaluate import Objective
from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import disturbance
from mjx_biped.sim.controllers import Controller
from mjx_biped.sim.disturbance import Push
from mjx_biped.sim.episode import EpisodeConfig
from mjx_biped.sim.model import BipedConfig
from mjx_biped.sim.perturb import Starts

SPEC_FORMAT = "mjx-biped/run-spec/1"
_NON_FINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}
# Fields that logs written before them lack, with the values that reproduce how those logs
# were simulated: unlimited motors, contact from foot height, no flight or hip-height falls.
# (A missing `ankle` is the default "fixed", which an old `ankle_limited = false` turns "off".)
LEGACY_DEFAULTS: dict[type, dict[str, Any]] = {
    BipedConfig: {"motor_limit": math.inf, "contact": "height", "joint_ranges": False},
    EpisodeConfig: {
        "max_flight_time": math.inf,
        "max_hip_height": math.inf,
        "start": "exact",
        "link_fall": False,
        "steps": "seed",
    },
}


# ---- encoding ----


def jsonable(x: Any) -> Any:
    """Plain JSON values from numpy/jax arrays, scalars, tuples and dicts (non-finite -> str)."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        f = float(x)
        return f if math.isfinite(f) else ("nan" if f != f else ("inf" if f > 0 else "-inf"))
    if isinstance(x, str) or x is None:
        return x
    if hasattr(x, "__array__"):
        return jsonable(np.asarray(x).tolist())
    raise ConfigError(f"cannot write {type(x).__name__} to JSON")


def dumps(x: Any) -> str:
    """Compact, strict JSON (no NaN/Infinity tokens)."""
    return json.dumps(jsonable(x), separators=(",", ":"), allow_nan=False)


def _dataclass(cfg: Any) -> dict:
    return {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)}


def controller_to_dict(c: Controller) -> dict:
    arrays = {k: np.asarray(getattr(c, k), np.float32) for k in ("K", "target", "bias", "duration", "ramp")}
    d = {"switch": c.switch, "loop_to": int(c.loop_to), "switch_foot": list(c.switch_foot), **arrays}
    if c.triggered:  # only then: every other controller's JSON is as before
        d.update(successor=list(c.successor), trigger_up=list(c.trigger_up), trigger_down=list(c.trigger_down),
                 trigger=np.asarray(c.trigger, np.float32))  # the wire form's order (the writer compares)  # fmt: skip
    return d


def push_to_dict(p: Push) -> dict:
    return {k: np.asarray(getattr(p, k), np.float32) for k in ("force", "start", "length")}


def objective_to_dict(o: Objective) -> dict:
    return {
        "episode": _dataclass(o.episode),
        "fitness": {"name": o.fitness.name, "weights": dict(o.fitness.weights)},
        "aggregate": o.aggregate,
    }


def spec_to_dict(spec: RunSpec) -> dict:
    return {
        "format": SPEC_FORMAT,
        "name": spec.name,
        "seed": int(spec.seed),
        "biped": _dataclass(spec.biped),
        "objective": objective_to_dict(spec.objective),
        "scenarios": push_to_dict(spec.scenarios),
        "encoder": spec.encoder,
        "encoder_options": dict(spec.encoder_options),
        "gene_names": list(spec.gene_names),
        **({} if spec.starts is None else {"starts": starts_to_dict(spec.starts)}),
    }


def starts_to_dict(s: Starts) -> dict:
    return {"draws": s.draws, **{k: np.asarray(getattr(s, k), np.float32) for k in ("qpos", "qvel")}}


# ---- decoding: every reader names the field it rejects ----


def _err(path: str, what: str, got: Any) -> ConfigError:
    text = repr(got)
    return ConfigError(f"{path}: {what}, got {text[:80] + '...' if len(text) > 80 else text}")


def obj(value: Any, path: str, keys: tuple[str, ...] | None = None) -> dict:
    """A JSON object; with `keys`, exactly those keys (unknown or missing ones are errors)."""
    if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
        raise _err(path, "expected an object", value)
    if keys is not None:
        unknown = sorted(set(value) - set(keys))
        missing = [k for k in keys if k not in value]
        if unknown:
            raise ConfigError(f"{path}: unknown field(s) {unknown}; valid: {', '.join(keys)}")
        if missing:
            raise ConfigError(f"{path}: missing field(s) {missing}")
    return value


def number(value: Any, path: str, finite: bool = False) -> float:
    if isinstance(value, str) and value in _NON_FINITE and not finite:
        return _NON_FINITE[value]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _err(path, "expected a number", value)
    f = float(value)
    if finite and not math.isfinite(f):
        raise _err(path, "expected a finite number", value)
    return f


def integer(value: Any, path: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _err(path, "expected an integer", value)
    return value


def string(value: Any, path: str) -> str:
    if not isinstance(value, str):
        raise _err(path, "expected a string", value)
    return value


def boolean(value: Any, path: str) -> bool:
    if not isinstance(value, bool):
        raise _err(path, "expected true or false", value)
    return value


def array(value: Any, path: str, ndim: int) -> np.ndarray:
    """A rectangular nested list of numbers with `ndim` dimensions, as float64."""

    def walk(v: Any, depth: int, where: str) -> list:
        if depth == ndim:
            return number(v, where)
        if not isinstance(v, list):
            raise _err(where, f"expected a {ndim - depth}-d list of numbers", v)
        return [walk(x, depth + 1, f"{where}[{i}]") for i, x in enumerate(v)]

    nested = walk(value, 0, path)
    try:
        a = np.array(nested, dtype=np.float64)
    except ValueError:
        raise _err(path, "expected a rectangular array", value) from None
    if a.ndim != ndim:
        raise _err(path, f"expected a rectangular {ndim}-d array", value)
    return a


def _shape(a: np.ndarray, path: str, shape: tuple) -> None:
    if a.shape != shape:
        raise ConfigError(f"{path}: expected shape {shape}, got {a.shape}")


def dataclass_from_dict(cls: type, value: Any, path: str) -> Any:
    """A frozen config dataclass from an object of its fields (types from the defaults).

    A field the object lacks takes its `LEGACY_DEFAULTS` value (an old log), else the default."""
    fields = {f.name: f.default for f in dataclasses.fields(cls)}
    d = obj(value, path)
    unknown = sorted(set(d) - set(fields))
    if unknown:
        raise ConfigError(f"{path}: unknown field(s) {unknown}; valid: {', '.join(fields)}")
    kw = {k: v for k, v in LEGACY_DEFAULTS.get(cls, {}).items() if k not in d}
    for name, v in d.items():
        default, where = fields[name], f"{path}.{name}"
        if isinstance(default, bool):
            kw[name] = boolean(v, where)
        elif isinstance(default, int):
            kw[name] = integer(v, where)
        elif isinstance(default, float):
            kw[name] = number(v, where)
        else:
            kw[name] = string(v, where)
    try:
        return cls(**kw)
    except BipedError as e:
        raise ConfigError(f"{path}: {e}") from None


def controller_from_dict(value: Any, path: str = "controller") -> Controller:
    d = {"switch_foot": [], **obj(value, path)}  # logs before switch_foot: either foot everywhere
    triggered = "trigger_up" in d
    obj(d, path, ("switch", "loop_to", "switch_foot", "K", "target", "bias", "duration", "ramp")
        + (("trigger", *ctl.SWITCH_TABLES) if triggered else ()))  # fmt: skip
    K = array(d["K"], f"{path}.K", 3)
    n = K.shape[0]
    if n < 1:
        raise ConfigError(f"{path}.K: needs at least one stage")
    _shape(K, f"{path}.K", (n, ctl.NJ, ctl.NX))
    target, bias = array(d["target"], f"{path}.target", 2), array(d["bias"], f"{path}.bias", 2)
    _shape(target, f"{path}.target", (n, ctl.NX))
    _shape(bias, f"{path}.bias", (n, ctl.NJ))
    duration, ramp = array(d["duration"], f"{path}.duration", 1), array(d["ramp"], f"{path}.ramp", 1)
    _shape(duration, f"{path}.duration", (n,))
    _shape(ramp, f"{path}.ramp", (n,))
    switch, loop_to = string(d["switch"], f"{path}.switch"), integer(d["loop_to"], f"{path}.loop_to")
    if not isinstance(d["switch_foot"], list):
        raise _err(f"{path}.switch_foot", "expected an array", d["switch_foot"])
    feet = tuple(integer(f, f"{path}.switch_foot[{i}]") for i, f in enumerate(d["switch_foot"]))
    if len(feet) not in (0, n) or not all(f in (-1, 0, 1) for f in feet):
        raise _err(f"{path}.switch_foot", f"expected [] or {n} of -1, 0, 1", d["switch_foot"])
    if triggered:  # read here: a bad one is named by its own path, once
        ints = {k: _ints(d[k], f"{path}.{k}") for k in ctl.SWITCH_TABLES}
        trigger = array(d["trigger"], f"{path}.trigger", 2)
    try:
        stages = [ctl.linear(K[i], target[i], bias[i]) for i in range(n)]
        c = ctl.staged(stages, duration, ramp, switch, loop_to).replace(switch_foot=feet)
        if triggered:
            c = ctl.with_triggers(c, trigger, ints["trigger_up"], ints["trigger_down"], ints["successor"])
        return c
    except BipedError as e:
        raise ConfigError(f"{path}: {e}") from None


def _ints(value: Any, path: str) -> tuple[int, ...]:
    if not isinstance(value, list):
        raise _err(path, "expected an array", value)
    return tuple(integer(v, f"{path}[{i}]") for i, v in enumerate(value))


def push_from_dict(value: Any, path: str = "scenarios") -> Push:
    d = obj(value, path, ("force", "start", "length"))
    a = {k: array(d[k], f"{path}.{k}", 2) for k in ("force", "start", "length")}
    shape = a["force"].shape
    if shape[0] < 1 or shape[1] < 1:
        raise ConfigError(f"{path}.force: expected shape (E, P) with E, P >= 1, got {shape}")
    for k in ("start", "length"):
        _shape(a[k], f"{path}.{k}", shape)
    try:
        return disturbance.push(a["force"], a["start"], a["length"])
    except BipedError as e:
        raise ConfigError(f"{path}: {e}") from None


def objective_from_dict(value: Any, path: str = "objective") -> Objective:
    d = obj(value, path, ("episode", "fitness", "aggregate"))
    episode = dataclass_from_dict(EpisodeConfig, d["episode"], f"{path}.episode")
    f = obj(d["fitness"], f"{path}.fitness", ("name", "weights"))
    name = string(f["name"], f"{path}.fitness.name")
    w = obj(f["weights"], f"{path}.fitness.weights")
    weights = {k: number(v, f"{path}.fitness.weights.{k}", finite=True) for k, v in w.items()}
    try:
        fitness = fitness_base.get(name, weights)
        return Objective(episode, fitness, string(d["aggregate"], f"{path}.aggregate"))
    except BipedError as e:
        raise ConfigError(f"{path}: {e}") from None


def starts_from_dict(value: Any, path: str = "starts") -> Starts:
    d = obj(value, path, ("draws", "qpos", "qvel"))
    draws = string(d["draws"], f"{path}.draws")
    if draws not in ("run", "generation"):
        raise _err(f"{path}.draws", "expected 'run' or 'generation'", draws)
    q = array(d["qpos"], f"{path}.qpos", 2)
    if q.shape[0] < 1 or q.shape[1] != 7:
        raise ConfigError(f"{path}.qpos: expected shape (K, 7) with K >= 1, got {q.shape}")
    v = array(d["qvel"], f"{path}.qvel", 2)
    _shape(v, f"{path}.qvel", q.shape)
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        raise ConfigError(f"{path}: every start must be finite")
    return Starts(np.asarray(q, np.float32), np.asarray(v, np.float32), draws)


def spec_from_dict(value: Any, path: str = "spec") -> RunSpec:
    keys = ("format", "name", "seed", "biped", "objective", "scenarios", "encoder", "encoder_options", "gene_names")
    d = obj(value, path)
    starts = d.get("starts")  # a spec written before perturbed starts has none
    d = obj({k: v for k, v in d.items() if k != "starts"}, path, keys)
    if d["format"] != SPEC_FORMAT:
        raise _err(f"{path}.format", f"expected {SPEC_FORMAT!r}", d["format"])
    genes = d["gene_names"]
    if not isinstance(genes, list):
        raise _err(f"{path}.gene_names", "expected a list of strings", genes)
    return RunSpec(
        name=string(d["name"], f"{path}.name"),
        seed=integer(d["seed"], f"{path}.seed"),
        biped=dataclass_from_dict(BipedConfig, d["biped"], f"{path}.biped"),
        objective=objective_from_dict(d["objective"], f"{path}.objective"),
        scenarios=push_from_dict(d["scenarios"], f"{path}.scenarios"),
        encoder=string(d["encoder"], f"{path}.encoder"),
        encoder_options=obj(d["encoder_options"], f"{path}.encoder_options"),
        gene_names=tuple(string(g, f"{path}.gene_names[{i}]") for i, g in enumerate(genes)),
        starts=None if starts is None else starts_from_dict(starts, f"{path}.starts"),
    )


def loads(text: str | bytes, what: str) -> Any:
    """Parse strict JSON (NaN/Infinity tokens rejected); errors name `what`."""

    def reject(token: str) -> None:
        raise ValueError(f"non-standard token {token}")

    try:
        return json.loads(text, parse_constant=reject)
    except (ValueError, RecursionError) as e:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        raise ConfigError(f"{what}: not valid JSON ({e})") from None
