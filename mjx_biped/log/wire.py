"""Our messages as written (format `layout.FORMAT`) and back: single-typed, no nested arrays.

The writer builds, and the reader returns, messages in their logical form: non-finite
floats as the strings "inf", "-inf", "nan" (as `spec_io.jsonable` writes them), a
controller as `resim.controller_json` makes it (K (S, NJ, NX), target, bias as nested
lists), metrics as nested per-scenario lists. On the wire, which viewers must parse:

- every number is a JSON number; a non-finite one is written as 0 and listed in the
  message's `non_finite` array as {pointer: its RFC 6901 JSON Pointer, value: "inf" |
  "-inf" | "nan"}; decoding puts the string back, so the values are exactly the same;
- `controller.stages[s]` = {K (flat, row-major, shape `controller.K_shape`), target, bias,
  duration, ramp} instead of per-field stacks;
- `metrics.<field>` = {type: boolean | integer | number, shape, values (flat, row-major)}.

Only /champion, /fitness and /summary change; other topics are written as built.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mjx_biped.errors import LogError
from mjx_biped.log import layout
from mjx_biped.sim.controllers import SWITCH_TABLES

NON_FINITE = "non_finite"
_STRINGS = ("inf", "-inf", "nan")
_CHANGED = (layout.SCHEMAS[layout.CHAMPION], layout.SCHEMAS[layout.FITNESS], layout.SCHEMAS[layout.SUMMARY])
_STAGE = ("K", "target", "bias", "duration", "ramp")


def _escape(key: str) -> str:
    return key.replace("~", "~0").replace("/", "~1")


def _non_finite(value: Any) -> str | None:
    """The logical non-finite string of `value`, if it is one (a string or a float)."""
    if isinstance(value, str) and value in _STRINGS:
        return value
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if value != value else ("inf" if value > 0 else "-inf")
    return None


def _finite(value: Any, schema: dict, pointer: str, found: list[dict]) -> Any:
    """`value` with every non-finite number where `schema` says number replaced by 0 (noted)."""
    t = schema.get("type")
    if t == "number":
        nf = _non_finite(value)
        if nf is not None:
            found.append({"pointer": pointer, "value": nf})
            return 0
        return value
    if t == "object" and isinstance(value, dict):
        props, extra = schema.get("properties", {}), schema.get("additionalProperties")
        out = {}
        for k, v in value.items():
            sub = props.get(k, extra if isinstance(extra, dict) else {})
            out[k] = _finite(v, sub, f"{pointer}/{_escape(k)}", found)
        return out
    if t == "array" and isinstance(value, list):
        item = schema.get("items", {})
        return [_finite(v, item, f"{pointer}/{i}", found) for i, v in enumerate(value)]
    return value


def _metric_out(value: Any) -> dict:
    a = np.asarray(value, dtype=object)
    flat = a.reshape(-1).tolist()
    kind = "boolean" if flat and all(isinstance(v, bool) for v in flat) else "number"
    if kind == "number" and all(isinstance(v, int) and not isinstance(v, bool) for v in flat) and flat:
        kind = "integer"
    return {"type": kind, "shape": list(a.shape), "values": [int(v) if kind == "boolean" else v for v in flat]}


def _controller_out(c: dict) -> dict:
    K = np.asarray(c["K"], dtype=object)
    stages = [{"K": K[s].reshape(-1).tolist(), "target": c["target"][s], "bias": c["bias"][s],
               "duration": c["duration"][s], "ramp": c["ramp"][s]} for s in range(K.shape[0])]  # fmt: skip
    out = {"switch": c["switch"], "loop_to": c["loop_to"], "switch_foot": c["switch_foot"]}
    if "trigger" in c:  # only a triggered controller has them: other logs are as before
        out.update({k: c[k] for k in SWITCH_TABLES})
        for s, w in zip(stages, c["trigger"], strict=True):
            s["trigger"] = w
    return {**out, "K_shape": list(K.shape[1:]), "stages": stages}


def encode(schema_name: str, msg: dict) -> dict:
    """The wire form of a logical message of schema `schema_name` (a new dict)."""
    if schema_name not in _CHANGED:
        return msg
    out = dict(msg)
    if "controller" in out:
        out["controller"] = _controller_out(out["controller"])
    if "metrics" in out:
        out["metrics"] = {k: _metric_out(v) for k, v in out["metrics"].items()}
    found: list[dict] = []
    out = _finite(out, layout.schema(schema_name), "", found)
    out[NON_FINITE] = found
    return out


# ---- decoding (of schema-checked wire messages) ----


def _restore(msg: dict, entries: list[dict], where: str) -> None:
    for e in entries:
        parts = [p.replace("~1", "/").replace("~0", "~") for p in e["pointer"].split("/")[1:]]
        node: Any = msg
        try:
            for p in parts[:-1]:
                node = node[int(p)] if isinstance(node, list) else node[p]
            last = int(parts[-1]) if isinstance(node, list) else parts[-1]
            ok = not isinstance(node[last], bool) and node[last] == 0
        except (LookupError, ValueError, TypeError):
            ok = False
        if not ok or not parts:
            raise LogError(f"{where}: non_finite pointer {e['pointer']!r} is not a 0 placeholder in the message")
        node[last] = e["value"]


def _nested(values: list, shape: list[int], where: str) -> Any:
    if math.prod(shape) != len(values):
        raise LogError(f"{where}: {len(values)} values, not shape {shape}")
    return np.array(values, dtype=object).reshape(shape).tolist() if shape else values[0]


def _metric_in(m: dict, where: str) -> Any:
    values = m["values"]
    if m["type"] == "boolean":
        if any(v not in (0, 1) for v in values):
            raise LogError(f"{where}: boolean values must be 0 or 1")
        values = [bool(v) for v in values]
    elif m["type"] == "integer" and not all(isinstance(v, int) for v in values):
        raise LogError(f"{where}: integer values expected")
    return _nested(values, m["shape"], where)


def _controller_in(c: dict, where: str) -> dict:
    rows = c["K_shape"]
    K = [_nested(s["K"], rows, f"{where}.stages[{i}].K") for i, s in enumerate(c["stages"])]
    out = {"switch": c["switch"], "loop_to": c["loop_to"], "switch_foot": c["switch_foot"], "K": K}
    out.update({k: [s[k] for s in c["stages"]] for k in _STAGE[1:]})
    if "trigger_up" in c:
        out.update({k: c.get(k, []) for k in SWITCH_TABLES})
        out["trigger"] = [s.get("trigger", []) for s in c["stages"]]
    return out


def decode(schema_name: str, msg: dict, fmt: str, where: str) -> dict:
    """The logical form of a schema-checked wire message (legacy logs: as written)."""
    if fmt == layout.LEGACY_FORMAT or schema_name not in _CHANGED:
        return msg
    out = dict(msg)
    _restore(out, out.pop(NON_FINITE), where)
    if "controller" in out:
        out["controller"] = _controller_in(out["controller"], f"{where}: controller")
    if "metrics" in out:
        out["metrics"] = {k: _metric_in(v, f"{where}: metrics.{k}") for k, v in out["metrics"].items()}
    return out
