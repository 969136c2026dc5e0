"""The layout of a champions log: file name, attachments, topics, schemas, the time base.

A log is one MCAP file. Its header is followed by three attachments (the MJCF, the
resolved experiment TOML, the RunSpec JSON), optionally a fourth (`ROBUSTNESS`: the champion's
robustness report, put there by `mjx-biped robust`, `annotate`), a `run` metadata record and a first chunk
holding every schema and channel and the `/run` message; then each generation is
written as its own chunk(s), ending with a `/generation_end` marker, and fsynced.
Every message is JSON (`message_encoding="json"`) with a JSON Schema
(`encoding="jsonschema"`) vendored in `schemas/`, in the subset that Foxglove's and
Lichtblick's parsers accept (`schema_check.viewer_problems`; `wire` maps our messages to it).
A log embeds these with the keys of their maps declared (`embedded`); readers validate with these.

Format: `FORMAT` (metadata `log_format`, `/run.format`); a log without it is `LEGACY_FORMAT`,
whose `mjx_biped.*` schemas are the `*.v1.json` files (union types, nested arrays).

Time base: generation g's messages lie in start + [g * span, g * span + duration], span =
duration + 1 s, so a viewer plays the champions one after another; start is the run's
wall-clock start in ns since the Unix epoch (`/run.start_time_ns`, metadata `start_time_ns`;
0 in legacy logs), kept when a log is resumed.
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
ROBUSTNESS = "robustness.json"  # optional: `robust_record`, written by `annotate.record_robustness`
METADATA = "run"
FORMAT = "mjx-biped/log/2"
LEGACY_FORMAT = "mjx-biped/log/1"
FORMATS = (FORMAT, LEGACY_FORMAT)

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
def schema_text(name: str, fmt: str = FORMAT) -> str:
    """The vendored JSON Schema `name` (e.g. "foxglove.SceneUpdate") of log format `fmt`, as text."""
    folder = resources.files("mjx_biped.log") / "schemas"
    legacy = folder / f"{name}.v1.json"
    return (legacy if fmt == LEGACY_FORMAT and legacy.is_file() else folder / f"{name}.json").read_text()


@functools.cache
def schema(name: str, fmt: str = FORMAT) -> dict:
    """The vendored JSON Schema `name` of log format `fmt`, parsed (shared: do not modify)."""
    return json.loads(schema_text(name, fmt))
