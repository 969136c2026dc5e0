"""The seed's GA three-stage linear walker: S gain matrices K and the time each stage lasts.

Per stage s: 72 genes `s{s}.K[row,col]` (row-major, as in `lqr`), optionally 6 target angles
`s{s}.target_{joint}` (option `targets`, default off: standing), and `s{s}.duration` (s).
Stage s applies u = -K_s (x - x*_s). Switching is the config option `switch`: `time` (after
the stage's duration), `touchdown` (a foot lands; no duration genes, durations inf) or
`either`. After the last stage the controller cycles to stage `loop_to` ("cycle" = 0,
default) or holds the last ("hold"; then its duration gene is inert).
Default size 3 x (72 + 1) = 219 genes (the seed's "over 200").
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from genomes.base import register
from genomes.layout import (
    DEFAULT_ANGLE_MAX,
    JOINTS,
    Layout,
    LayoutEncoder,
    angle_bounds,
    block,
    bool_option,
    duration_blocks,
    durations_option,
    full_target,
    host_stages,
    int_option,
    loop_option,
    per_type_option,
    plain_stages,
    positive_option,
    require,
    stage_durations,
    stage_names,
    switch_option,
)
from genomes.lqr import K_NAMES, k_bound
from mjx_biped.sim.controllers import NJ, NX, Controller

TARGET_NAMES = tuple(f"target_{j}_{side}" for side in ("l", "r") for j in JOINTS)


@register("staged_linear")
class StagedLinearEncoder(LayoutEncoder):
    """S stages of full linear state feedback, switched on time and/or touchdown."""

    def __init__(
        self,
        stages=3,
        switch="time",
        loop_to="cycle",
        k_angle_max=3000.0,
        k_rate_max=300.0,
        duration_bounds=(0.05, 1.0),
        targets=False,
        angle_max=DEFAULT_ANGLE_MAX,
    ):
        self.stages = int_option("stages", stages, 1)
        self.switch = switch_option(switch)
        self.loop_to = loop_option(loop_to, self.stages)
        self.k_angle_max = positive_option("k_angle_max", k_angle_max)
        self.k_rate_max = positive_option("k_rate_max", k_rate_max)
        self.duration_bounds = durations_option("duration_bounds", duration_bounds)
        self.targets = bool_option("targets", targets)
        self.angle_max = per_type_option("angle_max", angle_max)
        S, kb = self.stages, k_bound(self.k_angle_max, self.k_rate_max)
        blocks = [block("K", stage_names(S, K_NAMES), (S, NJ * NX), -kb, kb)]
        if self.targets:
            lo, hi = angle_bounds(self.angle_max)
            blocks.append(block("target", stage_names(S, TARGET_NAMES), (S, NJ), lo, hi))
        blocks += duration_blocks(S, self.switch, self.duration_bounds)
        self.layout = Layout(blocks)

    def decode(self, genome: jnp.ndarray) -> Controller:
        S = self.stages
        p = self.layout.split(jnp.asarray(genome, jnp.float32))
        angles = p["target"] if self.targets else jnp.zeros((S, NJ), jnp.float32)
        return Controller(
            K=p["K"].reshape(S, NJ, NX),
            target=full_target(angles),
            bias=jnp.zeros((S, NJ), jnp.float32),
            duration=stage_durations(p, S, self.switch),
            ramp=jnp.zeros((S,), jnp.float32),
            switch=self.switch,
            loop_to=self.loop_to,
        )

    def encode(self, controller: Controller) -> np.ndarray:
        mid = float(np.mean(self.duration_bounds))
        c = host_stages("staged_linear", controller, self.stages, self.switch, self.loop_to, mid)
        plain_stages("staged_linear", c)
        if not self.targets:
            require(
                np.allclose(c["target"], 0.0),
                "encode (staged_linear): non-standing targets need genome.targets = true",
            )
        parts = {"K": c["K"].reshape(self.stages, -1), "target": c["target"][:, :NJ], "duration": c["duration"]}
        return self.layout.join(parts)
