"""The Foxglove layout shipped with the package (`foxglove_layout.json`) and its check against a log.

The layout opens a champions log ready to watch: a 3D panel following scenario 0's torso
(`s0/torso`) over a world-fixed 1 m grid, the fitness per generation, scenario 0's joint angles
and torques (left blue, right red), its feet's contacts, and the champion's fitness terms and
gait. `problems(layout, log)` lists every topic, message path and frame the layout names that
the log does not have, so a change to the log's messages cannot leave the layout pointing at
nothing (tests/test_viewer_layout.py runs it on a log that `evolve` writes).

A message path is Foxglove's `/topic.field.field`: the topic is what comes before the first
dot, each field a key of the (JSON) message; paths here use no filters or slices.
"""

from __future__ import annotations

import functools
import json
from importlib import resources
from typing import Any

from mjx_biped.log import layout as log_layout
from mjx_biped.log.runlog import RunLog

FILE = "foxglove_layout.json"
PATH_KEYS = ("topicPath", "diffTopicPath")  # panel keys whose value is a message path


@functools.cache
def text() -> str:
    """The layout as shipped (JSON text)."""
    return (resources.files("mjx_biped.log") / FILE).read_text()


def load() -> dict:
    """The layout, parsed (a fresh copy)."""
    return json.loads(text())


def message_paths(lay: dict) -> list[str]:
    """Every message path the layout's panels name (plots' paths and x axes, raw message panels)."""
    out = []
    for config in lay["configById"].values():
        out += [p["value"] for p in config.get("paths", [])]
        if isinstance(config.get("xAxisPath"), dict):
            out.append(config["xAxisPath"]["value"])
        out += [config[k] for k in PATH_KEYS if config.get(k)]
    return out


def topics(lay: dict) -> list[str]:
    """Every topic the layout names: those of its message paths and its 3D panels' topics."""
    named = [split(p)[0] for p in message_paths(lay)]
    for config in lay["configById"].values():
        named += list(config.get("topics", {}))
    return sorted(set(named))


def frames(lay: dict) -> list[str]:
    """The transform frames its 3D panels follow or draw layers in."""
    out = []
    for config in lay["configById"].values():
        if config.get("followTf"):
            out.append(config["followTf"])
        out += [layer["frameId"] for layer in config.get("layers", {}).values() if layer.get("frameId")]
    return sorted(set(out))


def split(path: str) -> tuple[str, list[str]]:
    """A message path's topic and field names: "/s0/joints.angles.hip_l" -> ("/s0/joints", ["angles", "hip_l"])."""
    topic, _, rest = path.partition(".")
    return topic, [f for f in rest.split(".") if f] if rest else []


def _resolves(msg: Any, fields: list[str]) -> bool:
    for f in fields:
        if not isinstance(msg, dict) or f not in msg:
            return False
        msg = msg[f]
    return True


def problems(lay: dict, log: RunLog, generation: int | None = None) -> list[str]:
    """What the layout names that the log lacks (checked on the messages, as written, of one
    complete generation: default the last); empty if everything resolves."""
    g = log.get(generation).generation
    first: dict[str, dict] = {}
    for topic, _, msg in log.messages(g):
        first.setdefault(topic, msg)
    out = [f"topic {t}: not in the log (it has {', '.join(sorted(first))})" for t in topics(lay) if t not in first]
    for p in message_paths(lay):
        topic, fields = split(p)
        if topic in first and not _resolves(first[topic], fields):
            out.append(f"message path {p}: {topic} messages have no field {'.'.join(fields)}")
    tf = first.get(log_layout.TRANSFORMS, {}).get("transforms", [])
    known = {t["child_frame_id"] for t in tf} | {t["parent_frame_id"] for t in tf}
    out += [f"frame {f}: not in the log's {log_layout.TRANSFORMS}" for f in frames(lay) if f not in known]
    return out
