"""The campaign's state as what a device machine hands back: a few files, none over 16 MiB, 2 folders deep.

The work folder (member folders with their latest checkpoint, the sweeps' reports, figures' files)
is one deterministic `.tar.xz` stream split into parts of at most `PART_BYTES`, with a manifest
(format, parts with size and sha256, the files inside). Unpacking checks every part against the
manifest first, and extracts only regular files and folders under the target (tarfile's `data`
filter's rules), so a damaged, truncated or missing part is a one-line `StateError`.
"""

from __future__ import annotations

import hashlib
import io
import json
import lzma
import tarfile
from pathlib import Path, PurePosixPath

from mjx_biped.errors import BipedError

FORMAT = "mjx-biped-campaign-state/1"
MANIFEST = "manifest.json"
PART = "state.tar.xz.{:02d}"
PART_BYTES = 16 * 2**20 - 4096  # below the device's 16 MiB a file, with room to spare
MAX_FILES = 8  # what comes back from a device call: files...
MAX_DEPTH = 2  # ...and folders deep
# what the state keeps of a work folder: no plots (regenerated), no champion logs (the sweeps run --no-mcap)
SKIP_SUFFIXES = (".png", ".gif", ".tmp")


class StateError(BipedError):
    """The packed state is damaged, missing, or would not fit what a device call hands back."""


def _kept(path: Path, root: Path) -> bool:
    rel = path.relative_to(root)
    return (
        path.is_file()
        and not path.is_symlink()
        and path.suffix not in SKIP_SUFFIXES
        and not any(part.startswith(".") for part in rel.parts)
    )


def pack(work: Path, dest: Path, max_parts: int = MAX_FILES, part_bytes: int = PART_BYTES) -> dict:
    """Pack `work` into `dest` (manifest + parts, the folder emptied of older parts first); returns the manifest."""
    files = sorted(p for p in work.rglob("*") if _kept(p, work)) if work.is_dir() else []
    buf = io.BytesIO()
    with lzma.open(buf, "wb", preset=6) as xz, tarfile.open(fileobj=xz, mode="w", format=tarfile.PAX_FORMAT) as tar:
        for p in files:
            info = tarfile.TarInfo(p.relative_to(work).as_posix())
            info.size, info.mode, info.mtime = p.stat().st_size, 0o644, 0  # the same files pack to the same bytes
            with open(p, "rb") as f:
                tar.addfile(info, f)
    data = buf.getvalue()
    parts = [data[i : i + part_bytes] for i in range(0, len(data), part_bytes)] or [b""]
    if len(parts) > max_parts:
        raise StateError(
            f"the packed state is {len(data) / 2**20:.1f} MiB: {len(parts)} parts of "
            f"{part_bytes / 2**20:.0f} MiB, more than the {max_parts} a device call hands back"
        )
    dest.mkdir(parents=True, exist_ok=True)
    for old in dest.glob("state.tar.xz.*"):
        old.unlink()
    manifest = {"format": FORMAT, "bytes": len(data), "files": [p.relative_to(work).as_posix() for p in files],
                "parts": []}  # fmt: skip
    for i, chunk in enumerate(parts):
        (dest / PART.format(i)).write_bytes(chunk)
        manifest["parts"].append(
            {"name": PART.format(i), "size": len(chunk), "sha256": hashlib.sha256(chunk).hexdigest()}
        )
    (dest / MANIFEST).write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest


def read_manifest(src: Path) -> dict:
    """The manifest of packed state in `src`, checked for its form; a StateError otherwise."""
    try:
        m = json.loads((src / MANIFEST).read_text())
    except FileNotFoundError:
        raise StateError(f"{src}: no packed state ({MANIFEST} is missing)") from None
    except (OSError, ValueError) as e:
        raise StateError(f"{src / MANIFEST}: not a readable manifest ({type(e).__name__})") from None
    ok = isinstance(m, dict) and m.get("format") == FORMAT and isinstance(m.get("parts"), list)
    ok = ok and all(isinstance(p, dict) and {"name", "size", "sha256"} <= set(p) for p in m["parts"])
    if not ok or any(PurePosixPath(p["name"]).name != p["name"] for p in m["parts"]):
        raise StateError(f"{src / MANIFEST}: not a {FORMAT} manifest")
    return m


def read_parts(src: Path) -> bytes:
    """The packed stream: every part present, of its size and sha256."""
    data = []
    for p in read_manifest(src)["parts"]:
        path = src / p["name"]
        if not path.is_file():
            raise StateError(f"{path}: a part of the packed state is missing")
        chunk = path.read_bytes()
        if len(chunk) != p["size"] or hashlib.sha256(chunk).hexdigest() != p["sha256"]:
            raise StateError(f"{path}: damaged (its size or sha256 is not the manifest's)")
        data.append(chunk)
    return b"".join(data)


def unpack(src: Path, work: Path) -> list[str]:
    """Unpack the state in `src` into `work` (created; files there are replaced); returns the files."""
    data = read_parts(src)
    work.mkdir(parents=True, exist_ok=True)
    root = work.resolve()
    names = []
    try:
        with tarfile.open(fileobj=io.BytesIO(lzma.decompress(data)), mode="r:") as tar:
            for info in tar:
                target = (root / info.name).resolve()
                if not (info.isfile() or info.isdir()) or root not in target.parents:
                    raise StateError(f"{src}: the packed state holds {info.name!r}, not a file under its folder")
                if info.isdir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(tar.extractfile(info).read())
                names.append(info.name)
    except (lzma.LZMAError, tarfile.TarError, EOFError) as e:
        raise StateError(f"{src}: the packed state does not unpack ({type(e).__name__}: {e})") from None
    return names


def check_limits(folder: Path, max_files: int = MAX_FILES, max_bytes: int = 16 * 2**20, depth: int = MAX_DEPTH) -> None:
    """Raise StateError unless `folder` holds at most `max_files` files of `max_bytes`, `depth` folders deep."""
    files = [p for p in folder.rglob("*") if p.is_file()]
    if len(files) > max_files:
        raise StateError(f"{folder}: {len(files)} files, more than {max_files}")
    for p in files:
        rel = p.relative_to(folder)
        if p.stat().st_size > max_bytes or len(rel.parts) - 1 > depth:
            raise StateError(f"{folder}: {rel} is over {max_bytes} bytes or more than {depth} folders deep")
