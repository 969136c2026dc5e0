"""Recording a champion's robustness report in its closed champions log (`mjx-biped robust`).

Design. The report goes into the log as an attachment, `robustness.json` (`layout.ROBUSTNESS`,
`robust_record`), placed after the run's three attachments, and the log is rewritten to hold it:
- An attachment, not a message: the report is a file about the run (the same bytes as the
  robustness.json `robust` writes beside the log), not a sample in time. A `/robustness` message
  would need a log time (every message's time says its generation), a viewer-safe schema (the
  report has a null-or-object `fall_time`, so a wire form of its own) and a chunk of its own;
  a metadata record would hold it as a string in a string map. Viewers list attachments and
  MCAP tools extract them (`mcap get attachment --name robustness.json`).
- With the run's attachments, before the first chunk: the reader reads the preamble before any
  generation, so a damaged record (CRC, not JSON, not a report) is a LogError naming the file and
  the attachment, as for the other three, never a silently shorter log.
- Rewritten, not appended: MCAP keeps its indexes in the summary after the data, so a record added
  in place would leave the summary stale (or the file unindexed). The log is copied record by
  record (header, attachments, metadata, every chunk's schemas, channels and messages with their
  times and sequence numbers, one chunk per original chunk) into a temporary file in the same
  folder with the report added, finished with a fresh summary, fsynced, read back and compared
  with the original (run, metadata, the three attachments, every generation's message bytes),
  then put in the original's place by `os.replace` (atomic) and the folder fsynced. Any failure
  before the rename leaves the original as it was and removes the temporary file.
- One report per log: a second `robust` replaces the first (the old attachment is not copied). The
  report names its generation, starts, seed and half-widths; robustness.json beside the log is
  replaced alike. A resumed run's log drops it (its generations change; run `robust` again).
- Only a closed, undamaged log is rewritten (`why_not`): a log without its end is a run in progress
  or cut short, and a running writer would go on writing into the replaced file.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from mjx_biped.errors import LogError
from mjx_biped.log import layout, robust_record
from mjx_biped.log import mcap_records as mr
from mjx_biped.log.reader import RunLog, read_log

_MESSAGE_INDEX = 0x07  # after each chunk; the writer writes its own


def why_not(log: RunLog) -> str | None:
    """Why `log` cannot be rewritten to record a report (None: it can)."""
    if not log.complete:
        return "the log was not closed (a run in progress or cut short)"
    if log.damage:
        return f"the log is damaged ({'; '.join(log.damage)})"
    return None


def record_robustness(log: RunLog, report: dict[str, Any]) -> Path:
    """Rewrite `log`'s file with `report` as its robustness attachment (replacing any); its path."""
    path = Path(log.path)
    why = why_not(log)
    if why:
        raise LogError(f"{path}: not recording the robustness report: {why}")
    data = robust_record.encode(report)
    robust_record.decode(data, "the report", log.generations)  # what the reader will accept
    before = os.stat(path)
    tmp = path.with_name(f".{path.name}.robustness.tmp")
    try:
        with open(tmp, "wb") as f:
            w = Writer(f, chunk_size=1 << 30, compression=CompressionType.ZSTD)
            _copy(log, w, data)
            w.finish()
            f.flush()
            os.fsync(f.fileno())
        _check(log, read_log(tmp), report)
        now = os.stat(path)
        if (now.st_size, now.st_mtime_ns, now.st_ino) != (before.st_size, before.st_mtime_ns, before.st_ino):
            raise LogError(f"{path}: changed while the robustness report was being recorded; left as it is")
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)  # the rename itself
    finally:
        os.close(fd)
    return path


def _copy(log: RunLog, w: Writer, report: bytes) -> None:
    """Every record of `log`'s data section into `w`, the report after the run's attachments."""
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    added = False
    for r in mr.frames(log._data, len(mr.MAGIC)):
        if r.op == mr.HEADER:
            w.start(*mr.header(r))
            continue
        if r.op == mr.ATTACHMENT:
            create, when, name, media, body = _attachment(r)
            if name != layout.ROBUSTNESS:  # the previous report, if any, is replaced
                w.add_attachment(create, when, name, media, body)
            continue
        if not added:
            w.add_attachment(0, 0, layout.ROBUSTNESS, robust_record.MEDIA, report)
            added = True
        if r.op == mr.METADATA:
            w.add_metadata(*mr.metadata(r))
        elif r.op in (mr.SCHEMA, mr.CHANNEL):
            _inner(r, w, schemas, channels)
        elif r.op == mr.CHUNK:
            for x in mr.chunk_records(r):
                _inner(x, w, schemas, channels)
            w.flush()  # one chunk per original chunk: a generation stays whole in its own
        elif r.op == _MESSAGE_INDEX:
            pass
        elif r.op == mr.DATA_END:
            return
        else:
            raise LogError(f"{log.path}: record of opcode {r.op:#x} at byte {r.offset} in the data section; "
                           "not copied, the log is left as it is")  # fmt: skip
    raise LogError(f"{log.path}: no data-end record; the log is left as it is")


def _inner(r: mr.Record, w: Writer, schemas: dict[int, int], channels: dict[int, int]) -> None:
    c = mr.Cursor(r.body, r.offset)
    if r.op == mr.SCHEMA:
        sid, name, encoding = c.u16(), c.string(), c.string()
        schemas[sid] = w.register_schema(name, encoding, c.take(c.u32()))
    elif r.op == mr.CHANNEL:
        cid, sid, topic, encoding = c.u16(), c.u16(), c.string(), c.string()
        channels[cid] = w.register_channel(topic, encoding, schemas.get(sid, 0), c.str_map())
    elif r.op == mr.MESSAGE:
        cid, seq, log_time, publish = c.u16(), c.u32(), c.u64(), c.u64()
        w.add_message(channels[cid], log_time=log_time, data=c.rest(), publish_time=publish, sequence=seq)


def _attachment(r: mr.Record) -> tuple[int, int, str, str, bytes]:
    """(create time, log time, name, media type, data) of an attachment (CRC-checked when read)."""
    mr.attachment(r)
    c = mr.Cursor(r.body, r.offset)
    create, when, name, media = c.u64(), c.u64(), c.string(), c.string()
    return create, when, name, media, c.take(c.u64())


def _check(old: RunLog, new: RunLog, report: dict[str, Any]) -> None:
    """The rewritten log holds what the original did, and the report."""
    same = {
        "run": old.run == new.run,
        "metadata": old.metadata == new.metadata,
        "attachments": (old.mjcf, old.config_toml, old.spec_json, old.library)
        == (new.mjcf, new.config_toml, new.spec_json, new.library),
        "generations": sorted(old.generations) == sorted(new.generations) and new.complete and not new.damage,
        "report": new.robustness == report,
    }
    if same["generations"]:
        same["messages"] = all(old.raw_messages(g) == new.raw_messages(g) for g in old.generations)
    bad = [k for k, ok in same.items() if not ok]
    if bad:
        raise LogError(f"{old.path}: its rewrite with the robustness report differs in {', '.join(bad)}; "
                       "the log is left as it is")  # fmt: skip
