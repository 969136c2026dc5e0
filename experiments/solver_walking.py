"""Does walking hold at the cheaper solver setting? The hand-made walker at two solver settings.

    python experiments/solver_walking.py [--duration 20]

`bench` measured 1 Newton iteration (4 line-search iterations) about twice as fast on a GPU
as the default 4 (8); this runs the hand-made walker (experiments/hand_walker.json, load-
limited ankles) walking on and taking 10 steps then standing, at both settings in MJX, and
prints the gait metrics side by side with their largest difference.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import genomes
from mjx_biped.sim import disturbance, episode, model
from mjx_biped.sim.gait_metrics import gait_metrics

HAND = Path(__file__).with_name("hand_walker.json")
SETTINGS = ((4, 8), (1, 4))  # (iterations, ls_iterations): the default, and bench's fast lever


def run(steps: int, duration: float, iterations: int, ls_iterations: int) -> dict[str, float]:
    biped = model.load(model.BipedConfig(ankle="load", iterations=iterations, ls_iterations=ls_iterations))
    genome = jnp.asarray(json.loads(HAND.read_text())["genome"], jnp.float32)
    ctrl = jax.tree_util.tree_map(lambda a: a[None], genomes.get("gait", steps=steps).decode(genome))
    none = disturbance.push(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)))
    m, _ = episode.rollout(biped, ctrl, none, episode.EpisodeConfig(duration=duration))
    out = {k: float(v[0]) for k, v in gait_metrics(m, duration).items()}
    out["alive"] = float(m.alive[0])
    out["final_rate_max"] = float(np.max(np.abs(np.asarray(m.final_state[0, 6:]))))
    return out


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--duration", type=float, default=20.0)
    args = p.parse_args()
    for steps, duration in ((0, args.duration), (10, 12.0)):
        rows = [run(steps, duration, *s) for s in SETTINGS]
        print(f"\nhand walker, genome.steps = {steps}, {duration:g} s, device {jax.devices()[0].device_kind}")
        print(f"{'metric':<20}" + "".join(f"{f'iter {i}/{ls}':>14}" for i, ls in SETTINGS) + f"{'|diff|':>12}")
        for k in rows[0]:
            print(f"{k:<20}" + "".join(f"{r[k]:>14.4f}" for r in rows) + f"{abs(rows[0][k] - rows[1][k]):>12.4g}")


if __name__ == "__main__":
    main()
