"""The seed's GA three-stage PD walker: per stage, gains, target angles and its duration.

Genes come in blocks by kind (every stage's kp, then kd, targets, durations). Per stage s:
Kp and Kd per joint type `s{s}.kp_{joint}`, `s{s}.kd_{joint}` (option `legs`: "shared", the
default, 3 + 3 genes for both legs as in the seed's PD genome, or "per_leg", 6 + 6 with
`_l`/`_r` names), 6 target angles `s{s}.target_{joint}_{side}` and `s{s}.duration`.
Stage s is the PD law u = -Kp (q - q*_s) - Kd dq with its target set at once (no ramp: the
seed's "instantaneous target state"). Switching (`switch`, `loop_to`) is config,
as in `staged_linear`; "touchdown" drops the duration genes.
Default size 3 x (3 + 3 + 6 + 1) = 39 genes; per_leg 57.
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
    both_legs,
    bounds_option,
    choice_option,
    duration_blocks,
    durations_option,
    full_target,
    host_stages,
    int_option,
    legs_equal,
    loop_option,
    pd_gains_of,
    pd_matrix,
    per_type_option,
    plain_stages,
    stage_durations,
    stage_names,
    switch_option,
)
from genomes.staged_linear import TARGET_NAMES
from mjx_biped.sim.controllers import NJ, Controller

LEGS = ("shared", "per_leg")
SIDED_JOINTS = tuple(f"{j}_{side}" for side in ("l", "r") for j in JOINTS)


def gain_names(legs: str, prefix: str) -> tuple[str, ...]:
    joints = JOINTS if legs == "shared" else SIDED_JOINTS
    return tuple(f"{prefix}_{j}" for j in joints)


def gains6(g: jnp.ndarray, legs: str) -> jnp.ndarray:
    """(..., 3) shared or (..., 6) per-leg gains -> (..., 6) per joint."""
    return both_legs(g) if legs == "shared" else g


def host_gains(name: str, K: np.ndarray, legs: str) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd) of one stage's PD K in the gene layout of `legs`."""
    kp, kd = pd_gains_of(name, K)
    if legs == "shared":
        return legs_equal(f"{name}: kp", kp), legs_equal(f"{name}: kd", kd)
    return kp, kd


@register("staged_pd")
class StagedPDEncoder(LayoutEncoder):
    """S stages of PD with instantaneous targets, switched on time and/or touchdown."""

    def __init__(
        self,
        stages=3,
        legs="shared",
        switch="time",
        loop_to="cycle",
        kp_bounds=(0.0, 5000.0),
        kd_bounds=(0.0, 300.0),
        angle_max=DEFAULT_ANGLE_MAX,
        duration_bounds=(0.05, 1.0),
    ):
        self.stages = int_option("stages", stages, 1)
        self.legs = choice_option("legs", legs, LEGS)
        self.switch = switch_option(switch)
        self.loop_to = loop_option(loop_to, self.stages)
        self.kp_bounds = bounds_option("kp_bounds", kp_bounds)
        self.kd_bounds = bounds_option("kd_bounds", kd_bounds)
        self.angle_max = per_type_option("angle_max", angle_max)
        self.duration_bounds = durations_option("duration_bounds", duration_bounds)
        S, ng = self.stages, 3 if self.legs == "shared" else NJ
        lo, hi = angle_bounds(self.angle_max)
        self.layout = Layout(
            [
                block("kp", stage_names(S, gain_names(self.legs, "kp")), (S, ng), *self.kp_bounds),
                block("kd", stage_names(S, gain_names(self.legs, "kd")), (S, ng), *self.kd_bounds),
                block("target", stage_names(S, TARGET_NAMES), (S, NJ), lo, hi),
                *duration_blocks(S, self.switch, self.duration_bounds),
            ]
        )

    def decode(self, genome: jnp.ndarray) -> Controller:
        S = self.stages
        p = self.layout.split(jnp.asarray(genome, jnp.float32))
        return Controller(
            K=pd_matrix(gains6(p["kp"], self.legs), gains6(p["kd"], self.legs)),
            target=full_target(p["target"]),
            bias=jnp.zeros((S, NJ), jnp.float32),
            duration=stage_durations(p, S, self.switch),
            ramp=jnp.zeros((S,), jnp.float32),
            switch=self.switch,
            loop_to=self.loop_to,
        )

    def encode(self, controller: Controller) -> np.ndarray:
        mid = float(np.mean(self.duration_bounds))
        c = host_stages("staged_pd", controller, self.stages, self.switch, self.loop_to, mid)
        plain_stages("staged_pd", c)
        gains = [host_gains(f"encode (staged_pd) stage {i}", K, self.legs) for i, K in enumerate(c["K"])]
        parts = {
            "kp": np.stack([g[0] for g in gains]),
            "kd": np.stack([g[1] for g in gains]),
            "target": c["target"][:, :NJ],
            "duration": c["duration"],
        }
        return self.layout.join(parts)
