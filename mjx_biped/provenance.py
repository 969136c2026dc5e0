"""What made a result: a digest of the simulation and fitness source, versions, and what decides its bits.

Logs and checkpoints store them, so replay and resume can tell a changed program (or another
machine setting) from a damaged file.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.metadata
import os
import platform
from pathlib import Path

from mjx_biped import cpu_codegen

_VERSIONS = ("jax", "jaxlib", "mujoco", "mujoco-mjx", "numpy", "scipy", "mcap", "mjx-biped")

# the modules a champion's episodes and fitness are computed by: their source, hashed,
# tells replay whether a mismatch may come from changed code rather than a damaged log
SIM_MODULES = ("mjx_biped.sim.model", "mjx_biped.sim.coords", "mjx_biped.sim.controllers", "mjx_biped.sim.disturbance",
               "mjx_biped.sim.feet", "mjx_biped.sim.episode", "mjx_biped.problem.evaluate", "fitness.base")  # fmt: skip

# what decides the bits of a program's results, besides the code and the inputs: the packages that
# compile and simulate, XLA:CPU's code generation (`cpu_codegen`), and the device it runs on
BITS_PACKAGES = ("jax", "jaxlib", "mujoco", "mujoco-mjx")
CPU_KEYS = ("cpu_machine", "cpu_isa", "cpu_ynn_fusions", "cpu_fusion_emitters", "cpu_onednn_isa", "cpu_pin_effective")
# what a record written before a key was recorded ran under: XLA's default (nothing mjx-biped set)
BEFORE_RECORDED = {"cpu_fusion_emitters": "on"}
# gpu_deterministic_ops: recorded for GPU programs only; off, two runs on one GPU part in the last
# bits of reductions' sums (measured on an H100, docs/reproducibility.md)
GPU_KEYS = ("gpu_deterministic_ops",)
DEVICE_KEYS = ("platform", "device_kind", *GPU_KEYS)
BITS_KEYS = (*DEVICE_KEYS, *CPU_KEYS, *BITS_PACKAGES)
BITS_PREFIX = "bits."  # their keys in an MCAP log's metadata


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


def bits(device=None) -> dict[str, str]:
    """`BITS_KEYS` for programs run on `device` (default JAX's first) in this process: its platform
    and kind, XLA:CPU's setting (which also decides the CPU re-simulations of a GPU run), versions."""
    import jax  # here, not at import: `cpu_codegen.pin` must run before JAX starts

    d = device if device is not None else jax.devices()[0]
    cpu = cpu_codegen.setting()
    versions = package_versions()
    out = {"platform": d.platform, "device_kind": d.device_kind, "cpu_machine": cpu["machine"],
           "cpu_isa": cpu["cpu_isa"], "cpu_ynn_fusions": cpu["ynn_fusions"],
           "cpu_fusion_emitters": cpu["fusion_emitters"], "cpu_onednn_isa": cpu["onednn_isa"],
           "cpu_pin_effective": cpu["effective"]}  # fmt: skip
    if d.platform == "gpu":
        out["gpu_deterministic_ops"] = gpu_deterministic_ops()
    return {**out, **{k: versions[k] for k in BITS_PACKAGES}}


def gpu_deterministic_ops() -> str:
    """`on` where XLA_FLAGS asks XLA:GPU for deterministic ops (the last such flag wins), else `off`."""
    value = cpu_codegen.flags(os.environ.get("XLA_FLAGS", "")).get("--xla_gpu_deterministic_ops", "false")
    return "on" if value.lower() in ("true", "1") else "off"


def with_defaults(recorded: dict) -> dict:
    """`recorded` bits with `BEFORE_RECORDED` filled in where a CPU setting was recorded without them."""
    if "cpu_machine" not in recorded:
        return dict(recorded)
    return {**BEFORE_RECORDED, **recorded}


def differences(recorded: dict, now: dict, keys: tuple[str, ...] = BITS_KEYS) -> list[str]:
    """`key: recorded -> now` for each of `keys` that differs (`unrecorded` where a side lacks it; a key
    recorded only later counts at its `BEFORE_RECORDED` value on either side)."""
    recorded, now = with_defaults(recorded), with_defaults(now)
    return [f"{k}: {recorded.get(k, 'unrecorded')} -> {now.get(k, 'unrecorded')}" for k in keys
            if str(recorded.get(k, "unrecorded")) != str(now.get(k, "unrecorded"))]  # fmt: skip


def recorded_bits(metadata: dict) -> dict[str, str]:
    """The `bits()` an MCAP log's metadata records ({} for a log written before them; `BEFORE_RECORDED`
    for a key recorded only later)."""
    return with_defaults({k[len(BITS_PREFIX) :]: v for k, v in metadata.items() if k.startswith(BITS_PREFIX)})


def run_bits(ga_device=None) -> dict[str, dict[str, str]]:
    """What decides a run's bits: `ga`, the GA's device (default JAX's first), and `resim`, the CPU
    that re-simulates its champions alone (history's *_resim columns, the log, champion.json)."""
    import jax

    return {"ga": bits(ga_device), "resim": bits(jax.devices("cpu")[0])}


def run_differences(recorded: dict, now: dict) -> list[str]:
    """`run_bits` that differ, as `ga.key: recorded -> now` (`unrecorded` for what a run written
    before them lacks)."""
    return [f"{part}.{d}" for part in ("ga", "resim") for d in differences(recorded.get(part) or {}, now[part])]


CONFIG_HEADER = "# what decided this run's bits (mjx-biped --resume and replay compare them; not read as config):"


def config_header(run: dict[str, dict[str, str]]) -> str:
    """The comment block a run's config.toml starts with: `run_bits`, one `# part.key = "value"` a line."""
    lines = [CONFIG_HEADER] + [f'#   {part}.{k} = "{v}"' for part, b in run.items() for k, v in b.items()]
    return "\n".join(lines) + "\n\n"


def strip_config_header(text: str) -> str:
    """A config.toml's text without its `config_header` (unchanged if it has none)."""
    if not text.startswith(CONFIG_HEADER):
        return text
    head, sep, rest = text.partition("\n\n")
    return rest if sep else ""
