"""What early exit saves: one GA scoring of a random generation 0, with and without it.

    python experiments/early_exit.py [--experiment experiments/walk_ga_staged_pd.toml] [--population N]

Scores the experiment's random initial population (its encoder, fitness, episode) with
`episode.exit_chunk` as configured and with 0 (run every step), after a warm-up call, and
prints the wall time of each, the share of episodes fallen before the end and whether the
two give the same fitness (they must: a fallen episode's metrics are frozen).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import jax
import numpy as np

from mjx_biped.problem import evaluate, experiment
from mjx_biped.sim import model


def timed(fn, *args, repeats: int = 3) -> tuple[float, object]:
    out = jax.block_until_ready(fn(*args))  # compile and warm up
    t0 = time.perf_counter()
    for _ in range(repeats):
        out = jax.block_until_ready(fn(*args))
    return (time.perf_counter() - t0) / repeats, out


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--experiment", default="experiments/walk_ga_staged_pd.toml")
    p.add_argument("--population", type=int, default=0, help="0: the experiment's")
    p.add_argument("--set", nargs="*", default=[], help="overrides, as for evolve")
    args = p.parse_args()
    exp = experiment.load(args.experiment, args.set)
    n = args.population or exp.population
    genomes = exp.encoder.init(jax.random.PRNGKey(exp.seed), n)
    biped = model.load(exp.biped)
    ctrls = jax.vmap(exp.encoder.decode)(genomes)
    rows = {}
    for chunk in (exp.objective.episode.exit_chunk, 0):
        obj = dataclasses.replace(exp.objective, episode=dataclasses.replace(exp.objective.episode, exit_chunk=chunk))
        wall, (fit, _, metrics) = timed(evaluate.score_jit, biped, ctrls, exp.scenarios, obj)
        rows[chunk] = (wall, np.asarray(fit), np.asarray(metrics.fall_time))
    (w1, f1, fall), (w0, f0, _) = rows[exp.objective.episode.exit_chunk], rows[0]
    dur = exp.objective.episode.duration
    print(f"device {jax.devices()[0].device_kind}; {n} genomes x {exp.scenarios.force.shape[0]} scenarios, {dur:g} s")
    print(f"fallen before the end: {np.mean(fall < dur):.1%}; latest fall {fall.max():.3f} s")
    chunk = exp.objective.episode.exit_chunk
    print(f"exit_chunk {chunk}: {w1:.3f} s   exit_chunk 0: {w0:.3f} s   saved {1 - w1 / w0:.1%}")
    print(f"same fitness: {np.array_equal(f1, f0)}")


if __name__ == "__main__":
    main()
