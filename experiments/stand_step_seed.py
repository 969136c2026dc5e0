"""A seed genome for the stepping stander (genomes/stand_step.py, experiments/stand_step.toml): the
cross-entropy method over its 50 genes in native MuJoCo, from a hand-made genome, on the experiment's
model and episode under pushes of 30, 45, 60 and 70 N s both ways (the large ones; the GA adds small
ones), each from 2 perturbed starts drawn fresh each generation. A genome scores the mean over its
episodes of the time standing (+ up to 1 for ending still), so it is paid for every push it survives.
The GA run (`mjx-biped evolve experiments/stand_step.toml`) starts around the genome this writes;
random genomes of this space almost never step (a step needs the trigger, the swing and the stance to
agree).

    python3 experiments/stand_step_seed.py [--generations 30] [--population 48] [--out FILE]
    python3 experiments/stand_step_seed.py --eval FILE [--duration S]  # each push's share of 32 new
        # perturbed starts standing (native MuJoCo), and what the body does; FILE: a genome or champion.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import jax
import mujoco
import numpy as np

from mjx_biped.problem import experiment
from mjx_biped.sim import disturbance, native, perturb
from mjx_biped.sim.model import native_model, site_ids
from mjx_biped.sim.settle import settled_qpos

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "experiments" / "stand_step.toml"
OUT = ROOT / "experiments" / "stand_step_seed.json"
PUSH_AT = 1.0
IMPULSES = np.array([30.0, -30.0, 45.0, -45.0, 60.0, -60.0, 70.0, -70.0])
TRAIN_STARTS, CHECK_STARTS = 2, 32

# The hand-made genome the search starts from (seed angles: ankle = calf from vertical, + leaning
# forwards; knee + bent; hip + thigh back). Standing: the robust PD champion's gains; the trigger: a
# calf rate of about 0.7 rad/s either way; a forward step swings the left thigh forwards with its knee
# bent, a backward one back; the stances hold the feet about 0.3 m apart.
HAND = {
    "stand": [800.0, 885.0, 769.0, 240.0, 72.0, 43.0],
    "trigger": [0.0, 0.0, 0.0, 0.8, -0.8, 0.0],
    "step_kp": [300.0, 300.0, 300.0, 800.0, 885.0, 769.0],
    "step_kd": [30.0, 30.0, 30.0, 240.0, 72.0, 43.0],
    "fwd": [-0.3, 0.5, -0.8, 0.1, 0.0, 0.1],
    "fwd_duration": [0.25],
    "back": [0.3, 0.5, 0.3, -0.1, 0.0, -0.1],
    "back_duration": [0.25],
    "fwd_stance": [-0.2, 0.0, -0.2, 0.2, 0.0, 0.2],
    "back_stance": [0.2, 0.0, 0.2, -0.2, 0.0, -0.2],
}


def hand_genome(enc) -> np.ndarray:
    return np.concatenate([np.asarray(v, np.float64) for v in HAND.values()]).clip(enc.lower, enc.upper)


def run(model, exp, cfg, enc, genomes_: np.ndarray, starts) -> native.NativeResult:
    """Every genome under every push from every start (genome-major, then push, then start)."""
    q, v = starts
    k, p = q.shape[0], len(IMPULSES)
    g = np.repeat(genomes_, p * k, axis=0)
    ctrls = jax.vmap(enc.decode)(np.asarray(g, np.float32))
    pushes = disturbance.impulse_sweep(np.tile(np.repeat(IMPULSES, k), len(genomes_)), start=PUSH_AT)
    q0, v0 = np.tile(q, (len(genomes_) * p, 1)), np.tile(v, (len(genomes_) * p, 1))
    return native.rollout(model, exp.biped, ctrls, pushes, cfg, qpos0=q0, qvel0=v0)


def scores(res: native.NativeResult, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(n,) mean time standing + stillness, and (n, pushes) share of starts standing."""
    stood = res.alive & ~res.diverged
    t = np.where(res.diverged, 0.0, res.fall_time)
    still = np.where(stood, 1.0 / (1.0 + np.linalg.norm(res.qvel[:, -1], axis=1)), 0.0)
    f = (t + still).reshape(n, -1).mean(axis=1)
    return f, stood.reshape(n, len(IMPULSES), -1).mean(axis=2)


def search(model, exp, cfg, enc, generations: int, pop: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = enc.lower, enc.upper
    mean, sd = hand_genome(enc), 0.1 * (hi - lo)
    base = settled_qpos(model)
    best = (-np.inf, mean)
    for g in range(generations):
        t0 = time.time()
        starts = perturb.draw(base, exp.start_noise, TRAIN_STARTS, (seed, g))
        x = np.clip(mean + sd * rng.standard_normal((pop, enc.size)), lo, hi)
        x[0] = mean
        f, share = scores(run(model, exp, cfg, enc, x, starts), pop)
        i = int(np.argmax(f))
        if f[i] > best[0]:
            best = (float(f[i]), x[i].copy())
        elite = x[np.argsort(-f)[: pop // 6]]
        mean, sd = elite.mean(axis=0), 0.7 * sd + 0.3 * elite.std(axis=0) + 0.005 * (hi - lo)
        print(f"gen {g:3d}: best {f[i]:.3f} mean-genome {f[0]:.3f} stands {np.round(share[i], 2).tolist()} "
              f"({time.time() - t0:.0f} s)", flush=True)  # fmt: skip
    return best[1]


def check(model, exp, cfg, enc, genome: np.ndarray, seed: int = 7) -> tuple[np.ndarray, list[str]]:
    """Each push's share of CHECK_STARTS perturbed starts (a stream the search never draws) standing, and
    what the body does (`motion`)."""
    starts = perturb.draw(settled_qpos(model), exp.start_noise, CHECK_STARTS, (seed, 10_000))
    res = run(model, exp, dataclasses.replace(cfg, record_every=10), enc, genome[None], starts)
    _, share = scores(res, 1)
    return share[0], motion(model, res)


def motion(model, res: native.NativeResult) -> list[str]:
    """Per push, medians over its starts: when a foot first leaves the ground (s after the push; before
    it would be a step no push asked for), the share of starts that lift one before the push, how far
    apart the feet end, the torso's pitch at the end (+ forwards), the lowest hip, the speed at the end."""
    m, _ = native.with_touch(model)
    ids, d = site_ids(m), mujoco.MjData(m)
    k = CHECK_STARTS
    out = []
    for j, rows in zip(IMPULSES, np.arange(len(IMPULSES) * k).reshape(-1, k), strict=True):
        lift, early, spread, hip = [], 0, [], []
        for b in rows:
            off = ~np.all(res.contacts[b], axis=1)
            first = res.time[np.argmax(off)] if off.any() else np.inf
            early += int(first < PUSH_AT)
            lift.append(first - PUSH_AT)
            xs = []
            for q in res.qpos[b]:
                d.qpos[:] = q
                mujoco.mj_kinematics(m, d)
                xs.append([d.site_xpos[ids["ankle_l"], 0] - d.site_xpos[ids["ankle_r"], 0], d.site_xpos[ids["hip"], 2]])
            xs = np.array(xs)
            spread.append(abs(xs[-1, 0]))
            hip.append(xs[:, 1].min())
        speed = np.median(np.linalg.norm(res.qvel[rows, -1], axis=1))
        pitch = np.median(res.qpos[rows, -1, 2])
        out.append(f"{j:+.0f} N s: a foot lifts {np.median(lift):.2f} s after the push ({early} of {k} before "
                   f"it), feet end {np.median(spread):.2f} m apart, torso pitch {pitch:+.2f} rad, hip above "
                   f"{np.median(hip):.2f} m, end speed {speed:.3f}")  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--generations", type=int, default=30)
    p.add_argument("--population", type=int, default=48)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--eval", type=Path, metavar="JSON", help="no search: check a genome file")
    p.add_argument("--hand", action="store_true", help="no search: check the hand-made genome")
    p.add_argument("--duration", type=float, default=None, help="the check's episodes, s (default: the experiment's)")
    a = p.parse_args(argv)
    exp = experiment.load(CONFIG, ["genome.init=random"])  # its init file is what this makes
    enc = exp.encoder
    cfg = dataclasses.replace(exp.objective.episode, record_every=100)
    model = native_model(exp.biped)
    if a.eval or a.hand:
        g = hand_genome(enc) if a.hand else experiment.load_genome(str(a.eval), enc.gene_names)
        if a.duration:
            cfg = dataclasses.replace(cfg, duration=a.duration)
        share, lines = check(model, exp, cfg, enc, np.asarray(g, np.float64))
        print(" ".join(f"{j:+.0f} N s {s:.0%}" for j, s in zip(IMPULSES, share, strict=True)))
        print("\n".join(lines))
        return 0
    t0 = time.time()
    g = search(model, exp, cfg, enc, a.generations, a.population, a.seed)
    share, lines = check(model, exp, cfg, enc, g)
    print("\n".join(lines))
    doc = {"genome": [float(v) for v in g], "gene_names": list(enc.gene_names),
           "check": {f"{j:+.0f}": float(s) for j, s in zip(IMPULSES, share, strict=True)},
           "made_by": f"python3 experiments/stand_step_seed.py --generations {a.generations} --population "
                      f"{a.population} --seed {a.seed}", "wall_s": round(time.time() - t0)}  # fmt: skip
    a.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(doc["check"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
