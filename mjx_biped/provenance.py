"""What code and packages made a result: a digest of the simulation and fitness source, versions.

Logs and checkpoints store both, so replay and resume can tell a changed program from a
damaged file.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import platform
from pathlib import Path

_VERSIONS = ("jax", "jaxlib", "mujoco", "mujoco-mjx", "numpy", "mcap", "mjx-biped")

# the modules a champion's episodes and fitness are computed by: their source, hashed,
# tells replay whether a mismatch may come from changed code rather than a damaged log
SIM_MODULES = ("mjx_biped.model", "mjx_biped.coords", "mjx_biped.controllers", "mjx_biped.disturbance",
               "mjx_biped.feet", "mjx_biped.episode", "mjx_biped.evaluate", "fitness.base")  # fmt: skip


def code_digest(fitness_module: str) -> str:
    """sha256 (first 16 hex digits) of the simulation modules' and the fitness module's source."""
    h = hashlib.sha256()
    for name in (*SIM_MODULES, fitness_module):
        h.update(name.encode())
        h.update(Path(importlib.import_module(name).__file__).read_bytes())
    return h.hexdigest()[:16]


def package_versions() -> dict[str, str]:
    """Python's and each package's installed version ('not installed' where absent)."""
    out = {"python": platform.python_version()}
    for name in _VERSIONS:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
