"""Traced generation chunks kept across processes, so a later run neither traces nor lowers them.

Tracing and lowering the GA's generation (MJX's step inside it) takes seconds of Python before
XLA compiles anything; the persistent compilation cache (`compile_cache`) only skips the
compile. Here the chunk is staged once as a `jax.export` program (StableHLO, serialized with
flatbuffers: data, no pickle) in the cache folder under a key of everything that shapes it:
the arguments' tree and shapes, the static program key, chunk size, the source of this
package, `genomes` and `fitness`, the JAX and MuJoCo versions and the device. A later process
with the same key deserializes it and compiles (from XLA's cache: a fraction of a second).
The program is the same either way: results are bit-identical (tests/test_program_cache.py).
A damaged entry (each file starts with its sha256) is ignored and written again.
"""

from __future__ import annotations

import hashlib
import os
import re
import uuid
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import mujoco
import numpy as np
from jax import export

from mjx_biped.run.generation import ChunkFn, Generations
from mjx_biped.sim import small_linalg

_PACKAGES = ("mjx_biped", "genomes", "fitness")
_ROOT = Path(__file__).resolve().parents[2]  # the repository: mjx_biped, genomes, fitness beside each other
# jax settings that change what a trace stages (`jax.export` neither records nor checks them)
_TRACE_SETTINGS = ("jax_enable_x64", "jax_default_matmul_precision", "jax_threefry_partitionable",
                   "jax_numpy_dtype_promotion", "jax_numpy_rank_promotion", "jax_softmax_custom_jvp")  # fmt: skip


def _sources() -> list[Path]:
    return [p for pkg in _PACKAGES for p in sorted((_ROOT / pkg).rglob("*.py"))]


def _digest_now() -> tuple[str, float]:
    h = hashlib.sha256()
    newest = 0.0
    for path in _sources():
        h.update(str(path.relative_to(_ROOT)).encode())
        h.update(path.read_bytes())
        newest = max(newest, path.stat().st_mtime)
    return h.hexdigest(), newest


# taken when the run loop is imported, i.e. of the code this process runs; a file edited since makes
# `source_changed()` true and the cache is bypassed (its key would name code this process did not load)
_SOURCE_DIGEST, _SOURCE_TIME = _digest_now()


def source_digest() -> str:
    """sha256 of every Python file of this package, `genomes` and `fitness`, as imported."""
    return _SOURCE_DIGEST


def source_changed() -> bool:
    return any(p.stat().st_mtime > _SOURCE_TIME for p in _sources())


def _trace_settings() -> str:
    values = [f"{name}={getattr(jax.config, name, None)!r}" for name in _TRACE_SETTINGS]
    try:  # everything JAX keys its own trace caches on, where this version has it
        from jax._src import config as jax_config

        values.append(re.sub(r" at 0x[0-9a-fA-F]+", "", repr(jax_config.trace_context())))
    except Exception:  # noqa: BLE001 (a private API: the list above still holds)
        pass
    return ";".join(values)


def key(leaves: list, in_tree: Any, static: Any) -> str:
    """The cache key of a program over `leaves` (with tree `in_tree`) and static description `static`."""
    dev = jax.devices()[0]
    parts = [
        source_digest(),
        jax.__version__,
        getattr(jax.lib, "__version__", ""),
        mujoco.__version__,
        f"{dev.platform}:{dev.device_kind}:{jax.device_count()}",
        _trace_settings(),
        f"small_linalg:{small_linalg.ENABLED}:{small_linalg.MAX_N}",
        # object addresses (MJX wraps its static numpy arrays) differ per process; what they hold is
        # fixed by the model config, which `static` (the program key) carries
        re.sub(r" at 0x[0-9a-fA-F]+", "", str(in_tree)),
        repr([(np.shape(a), str(jax.numpy.result_type(a))) for a in leaves]),
        repr(static),
    ]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:32]


def _read(path: Path) -> export.Exported | None:
    """The staged program at path, or None if it is missing, damaged or not one (its sha256 leads the file)."""
    try:
        data = path.read_bytes()
        digest, blob = data[:32], data[32:]
        if hashlib.sha256(blob).digest() != digest:
            return None
        return export.deserialize(bytearray(blob))
    except Exception:  # unreadable or not a program: stage it again
        return None


def _write(path: Path, blob: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{uuid.uuid4().hex}.tmp")
    tmp.write_bytes(hashlib.sha256(blob).digest() + blob)
    os.replace(tmp, path)  # a reader never sees half a file


def compiled_chunk(gens: Generations, state: Any, params: Any, context: Any, k: int, folder: Path,
                   static: Any) -> tuple[ChunkFn, bool]:  # fmt: skip
    """`gens.run(., ., ., k)` compiled for these arguments through the program folder; returns the
    function and whether the staged program came from the folder."""
    leaves, in_tree = jax.tree_util.tree_flatten((state, params, context))
    if source_changed():  # this process runs code older than the files: nothing to key it by
        return gens.compile(state, params, context, k=k), False
    # the GA's own constants too (bounds, sigma, structure), whatever `static` says
    ga = gens.ga
    own = hashlib.sha256(b"".join(np.asarray(a, np.float32).tobytes() for a in (ga.lower, ga.upper,
                                                                               ga.sigma))).hexdigest()  # fmt: skip
    path = Path(folder) / f"chunk-{key(leaves, in_tree, (static, k, own, gens.structure))}.jaxexport"
    try:
        return _through_folder(gens, state, params, context, k, path, leaves, in_tree)
    except Exception as e:  # noqa: BLE001 (an unwritable folder, an export JAX refuses: trace here)
        warnings.warn(f"program cache {path.parent}: {type(e).__name__}: {e}; compiling without it", stacklevel=2)
        return gens.compile(state, params, context, k=k), False


def _through_folder(gens: Generations, state: Any, params: Any, context: Any, k: int, path: Path, leaves: list,
                    in_tree: Any) -> tuple[ChunkFn, bool]:  # fmt: skip
    exported = _read(path)
    found = exported is not None
    out_tree = jax.tree_util.tree_structure(gens.abstract_run(state, params, context, k))
    if exported is not None and exported.out_tree.num_leaves != out_tree.num_leaves:
        exported, found = None, False
    if exported is None:
        chunk = gens.chunk(k)

        def flat(*xs):
            return jax.tree_util.tree_leaves(chunk(*jax.tree_util.tree_unflatten(in_tree, xs)))

        avals = [jax.ShapeDtypeStruct(np.shape(a), jax.numpy.result_type(a)) for a in leaves]
        exported = export.export(jax.jit(flat))(*avals)
        _write(path, exported.serialize())
    program = jax.jit(exported.call).lower(*leaves).compile()

    def run(s: Any, p: Any, c: Any) -> Any:
        return jax.tree_util.tree_unflatten(out_tree, program(*jax.tree_util.tree_leaves((s, p, c))))

    return run, found


def folder() -> Path | None:
    """The program folder: inside JAX's persistent compilation cache folder, if that is set (`compile_cache`),
    unless `MJX_BIPED_PROGRAM_CACHE` is `off` (the tests: XLA's cache only)."""
    if os.environ.get("MJX_BIPED_PROGRAM_CACHE", "").strip().lower() in ("off", "0"):
        return None
    where = jax.config.jax_compilation_cache_dir
    return Path(where) / "mjx-biped-programs" if where else None


def usable(shard: Callable | None, batched: bool) -> bool:
    """Whether a group's chunk goes through the program folder: one run on one device (a sharded or
    batched group keeps its placement, which an exported program would have to carry)."""
    return shard is None and not batched
