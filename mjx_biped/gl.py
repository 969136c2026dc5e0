"""MuJoCo's OpenGL backend, checked before MuJoCo is imported.

MuJoCo picks its backend from MUJOCO_GL when it is first imported, and an unknown value (or,
with some PyOpenGL versions, osmesa without libOSMesa) makes that import fail: every command
would crash, even `--help`. `import_mujoco` imports it with rendering disabled instead when
the backend cannot work, and keeps the reason in `PROBLEM` for the commands that render.
"""

from __future__ import annotations

import contextlib
import ctypes.util
import io
import os
import sys
from collections.abc import Callable, Mapping

# MUJOCO_GL values that need a library we can look for, and the library's ctypes name
LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}
# values MuJoCo accepts that need no library check here (glfw/glx fail at render time, and fall back)
OTHER_VALUES = ("", "glfw", "glx", "disable", "disabled", "off", "false", "0", "enable", "enabled", "on", "true", "1")
# what mujoco-mjx prints on stdout when the optional Warp backend is not installed
WARP_NOISE = ("Failed to import warp", "Failed to import mujoco_warp")

PROBLEM: str | None = None  # why MuJoCo's renderer cannot run here (set by import_mujoco)


def problem(env: Mapping[str, str], find_library: Callable[[str], str | None] = ctypes.util.find_library) -> str | None:
    """Why MUJOCO_GL in `env` cannot work on this machine, in one line; None if it may."""
    gl = env.get("MUJOCO_GL", "").strip().lower()
    if gl in OTHER_VALUES:
        return None
    if gl not in LIBRARIES:
        return f"MUJOCO_GL={gl!r} is not a backend MuJoCo knows (egl, osmesa, glfw, glx)"
    if find_library(LIBRARIES[gl]) is None:
        return f"MUJOCO_GL={gl} needs lib{LIBRARIES[gl]}, which is not installed (try MUJOCO_GL=egl)"
    return None


def import_mujoco() -> None:
    """Import mujoco (with rendering disabled if MUJOCO_GL cannot work) and mujoco.mjx (its
    Warp notice kept off stdout, other output sent to stderr). Idempotent."""
    global PROBLEM
    if "mujoco" not in sys.modules:
        PROBLEM = problem(os.environ)
        saved = os.environ.get("MUJOCO_GL")
        if PROBLEM is not None:
            os.environ["MUJOCO_GL"] = "disable"  # read once, at import; restored for child processes
        try:
            import mujoco  # noqa: F401
        finally:
            if saved is not None:
                os.environ["MUJOCO_GL"] = saved
    if "mujoco.mjx" not in sys.modules:
        captured = io.StringIO()
        with contextlib.redirect_stdout(captured):  # stdout is data (`info --mjcf > model.xml`)
            import mujoco.mjx  # noqa: F401
        for line in captured.getvalue().splitlines():
            if not line.startswith(WARP_NOISE):
                print(line, file=sys.stderr)
