"""The robustness report a champions log may carry: attachment `robustness.json` (`layout.ROBUSTNESS`).

`mjx-biped robust` writes it into a closed log (`annotate.record_robustness`, which says why it is an
attachment); `reader.read_log` decodes it to `RunLog.robustness` (None in a log without it). The
bytes are the report as `robust` writes robustness.json (`encode`), so `json.loads` of either is the
same report. A record that is not UTF-8 JSON, not shaped like a report (`REPORT`) or about a
generation the log does not hold complete is a LogError naming the file and the attachment.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

from mjx_biped.errors import BipedError, LogError
from mjx_biped.log import layout
from mjx_biped.log.schema_check import errors as schema_errors
from mjx_biped.problem.spec_io import loads

MEDIA = "application/json"

_NUMBER = {"type": "number"}
_SPREAD = {"type": "object", "required": ["median", "min", "max"],
           "properties": {"median": _NUMBER, "min": _NUMBER, "max": _NUMBER}}  # fmt: skip
_SUMMARY = {
    "type": "object",
    "required": ["steps", "distance", "speed", "stands", "fall_time"],
    "properties": {
        "steps": _SPREAD,
        "distance": _SPREAD,
        "speed": _SPREAD,
        "stands": {"type": "number", "minimum": 0, "maximum": 1},
        "fall_time": {"anyOf": [_SPREAD, {"type": "null"}]},
    },  # fmt: skip
}
_BACKEND = {"type": "object", "required": ["all", "per_scenario"],
            "properties": {"all": _SUMMARY, "per_scenario": {"type": "array", "items": _SUMMARY}}}  # fmt: skip
# what a reader relies on; open (a later report may add keys), not a viewer schema (it is no message)
REPORT = {
    "type": "object",
    "required": ["generation", "starts", "seed", "noise", "steps_rule", "scenarios", "duration", "mjx"],
    "properties": {
        "generation": {"type": "integer", "minimum": 0},
        "starts": {"type": "integer", "minimum": 1},
        "seed": {"type": "integer"},
        "noise": {"type": "object", "additionalProperties": _NUMBER},
        "steps_rule": {"type": "string"},
        "start": {"type": "string"},
        "scenarios": {"type": "integer", "minimum": 1},
        "duration": _NUMBER,
        "logged_steps": {"type": "array", "items": {"type": "integer"}},
        "pushes": {"type": "array", "items": {"type": "string"}},
        "mjx": _BACKEND,
        "native": _BACKEND,
    },
}


def encode(report: dict[str, Any]) -> bytes:
    """The attachment's bytes: the report as `robust` writes robustness.json (finite numbers only)."""
    try:
        return (json.dumps(report, indent=1, allow_nan=False) + "\n").encode()
    except (TypeError, ValueError) as e:
        raise LogError(f"robustness report: not recordable as strict JSON ({e})") from None


def decode(data: bytes, where: str, generations: Iterable[int]) -> dict[str, Any]:
    """The report in attachment bytes `data`; `where` names the file; `generations`: the log's complete ones."""
    what = f"{where}: attachment {layout.ROBUSTNESS}"
    try:
        rep = loads(data, what)
    except BipedError as e:
        raise LogError(str(e).replace("\n", " ")) from None
    bad = schema_errors(rep, REPORT, strict=False)
    if bad:
        raise LogError(f"{what}: not a robustness report: {bad[0]}")
    for name in ("mjx", "native"):
        if name in rep and len(rep[name]["per_scenario"]) != rep["scenarios"]:
            raise LogError(f"{what}: {name} has {len(rep[name]['per_scenario'])} scenarios, "
                           f"the report says {rep['scenarios']}")  # fmt: skip
    if rep["generation"] not in set(generations):
        raise LogError(f"{what}: about generation {rep['generation']}, which the log does not hold complete")
    return rep


def summary_line(rep: dict[str, Any]) -> str:
    """One line for `replay`'s summary: the recorded report's share that stands and its steps."""

    def one(name: str) -> str:
        a = rep[name]["all"]
        s = a["steps"]
        return f"{name} stands {a['stands']:.0%}, steps {s['median']:.0f} [{s['min']:.0f}-{s['max']:.0f}]"

    parts = [one(n) for n in ("mjx", "native") if n in rep]
    return (f"  robustness (recorded by `robust`): generation {rep['generation']}, {rep['starts']} perturbed "
            f"starts (seed {rep['seed']}), {rep['steps_rule']} steps: " + "; ".join(parts))  # fmt: skip
