"""The ground measurements quoted in docs/fitness.md and docs/walking.md: the manual PD under the
seed's 20 N s push (1 ms at 0.5 s, 2 s episodes) on the default floor and a slippery one.

    python3 experiments/ground_measures.py
"""

import jax
import numpy as np

from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import disturbance, model
from mjx_biped.sim.episode import EpisodeConfig, broadcast, rollout


def main() -> None:
    for mu in (2.0, 0.02):
        biped = model.load(model.BipedConfig(friction=mu))
        c, p = broadcast(ctl.manual_pd(), disturbance.impulse_sweep([0.0, 20.0], start=0.5))
        m = jax.tree_util.tree_map(np.asarray, rollout(biped, c, p, EpisodeConfig(duration=2.0))[0])
        for e, push in enumerate(("no push", "20 N s")):
            print(f"mu {mu}, {push}: alive {bool(m.alive[e])}, foot slip {m.foot_slip[e] * 1e3:.3g} mm, "
                  f"grf_h_sq {m.grf_h_sq[e]:.3g} N^2 s, grf_v_err_sq {m.grf_v_err_sq[e]:.3g} N^2 s")  # fmt: skip


if __name__ == "__main__":
    main()
