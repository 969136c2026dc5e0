"""Where a GA generation's GPU time goes: a `jax.profiler` trace of `mjx-biped evolve` against the bare
rollout at the same batch and solver (issue 22: GA steps/s over bare, target 0.9).

    python3 experiments/ga_profile.py --out /tmp/gaprof [--generations 10] [--set run.population=1000]

1. warm: the experiment for --generations generations (fills a fresh persistent compile cache with the
   same chunks, so the traced run below measures no compile);
2. traced: the same experiment for --generations generations under `jax.profiler.trace`;
3. bare: the bare episode rollout (`bench.time_mjx`) at the GA's batch, duration and solver, traced.
Writes profile.json: per generation the wall, the GPU's busy time (kernels and copies on its
streams), its span and idle share, kernels per simulated step, and the top kernels of each.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import jax

sys.path.insert(0, str(Path(__file__).resolve().parent))
from perf_probe import kernel_profile  # noqa: E402

from mjx_biped.cli.main import main as cli  # noqa: E402
from mjx_biped.problem import experiment  # noqa: E402
from mjx_biped.sim import model  # noqa: E402
from mjx_biped.tools import bench  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("/tmp/gaprof"))
    ap.add_argument("--config", default="experiments/stand_ga_pd.toml")
    ap.add_argument("--generations", type=int, default=10)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--no-bare", action="store_true")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="gaprof-"))
    os.environ["MJX_BIPED_COMPILE_CACHE"] = str(tmp / "cache")
    sets = [a for s in args.sets for a in ("--set", s)]
    exp = experiment.load(args.config, overrides=args.sets)
    duration = float(exp.config["episode"]["duration"])
    steps = round(duration / exp.biped.timestep)
    result: dict = {"environment": bench.environment(), "config": args.config, "sets": args.sets,
                    "generations": args.generations, "episode_steps": steps}  # fmt: skip

    def save() -> None:
        (args.out / "profile.json").write_text(json.dumps(result, indent=2, default=float) + "\n")

    t0 = time.perf_counter()
    cli(["evolve", args.config, "--out", str(tmp / "warm"), "--quiet", "--no-mcap", *sets,
         "--set", f"run.generations={args.generations}"])  # fmt: skip
    result["warm_s"] = time.perf_counter() - t0
    trace = args.out / "trace_ga"
    t0 = time.perf_counter()
    with jax.profiler.trace(str(trace), create_perfetto_trace=True):
        cli(["evolve", args.config, "--out", str(tmp / "run"), "--quiet", "--no-mcap", *sets,
             "--set", f"run.generations={args.generations}"])  # fmt: skip
    wall = time.perf_counter() - t0
    summary = json.loads((tmp / "run" / "summary.json").read_text())
    gens = args.generations
    prof = kernel_profile(trace, gens * steps)
    result["ga"] = {
        "process_wall_s": wall, "wall_per_generation_s": summary["wall_s"] / gens,
        "summary": {k: summary.get(k) for k in ("wall_s", "compile_s", "resim_s", "steps_per_s_mean", "population")},
        "gpu_busy_per_generation_s": prof.get("busy_us_per_step", 0) * steps / 1e6,
        "gpu_span_per_generation_s": prof.get("span_us_per_step", 0) * steps / 1e6,
        **prof,
    }  # fmt: skip
    save()
    for f in sorted(trace.rglob("perfetto_trace.json.gz"))[-1:]:  # where the device machine hands files back
        f.replace(args.out / "ga_trace.json.gz")
    print(json.dumps({k: v for k, v in result["ga"].items() if k not in ("top", "processes")}, indent=1))
    if not args.no_bare:
        batch = exp.population * int(exp.scenarios.force.shape[0])  # one episode per genome and scenario
        biped = model.load(exp.biped)
        bspec = bench.BenchSpec(batches=(batch,), duration=duration, repeats=2, native=False)
        setting = bench.Setting(batch, 1, exp.biped.iterations, exp.biped.ls_iterations)
        stats, _ = bench.time_mjx(biped, setting, bspec)
        result["bare"] = {"batch": batch, **stats}
        save()
        print("bare", json.dumps(stats, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
