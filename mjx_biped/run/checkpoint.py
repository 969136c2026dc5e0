"""Checkpoints: a run's whole state (`run.generation.RunState`), the history so far and JSON metadata in one `.npz`.

No pickle: arrays only (`allow_pickle=False`), the metadata is UTF-8 JSON stored as a
uint8 array. Written to a temp file and renamed, so a checkpoint is whole or absent.
Loading checks every array against the state the experiment would build (names, shapes,
dtypes), the metadata and history against what `run_evolution` writes, so a checkpoint of
another experiment or a damaged file is a `LogError`.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
import zipfile
import zlib
from pathlib import Path
from typing import Any

import jax
import numpy as np

from mjx_biped.errors import LogError
from mjx_biped.problem.history import TIMING

FORMAT = "mjx-biped-ga-checkpoint/3"  # 3: the run state (GA state, key, elites' evaluations) of run.generation
NAME_RE = re.compile(r"^gen_(\d{6,})\.npz$")
# what `run_evolution` keeps in a checkpoint's meta (and reads back on resume), with its JSON types
META: dict[str, type | tuple[type, ...]] = {"generation": int, "fingerprint": str, "wall_s": (int, float), "name": str}
# every history has these columns (mjx_biped.problem.history); each fitness term adds <term>_champion, _mean and _std
HISTORY_COLUMNS = (
    "generation",
    "fitness_best",
    "fitness_mean",
    "fitness_std",
    "invalid",
    "best_ever",
    "sigma_mean",
    "diversity",
    "on_bound",
    "evaluated",
    *TIMING,
)


def _leaves(state: Any) -> list[tuple[str, Any]]:
    flat, _ = jax.tree_util.tree_flatten_with_path(state)
    return [("state" + jax.tree_util.keystr(path), leaf) for path, leaf in flat]


def path_for(directory: Path, generation: int) -> Path:
    return Path(directory) / f"gen_{generation:06d}.npz"


def save(path: str | os.PathLike, state: Any, history: dict[str, np.ndarray], meta: dict) -> Path:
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


def load(path: str | os.PathLike, template: Any) -> tuple[Any, dict[str, np.ndarray], dict]:
    """(state, history, meta) from a checkpoint; `template` gives the expected structure and shapes.
    The meta must hold `META` and the history what `run_evolution` saves: columns (g,), champions (g, G)."""
    path = Path(path)
    data, meta = _read(path)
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
    generation = int(state.generation)
    if generation < 0:
        raise LogError(f"{path}: state.generation is {generation}, must be >= 0")
    _check_meta(path, meta, generation)
    _check_history(path, history, generation, int(np.shape(template.ga.pool.genomes)[-1]))
    return state, history, meta


def peek(path: str | os.PathLike) -> tuple[dict, tuple[int, ...]]:
    """(meta, (N, G): the GA's pool) of a checkpoint, without a template: what resume checks against the
    experiment before building or compiling anything."""
    path = Path(path)
    data, meta = _read(path)
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise LogError(f"{path}: not a {FORMAT} file")
    name = "state.ga.pool.genomes"
    if name not in data:
        raise LogError(f"{path}: {name} is missing")
    return meta, tuple(int(n) for n in data[name].shape)


def _read(path: Path) -> tuple[dict[str, np.ndarray], Any]:
    """The arrays of an `.npz` and its decoded JSON meta; anything unreadable is a LogError."""
    try:
        z = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise LogError(f"{path}: no such checkpoint") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as e:
        raise LogError(f"{path}: not a readable checkpoint ({type(e).__name__}: {e})") from None
    if not isinstance(z, np.lib.npyio.NpzFile):  # a lone .npy array (renamed), not an archive
        raise LogError(f"{path}: not a readable checkpoint (a single .npy array, not an .npz archive)")
    try:
        with z:
            data = {k: z[k] for k in z.files}
        meta = json.loads(bytes(data.pop("meta")).decode())
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error, UnicodeDecodeError) as e:
        raise LogError(f"{path}: not a readable checkpoint ({type(e).__name__}: {e})") from None
    return data, meta


def _check_meta(path: Path, meta: dict, generation: int) -> None:
    for key, kind in META.items():
        if key not in meta:
            raise LogError(f"{path}: meta.{key} is missing")
        v = meta[key]
        if isinstance(v, bool) or not isinstance(v, kind):
            names = " or ".join(k.__name__ for k in (kind if isinstance(kind, tuple) else (kind,)))
            raise LogError(f"{path}: meta.{key}: expected {names}, got {type(v).__name__} {v!r}")
    if not (math.isfinite(meta["wall_s"]) and meta["wall_s"] >= 0):
        raise LogError(f"{path}: meta.wall_s: must be finite and >= 0, got {meta['wall_s']!r}")
    if meta["generation"] != generation:
        raise LogError(f"{path}: meta.generation is {meta['generation']}, state.generation is {generation}")


def _check_history(path: Path, history: dict[str, np.ndarray], generation: int, genes: int) -> None:
    """What `save` is given by `run_evolution`: nothing at generation 0, else every column (g,) and
    history.champion (g, G), with the generations 0..g-1 in order."""
    if not history and generation == 0:
        return
    if "champion" not in history:
        raise LogError(f"{path}: history.champion is missing (the run is at generation {generation})")
    champ = history["champion"]
    if champ.shape != (generation, genes) or champ.dtype.kind != "f":
        raise LogError(
            f"{path}: history.champion is {champ.dtype}{list(champ.shape)}, expected float[{generation}, {genes}]"
        )
    columns = {k: v for k, v in history.items() if k != "champion"}
    terms = [k[: -len("_champion")] for k in columns if k.endswith("_champion")]
    for name in (*HISTORY_COLUMNS, *(f"{t}_{s}" for t in terms for s in ("mean", "std"))):
        if name not in columns:
            raise LogError(f"{path}: history.{name} is missing")
    for name, col in columns.items():
        if col.shape != (generation,) or col.dtype.kind not in "biuf":
            raise LogError(f"{path}: history.{name} is {col.dtype}{list(col.shape)}, expected numbers [{generation}]")
    if not np.array_equal(columns["generation"], np.arange(generation)):
        raise LogError(f"{path}: history.generation is not 0..{generation - 1} in order")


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
