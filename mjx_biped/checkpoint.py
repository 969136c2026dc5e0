"""GA checkpoints: the whole GA state, the history so far and JSON metadata in one `.npz`.

No pickle: arrays only (`allow_pickle=False`), the metadata is UTF-8 JSON stored as a
uint8 array. Written to a temp file and renamed, so a checkpoint is whole or absent.
Loading checks every array against the state the experiment would build (names, shapes,
dtypes), so a checkpoint of another experiment or a damaged file is a `LogError`.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import jax
import numpy as np

from mjx_biped.errors import LogError
from mjx_biped.ga.state import GAState

FORMAT = "mjx-biped-ga-checkpoint/1"
NAME_RE = re.compile(r"^gen_(\d{6,})\.npz$")


def _leaves(state: GAState) -> list[tuple[str, Any]]:
    flat, _ = jax.tree_util.tree_flatten_with_path(state)
    return [("state" + jax.tree_util.keystr(path), leaf) for path, leaf in flat]


def path_for(directory: Path, generation: int) -> Path:
    return Path(directory) / f"gen_{generation:06d}.npz"


def save(path: str | os.PathLike, state: GAState, history: dict[str, np.ndarray], meta: dict) -> Path:
    """Write state + history columns + metadata atomically; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {name: np.asarray(leaf) for name, leaf in _leaves(state)}
    arrays.update({f"history.{k}": np.asarray(v) for k, v in history.items()})
    arrays["meta"] = np.frombuffer(json.dumps({"format": FORMAT, **meta}).encode(), np.uint8)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def load(path: str | os.PathLike, template: GAState) -> tuple[GAState, dict[str, np.ndarray], dict]:
    """(state, history, meta) from a checkpoint; `template` gives the expected structure and shapes."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        meta = json.loads(bytes(data.pop("meta")).decode())
    except FileNotFoundError:
        raise LogError(f"{path}: no such checkpoint") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError, UnicodeDecodeError) as e:
        raise LogError(f"{path}: not a readable checkpoint ({type(e).__name__}: {e})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise LogError(f"{path}: not a {FORMAT} file")
    leaves = []
    for name, want in _leaves(template):
        if name not in data:
            raise LogError(f"{path}: {name} is missing")
        got = data[name]
        if got.shape != np.shape(want) or got.dtype != np.asarray(want).dtype:
            raise LogError(
                f"{path}: {name} is {got.dtype}{list(got.shape)}, the experiment needs "
                f"{np.asarray(want).dtype}{list(np.shape(want))}"
            )
        leaves.append(got)
    state = jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(template), leaves)
    history = {k[len("history.") :]: v for k, v in data.items() if k.startswith("history.")}
    return state, history, meta


def generations(directory: str | os.PathLike) -> list[int]:
    """Generations of the checkpoints in `directory`, ascending."""
    d = Path(directory)
    if not d.is_dir():
        return []
    return sorted(int(m.group(1)) for p in d.iterdir() if (m := NAME_RE.match(p.name)))


def prune(directory: str | os.PathLike, keep: int) -> None:
    """Delete all but the `keep` latest checkpoints."""
    for g in generations(directory)[:-keep]:
        path_for(Path(directory), g).unlink(missing_ok=True)
