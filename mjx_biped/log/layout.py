"""The layout of a champions log: file name, attachments, topics, schemas, the time base.

A log is one MCAP file. Its header is followed by three attachments (the MJCF, the
resolved experiment TOML, the RunSpec JSON), a `run` metadata record and a first chunk
holding every schema and channel and the `/run` message; then each generation is
written as its own chunk(s), ending with a `/generation_end` marker, and fsynced.
Every message is JSON (`message_encoding="json"`) with a JSON Schema
(`encoding="jsonschema"`) vendored in `schemas/`.

Time base: generation g's messages lie in [g * span, g * span + duration], span =
duration + 1 s, so a viewer plays the champions one after another.
"""

from __future__ import annotations

import functools
import json
import math
from importlib import resources

LOG_NAME = "champions.mcap"
PROFILE = ""  # no ROS profile: plain JSON messages
LIBRARY = "mjx-biped champion logger"

MJCF = "model.xml"
CONFIG_TOML = "experiment.toml"
SPEC = "run_spec.json"
ATTACHMENTS = {MJCF: "application/xml", CONFIG_TOML: "application/toml", SPEC: "application/json"}
METADATA = "run"

# topic -> schema name; `s{e}` topics are one per logged scenario
RUN = "/run"
CHAMPION = "/champion"
FITNESS = "/fitness"
SCENE = "/scene"
TRANSFORMS = "/tf"
JOINTS = "/s{e}/joints"
TRAJECTORY = "/trajectory"
SUMMARY = "/summary"
GENERATION_END = "/generation_end"
SCHEMAS = {
    RUN: "mjx_biped.Run",
    CHAMPION: "mjx_biped.Champion",
    FITNESS: "mjx_biped.Fitness",
    SCENE: "foxglove.SceneUpdate",
    TRANSFORMS: "foxglove.FrameTransforms",
    JOINTS: "mjx_biped.JointFrame",
    TRAJECTORY: "mjx_biped.Trajectory",
    SUMMARY: "mjx_biped.EpisodeSummary",
    GENERATION_END: "mjx_biped.GenerationEnd",
}
FRAME_TOPICS = (SCENE, TRANSFORMS, JOINTS)  # per recorded frame; read lazily

GAP_S = 1.0  # seconds of log time between one generation's episode and the next


def span_ns(duration: float) -> int:
    """Log time (ns) that one generation occupies."""
    return int(math.ceil((duration + GAP_S) * 1e3)) * 1_000_000


@functools.cache
def schema_text(name: str) -> str:
    """The vendored JSON Schema `name` (e.g. "foxglove.SceneUpdate"), as text."""
    return (resources.files("mjx_biped.log") / "schemas" / f"{name}.json").read_text()


@functools.cache
def schema(name: str) -> dict:
    return json.loads(schema_text(name))
