"""Cost of logging one generation with ChampionLogger on CPU (see results/replay.md).

    python results/videos/log_cost.py [--scenarios 1 2] [--generations 8]

Per generation: the champion's re-simulation (champion_episodes, 3 s at 1 ms, frames every
10 ms) and everything else (messages, JSON, zstd, fsync), for a new champion every
generation and for an unchanged one; and, for scale, one GA-sized scoring of 64 genomes.
"""

import argparse
import os
import tempfile
import time

import jax
import numpy as np

from fitness.base import get as get_fitness
from mjx_biped.log import ChampionLogger
from mjx_biped.problem import evaluate
from mjx_biped.problem.champion import ChampionRecord, RunSpec
from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import disturbance, model
from mjx_biped.sim.episode import EpisodeConfig

p = argparse.ArgumentParser()
p.add_argument("--scenarios", type=int, nargs="+", default=[1, 2])
p.add_argument("--generations", type=int, default=8)
p.add_argument("--population", type=int, default=64)
args = p.parse_args()

cfg = model.BipedConfig()
biped = model.load(cfg)
objective = evaluate.Objective(EpisodeConfig(duration=3.0), get_fitness("standing"))
print(f"jax {jax.__version__} on {jax.devices()[0].device_kind}, {os.cpu_count()} cores")
for n_scen in args.scenarios:
    force = np.array([[disturbance.SEED_FORCE], [-disturbance.SEED_FORCE]] * 2)[:n_scen]
    scen = disturbance.push(force, np.ones_like(force), np.full_like(force, disturbance.SEED_LENGTH))
    spec = RunSpec("log-cost", 0, cfg, objective, scen, "pd", {}, ("kp", "kd"))
    path = os.path.join(tempfile.mkdtemp(), "champions.mcap")
    lg = ChampionLogger(path)
    lg.start(spec, model.mjcf(cfg), "", {})

    def record(g, kp):
        c = jax.device_get(ctl.pd(kp, 100.0))
        return ChampionRecord(g, np.array([kp, 100.0], np.float32), c, 0.0, {}, {}, 0.0, {"fitness_mean": 0.0})

    t = time.perf_counter()
    lg.generation(record(0, 999.0))  # compiles champion_episodes
    print(f"E={n_scen}: first generation (compile) {time.perf_counter() - t:.1f} s")
    rows = {"new champion": [], "unchanged champion": []}
    g = 1
    for kind in rows:
        for i in range(args.generations):
            size0 = os.path.getsize(path)
            w, c = time.perf_counter(), time.process_time()
            lg.generation(record(g, 1000.0 + (i if kind == "new champion" else 0)))
            rows[kind].append((time.perf_counter() - w, time.process_time() - c, os.path.getsize(path) - size0))
            g += 1
    lg.close()
    sim = []
    for i in range(args.generations):
        t = time.perf_counter()
        jax.block_until_ready(evaluate.champion_episodes(biped, ctl.pd(1000.0 + i, 100.0), scen, objective, 10))
        sim.append(time.perf_counter() - t)
    for kind, r in rows.items():
        a = np.array(r)
        print(
            f"E={n_scen} {kind}: wall median {np.median(a[:, 0]):.3f} s (min {a[:, 0].min():.3f}), "
            f"CPU {np.median(a[:, 1]):.3f} s, {np.median(a[:, 2]) / 1024:.0f} KiB per generation"
        )
    print(f"E={n_scen} champion_episodes alone: median {np.median(sim):.3f} s (min {min(sim):.3f})")
    pop = ctl.stack([ctl.pd(1000.0 + i, 100.0) for i in range(args.population)])
    t = time.perf_counter()
    jax.block_until_ready(evaluate.score_jit(biped, pop, scen, objective))
    print(f"E={n_scen} scoring {args.population} genomes: compile+run {time.perf_counter() - t:.1f} s")
    runs = []
    for _ in range(2):
        t = time.perf_counter()
        jax.block_until_ready(evaluate.score_jit(biped, pop, scen, objective))
        runs.append(time.perf_counter() - t)
    print(f"E={n_scen} scoring {args.population} genomes (one GA generation's episodes): {min(runs):.2f} s")
