"""A strict, bounded MCAP record parser for reading logs that may be truncated or damaged.

`mcap`'s own readers trust lengths and skip CRCs (attachments); a log cut by a crash or
damaged on disk must give clean errors instead: every read here is bounds-checked,
chunks are decompressed to at most their declared size and CRC-checked, attachments
are CRC-checked. `Damaged` says what broke and where; the reader turns it into a
LogError or into "the generations before this point".
"""

from __future__ import annotations

import dataclasses
import io
import struct
import zlib
from collections.abc import Iterator

import zstandard

MAGIC = b"\x89MCAP0\r\n"
HEADER, FOOTER, SCHEMA, CHANNEL, MESSAGE, CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
ATTACHMENT, METADATA, DATA_END = 0x09, 0x0C, 0x0F
_MAX_CHUNK = 1 << 30  # bytes, uncompressed


class Damaged(Exception):
    """The bytes at `offset` are not a valid record."""

    def __init__(self, offset: int, what: str):
        super().__init__(f"{what} at byte {offset}")
        self.offset = offset


@dataclasses.dataclass(frozen=True)
class Record:
    op: int
    offset: int  # of the opcode byte, in the file (or in the chunk for chunk records)
    body: bytes


class Cursor:
    """Exact little-endian reads from a record body; running out is `Damaged`."""

    def __init__(self, body: bytes, offset: int):
        self.body, self.pos, self.offset = body, 0, offset

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > len(self.body):
            raise Damaged(self.offset, f"record field of {n} bytes runs past the record end")
        out = self.body[self.pos : self.pos + n]
        self.pos += n
        return out

    def u16(self) -> int:
        return struct.unpack("<H", self.take(2))[0]

    def u32(self) -> int:
        return struct.unpack("<I", self.take(4))[0]

    def u64(self) -> int:
        return struct.unpack("<Q", self.take(8))[0]

    def string(self) -> str:
        raw = self.take(self.u32())
        try:
            return raw.decode("utf-8")
        except UnicodeDecodeError:
            raise Damaged(self.offset, "string is not UTF-8") from None

    def str_map(self) -> dict[str, str]:
        inner = Cursor(self.take(self.u32()), self.offset)
        out = {}
        while inner.pos < len(inner.body):
            k = inner.string()
            out[k] = inner.string()
        return out

    def rest(self) -> bytes:
        return self.take(len(self.body) - self.pos)


def frames(data: bytes, start: int, base: int = 0) -> Iterator[Record]:
    """Records from `start`; a record that runs past the end is `Damaged` (truncation)."""
    pos, n = start, len(data)
    while pos < n:
        if pos + 9 > n:
            raise Damaged(base + pos, "truncated record header")
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        if length > n - pos - 9:
            raise Damaged(base + pos, f"record of {length} bytes runs past the end")
        yield Record(op, base + pos, data[pos + 9 : pos + 9 + length])
        pos += 9 + length


def check_magic(data: bytes) -> None:
    if data[: len(MAGIC)] != MAGIC:
        raise Damaged(0, "no MCAP magic")


@dataclasses.dataclass(frozen=True)
class Message:
    channel_id: int
    log_time: int
    data: bytes


def message(r: Record) -> Message:
    c = Cursor(r.body, r.offset)
    channel_id, _seq, log_time, _pub = c.u16(), c.u32(), c.u64(), c.u64()
    return Message(channel_id, log_time, c.rest())


def schema(r: Record) -> tuple[int, str, str, bytes]:
    c = Cursor(r.body, r.offset)
    return c.u16(), c.string(), c.string(), c.take(c.u32())


def channel(r: Record) -> tuple[int, int, str, str]:
    c = Cursor(r.body, r.offset)
    cid, sid, topic, encoding = c.u16(), c.u16(), c.string(), c.string()
    c.str_map()
    return cid, sid, topic, encoding


def header(r: Record) -> tuple[str, str]:
    c = Cursor(r.body, r.offset)
    return c.string(), c.string()


def metadata(r: Record) -> tuple[str, dict[str, str]]:
    c = Cursor(r.body, r.offset)
    return c.string(), c.str_map()


def attachment(r: Record) -> tuple[str, str, bytes]:
    """(name, media type, data), CRC-checked."""
    c = Cursor(r.body, r.offset)
    c.u64(), c.u64()
    name, media = c.string(), c.string()
    data = c.take(c.u64())
    crc = c.u32()
    if crc and zlib.crc32(r.body[:-4]) != crc:
        raise Damaged(r.offset, f"attachment {name!r} fails its CRC")
    return name, media, data


def chunk_records(r: Record) -> list[Record]:
    """The records inside a chunk: decompressed to its declared size, CRC-checked."""
    c = Cursor(r.body, r.offset)
    c.u64(), c.u64()
    size, crc, compression = c.u64(), c.u32(), c.string()
    payload = c.take(c.u64())
    if size > _MAX_CHUNK:
        raise Damaged(r.offset, f"chunk declares {size} uncompressed bytes")
    if compression == "":
        data = payload
    elif compression == "zstd":
        try:
            with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(payload)) as z:
                data = z.read(size + 1)
        except zstandard.ZstdError as e:
            raise Damaged(r.offset, f"chunk does not decompress ({e})") from None
    else:
        raise Damaged(r.offset, f"chunk compression {compression!r} is not supported (zstd or none)")
    if len(data) != size:
        raise Damaged(r.offset, f"chunk holds {len(data)} bytes, declares {size}")
    if crc and zlib.crc32(data) != crc:
        raise Damaged(r.offset, "chunk fails its CRC")
    return list(frames(data, 0, base=r.offset))
