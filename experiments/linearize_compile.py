"""The LQR linearisation's program two ways: `jax.jacfwd` beside a call of the step (before 2026-12-18),
and `linearize._jacobian_and_step` (vmapped JVPs, the step's value from them). Compile seconds, and
whether Jacobian and next state are bit-identical.

    JAX_ENABLE_COMPILATION_CACHE=false python experiments/linearize_compile.py [old|new ...]

Each variant compiles in a process of its own (the default: both, one after the other), on the
default model at its standing equilibrium, float64.
"""

import subprocess
import sys
import time

import numpy as np


def one(which: str) -> None:
    import jax
    import jax.numpy as jnp
    from mujoco import mjx

    import mjx_biped  # noqa: F401  XLA:CPU's pin before the backend starts
    from mjx_biped.sim import linearize as lin
    from mjx_biped.sim.model import BipedConfig, load

    def old(biped, data, z):
        return jax.jacfwd(lin._mjx_step, argnums=2)(biped, data, z), lin._mjx_step(biped, data, z)

    bcfg = BipedConfig()
    z0 = np.concatenate([lin.equilibrium(bcfg), np.zeros(lin.NQ), np.zeros(lin.NU)])
    with jax.enable_x64(True):
        biped = lin._cold_start(load(bcfg))
        data = mjx.make_data(biped.mx)
        z = jnp.asarray(z0)
        fn = jax.jit(old) if which == "old" else lin._jacobian_and_step
        t = time.time()
        compiled = fn.lower(biped, data, z).compile()
        secs = time.time() - t
        J, nxt = (np.asarray(a) for a in compiled(biped, data, z))
    np.savez(f"/tmp/linearize_{which}.npz", J=J, nxt=nxt)
    print(f"{which}: compile {secs:.1f} s", flush=True)


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--one":
        one(sys.argv[2])
        sys.exit(0)
    variants = sys.argv[1:] or ["old", "new"]
    for v in variants:
        subprocess.run([sys.executable, __file__, "--one", v], check=True)
    if len(variants) == 2:
        a, b = (np.load(f"/tmp/linearize_{v}.npz") for v in variants)
        same = all(np.array_equal(a[k], b[k]) for k in ("J", "nxt"))
        print("bit-identical (Jacobian and next state):", same)
