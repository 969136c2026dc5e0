"""Throughput of batched MJX episodes against native MuJoCo on the same machine.

Steps/s = B episodes x steps per episode / wall seconds of one `episode.rollout` call,
compiled ahead of time (compile reported apart), after one warm-up run, median of repeats.
Native MuJoCo (`native.rollout`, all cores) runs the same PD in numpy at a smaller batch:
once the cores are busy its throughput is flat in B. Each lever row (unroll, solver
iterations) also rolls an impulse sweep to show what the setting does to the physics.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import statistics
import time
from collections.abc import Callable

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

from mjx_biped.errors import ConfigError
from mjx_biped.sim import controllers, disturbance, episode, model, native

SWEEP_MAX_IMPULSE = 60.0  # N s: the manual PD survives the seed's 20 and falls at 60


@dataclasses.dataclass(frozen=True)
class Setting:
    """One measured configuration: batch size and the levers."""

    batch: int
    unroll: int = 1
    iterations: int = 4
    ls_iterations: int = 8
    lever: str = "baseline"  # which lever this row varies from the baseline

    @property
    def solver(self) -> tuple[int, int]:
        return (self.iterations, self.ls_iterations)


@dataclasses.dataclass(frozen=True)
class BenchSpec:
    """What `run` measures; validated before anything is compiled."""

    batches: tuple[int, ...] = (1000, 4096, 16384)
    duration: float = 3.0
    unroll: int = 1
    iterations: int = 4
    ls_iterations: int = 8
    repeats: int = 5
    native: bool = True
    native_batches: tuple[int, ...] = (2048,)
    native_repeats: int = 3
    scan_batch: int = 0  # 0: the largest of `batches`
    scan_unroll: tuple[int, ...] = ()
    scan_solver: tuple[tuple[int, int], ...] = ()  # (iterations, ls_iterations)
    sweep: bool = True  # roll the impulse sweep for every row (one extra run each)
    budget_s: float = 0.0  # stop starting new rows after this many seconds; 0 = no limit

    def __post_init__(self) -> None:
        ints = {
            "batch": self.batches,
            "unroll": (self.unroll,),
            "iterations": (self.iterations,),
            "ls-iterations": (self.ls_iterations,),
            "repeats": (self.repeats,),
            "native-batch": self.native_batches,
            "native-repeats": (self.native_repeats,),
            "scan-unroll": self.scan_unroll,
            "scan-solver": tuple(v for pair in self.scan_solver for v in pair),
        }
        if not self.batches:
            raise ConfigError("--batch: give at least one batch size")
        for key, values in ints.items():
            bad = [v for v in values if int(v) != v or v < 1]
            if bad:
                raise ConfigError(f"--{key}: must be integers >= 1, got {bad}")
        if not (0 < self.duration < 1e4):
            raise ConfigError(f"--duration: must be > 0 seconds, got {self.duration!r}")
        if self.scan_batch < 0:
            raise ConfigError(f"--scan-batch: must be >= 0, got {self.scan_batch}")
        if self.budget_s < 0:
            raise ConfigError(f"--budget: must be >= 0 seconds, got {self.budget_s}")

    @property
    def push_start(self) -> float:
        """The seed push comes at 1 s, or halfway through a shorter episode."""
        return min(1.0, self.duration / 2)

    def settings(self) -> list[Setting]:
        """Baseline rows at every batch, then one row per solver, then per unroll value, at the scan batch."""
        base = Setting(0, self.unroll, self.iterations, self.ls_iterations)
        rows = [dataclasses.replace(base, batch=b) for b in self.batches]
        sb = self.scan_batch or max(self.batches)
        if (self.scan_unroll or self.scan_solver) and sb not in self.batches:
            rows.append(dataclasses.replace(base, batch=sb))
        for k, ls in self.scan_solver:
            if (k, ls) != base.solver:
                rows.append(dataclasses.replace(base, batch=sb, iterations=k, ls_iterations=ls, lever="solver"))
        for u in self.scan_unroll:
            if u != self.unroll:
                rows.append(dataclasses.replace(base, batch=sb, unroll=u, lever="unroll"))
        return rows


def environment() -> dict:
    """Where the numbers come from: device, versions, CPU."""
    dev = jax.devices()[0]
    cpu_model = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            cpu_model = next((ln.split(":", 1)[1].strip() for ln in f if ln.startswith("model name")), cpu_model)
    except OSError:
        pass
    return {
        "device": dev.device_kind,
        "platform": dev.platform,
        "jax": jax.__version__,
        "jaxlib": getattr(jax.lib, "__version__", None) or jax.__version__,
        "mujoco": mujoco.__version__,
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "cpu_affinity": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
        "cpu_model": cpu_model,
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


def _batched(tree, b: int):
    return jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (b,) + a.shape), tree)


def _rate(batch: int, n_steps: int, seconds: list[float]) -> dict:
    med = statistics.median(seconds)
    return {
        "seconds": seconds,
        "median_s": med,
        "steps_per_s": batch * n_steps / med,
        "steps_per_s_min": batch * n_steps / max(seconds),
        "steps_per_s_max": batch * n_steps / min(seconds),
    }


def time_mjx(biped: model.Biped, s: Setting, spec: BenchSpec) -> tuple[dict, Callable]:
    """Compile the rollout for `s`, warm up, time `spec.repeats` runs; returns stats and the program."""
    cfg = episode.EpisodeConfig(duration=spec.duration, unroll=s.unroll)
    n = cfg.n_steps(biped.config.timestep)
    ctrls = _batched(controllers.manual_pd(), s.batch)
    pushes = _batched(disturbance.push(disturbance.SEED_FORCE, spec.push_start, disturbance.SEED_LENGTH), s.batch)
    t0 = time.perf_counter()
    compiled = episode.rollout.lower(biped, ctrls, pushes, cfg).compile()
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    m, _ = compiled(biped, ctrls, pushes)
    jax.block_until_ready(m)
    first_s = time.perf_counter() - t0
    seconds = []
    for _ in range(spec.repeats):
        t0 = time.perf_counter()
        m, _ = compiled(biped, ctrls, pushes)
        jax.block_until_ready(m)
        seconds.append(time.perf_counter() - t0)
    alive = np.asarray(m.alive)
    out = {"compile_s": compile_s, "first_run_s": first_s, "n_steps": n, **_rate(s.batch, n, seconds),
           "seed_push_alive": float(alive.mean())}  # fmt: skip
    return out, lambda p: compiled(biped, ctrls, p)[0]


def sweep_pushes(batch: int, push_start: float) -> disturbance.Push:
    """B single 1 ms pushes of impulses evenly from 0 to SWEEP_MAX_IMPULSE N s."""
    return disturbance.impulse_sweep(np.linspace(0.0, SWEEP_MAX_IMPULSE, batch), start=push_start)


def sweep_summary(m: episode.Metrics, impulses: np.ndarray) -> dict:
    """A sweep's scalar fingerprint: falls, divergences, the smallest impulse that fell."""
    alive = np.asarray(m.alive)
    fell = ~alive
    return {
        "n": int(alive.size),
        "fell": int(fell.sum()),
        "diverged": int(np.asarray(m.diverged).sum()),
        "critical_impulse": float(impulses[fell].min()) if fell.any() else None,
        "mean_fall_time_fallen": float(np.asarray(m.fall_time)[fell].mean()) if fell.any() else None,
    }


def compare_sweeps(ref: episode.Metrics, alt: episode.Metrics) -> dict:
    """How far a lever's sweep is from the baseline's, episode by episode."""
    ra, aa = np.asarray(ref.alive), np.asarray(alt.alive)
    rf, af = np.asarray(ref.fall_time), np.asarray(alt.fall_time)
    both_fell, both_alive = ~ra & ~aa, ra & aa
    dfall = np.abs(rf - af)[both_fell]
    dstate = (np.asarray(ref.final_state) - np.asarray(alt.final_state))[both_alive]
    return {
        "alive_agree": float((ra == aa).mean()),
        "fall_time_max_abs_diff": float(dfall.max()) if dfall.size else None,
        "fall_time_median_abs_diff": float(np.median(dfall)) if dfall.size else None,
        "final_state_rms_diff": float(np.sqrt(np.mean(dstate**2))) if dstate.size else None,
    }


def time_native(bcfg: model.BipedConfig, spec: BenchSpec, b: int) -> dict:
    """Native MuJoCo (mujoco.batch, nthread=0 = all cores) at batch b, median of repeats."""
    cfg = episode.EpisodeConfig(duration=spec.duration)
    mm = model.native_model(bcfg)
    to_np = lambda t: jax.tree_util.tree_map(np.asarray, t)  # noqa: E731
    ctrls = to_np(_batched(controllers.manual_pd(), b))
    pushes = to_np(_batched(disturbance.push(disturbance.SEED_FORCE, spec.push_start, disturbance.SEED_LENGTH), b))
    n = cfg.n_steps(bcfg.timestep)
    seconds = []
    for _ in range(spec.native_repeats):
        t0 = time.perf_counter()
        r = native.rollout(mm, bcfg, ctrls, pushes, cfg, nthread=0)
        seconds.append(time.perf_counter() - t0)
    return {"batch": b, "n_steps": n, "nthread": 0, **_rate(b, n, seconds), "seed_push_alive": float(r.alive.mean())}


def run(spec: BenchSpec, on_row: Callable[[dict, dict], None] = lambda row, result: None) -> dict:
    """Measure every setting of `spec`; `on_row(row, partial_result)` sees each finished row."""
    start = time.perf_counter()
    result = {"environment": environment(), "spec": dataclasses.asdict(spec), "push_start": spec.push_start,
              "sweep_max_impulse": SWEEP_MAX_IMPULSE, "rows": [], "native": {}, "complete": False}  # fmt: skip
    bipeds: dict[tuple[int, int], model.Biped] = {}
    sweeps: dict[int, episode.Metrics] = {}  # the baseline's sweep per batch size
    for s in spec.settings():
        if spec.budget_s and time.perf_counter() - start > spec.budget_s:
            result["rows"].append({**dataclasses.asdict(s), "skipped": "budget"})
            continue
        bcfg = model.BipedConfig(iterations=s.iterations, ls_iterations=s.ls_iterations)
        if s.solver not in bipeds:
            bipeds[s.solver] = model.load(bcfg)
        stats, program = time_mjx(bipeds[s.solver], s, spec)
        row = {**dataclasses.asdict(s), **stats}
        if spec.sweep:
            impulses = np.linspace(0.0, SWEEP_MAX_IMPULSE, s.batch)
            m = jax.tree_util.tree_map(np.asarray, program(sweep_pushes(s.batch, spec.push_start)))
            row["sweep"] = sweep_summary(m, impulses)
            if s.lever == "baseline":
                sweeps.setdefault(s.batch, m)
            elif s.batch in sweeps:
                row["sweep_vs_baseline"] = compare_sweeps(sweeps[s.batch], m)
        key = f"{s.iterations}/{s.ls_iterations}"
        if spec.native:
            if key not in result["native"]:
                result["native"][key] = [time_native(bcfg, spec, b) for b in spec.native_batches]
            best = max(result["native"][key], key=lambda n: n["steps_per_s"])
            # against native's best batch, so the ratio is not flattered by a poor native batch
            row["native_steps_per_s"], row["native_batch"] = best["steps_per_s"], best["batch"]
            row["ratio"] = row["steps_per_s"] / row["native_steps_per_s"]
        result["rows"].append(row)
        on_row(row, result)
    result["complete"] = True
    result["wall_s"] = time.perf_counter() - start
    return result


def table(result: dict) -> str:
    """A plain-text table of the rows."""
    head = (f"{'lever':9} {'B':>6} {'unroll':>6} {'iter/ls':>7} {'compile s':>9} {'MJX steps/s':>12} "
            f"{'(min-max)':>21} {'native':>11} {'ratio':>6} {'crit J':>6} {'alive agree':>11}")  # fmt: skip
    lines = [head, "-" * len(head)]
    for r in result["rows"]:
        if "skipped" in r:
            lines.append(
                f"{r['lever']:9} {r['batch']:>6} {r['unroll']:>6} {r['iterations']:>3}/{r['ls_iterations']:<3} skipped"
            )
            continue
        nat = f"{r['native_steps_per_s']:.3g}" if "native_steps_per_s" in r else "-"
        ratio = f"{r['ratio']:.2f}" if "ratio" in r else "-"
        crit = (r.get("sweep") or {}).get("critical_impulse")
        agree = (r.get("sweep_vs_baseline") or {}).get("alive_agree")
        lines.append(
            f"{r['lever']:9} {r['batch']:>6} {r['unroll']:>6} {r['iterations']:>3}/{r['ls_iterations']:<3} "
            f"{r['compile_s']:>9.1f} {r['steps_per_s']:>12.4g} "
            f"{'(' + format(r['steps_per_s_min'], '.3g') + '-' + format(r['steps_per_s_max'], '.3g') + ')':>21} "
            f"{nat:>11} {ratio:>6} {'-' if crit is None else format(crit, '.1f'):>6} "
            f"{'-' if agree is None else format(agree, '.4f'):>11}"
        )
    env = result["environment"]
    lines.append(f"device {env['device']} ({env['platform']}), {env['cpu_count']} CPUs {env['cpu_model']}; "
                 f"jax {env['jax']}, mujoco {env['mujoco']}; XLA_FLAGS={env['xla_flags']!r}")  # fmt: skip
    for key, runs in result["native"].items():
        rates = ", ".join(f"B={n['batch']}: {n['steps_per_s']:.4g}" for n in runs)
        reps = result["spec"]["native_repeats"]
        lines.append(f"native steps/s (iter/ls {key}, nthread=0, median of {reps}): {rates}")
    return "\n".join(lines)
