"""JAX's persistent compilation cache, on by default for the command line.

A compiled generation chunk or rollout is written to a folder and a later process with the
same program loads it instead of compiling (tracing still runs). The folder:
`MJX_BIPED_COMPILE_CACHE` (a path; `off` or `0`: no cache), else `JAX_COMPILATION_CACHE_DIR`
if the user set it, else `$XDG_CACHE_HOME/mjx-biped/jax` (`~/.cache/mjx-biped/jax`).
A cached program is the program: results are bit-identical with or without it.
"""

from __future__ import annotations

import os
import sys
from collections.abc import MutableMapping
from pathlib import Path

ENV = "MJX_BIPED_COMPILE_CACHE"
JAX_ENV = "JAX_COMPILATION_CACHE_DIR"
OFF = ("off", "0", "")


def default_dir(environ: MutableMapping[str, str] = os.environ) -> Path:
    base = environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "mjx-biped" / "jax"


def folder(environ: MutableMapping[str, str] = os.environ) -> Path | None:
    """Where the cache goes for this environment (None: off)."""
    ours = environ.get(ENV)
    if ours is not None:
        return None if ours.strip().lower() in OFF else Path(ours).expanduser()
    if environ.get(JAX_ENV):
        return Path(environ[JAX_ENV]).expanduser()
    return default_dir(environ)


def configure(environ: MutableMapping[str, str] = os.environ) -> Path | None:
    """Point JAX's persistent cache at `folder()`; before JAX is imported through the environment
    (nothing is imported here), after it through its config. Returns the folder (None: off)."""
    where = folder(environ)
    value = str(where) if where else ""
    if "jax" in sys.modules:
        import jax

        jax.config.update("jax_compilation_cache_dir", value or None)
    else:
        environ[JAX_ENV] = value
    return where
