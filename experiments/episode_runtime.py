"""Run time of `rollout` after its compile (best of 3): the manual PD, 5 s under a 20 N s push, in early-exit
chunks and with a frame every 20 steps (docs/perf-notes.md, "one step body in every loop").

    JAX_ENABLE_COMPILATION_CACHE=false python experiments/episode_runtime.py TREE EPISODES

TREE is the repository root whose `mjx_biped` is imported (a `git worktree` of another commit to compare).
"""

import sys
import time

sys.path[:0] = [sys.argv[1], sys.argv[1] + "/tests"]

import jax  # noqa: E402
import sim_programs as sp  # noqa: E402

from mjx_biped.sim import controllers as ctl  # noqa: E402
from mjx_biped.sim import disturbance, model  # noqa: E402
from mjx_biped.sim.episode import EpisodeConfig, rollout  # noqa: E402

biped = model.load(model.BipedConfig())
b = int(sys.argv[2])
ctrls, pushes = sp._batch([ctl.manual_pd()] * b, disturbance.impulse_sweep([20.0] * b, start=0.5), b, 1)
for name, cfg in [
    ("chunks 5 s", EpisodeConfig(duration=5.0)),
    ("rec20 5 s", EpisodeConfig(duration=5.0, record_every=20)),
]:
    f = jax.jit(rollout, static_argnames="cfg").lower(biped, ctrls, pushes, cfg).compile()
    jax.block_until_ready(f(biped, ctrls, pushes))
    times = []
    for _ in range(3):
        t = time.perf_counter()
        jax.block_until_ready(f(biped, ctrls, pushes))
        times.append(time.perf_counter() - t)
    print(name, f"B={b}", f"{min(times):.3f} s", flush=True)
