"""XLA:CPU's code generation and kernels fixed before JAX starts, so one config and seed give the same
bits on every x86-64 CPU with AVX2 (Intel or AMD, with or without AVX-512).

Left alone, what XLA:CPU runs depends on the CPU found: the instructions it compiles for, YNNPACK
fusions of small dots whose kernels are picked at run time, and oneDNN's matrix multiply behind
the dots it does not fuse, also picked at run time (measured: docs/reproducibility.md; a log
written on an Intel with AVX-512 replays on an AVX2 CPU only with all three fixed). `pin()` sets,
unless the user set them:

- `--xla_cpu_max_isa=AVX2` in `XLA_FLAGS`: no AVX-512 instructions even where the CPU has them;
- `--xla_cpu_experimental_ynn_fusion_type=` in `XLA_FLAGS`: no YNNPACK fusions;
- `ONEDNN_MAX_CPU_ISA=AVX2`: oneDNN's AVX2 kernels on every CPU.

(MJX's 7 x 7 Cholesky, a LAPACK call whose OpenBLAS kernels are picked per CPU, is written out in
XLA ops: `small_linalg`.) On other processors (aarch64) nothing is set and the bits are that CPU's.
`setting()` is what a run records (provenance); it says whether the pin took effect: a process whose
JAX backends started before this module ran keeps the host's code.
"""

from __future__ import annotations

import os
import platform
import shlex
import sys
from collections.abc import MutableMapping

ISA_FLAG = "--xla_cpu_max_isa"
YNN_FLAG = "--xla_cpu_experimental_ynn_fusion_type"
# not pinned, recorded: XLA:CPU's fusion emitters (default on); off, the classic emitters compile an MJX
# program in ~60 % of the time with other rounding (the test suite's setting: tests/conftest.py)
EMITTERS_FLAG = "--xla_cpu_use_fusion_emitters"
ONEDNN = "ONEDNN_MAX_CPU_ISA"
# XLA flags pinned on x86-64 (both exist in jaxlib 0.10.2 and 0.11.2; an unknown flag aborts XLA) ...
PINNED = {ISA_FLAG: "AVX2", YNN_FLAG: ""}
# ... and environment variables the kernels' libraries read when they first run (oneDNN: also its older name)
ENV_PINNED = {ONEDNN: "AVX2"}
ENV_ALIASES = {ONEDNN: (ONEDNN, "DNNL_MAX_CPU_ISA")}
X86 = ("x86_64", "amd64", "x86-64")
MARK = "MJX_BIPED_CPU_PIN"  # what pin() set, so that a child process (which inherits it) knows it is ours

_state: dict[str, str] = {}  # what pin() found and did, for setting()


def flags(value: str) -> dict[str, str]:
    """`--name=value` pairs of an XLA_FLAGS string (a bare `--name` maps to "true")."""
    out = {}
    for tok in shlex.split(value or ""):
        name, eq, v = tok.partition("=")
        out[name] = v if eq else "true"
    return out


def _backends_started() -> bool:
    if "jax" not in sys.modules:
        return False
    try:
        from jax._src import xla_bridge

        return bool(xla_bridge.backends_are_initialized())
    except Exception:  # a JAX without that internal: assume it may have started
        return True


def _env(environ: MutableMapping[str, str], name: str) -> str | None:
    return next((environ[n] for n in ENV_ALIASES[name] if n in environ), None)


def pin(environ: MutableMapping[str, str] = os.environ, machine: str | None = None) -> dict[str, str]:
    """Set `PINNED` in `environ["XLA_FLAGS"]` and `ENV_PINNED` in `environ` on x86-64, keeping whatever the
    user set there; returns `setting()`. Must run before JAX creates its CPU backend (importing JAX
    first is fine)."""
    machine = (machine or platform.machine()).lower()
    x86 = machine in X86
    marked = set(environ.get(MARK, "").split(","))
    xla = flags(environ.get("XLA_FLAGS", ""))
    add = [k for k in PINNED if k not in xla] if x86 else []
    if add:
        environ["XLA_FLAGS"] = " ".join(filter(None, [environ.get("XLA_FLAGS", "").strip(),
                                                      *(f"{k}={PINNED[k]}" for k in add)]))  # fmt: skip
    env_add = [k for k in ENV_PINNED if _env(environ, k) is None] if x86 else []
    for k in env_add:
        environ[k] = ENV_PINNED[k]
    xla = flags(environ.get("XLA_FLAGS", ""))
    ours = [k for k in PINNED if k in add or (k in marked and xla.get(k) == PINNED[k])]
    ours += [k for k in ENV_PINNED if k in env_add or (k in marked and _env(environ, k) == ENV_PINNED[k])]
    if ours:
        environ[MARK] = ",".join(ours)
    isa = xla.get(ISA_FLAG, "host")
    if isa != "host" and x86 and not {"avx2", "fma"} <= (host_features() or {"avx2", "fma"}):
        isa = f"{isa} (capped: this CPU lacks AVX2/FMA)"
    _state.clear()
    _state.update(
        machine=machine,
        cpu_isa=isa,
        ynn_fusions="off" if xla.get(YNN_FLAG, "on") == "" else "on",
        fusion_emitters="off" if xla.get(EMITTERS_FLAG, "true").lower() in ("false", "0") else "on",
        onednn_isa=_env(environ, ONEDNN) or "host",
        pinned_by=_who(x86, len(ours), len(PINNED) + len(ENV_PINNED)),
        effective="no: JAX's backends started before mjx_biped was imported" if _backends_started() else "yes",
    )
    return setting()


def _who(x86: bool, ours: int, every: int) -> str:
    if not x86:
        return "none (not x86-64)"
    return "mjx-biped" if ours == every else "user" if not ours else "mjx-biped and user"


def setting() -> dict[str, str]:
    """What decides XLA:CPU's bits in this process: machine (the architecture), cpu_isa (the
    instruction set pinned, `host` when none), ynn_fusions (on: library kernels picked per CPU),
    fusion_emitters (XLA's own code generators: `on`, its default, or `off`, the classic ones),
    onednn_isa (oneDNN's kernels for the dots XLA does not fuse; `host` when not pinned), pinned_by,
    and effective ("no: ..." when JAX's backends had started before `pin`: the host's code stands)."""
    if not _state:
        pin()
    return dict(_state)


def host_features() -> set[str]:
    """The CPU's feature flags (Linux /proc/cpuinfo; empty where unknown)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()
