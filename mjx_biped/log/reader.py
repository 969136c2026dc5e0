"""Read a champions log, complete or cut short: the run's files and its complete generations.

Works the same on a finished file and on one a crash left without its summary/footer:
records are read in order (`mcap_records`, bounds- and CRC-checked) and a generation
counts only once its `/generation_end` marker arrived with the right message count.
Damage after the preamble stops the read (or skips a chunk whose CRC fails) and is noted
in `RunLog.damage`; a file that is missing, not MCAP, not ours, or damaged before its
first generation is a LogError.

Messages are checked against the vendored schemas of the log's format (metadata
`log_format`; `layout.LEGACY_FORMAT` when absent) and `/champion`, `/fitness`, `/summary`
are decoded to their logical form (`wire.decode`): the same values whichever format wrote
them. A message's generation is (log time - `/run.start_time_ns`) // `generation_span_ns`. An
optional `robustness.json` attachment (`robust_record`) becomes `RunLog.robustness`.
"""

from __future__ import annotations

from pathlib import Path

from mjx_biped.errors import LogError
from mjx_biped.log import layout, robust_record, wire
from mjx_biped.log import mcap_records as mr
from mjx_biped.log.runlog import GenerationLog, RunLog, parse_json
from mjx_biped.log.schema_check import errors as schema_errors

__all__ = ["GenerationLog", "RunLog", "read_log", "resolve"]

_LAZY = {layout.SCENE, layout.TRANSFORMS, layout.TRAJECTORY}  # and every /s{e}/joints


def _lazy(topic: str) -> bool:
    return topic in _LAZY or (topic.startswith("/s") and topic.endswith("/joints"))


def resolve(path: str | Path) -> Path:
    """A log file, or the champions log of a run directory."""
    p = Path(path)
    if p.is_dir():
        p = p / layout.LOG_NAME
    if not p.is_file():
        raise LogError(f"{p}: no such log file")
    return p


class _Reader:
    def __init__(self, path: Path, data: bytes):
        self.path, self.data = path, data
        self.library, self.metadata, self.attachments = None, {}, {}
        self.schemas: dict[int, str] = {}
        self.topics: dict[int, tuple[str, str]] = {}
        self.run: dict | None = None
        self.format = layout.LEGACY_FORMAT
        self.start = 0
        self.generations: dict[int, GenerationLog] = {}
        self.pending: dict | None = None  # the generation being assembled
        self.damage: list[str] = []
        self.complete = False

    def fail(self, what: str) -> LogError:
        return LogError(f"{self.path}: {what}")

    def read(self) -> None:
        try:
            mr.check_magic(self.data)
        except mr.Damaged:
            raise self.fail("not an MCAP file (no MCAP magic at its start)") from None
        try:
            for r in mr.frames(self.data, len(mr.MAGIC)):
                if not self.record(r):
                    break
        except mr.Damaged as e:
            if self.run is None:
                raise self.fail(f"damaged or truncated before its first generation: {e}") from None
            self.damage.append(f"read stopped: {e}")
        self.ours()
        if self.run is None:
            raise self.fail("ends before its first generation (no /run message)")
        if self.pending is not None:
            self.damage.append(f"generation {self.pending['generation']} is incomplete (no end marker)")

    def record(self, r: mr.Record) -> bool:
        """Handle one top-level record; False when the data section ended."""
        if r.op == mr.HEADER:
            self.library = mr.header(r)[1]
        elif r.op == mr.ATTACHMENT:
            name, _, data = mr.attachment(r)  # Damaged here is fatal: attachments come first
            self.attachments[name] = data
        elif r.op == mr.METADATA:
            name, meta = mr.metadata(r)
            if name == layout.METADATA:
                self.metadata = meta
        elif r.op in (mr.SCHEMA, mr.CHANNEL):
            self.ours()
            self.inner(r)
        elif r.op == mr.MESSAGE:  # ours are all in chunks
            self.ours()
            raise mr.Damaged(r.offset, "a message outside a chunk")
        elif r.op == mr.CHUNK:
            self.ours()
            try:
                inner = mr.chunk_records(r)
            except mr.Damaged as e:
                if self.run is None:
                    raise
                self.damage.append(f"skipped a damaged chunk: {e}")
                self.pending = None
                return True
            for x in inner:
                self.inner(x, r.offset)
        elif r.op in (mr.DATA_END, mr.FOOTER):
            self.complete = True
            return False
        return True

    def ours(self) -> None:
        """Our attachments precede every chunk and message; without them it is someone else's MCAP."""
        missing = [n for n in layout.ATTACHMENTS if n not in self.attachments]
        if missing:
            raise self.fail(f"not an mjx-biped champions log (no {', '.join(missing)} attachment)")

    def inner(self, r: mr.Record, chunk: int = 0) -> None:
        if r.op == mr.SCHEMA:
            sid, name, _, _ = mr.schema(r)
            self.schemas[sid] = name
        elif r.op == mr.CHANNEL:
            cid, sid, topic, _ = mr.channel(r)
            self.topics[cid] = (topic, self.schemas.get(sid, ""))
        elif r.op == mr.MESSAGE:
            self.message(mr.message(r), chunk)

    def message(self, m: mr.Message, chunk: int) -> None:
        topic, schema = self.topics.get(m.channel_id, (None, None))
        if topic is None:
            raise mr.Damaged(chunk, f"message on unknown channel {m.channel_id}")
        if topic == layout.RUN:
            self.format = self.metadata.get("log_format", layout.LEGACY_FORMAT)
            if self.format not in layout.FORMATS:
                raise self.fail(f"log format {self.format!r} is not supported (this version reads "
                                f"{', '.join(layout.FORMATS)})")  # fmt: skip
            self.run = self.checked(m.data, schema, "/run message")
            self.start = int(self.run.get("start_time_ns", 0))
            return
        if self.run is None:
            raise mr.Damaged(chunk, f"{topic} message before the /run message")
        if m.log_time < self.start:
            raise mr.Damaged(chunk, f"{topic} message at log time {m.log_time}, before the run's start {self.start}")
        g = (m.log_time - self.start) // self.run["generation_span_ns"]
        p = self.pending
        if p is not None and p["generation"] != g:
            self.damage.append(f"generation {p['generation']} is incomplete (no end marker)")
            p = None
        if p is None:
            p = self.pending = {"generation": g, "count": 0, "chunks": [], "msgs": {}}
        if chunk not in p["chunks"]:
            p["chunks"].append(chunk)
        if topic == layout.GENERATION_END:
            self.pending = None
            try:
                end = self.checked(m.data, schema, "/generation_end message")
            except LogError as e:
                self.damage.append(str(e))
                return
            msgs = p["msgs"]
            whole = set(msgs) == {layout.CHAMPION, layout.FITNESS, layout.SUMMARY}
            if not whole or end["messages"] != p["count"] or any(v["generation"] != g for v in (end, *msgs.values())):
                self.damage.append(f"generation {g} is incomplete ({p['count']} messages, marker says {end})")
                return
            self.generations[g] = GenerationLog(g, p["msgs"][layout.CHAMPION], p["msgs"][layout.FITNESS],
                                                p["msgs"][layout.SUMMARY], tuple(p["chunks"]))  # fmt: skip
            return
        p["count"] += 1
        if not _lazy(topic):
            try:
                p["msgs"][topic] = self.checked(m.data, schema, f"generation {g} {topic} message")
            except LogError as e:
                self.damage.append(str(e))

    def checked(self, data: bytes, schema: str, what: str) -> dict:
        msg = parse_json(data, f"{self.path}: {what}")
        if schema not in layout.SCHEMAS.values():
            raise self.fail(f"{what}: unknown schema {schema!r}")
        bad = schema_errors(msg, layout.schema(schema, self.format))
        if bad:
            raise self.fail(f"{what}: {bad[0]}")
        return wire.decode(schema, msg, self.format, f"{self.path}: {what}")

    def text(self, name: str) -> str:
        try:
            return self.attachments[name].decode("utf-8")
        except UnicodeDecodeError:
            raise self.fail(f"attachment {name} is not UTF-8 text") from None


def read_log(path: str | Path) -> RunLog:
    """Open a champions log (or a run directory holding one) and index its generations."""
    p = resolve(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise LogError(f"{p}: cannot read ({e.strerror})") from None
    rd = _Reader(p, data)
    rd.read()
    spec_json = parse_json(rd.attachments[layout.SPEC], f"{p}: attachment {layout.SPEC}")
    if not isinstance(spec_json, dict):
        raise LogError(f"{p}: attachment {layout.SPEC} is not a JSON object")
    robustness = rd.attachments.get(layout.ROBUSTNESS)
    if robustness is not None:
        robustness = robust_record.decode(robustness, str(p), rd.generations)
    return RunLog(
        path=p,
        library=rd.library or "",
        mjcf=rd.text(layout.MJCF),
        config_toml=rd.text(layout.CONFIG_TOML),
        spec_json=spec_json,
        metadata=rd.metadata,
        run=rd.run,
        generations=rd.generations,
        complete=rd.complete,
        damage=rd.damage,
        format=rd.format,
        _data=data,
        _topics=rd.topics,
        robustness=robustness,
    )
