"""What bounds one MJX step on a GPU: each step lever timed and checked, and a kernel profile.

    python3 experiments/perf_probe.py --out /tmp/probe [--budget 420]   # writes probe.json (+ traces)

Stages (each skipped once the budget is spent; results rewritten after every row):
1. levers: B episodes of the bare standing rollout (manual PD, 1 s, an impulse sweep of 1 ms
   pushes at 0.5 s) for each variant: solver iterations/line-search iterations, the time loop's
   unroll, and MJX's 7 x 7 Cholesky calls as the library (cuSOLVER/cuBLAS) or unrolled
   (`mjx_biped.sim.small_linalg`). Steps/s (median of repeats) and the sweep's outcomes against the
   first variant's, episode by episode.
2. profile: `jax.profiler` traces of a short rollout per variant; GPU kernels per step, their
   busy time per step, and the top kernels by time.
3. big batch: steps/s at --big-batch for the best variant and the default solver.
"""

from __future__ import annotations

import argparse
import gzip
import json
import time
from collections import Counter, defaultdict
from pathlib import Path

import jax
import numpy as np

from mjx_biped.sim import model, small_linalg
from mjx_biped.tools import bench

VARIANTS = [  # (name, iterations, ls_iterations, unroll, unrolled linalg)
    ("4/8 lib", 4, 8, 1, False),
    ("4/8 unr", 4, 8, 1, True),
    ("1/4 lib", 1, 4, 1, False),
    ("1/4 unr", 1, 4, 1, True),
    ("1/4 unr u4", 1, 4, 4, True),
    ("1/2 unr", 1, 2, 1, True),
    ("1/1 unr", 1, 1, 1, True),
    ("1/2 unr u4", 1, 2, 4, True),
]


def variant_program(name: str, iters: int, ls: int, unroll: int, unrolled: bool, batch: int, duration: float,
                    repeats: int) -> tuple[dict, object]:  # fmt: skip
    small_linalg.ENABLED = unrolled
    jax.clear_caches()  # the linalg choice is made while tracing
    biped = model.load(model.BipedConfig(iterations=iters, ls_iterations=ls))
    spec = bench.BenchSpec(batches=(batch,), duration=duration, repeats=repeats, native=False)
    s = bench.Setting(batch, unroll, iters, ls)
    stats, program = bench.time_mjx(biped, s, spec)
    return {"variant": name, "batch": batch, **stats}, program


def kernel_profile(trace_dir: Path, steps: int) -> dict:
    """GPU kernel events of the perfetto trace under trace_dir: count and busy time per step, top kernels."""
    files = sorted(trace_dir.rglob("*.trace.json.gz")) + sorted(trace_dir.rglob("perfetto_trace.json.gz"))
    if not files:
        return {"error": f"no trace file under {trace_dir}"}
    doc = json.loads(gzip.open(files[-1]).read())
    events = doc["traceEvents"] if isinstance(doc, dict) else doc
    meta = [e for e in events if e.get("ph") == "M"]
    pname = {e["pid"]: e.get("args", {}).get("name", "") for e in meta if e.get("name") == "process_name"}
    threads = [e for e in meta if e.get("name") == "thread_name"]
    tname = {(e["pid"], e.get("tid")): e.get("args", {}).get("name", "") for e in threads}
    on_gpu = [e for e in events if e.get("ph") == "X" and "gpu" in pname.get(e.get("pid"), "").lower()]
    by_thread = Counter(f"{pname[e['pid']]} / {tname.get((e['pid'], e.get('tid')), '?')}" for e in on_gpu)
    # a GPU's "Stream #..." rows hold the kernels and copies; its "XLA Ops" rows repeat them by op
    gpu = [e for e in on_gpu if tname.get((e["pid"], e.get("tid")), "").startswith("Stream")]
    by_pid = by_thread
    count, busy = Counter(), defaultdict(float)
    for e in gpu:
        count[e["name"]] += 1
        busy[e["name"]] += float(e.get("dur", 0.0))
    span = (max(e["ts"] + e.get("dur", 0) for e in gpu) - min(e["ts"] for e in gpu)) if gpu else 0.0
    top = sorted(busy, key=busy.get, reverse=True)[:25]
    return {
        "trace": str(files[-1]),
        "processes": dict(by_pid),
        "events": len(gpu),
        "kernels_per_step": len(gpu) / steps,
        "busy_us_per_step": sum(busy.values()) / steps,
        "span_us_per_step": span / steps,
        "top": [{"name": k[:120], "per_step": count[k] / steps, "us_per_step": busy[k] / steps} for k in top],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("/tmp/probe"))
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--budget", type=float, default=420.0, help="seconds after which no new stage row starts")
    ap.add_argument("--variants", nargs="*", default=None, help="names from VARIANTS (default: all)")
    ap.add_argument("--profile", nargs="*", default=["1/4 lib", "1/4 unr"], help="variants to profile")
    ap.add_argument("--profile-steps", type=int, default=200)
    ap.add_argument("--big-batch", type=int, default=65536)
    ap.add_argument("--big", nargs="*", default=["1/4 unr", "4/8 unr", "4/8 lib"], help="variants at --big-batch")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    left = lambda: args.budget - (time.perf_counter() - t_start)  # noqa: E731
    result: dict = {"environment": bench.environment(), "args": {k: str(v) for k, v in vars(args).items()},
                    "levers": [], "profile": [], "big": []}  # fmt: skip

    def save() -> None:
        (args.out / "probe.json").write_text(json.dumps(result, indent=2, default=float) + "\n")

    table = {v[0]: v for v in VARIANTS}
    chosen = [table[n] for n in (args.variants or table)]
    impulses = np.linspace(0.0, bench.SWEEP_MAX_IMPULSE, args.batch)
    ref = None
    for v in chosen:
        if left() < 0:
            result["levers"].append({"variant": v[0], "skipped": "budget"})
            continue
        row, program = variant_program(*v, args.batch, args.duration, args.repeats)
        m = jax.tree_util.tree_map(np.asarray, program(bench.sweep_pushes(args.batch, args.duration / 2)))
        row["sweep"] = bench.sweep_summary(m, impulses)
        if ref is None:  # the first variant is the reference
            ref, result["reference"] = m, v[0]
        else:
            row["sweep_vs_reference"] = bench.compare_sweeps(ref, m)
        row["ms_per_step"] = 1e3 * row["median_s"] / row["n_steps"]
        result["levers"].append(row)
        save()
        print(f"{v[0]:12} compile {row['compile_s']:6.1f} s  {row['steps_per_s'] / 1e6:7.3f} M steps/s  "
              f"{row['ms_per_step']:.3f} ms/step  agree {row.get('sweep_vs_reference', {}).get('alive_agree')}",
              flush=True)  # fmt: skip

    for name in args.profile:
        if left() < 0:
            result["profile"].append({"variant": name, "skipped": "budget"})
            continue
        _, program = variant_program(*table[name], args.batch, args.profile_steps / 1000.0, 1)
        pushes = bench.sweep_pushes(args.batch, args.profile_steps / 2000.0)
        jax.block_until_ready(program(pushes))
        trace_dir = args.out / ("trace_" + name.replace("/", "_").replace(" ", "_"))
        with jax.profiler.trace(str(trace_dir), create_perfetto_trace=True):
            jax.block_until_ready(program(pushes))
        prof = {"variant": name, "steps": args.profile_steps, **kernel_profile(trace_dir, args.profile_steps)}
        result["profile"].append(prof)
        save()
        print(f"profile {name}: {prof.get('kernels_per_step')} kernels/step, busy {prof.get('busy_us_per_step')} us, "
              f"span {prof.get('span_us_per_step')} us per step", flush=True)  # fmt: skip

    for name in args.big:
        if left() < 0:
            result["big"].append({"variant": name, "skipped": "budget"})
            continue
        row, _ = variant_program(*table[name], args.big_batch, args.duration, 2)
        result["big"].append(row)
        save()
        print(f"B={args.big_batch} {name}: {row['steps_per_s'] / 1e6:.2f} M steps/s (compile {row['compile_s']:.1f} s)",
              flush=True)  # fmt: skip
    result["wall_s"] = time.perf_counter() - t_start
    save()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
