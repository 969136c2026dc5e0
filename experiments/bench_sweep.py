"""The sweep benchmark: a 16-member sweep of stand_ga_pd (16 x 1000 genomes, one program) against
one 1000-genome run of it, on the same machine, for the same generations (results/bench.md).

    python3 experiments/bench_sweep.py --generations 20 --out /tmp/bench_sweep   # prints and writes bench_sweep.json

Each part runs in its own process (`mjx-biped evolve`, `mjx-biped sweep`, MCAP logging off in
both), so both pay their own compile; wall times include it and are also given without it.
Throughput = genomes evaluated x scenarios x steps per episode / seconds running generations.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

BASE = "experiments/stand_ga_pd.toml"


def run(cmd: list[str], timeout: float, log: Path) -> float:
    """Seconds the command took (it must exit 0 within `timeout`)."""
    t0 = time.perf_counter()
    with log.open("w") as f:
        subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT, timeout=timeout, check=True)
    return time.perf_counter() - t0


def summary(run_dir: Path) -> dict:
    return json.loads((run_dir / "summary.json").read_text())


def part(summaries: list[dict], wall: float, steps_per_gen: int) -> dict:
    """Wall, compile, generation time and throughput of one part (a run or a sweep's members)."""
    compile_s = max(s["compile_s"] for s in summaries)
    gens = summaries[0]["generations_done"]
    running = wall - compile_s
    return {
        "members": len(summaries),
        "generations": gens,
        "process_wall_s": wall,
        "run_wall_s": max(s["wall_s"] for s in summaries),
        "compile_s": compile_s,
        "resim_s_per_member": sum(s["resim_s"] for s in summaries) / len(summaries),
        "steps_per_s": len(summaries) * gens * steps_per_gen / running,
        "best_fitness": [s["best_fitness"] for s in summaries],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generations", type=int, default=20)
    ap.add_argument("--members", type=int, default=16, help="sweep members: seeds x mutation scales (4 each at 16)")
    ap.add_argument("--out", default="/tmp/bench_sweep")
    ap.add_argument("--timeout", type=float, default=540, help="seconds per part")
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="more overrides for both parts")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sys.path.insert(0, os.getcwd())
    # this process only reads the device's name: without this JAX would take 75 % of the GPU's
    # memory here, and the runs (child processes) could not get theirs
    os.environ["XLA_PYTHON_CLIENT_PREALLOCATE"] = "false"
    from mjx_biped.problem import experiment

    overrides = [f"run.generations={args.generations}", *args.overrides]
    exp = experiment.load(BASE, overrides)
    evaluated = exp.population - exp.ga.elitism
    steps_per_gen = evaluated * exp.scenarios.force.shape[0] * exp.objective.episode.n_steps(exp.biped.timestep)
    seeds = list(range(max(1, args.members // 4)))
    scales = [0.25, 0.5, 1.0, 2.0][: args.members // len(seeds)]
    sweep_file = out / "bench_sweep.toml"
    sweep_file.write_text(
        f'base = "{Path(BASE).resolve()}"\nout = "{(out / "sweep").resolve()}"\nseeds = {seeds}\n'
        "[set]\n"
        + "".join(f'"{k}" = {v}\n' for k, v in (o.split("=", 1) for o in overrides))
        + f'[grid]\n"ga.mutation_scale" = {scales}\n'
    )
    mjx = [sys.executable, "-m", "mjx_biped.cli.main"]
    single_cmd = [*mjx, "evolve", BASE, *(f"--set={o}" for o in overrides), "--no-mcap",
                  "--overwrite", "--out", str(out / "single")]  # fmt: skip
    sweep_cmd = [*mjx, "sweep", str(sweep_file), "--no-mcap", "--overwrite"]
    import jax

    doc = {
        "command": " ".join(sys.argv),
        "device": str(jax.devices()[0]),
        "device_kind": jax.devices()[0].device_kind,
        "jax": jax.__version__,
        "base": BASE,
        "population": exp.population,
        "evaluated_per_generation": evaluated,
        "steps_per_generation": steps_per_gen,
        "single_command": " ".join(single_cmd),
        "sweep_command": " ".join(sweep_cmd),
    }
    wall = run(single_cmd, args.timeout, out / "single.log")
    doc["single"] = part([summary(out / "single")], wall, steps_per_gen)
    print(json.dumps(doc["single"]), flush=True)
    wall = run(sweep_cmd, args.timeout, out / "sweep.log")
    members = sorted(p for p in (out / "sweep").iterdir() if (p / "summary.json").is_file())
    doc["sweep"] = part([summary(p) for p in members], wall, steps_per_gen)
    doc["sweep_over_single_wall"] = doc["sweep"]["process_wall_s"] / doc["single"]["process_wall_s"]
    doc["sweep_over_single_throughput"] = doc["sweep"]["steps_per_s"] / doc["single"]["steps_per_s"]
    (out / "bench_sweep.json").write_text(json.dumps(doc, indent=1))
    print(json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
