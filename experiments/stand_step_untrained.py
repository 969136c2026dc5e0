"""The stander that steps on pushes it was not trained on (issue 21: judge a champion on what it did
not train on): 60 N s both ways at other times (0.5, 2.3 s) and spread over 100 or 200 ms, no push,
and a second 45 N s push 2 s after a first, the same way or back. Native MuJoCo, 16 perturbed starts
(a stream no search or GA draws), 6 s episodes; prints each case's share standing to the end.

    python3 experiments/stand_step_untrained.py [RUN_OR_GENOME_JSON]   # default: the CPU champion
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import jax
import numpy as np

from mjx_biped.problem import experiment
from mjx_biped.sim import disturbance, native, perturb
from mjx_biped.sim.model import native_model
from mjx_biped.sim.settle import settled_qpos

ROOT = Path(__file__).resolve().parents[1]
STARTS = 16
# (impulses N s, start times s, lengths s) of each case's pushes
CASES = [
    ([60.0], [0.5], [0.001]), ([-60.0], [0.5], [0.001]), ([60.0], [2.3], [0.001]), ([-60.0], [2.3], [0.001]),
    ([60.0], [1.0], [0.1]), ([-60.0], [1.0], [0.1]), ([60.0], [1.0], [0.2]), ([-60.0], [1.0], [0.2]),
    ([0.0], [1.0], [0.001]), ([45.0, 45.0], [1.0, 3.0], [0.001, 0.001]), ([45.0, -45.0], [1.0, 3.0], [0.001, 0.001]),
]  # fmt: skip


def main(argv: list[str]) -> int:
    src = Path(argv[0]) if argv else ROOT / "results" / "standing" / "stand_step_cpu"
    exp = experiment.load(ROOT / "experiments" / "stand_step.toml")
    genome = experiment.load_genome(str(src / "champion.json" if src.is_dir() else src), exp.encoder.gene_names)
    cfg = dataclasses.replace(exp.objective.episode, duration=6.0, record_every=100)
    model = native_model(exp.biped)
    q, v = perturb.draw(settled_qpos(model), exp.start_noise, STARTS, (11, 11))
    ctrls = jax.vmap(exp.encoder.decode)(np.repeat(genome[None], STARTS, axis=0))
    for impulses, starts, lengths in CASES:
        j, t, n = (np.tile(np.asarray(a, np.float64), (STARTS, 1)) for a in (impulses, starts, lengths))
        res = native.rollout(model, exp.biped, ctrls, disturbance.push(j / n, t, n), cfg, qpos0=q, qvel0=v)
        what = " then ".join(
            f"{a:+g} N s at {b:g} s over {c * 1000:g} ms" for a, b, c in zip(impulses, starts, lengths, strict=True)
        )
        print(f"{what}: {np.mean(res.alive & ~res.diverged):.0%} of {STARTS} starts stand {cfg.duration:g} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
