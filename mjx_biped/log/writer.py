"""`ChampionLogger`: the GenerationSink that writes a run's champions to one MCAP file.

Crash-safe: the preamble (header, attachments, metadata, schemas and channels) and then
each generation are flushed as whole chunks and fsynced before `start` / `generation`
return, each generation ending with a `/generation_end` marker that counts its messages.
A run killed at any moment leaves a file whose complete generations `reader.read_log`
recovers; `close` adds MCAP's summary and footer.

Each champion is re-simulated alone (`resim.Resimulator`: `evaluate.champion_episodes`
from the controller and spec exactly as they are stored in the file, on the CPU, from the
attached MJCF): what replay does, so replay reproduces it bit for bit on a CPU. A record
that carries the run's own re-simulation by the same program (`ChampionRecord.resim`) is
written as it is, not simulated again. A champion whose controller is bit-identical to
the last re-simulated one (elitism) is not simulated again either: its summary repeats
that one's and names the generation holding its frames and trajectory
(`trajectory_generation`). Every summary says whether the re-simulation reproduces the
GA's score (`mjx_biped.problem.reproduce`). `/champion` and `/summary` carry the gait metrics of the GA's
and of the re-simulated episodes (`frames.gait_dict`).

Messages are built in their logical form and written as `wire.encode` maps them (format
`layout.FORMAT`: single-typed, no nested arrays, what Foxglove and Lichtblick parse); the
embedded schemas declare every key of their maps (`embedded`), a message with another is a LogError. Log
times start at the run's wall-clock start (`start_time_ns`, recorded once in `/run` and the
metadata; a resumed log keeps its own), the only wall-clock value in the file.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import jax
import numpy as np
from mcap.writer import CompressionType, Writer

from mjx_biped.errors import LogError
from mjx_biped.log import embedded, frames, layout, wire
from mjx_biped.log.append import check_resumable, copy_generations
from mjx_biped.log.reader import RunLog, read_log
from mjx_biped.problem.champion import ChampionRecord, GenerationSink, RunSpec
from mjx_biped.problem.reproduce import reproduces
from mjx_biped.problem.resimulate import Resim, Resimulator, controller_json
from mjx_biped.problem.spec_io import dumps, jsonable, number, spec_to_dict
from mjx_biped.provenance import BITS_PREFIX, bits, code_digest, package_versions
from mjx_biped.sim import model
from mjx_biped.sim.episode import Metrics


class ChampionLogger(GenerationSink):
    """Writes `path` (e.g. RUN_DIR/champions.mcap); an existing file is an error unless `overwrite`
    or `resume`.

    record_dt: seconds between recorded frames (rounded to whole steps); scene_scenarios:
    how many scenarios get per-frame messages (all get their exact trajectory);
    device: where champions are re-simulated ("cpu": reproducible on any CPU machine);
    resume: continue an existing log of the same run (see `resume`, `_carry_over`);
    start_time_ns: the log's time base (default: now, `time.time_ns()`; a resumed log keeps its own).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        record_dt: float = 0.01,
        scene_scenarios: int = 4,
        overwrite: bool = False,
        device: str = "cpu",
        fsync: bool = True,
        resume: bool = False,
        start_time_ns: int | None = None,
    ):
        if not record_dt > 0:
            raise LogError(f"log.record_dt: must be > 0 seconds, got {record_dt}")
        self.path, self.record_dt, self.scene_scenarios = Path(path), float(record_dt), int(scene_scenarios)
        self.overwrite, self.device_kind, self.fsync, self.resume = overwrite, device, fsync, resume
        if start_time_ns is not None and (type(start_time_ns) is not int or start_time_ns < 0):
            raise LogError(f"start_time_ns: must be an integer >= 0, got {start_time_ns!r}")
        self._start_arg = start_time_ns
        self._previous: RunLog | None = None  # the log being resumed, until its generations are copied
        self._file = None
        self._writer: Writer | None = None
        self._count = 0  # messages of the generation being written
        self._last: tuple[str, dict] | None = None  # the last re-simulated controller and its summary
        self._last_generation: int | None = None

    # ---- GenerationSink ----

    def start(self, spec: RunSpec, mjcf: str, config_toml: str, metadata: dict[str, str]) -> None:
        if self._writer is not None:
            raise LogError(f"{self.path}: the logger was already started")
        if not self.path.parent.is_dir():
            raise LogError(f"{self.path}: directory {str(self.path.parent)!r} does not exist")
        spec_json = dumps(spec_to_dict(spec))
        dt = spec.biped.timestep
        self._record_every = max(1, round(self.record_dt / dt))
        # simulate what the file holds: the spec as decoded from its own JSON, the attached MJCF
        self._resim = Resimulator(spec, mjcf, self._record_every, self.device_kind)
        self._spec, self._device = self._resim.spec, self._resim.device
        self._native = model.native_model(self._spec.biped, xml=mjcf)
        self._duration = self._spec.objective.episode.duration
        self._span = layout.span_ns(self._duration)
        n_scen = self._spec.episodes  # scenarios x training starts
        self._lanes = list(range(min(n_scen, max(self.scene_scenarios, 0))))
        self._drawer = frames.FrameDrawer(self._native, self._spec, self._record_every)

        if self.resume and self.path.exists():
            self._previous = read_log(self.path)  # unreadable: a LogError, and the file is left alone
            check_resumable(self._previous, self.path, spec_json, mjcf, self._record_every, len(self._lanes))
        if self._previous is not None:
            self._t0 = self._previous.start_time_ns  # copied messages keep their times
        else:
            self._t0 = time.time_ns() if self._start_arg is None else self._start_arg
        target = self._resume_path() if self._previous else self.path
        try:
            self._file = open(target, "wb" if self.overwrite or self._previous else "xb")
        except FileExistsError:
            raise LogError(f"{self.path}: exists; a log is never overwritten (remove it, or a new run dir)") from None
        w = self._writer = Writer(self._file, chunk_size=1 << 30, compression=CompressionType.ZSTD)
        w.start(layout.PROFILE, layout.LIBRARY)
        texts = {layout.MJCF: mjcf, layout.CONFIG_TOML: config_toml, layout.SPEC: spec_json}
        for name, media in layout.ATTACHMENTS.items():
            w.add_attachment(0, 0, name, media, texts[name].encode())
        meta = {
            "seed": str(spec.seed),
            "timestep": repr(dt),
            "record_every": str(self._record_every),
            "log_format": layout.FORMAT,
            "start_time_ns": str(self._t0),
            "backend": self._device.platform,
            "device": self._device.device_kind,
            "code_sha256": code_digest(type(self._spec.objective.fitness).__module__),
            **package_versions(),
            **{str(k): str(v) for k, v in metadata.items()},
            # what decides the re-simulations' bits (replay compares bit for bit where these match)
            **{BITS_PREFIX + k: v for k, v in bits(self._device).items()},
        }
        w.add_metadata(layout.METADATA, meta)
        self._channels, self._schema_of = {}, {}  # schemas: maps' keys declared for viewers (`embedded`)
        texts = embedded.schema_texts(self._spec.objective.fitness.weights)
        self._declared = {n: json.loads(t) for n, t in texts.items() if t != layout.schema_text(n)}
        for topic, schema_name in layout.SCHEMAS.items():
            sid = w.register_schema(schema_name, "jsonschema", texts[schema_name].encode())
            topics = [topic.format(e=e) for e in self._lanes] if "{e}" in topic else [topic]
            for t in topics:
                self._channels[t] = w.register_channel(t, "json", sid)
                self._schema_of[t] = schema_name
        run = {
            "format": layout.FORMAT,
            "name": spec.name,
            "seed": int(spec.seed),
            "scenarios": n_scen,
            "logged_scenarios": len(self._lanes),
            "record_every": self._record_every,
            "timestep": dt,
            "duration": self._duration,
            "generation_span_ns": self._span,
            "start_time_ns": self._t0,
        }
        self._put(layout.RUN, self._t0, run)
        self._durable()

    def generation(self, record: ChampionRecord) -> None:
        if self._writer is None:
            raise LogError(f"{self.path}: generation() before start() or after close()")
        g = int(record.generation)
        if g < 0:
            raise LogError(f"generation: must be >= 0, got {g}")
        self._carry_over(g)
        if self._last_generation is not None and g <= self._last_generation:
            raise LogError(f"generation {g} after generation {self._last_generation}: generations must increase")
        key = json.dumps(controller_json(record.controller))
        unchanged = self._last is not None and self._last[0] == key and g > self._last[1]["generation"]
        resim = None if unchanged else self._resimulated(record)
        resim_fitness = number(self._last[1]["fitness"], "summary.fitness") if unchanged else resim.fitness
        # fresh starts each generation: the GA's score is on other starts than the re-simulation's, so, as
        # the run's history has it (`reproduce.check_chunk`), the re-simulation is the result
        ok = self._spec.fresh_starts or reproduces(record.fitness, resim_fitness)
        champion = {
            "generation": g,
            "genome": np.asarray(record.genome),
            "gene_names": list(self._spec.gene_names),
            "controller": controller_json(record.controller),
            "fitness": float(record.fitness),
            "reproduces": ok,
            "terms": {k: float(v) for k, v in record.terms.items()},
            "best_ever_fitness": float(record.best_ever_fitness),
            "stats": {k: float(v) for k, v in record.stats.items()},
            "metrics": {k: np.asarray(v) for k, v in record.metrics.items()},
            "gait": self._gait(Metrics(**record.metrics)),
        }
        champion = jsonable(champion)
        base = self._t0 + g * self._span
        end = base + round(self._duration * 1e9)
        self._count = 0
        self._put(layout.CHAMPION, base, champion)
        if unchanged:
            # the same controller re-simulates bit-identically: point at its episodes, skip the work
            summary = {**self._last[1], "generation": g, "ga_fitness": champion["fitness"], "reproduces": ok}
        else:
            summary = self._write_episodes(g, base, end, champion, resim)
            self._last = (key, summary)
        fitness = {
            "generation": g,
            "fitness": champion["fitness"],
            "resim_fitness": summary["fitness"],
            "reproduces": ok,
            "best_ever_fitness": champion["best_ever_fitness"],
            "stats": champion["stats"],
        }
        self._put(layout.FITNESS, end, fitness)
        self._put(layout.SUMMARY, end, summary)
        self._put(layout.GENERATION_END, end, {"generation": g, "messages": self._count})
        self._durable()
        self._last_generation = g

    def _resimulated(self, record: ChampionRecord) -> Resim:
        """The record's own re-simulation if this log's program made it, else a fresh one."""
        if record.resim is not None and record.resim.program == self._resim.program:
            return record.resim
        return self._resim(record.controller)

    def _write_episodes(self, g: int, base: int, end: int, champion: dict, r: Resim) -> dict:
        """Log the re-simulated champion's frames and trajectory; return its summary."""
        for topic, ns, msg in self._drawer.messages(g, base, r.trajectory, self._lanes):
            self._put(topic, ns, msg)
        for msg in frames.trajectory_messages(g, r.trajectory, self._record_every):
            self._put(layout.TRAJECTORY, end, msg)
        return {
            "generation": g,
            "fitness": jsonable(r.fitness),
            "terms": jsonable(r.terms),
            "ga_fitness": champion["fitness"],
            "reproduces": champion["reproduces"],
            "record_every": self._record_every,
            "frames": int(np.asarray(r.trajectory.time).shape[1]),
            "trajectory_generation": g,
            "backend": self._device.platform,
            "device": self._device.device_kind,
            "metrics": frames.metrics_dict(r.metrics),
            "gait": self._gait(r.metrics),
        }

    def _gait(self, m: Metrics) -> dict:
        with jax.default_device(self._device):  # where replay computes them: the same bits
            return frames.gait_dict(m, self._duration)

    def close(self) -> None:
        if self._writer is None:
            return
        self._carry_over(None)
        self._writer.finish()
        self._durable()
        self._file.close()
        self._writer = self._file = None

    # ---- resuming ----

    def _resume_path(self) -> Path:
        return self.path.with_name(f".{self.path.name}.resuming")

    def _carry_over(self, first_new: int | None) -> None:
        """Copy the resumed log's complete generations before `first_new` (all: None) into the
        new file, then put it in the old one's place; generations from `first_new` on are the
        resumed run's to write again (the GA re-runs them from its checkpoint)."""
        prev, self._previous = self._previous, None
        if prev is None:
            return
        last, last_generation = copy_generations(prev, self._writer, self._channels, first_new)
        if last is not None:
            self._last, self._last_generation = last, last_generation
        self._durable()
        os.replace(self._resume_path(), self.path)
        if self.fsync:
            fd = os.open(self.path.parent, os.O_RDONLY)
            try:
                os.fsync(fd)  # the rename itself
            finally:
                os.close(fd)

    # ---- helpers ----

    def _put(self, topic: str, ns: int, msg: dict) -> None:
        # messages are plain JSON values already (jsonable'd where a value may be non-finite)
        name = self._schema_of[topic]
        out = wire.encode(name, msg)
        if name in self._declared:  # the schema was fixed at start: a key it lacks would not be plottable
            bad = embedded.undeclared(out, self._declared[name])
            if bad:
                raise LogError(f"{topic}: {', '.join(bad[:5])} not declared in the log's schema (see log.embedded)")
        data = json.dumps(out, separators=(",", ":"), allow_nan=False).encode()
        self._writer.add_message(self._channels[topic], log_time=ns, data=data, publish_time=ns)
        self._count += 1

    def _durable(self) -> None:
        self._writer.flush()  # the chunk in progress, as one whole chunk
        if self.fsync:
            os.fsync(self._file.fileno())

    def __enter__(self) -> ChampionLogger:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
