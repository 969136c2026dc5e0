"""How deep the feet sink into the floor, by floor stiffness (`model.solref_timeconst`): standing at
rest (the settled start's depth: both feet loaded) and along the hand walker's 12 s walk (native
MuJoCo, float64; its steps too, so a stiffer floor is seen not to break the walk).

    python3 experiments/floor_stiffness.py [--timeconsts 0.02 0.01 0.005] > results/walking/floor_stiffness.txt
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

import genomes
from mjx_biped.sim import disturbance, episode, model, native
from mjx_biped.sim.settle import settled_qpos

HAND = Path(__file__).resolve().parent / "hand_walker.json"


def depths(m: mujoco.MjModel, qpos: np.ndarray, radius: float) -> np.ndarray:
    """(F, 2) each foot sphere's depth below the floor (m, >0: sunk) in each qpos frame."""
    d = mujoco.MjData(m)
    s = model.site_ids(m)
    out = np.zeros((len(qpos), 2))
    for f, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out[f] = radius - d.site_xpos[[s["ankle_l"], s["ankle_r"]], 2]
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeconsts", type=float, nargs="*", default=[0.02, 0.01, 0.005])
    args = ap.parse_args()
    doc = json.loads(HAND.read_text())
    ctrl = genomes.get("gait", steps=10).decode(jnp.asarray(doc["genome"], jnp.float32))
    ctrls = jax.tree_util.tree_map(lambda a: np.asarray(a)[None], ctrl)
    none = disturbance.push(np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)))
    print("floor timeconst | rest depth (both feet) | walk: max depth, median loaded depth | steps, stands")
    for tc in args.timeconsts:
        cfg = model.BipedConfig(ankle="load", solref_timeconst=tc)
        m = model.native_model(cfg)
        rest = -settled_qpos(m)[1]
        ec = episode.EpisodeConfig(duration=12.0, record_every=1, start="settled")
        r = native.rollout(m, cfg, ctrls, none, ec, nthread=1)
        dep = depths(m, r.qpos[0], cfg.foot_radius)
        loaded = dep[r.contacts[0]]
        print(f"{tc:15g} | {rest * 1e3:19.2f} mm | {dep.max() * 1e3:9.2f} mm, {np.median(loaded) * 1e3:6.2f} mm "
              f"| {int(r.steps[0])}, {bool(r.alive[0])}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
