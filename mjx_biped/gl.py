"""MuJoCo's OpenGL backend, checked before MuJoCo is imported.

MuJoCo picks its backend from MUJOCO_GL when it is first imported, and an unknown value (or,
with some PyOpenGL versions, osmesa without libOSMesa) makes that import fail: every command
would crash, even `--help`. `import_mujoco` imports it with rendering disabled instead when
the backend cannot work, and keeps the reason in `PROBLEM` for the commands that render.

`guard_imports` makes that happen whenever mujoco is first imported, by any module, without
importing it now: `mjx-biped --help` loads neither MuJoCo nor JAX (seconds saved). Once mujoco is
in, its warnings (a diverging simulation's BADQACC, which the native peer reads from
`MjData.warning` and counts as a fall) go to stderr, each kind once, instead of to stdout and to a
MUJOCO_LOG.TXT in the current directory (`warn_once`).
"""

from __future__ import annotations

import contextlib
import ctypes.util
import importlib.abc
import io
import os
import sys
from collections.abc import Callable, Iterator, Mapping
from types import ModuleType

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


@contextlib.contextmanager
def _mujoco_gl() -> Iterator[None]:
    """Around mujoco's first import: MUJOCO_GL=disable while it runs if the backend cannot work
    (the reason kept in `PROBLEM`), the user's value restored after, for child processes."""
    global PROBLEM
    PROBLEM = problem(os.environ)
    saved = os.environ.get("MUJOCO_GL")
    if PROBLEM is not None:
        os.environ["MUJOCO_GL"] = "disable"  # read once, at import
    try:
        yield
    finally:
        if saved is not None:
            os.environ["MUJOCO_GL"] = saved


_WARNED: set[str] = set()  # the kinds of MuJoCo warning already printed (their text before " Time = ")


def warn_once(message: str) -> None:
    """MuJoCo's warning handler (`mujoco.set_mju_user_warning`): each kind of warning once on stderr,
    never MuJoCo's default (stdout, and MUJOCO_LOG.TXT in the current directory). Called from
    MuJoCo's threads too (the bindings take the GIL)."""
    kind = message.split(" Time = ")[0].strip()
    if kind not in _WARNED:
        _WARNED.add(kind)
        print(f"mujoco warning (further ones of this kind not shown): {message.strip()}", file=sys.stderr)


def _after_mujoco() -> None:
    import mujoco

    if mujoco.get_mju_user_warning() is None:  # a handler of the user's stays
        mujoco.set_mju_user_warning(warn_once)


@contextlib.contextmanager
def _quiet_mjx() -> Iterator[None]:
    """Around mujoco.mjx's import: its Warp notice kept off stdout (data: `info --mjcf > model.xml`),
    anything else it prints sent to stderr."""
    captured = io.StringIO()
    try:
        with contextlib.redirect_stdout(captured):
            yield
    finally:
        for line in captured.getvalue().splitlines():
            if not line.startswith(WARP_NOISE):
                print(line, file=sys.stderr)


def import_mujoco() -> None:
    """Import mujoco and mujoco.mjx now, guarded as `guard_imports` says. Idempotent."""
    _install()
    import mujoco.mjx  # noqa: F401


_AFTER_MJX: list[Callable[[], None]] = []  # run once mujoco.mjx is imported (guard_imports' after_mjx)


def _after_mjx() -> None:
    for hook in _AFTER_MJX:
        hook()


class _GuardedLoader(importlib.abc.Loader):
    """The real loader, its `exec_module` run inside `around`, then `after`; the module keeps the real one."""

    def __init__(self, loader: importlib.abc.Loader, around: Callable, after: Callable[[], None] | None):
        self.loader, self.around, self.after = loader, around, after

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module: ModuleType) -> None:
        module.__loader__ = module.__spec__.loader = self.loader  # importlib.resources etc. see the real one
        with self.around():
            self.loader.exec_module(module)
        if self.after is not None:
            self.after()


class _ImportGuard(importlib.abc.MetaPathFinder):
    """Finds `mujoco` and `mujoco.mjx` where the finders after it would, their loaders wrapped
    (`_GuardedLoader`); nothing else."""

    def find_spec(self, name, path, target=None):
        around = {"mujoco": _mujoco_gl, "mujoco.mjx": _quiet_mjx}.get(name)
        if around is None:
            return None
        others = (f for f in sys.meta_path if f is not self and hasattr(f, "find_spec"))
        spec = next((s for s in (f.find_spec(name, path, target) for f in others) if s is not None), None)
        if spec is not None and spec.loader is not None:
            spec.loader = _GuardedLoader(spec.loader, around, _after_mjx if name == "mujoco.mjx" else _after_mujoco)
        return spec


def guard_imports(after_mjx: Callable[[], None]) -> None:
    """Whenever mujoco is first imported (by any module, later): as `import_mujoco` does it, and
    `after_mjx()` once mujoco.mjx is in. Imports nothing now; if they are already in, acts now. Idempotent."""
    if after_mjx not in _AFTER_MJX:
        _AFTER_MJX.append(after_mjx)
    _install()
    if "mujoco" in sys.modules:
        _after_mujoco()
    if "mujoco.mjx" in sys.modules:
        after_mjx()


def _install() -> None:
    if not any(isinstance(f, _ImportGuard) for f in sys.meta_path):
        sys.meta_path.insert(0, _ImportGuard())
