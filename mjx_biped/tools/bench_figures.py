"""The performance figures `mjx-biped bench --figures` reports, each against its target and with
its baseline measured in the same run (docs/perf-notes.md says what bounds each).

A figure is a function of `FigureSpec` returning a dict with `value` (the figure), `target`,
`met`, and what it came from. Whole GA runs go through `mjx-biped evolve` in a child process,
each with a fresh persistent compilation cache unless the figure is about the cache, so
"wall incl. compile" means a first run. Figures by name: `FIGURES`.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from mjx_biped.errors import ConfigError
from mjx_biped.sim import model
from mjx_biped.tools import bench

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"


@dataclasses.dataclass(frozen=True)
class FigureSpec:
    """What the figures run: generations of the seed-scale runs (fewer than 200 projects the rest
    from the measured generations), and the solver the experiments use."""

    generations: int = 200
    walk_generations: int = 200
    repeats: int = 3
    iterations: int = 1
    ls_iterations: int = 4
    timeout_s: float = 900.0  # per child run

    def __post_init__(self) -> None:
        for key in ("generations", "walk_generations", "repeats", "iterations", "ls_iterations"):
            if getattr(self, key) < 1:
                raise ConfigError(f"--{key.replace('_', '-')}: must be >= 1, got {getattr(self, key)}")


def evolve(config: str, out: Path, sets: list[str], cache: Path | None, mcap: bool, timeout: float,
           env: dict | None = None) -> dict:  # fmt: skip
    """Run `mjx-biped evolve` in a child process: its summary.json plus the process wall."""
    cmd = [sys.executable, "-m", "mjx_biped.cli.main", "evolve", str(EXPERIMENTS / config), "--out", str(out),
           "--quiet", "--overwrite", *(a for s in sets for a in ("--set", s))]  # fmt: skip
    cmd += [] if mcap else ["--no-mcap"]
    child = {**os.environ, **(env or {}), "XLA_PYTHON_CLIENT_PREALLOCATE": "false"}
    child["MJX_BIPED_COMPILE_CACHE"] = str(cache) if cache else "off"
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=child, capture_output=True, text=True, timeout=timeout)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()[-800:]}")
    summary = json.loads((out / "summary.json").read_text())
    keep = ("generations_done", "population", "wall_s", "compile_s", "resim_s", "steps_per_s_mean", "best_fitness")
    return {"command": " ".join(cmd[1:]), "process_wall_s": wall, **{k: summary.get(k) for k in keep}}


def _solver(spec: FigureSpec) -> list[str]:
    return [f"model.iterations={spec.iterations}", f"model.ls_iterations={spec.ls_iterations}"]


def _seed_scale(spec: FigureSpec, config: str, generations: int, target: float) -> dict:
    """A seed-scale run's process wall (fresh compile cache); fewer generations: projected to 200."""
    with tempfile.TemporaryDirectory() as tmp:
        sets = _solver(spec) + [f"run.generations={generations}"]
        r = evolve(config, Path(tmp) / "run", sets, Path(tmp) / "cache", True, spec.timeout_s)
    per_gen = (r["wall_s"] - r["compile_s"]) / generations
    value = r["process_wall_s"] + per_gen * (200 - generations)
    return {"value": value, "unit": "s", "target": target, "met": value <= target, "projected": generations < 200,
            "per_generation_s": per_gen, "run": r}  # fmt: skip


def stand_run(spec: FigureSpec) -> dict:
    """Seed-scale standing (stand_ga_pd: 1000 x 200, 3 s), process wall including compile."""
    return _seed_scale(spec, "stand_ga_pd.toml", min(spec.generations, 200), 120.0)


def walk_run(spec: FigureSpec) -> dict:
    """Seed-scale walking (walk_ga_staged_pd: 1000 x 200, 5 s), process wall including compile."""
    return _seed_scale(spec, "walk_ga_staged_pd.toml", min(spec.walk_generations, 200), 180.0)


def ga_vs_bare(spec: FigureSpec) -> dict:
    """GA steps/s (stand_ga_pd, 1000 genomes, 20 generations) over the bare 1000-episode rollout's."""
    biped = model.load(model.BipedConfig(iterations=spec.iterations, ls_iterations=spec.ls_iterations))
    bspec = bench.BenchSpec(batches=(1000,), duration=3.0, repeats=spec.repeats, native=False)
    bare, _ = bench.time_mjx(biped, bench.Setting(1000, 1, spec.iterations, spec.ls_iterations), bspec)
    with tempfile.TemporaryDirectory() as tmp:
        r = evolve("stand_ga_pd.toml", Path(tmp) / "run", _solver(spec) + ["run.generations=20"], None, False,
                   spec.timeout_s)  # fmt: skip
    value = r["steps_per_s_mean"] / bare["steps_per_s"]
    return {"value": value, "unit": "ratio", "target": 0.95, "met": value >= 0.95, "ga_steps_per_s":
            r["steps_per_s_mean"], "bare_steps_per_s": bare["steps_per_s"], "run": r}  # fmt: skip


def mcap_overhead(spec: FigureSpec) -> dict:
    """Run wall (1000 x 20, stand_ga_pd) with MCAP logging over without; each from a warm cache."""
    with tempfile.TemporaryDirectory() as tmp:
        cache, sets = Path(tmp) / "cache", _solver(spec) + ["run.generations=20"]
        evolve("stand_ga_pd.toml", Path(tmp) / "warm", _solver(spec) + ["run.generations=1"], cache, True,
               spec.timeout_s)  # fmt: skip
        off = evolve("stand_ga_pd.toml", Path(tmp) / "off", sets, cache, False, spec.timeout_s)
        on = evolve("stand_ga_pd.toml", Path(tmp) / "on", sets, cache, True, spec.timeout_s)
    value = on["wall_s"] / off["wall_s"]
    return {"value": value, "unit": "ratio", "target": 1.05, "met": value <= 1.05, "on": on, "off": off}


def _rollout_rate(batch: int, iterations: int, ls_iterations: int, repeats: int) -> dict:
    biped = model.load(model.BipedConfig(iterations=iterations, ls_iterations=ls_iterations))
    bspec = bench.BenchSpec(batches=(batch,), duration=1.0, repeats=repeats, native=False)
    stats, _ = bench.time_mjx(biped, bench.Setting(batch, 1, iterations, ls_iterations), bspec)
    return {"batch": batch, "solver": f"{iterations}/{ls_iterations}", **stats}


def native_16k(spec: FigureSpec) -> dict:
    """B = 16384 MJX steps/s over native mujoco.batch (all cores) with the same policy, default solver."""
    mjx = _rollout_rate(16384, 4, 8, spec.repeats)
    nspec = bench.BenchSpec(duration=1.0, native_repeats=spec.repeats)
    native = bench.time_native(model.BipedConfig(), nspec, 2048)
    value = mjx["steps_per_s"] / native["steps_per_s"]
    return {"value": value, "unit": "x", "target": 30.0, "met": value >= 30.0, "mjx": mjx, "native": native}


def batch_65k(spec: FigureSpec) -> dict:
    """Steps/s at B = 65536, the experiments' solver (the default solver's alongside)."""
    fast = _rollout_rate(65536, spec.iterations, spec.ls_iterations, spec.repeats)
    default = _rollout_rate(65536, 4, 8, spec.repeats)
    value = fast["steps_per_s"]
    return {"value": value, "unit": "steps/s", "target": 40e6, "met": value >= 40e6, "experiments_solver": fast,
            "default_solver": default}  # fmt: skip


def compile_time(spec: FigureSpec) -> dict:
    """stand_ga_pd's compile (trace, lower, compile of its generation chunk): a fresh cache, then from it."""
    with tempfile.TemporaryDirectory() as tmp:
        cache, sets = Path(tmp) / "cache", _solver(spec) + ["run.generations=1"]
        first = evolve("stand_ga_pd.toml", Path(tmp) / "a", sets, cache, False, spec.timeout_s)
        cached = evolve("stand_ga_pd.toml", Path(tmp) / "b", sets, cache, False, spec.timeout_s)
    value = [first["compile_s"], cached["compile_s"]]
    return {"value": value, "unit": "s", "target": [20.0, 3.0], "met": value[0] <= 20.0 and value[1] <= 3.0,
            "first": first, "cached": cached}  # fmt: skip


def cpu_default(spec: FigureSpec) -> dict:
    """The README's main job (`evolve experiments/default.toml`) on the CPU, process wall, fresh cache
    and warm; the target is for a 2-core CPU (see `cpu_count` in the environment)."""
    with tempfile.TemporaryDirectory() as tmp:
        cache, env = Path(tmp) / "cache", {"JAX_PLATFORMS": "cpu"}
        cold = evolve("default.toml", Path(tmp) / "a", [], cache, True, spec.timeout_s, env)
        warm = evolve("default.toml", Path(tmp) / "b", [], cache, True, spec.timeout_s, env)
    value = cold["process_wall_s"]
    return {"value": value, "unit": "s", "target": 45.0, "met": value <= 45.0, "cores": os.cpu_count(),
            "warm_process_wall_s": warm["process_wall_s"], "cold": cold, "warm": warm}  # fmt: skip


FIGURES: dict[str, Callable[[FigureSpec], dict]] = {
    "stand_run": stand_run,
    "walk_run": walk_run,
    "ga_vs_bare": ga_vs_bare,
    "mcap_overhead": mcap_overhead,
    "native_16k": native_16k,
    "batch_65k": batch_65k,
    "compile": compile_time,
    "cpu_default": cpu_default,
}


def run(names: list[str], spec: FigureSpec, on_figure: Callable[[str, dict], None] = lambda n, r: None,
        command: str = "") -> dict:  # fmt: skip
    """Measure the named figures in order; a figure that fails records its error and the rest go on."""
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ConfigError(f"--figures: unknown {', '.join(unknown)}; valid: all, {', '.join(FIGURES)}")
    out = {"command": command, "environment": bench.environment(), "spec": dataclasses.asdict(spec), "figures": {}}
    for name in names:
        t0 = time.perf_counter()
        try:
            fig = FIGURES[name](spec)
        except Exception as e:  # noqa: BLE001 (a failed child, a missing summary: the other figures go on)
            fig = {"error": f"{type(e).__name__}: {e}"[-1000:]}
        fig["seconds"] = time.perf_counter() - t0
        fig["bench_command"] = command  # each figure its own: a results file may merge several runs
        out["figures"][name] = fig
        on_figure(name, out)
    return out


def table(result: dict) -> str:
    """One line per figure: value, target, met."""
    lines = [f"{'figure':14} {'value':>22} {'target':>16} met"]
    for name, f in result["figures"].items():
        if "error" in f:
            lines.append(f"{name:14} error: {f['error'][:90]}")
            continue
        show = lambda v: "/".join(format(x, ".4g") for x in v) if isinstance(v, list) else format(v, ".4g")  # noqa: E731
        proj = " (projected)" if f.get("projected") else ""
        lines.append(f"{name:14} {show(f['value']) + ' ' + f['unit'] + proj:>22} {show(f['target']):>16} "
                     f"{'yes' if f['met'] else 'NO'}")  # fmt: skip
    env = result["environment"]
    lines.append(f"device {env['device']} ({env['platform']}), {env['cpu_count']} CPUs; jax {env['jax']}, "
                 f"mujoco {env['mujoco']}; {result.get('command', '')}")  # fmt: skip
    return "\n".join(lines)
