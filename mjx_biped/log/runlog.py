"""What `reader.read_log` returns: a run's files, its /run message and its complete generations.

`GenerationLog` holds the decoded (`wire.decode`) /champion, /fitness and /summary of one
generation; `RunLog` reads its other messages lazily from the file's bytes.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from mjx_biped.errors import BipedError, LogError
from mjx_biped.log import layout
from mjx_biped.log import mcap_records as mr
from mjx_biped.log.frames import decode_trajectory
from mjx_biped.log.schema_check import errors as schema_errors
from mjx_biped.problem.champion import RunSpec
from mjx_biped.problem.spec_io import loads, spec_from_dict


@dataclasses.dataclass(frozen=True)
class GenerationLog:
    generation: int
    champion: dict  # /champion: genome, controller, GA fitness and terms, stats, metrics
    fitness: dict  # /fitness
    summary: dict  # /summary: the re-simulated fitness, terms, metrics replay must reproduce
    chunks: tuple[int, ...]  # file offsets of the chunks holding its messages


@dataclasses.dataclass
class RunLog:
    path: Path
    library: str
    mjcf: str
    config_toml: str
    spec_json: dict
    metadata: dict[str, str]
    run: dict  # the /run message
    generations: dict[int, GenerationLog]
    complete: bool  # the file was closed (has MCAP's data-end record)
    damage: list[str]  # what stopped or narrowed the read, if anything
    format: str  # layout.FORMAT, or LEGACY_FORMAT for a log written before it
    _data: bytes = dataclasses.field(repr=False)
    _topics: dict[int, tuple[str, str]] = dataclasses.field(repr=False)  # channel -> (topic, schema)
    robustness: dict | None = None  # the report `mjx-biped robust` recorded (`robust_record`); None: none

    @property
    def start_time_ns(self) -> int:
        """Log time of generation 0 (wall-clock ns since the epoch; 0 in legacy logs)."""
        return int(self.run.get("start_time_ns", 0))

    def spec(self) -> RunSpec:
        try:
            return spec_from_dict(self.spec_json, "run_spec.json")
        except BipedError as e:
            raise LogError(f"{self.path}: {e}") from None

    def last(self) -> int:
        if not self.generations:
            raise LogError(f"{self.path}: holds no complete generation" + self._why())
        return max(self.generations)

    def get(self, generation: int | None = None) -> GenerationLog:
        """A complete generation (default: the last)."""
        g = self.last() if generation is None else generation
        if g not in self.generations:
            have = sorted(self.generations)
            span = f"{have[0]}..{have[-1]} ({len(have)} generations)" if have else "none"
            raise LogError(f"{self.path}: generation {g} is not complete in the log; complete: {span}" + self._why())
        return self.generations[g]

    def raw_messages(self, generation: int) -> list[tuple[str, int, bytes]]:
        """(topic, log time, bytes) of every message of a complete generation, in file order."""
        gen = self.get(generation)
        span, start = self.run["generation_span_ns"], self.start_time_ns
        out = []
        for offset in gen.chunks:
            try:
                inner = mr.chunk_records(next(mr.frames(self._data, offset)))
            except mr.Damaged as e:  # read once already; only a changed buffer gets here
                raise LogError(f"{self.path}: {e}") from None
            for r in inner:
                if r.op == mr.MESSAGE:
                    m = mr.message(r)
                    topic = self._topics.get(m.channel_id, ("", ""))[0]
                    if (m.log_time - start) // span == generation and topic != layout.RUN:
                        out.append((topic, m.log_time, m.data))
        return out

    def messages(self, generation: int, topic: str | None = None) -> list[tuple[str, int, dict]]:
        """(topic, log time, message as written: parsed JSON, not `wire.decode`d) of a complete
        generation, optionally of one topic; `get()` holds the decoded /champion, /fitness, /summary."""
        return [(t, ns, parse_json(data, f"{self.path}: {t} message")) for t, ns, data in self.raw_messages(generation)
                if topic is None or t == topic]  # fmt: skip

    def trajectories(self, generation: int | None = None) -> list[dict[str, np.ndarray]]:
        """The exact logged trajectory of every scenario of a generation: {field: (F, ...)}.

        An unchanged champion's episodes are those of the generation that first logged them."""
        k = self.get(generation).summary["trajectory_generation"]
        if k > self.get(generation).generation:
            raise LogError(f"{self.path}: generation {generation} points at a later generation's trajectory ({k})")
        g = self.get(k).generation
        out = {}
        for _, _, msg in self.messages(g, layout.TRAJECTORY):
            where = f"{self.path}: generation {g} trajectory"
            bad = schema_errors(msg, layout.schema(layout.SCHEMAS[layout.TRAJECTORY], self.format))
            if bad:
                raise LogError(f"{where}: {bad[0]}")
            out[msg["scenario"]] = decode_trajectory(msg, where)
        n = self.run["scenarios"]
        if sorted(out) != list(range(n)):
            raise LogError(f"{self.path}: generation {g} has trajectories of scenarios {sorted(out)}, expected {n}")
        return [out[e] for e in range(n)]

    def _why(self) -> str:
        return f" ({'; '.join(self.damage)})" if self.damage else ""


def parse_json(data: bytes, what: str) -> Any:
    """Strict JSON (`spec_io.loads`), its errors as LogError."""
    try:
        return loads(data, what)
    except BipedError as e:
        raise LogError(str(e)) from None
