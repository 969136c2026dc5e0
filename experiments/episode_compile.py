"""Episode programs of `rollout` in eight configs: compile seconds and a digest of every output leaf, for
comparing two source trees (docs/perf-notes.md, "one step body in every loop").

    JAX_ENABLE_COMPILATION_CACHE=false python experiments/episode_compile.py TREE OUT.json [CASE ...]

TREE is the repository root whose `mjx_biped` is imported (a `git worktree` of another commit compares it
with this one); OUT.json holds per case the compile seconds and the digests of all outputs and of each leaf.
The model is closed over (constants in the program), as the GA's generation holds it.
"""

import dataclasses
import hashlib
import json
import sys
import time

sys.path[:0] = [sys.argv[1], sys.argv[1] + "/tests"]

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import sim_programs as sp  # noqa: E402

import mjx_biped  # noqa: E402
from mjx_biped.sim import controllers as ctl  # noqa: E402
from mjx_biped.sim import disturbance, model  # noqa: E402
from mjx_biped.sim.episode import EpisodeConfig, rollout  # noqa: E402

assert mjx_biped.__file__.startswith(sys.argv[1]), mjx_biped.__file__
biped = model.load(model.BipedConfig())
load = model.load(model.BipedConfig(ankle="load"))
pushes = disturbance.impulse_sweep([0.0, 20.0, 60.0, 20, 20, 20, 0, 0], start=0.3)
nan_pd = ctl.manual_pd().replace(K=ctl.manual_pd().K.at[0, 1, 1].set(np.nan))
cs = [ctl.manual_pd()] * 3 + [ctl.pd(1e9, 1e7), ctl.manual_pd(), nan_pd, ctl.pd(50, 5), ctl.manual_pd()]
ctrls, p = sp._batch(cs, pushes, 8, 3)
rng = np.random.default_rng(0)
q0 = np.zeros((8, 7), np.float32)
q0[:, 1] += rng.normal(0, 1e-3, 8)
q0[:, 3:] += rng.normal(0, 0.02, (8, 4))
q0 = jnp.asarray(q0)
qnan = q0.at[2, 0].set(np.nan)
wk = sp.walker()
wctrls, wp = sp._batch([wk] * 8, disturbance.impulse_sweep([0.0] * 8, start=0.3), 8, wk.n_stages)
short = sp.SHORT
stiff = sp._batch([ctl.pd(1e9, 1e7)] * 8, pushes, 8, 3)[0]
cases = {
    "short_chunk_rest": (biped, ctrls, p, short, None),
    "short_plain_q0": (biped, ctrls, p, sp.SHORT_PLAIN, q0),
    "short_trace_qnan": (biped, ctrls, p, sp.SHORT_TRACE, qnan),
    "rec10_rest": (biped, ctrls, p, dataclasses.replace(short, duration=0.855, record_every=10), q0),
    "stand_chunk": (biped, ctrls, p, sp.STAND, None),
    "walk_load_settled": (load, wctrls, wp, EpisodeConfig(duration=1.55, steps="walking", start="settled"), None),
    "walk_rec20": (load, wctrls, wp, EpisodeConfig(duration=1.5, record_every=20), None),
    "all_fall": (biped, stiff, p, dataclasses.replace(short, duration=1.0, exit_chunk=50), q0),
}
out = {}
for name in sys.argv[3:] or list(cases):
    b, c, pu, cfg, q = cases[name]
    f = jax.jit(lambda c, pu, q, b=b, cfg=cfg: rollout(b, c, pu, cfg, q))
    t = time.time()
    compiled = f.lower(c, pu, q).compile()
    secs = time.time() - t
    r = jax.block_until_ready(compiled(c, pu, q))
    leaves = jax.tree_util.tree_leaves_with_path(r)
    h = hashlib.sha256()
    for _, x in leaves:
        h.update(np.asarray(x).tobytes())
    per = {jax.tree_util.keystr(k): hashlib.sha256(np.asarray(x).tobytes()).hexdigest()[:10] for k, x in leaves}
    out[name] = dict(digest=h.hexdigest()[:12], compile_s=round(secs, 1), leaves=per)
    print(name, out[name]["digest"], out[name]["compile_s"], flush=True)
with open(sys.argv[2], "w") as fh:
    json.dump(out, fh, indent=1)
