"""`mjx-biped info`: versions, devices, the model's masses, geometry and conventions."""

from __future__ import annotations

import argparse


def add_parser(sub, name: str) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help="versions, devices and the biped model")
    p.add_argument("--mjcf", action="store_true", help="print the model's MJCF text")
    return p


def run(args: argparse.Namespace) -> int:
    import jax  # here, not at the top: `--help` imports neither JAX nor MuJoCo
    import mujoco
    import numpy as np

    from mjx_biped import __version__, cpu_codegen
    from mjx_biped.sim import model
    from mjx_biped.sim.coords import STATE_NAMES

    cfg = model.BipedConfig()
    if args.mjcf:
        print(model.mjcf(cfg))
        return 0
    m = model.native_model(cfg)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    print(f"mjx-biped {__version__}  jax {jax.__version__}  mujoco {mujoco.__version__}")
    print(f"devices: {', '.join(f'{x.platform}:{x.device_kind}' for x in jax.devices())}")
    c = cpu_codegen.setting()  # what decides a CPU run's bits (docs/reproducibility.md)
    print(f"XLA:CPU: {c['machine']}, instruction set {c['cpu_isa']}, YNNPACK fusions {c['ynn_fusions']}, fusion "
          f"emitters {c['fusion_emitters']}, oneDNN "
          f"{c['onednn_isa']} (pinned by {c['pinned_by']}; in effect: {c['effective']})")  # fmt: skip
    print(f"timestep {cfg.timestep} s, solver {cfg.solver} x{cfg.iterations}, foot friction {cfg.friction}, "
          f"ankle limit {cfg.ankle_limit if cfg.ankle_limited else 'none'} N m")  # fmt: skip
    print(f"{'body':8s} {'mass kg':>8s} {'I_yy':>8s} {'COM z (standing) m':>20s}")
    for b in range(1, m.nbody):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
        print(f"{name:8s} {m.body_mass[b]:8.4f} {m.body_inertia[b][1]:8.5f} {d.xipos[b][2]:20.4f}")
    print(f"total mass {model.TOTAL_MASS:.4f} kg; whole-body COM {d.subtree_com[1][2]:.4f} m above the floor "
          f"(foot radius {cfg.foot_radius} m)")  # fmt: skip
    print(f"seed state: {', '.join(STATE_NAMES)}  (ankle = calf angle from vertical)")
    print(f"qpos: {', '.join(model.QPOS_NAMES)}; standing qpos = {np.zeros(m.nq).tolist()}")
    return 0
