"""Resuming a champions log: whether an existing log is this run's, and copying its generations.

A resumed run writes a new file that starts with the old log's complete generations, copied
byte for byte (same log times: the new file keeps the old `start_time_ns`), then its own.
"""

from __future__ import annotations

import json
from pathlib import Path

from mcap.writer import Writer

from mjx_biped.errors import LogError
from mjx_biped.log import layout
from mjx_biped.log.reader import RunLog
from mjx_biped.problem.spec_io import loads


def check_resumable(prev: RunLog, path: Path, spec_json: str, mjcf: str, record_every: int, lanes: int) -> None:
    """Raise LogError unless `prev` is a log of this format and of this run (spec, MJCF, rates)."""
    if prev.format != layout.FORMAT:
        raise LogError(f"{path}: cannot resume a log of format {prev.format} (this version writes "
                       f"{layout.FORMAT}); start a new run directory")  # fmt: skip
    same = {
        "run spec": prev.spec_json == loads(spec_json, layout.SPEC),
        "MJCF": prev.mjcf == mjcf,
        "record_dt": prev.run["record_every"] == record_every,
        "scene_scenarios": prev.run["logged_scenarios"] == lanes,
    }
    differ = [k for k, ok in same.items() if not ok]
    if differ:
        raise LogError(f"{path}: cannot resume a log of another run: its {', '.join(differ)} differ")


def copy_generations(
    prev: RunLog, writer: Writer, channels: dict[str, int], first_new: int | None
) -> tuple[tuple[str, dict] | None, int | None]:
    """Write `prev`'s complete generations before `first_new` (all: None), one flushed chunk each.

    Returns (the last copied re-simulated controller's JSON key and summary, the last copied
    generation), or (None, None) when none was copied."""
    last, last_generation = None, None
    for g in sorted(prev.generations):
        if first_new is not None and g >= first_new:
            break
        for topic, ns, data in prev.raw_messages(g):
            if topic not in channels:
                raise LogError(f"{prev.path}: generation {g} has a message on {topic!r}, unknown to this log")
            writer.add_message(channels[topic], log_time=ns, data=data, publish_time=ns)
        writer.flush()
        k = prev.get(g).summary["trajectory_generation"]
        last, last_generation = (json.dumps(prev.get(k).champion["controller"]), prev.get(k).summary), g
    return last, last_generation
