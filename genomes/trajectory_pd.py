"""PD along linear trajectories: the space of the seed's successful hand-made walker.

Stage s moves its angle target in a straight line from the pose at which the stage began
to `s{s}.target_{joint}_{side}` over the ramp, then holds it: u = bias_s - Kp (q - q*(t)) - Kd dq.
Genes, in blocks:
  gains   Kp, Kd per joint type (3 + 3; option `legs` "per_leg": 6 + 6), once for all stages
          (option `gains` "shared", default) or for each stage ("per_stage": `s{s}.kp_...`)
  target  6 angles per stage (rad)
  duration  seconds per stage: the time switch and the ramp's time base (kept under
          "touchdown" switching, where it only sets the ramp)
  ramp    per stage, the fraction of the duration the line takes (option `ramp` "gene",
          default); `ramp` "full" has no genes and ramps over the whole duration
  ankle_bias  per stage, a constant torque on each ankle `s{s}.bias_ankle_l/_r` (N m,
          within +-bias_max; option `ankle_bias`, default on), as the course walker sets
          its stance ankle torque on each transition
Switching (`switch` time|touchdown|either) and cycling (`loop_to`: "cycle", "hold" or a stage
index, e.g. 1 so stage 0 is a launch and 1..S-1 repeat as a gait) are config, not genes.
Default size (4 stages): 6 + 4 x (6 + 1 + 1 + 2) = 46 genes.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from genomes.base import register
from genomes.layout import (
    DEFAULT_ANGLE_MAX,
    Layout,
    LayoutEncoder,
    angle_bounds,
    block,
    bool_option,
    bounds_option,
    choice_option,
    durations_option,
    full_target,
    host_stages,
    int_option,
    loop_option,
    pd_matrix,
    per_type_option,
    positive_option,
    require,
    stage_names,
    switch_option,
)
from genomes.staged_linear import TARGET_NAMES
from genomes.staged_pd import LEGS, gain_names, gains6, host_gains
from mjx_biped.sim.controllers import NJ, Controller

GAINS = ("shared", "per_stage")
RAMPS = ("gene", "full")
ANKLES = (0, 3)  # the ankle entries of a seed torque vector


@register("trajectory_pd")
class TrajectoryPDEncoder(LayoutEncoder):
    """S PD stages whose targets move along lines; a cycle of them is a gait."""

    def __init__(
        self,
        stages=4,
        gains="shared",
        legs="shared",
        ramp="gene",
        ankle_bias=True,
        switch="time",
        loop_to="cycle",
        kp_bounds=(0.0, 5000.0),
        kd_bounds=(0.0, 300.0),
        angle_max=DEFAULT_ANGLE_MAX,
        duration_bounds=(0.05, 1.0),
        bias_max=74.0,
    ):
        self.stages = int_option("stages", stages, 1)
        self.gains = choice_option("gains", gains, GAINS)
        self.legs = choice_option("legs", legs, LEGS)
        self.ramp = choice_option("ramp", ramp, RAMPS)
        self.ankle_bias = bool_option("ankle_bias", ankle_bias)
        self.switch = switch_option(switch)
        self.loop_to = loop_option(loop_to, self.stages)
        self.kp_bounds = bounds_option("kp_bounds", kp_bounds)
        self.kd_bounds = bounds_option("kd_bounds", kd_bounds)
        self.angle_max = per_type_option("angle_max", angle_max)
        self.duration_bounds = durations_option("duration_bounds", duration_bounds)
        self.bias_max = positive_option("bias_max", bias_max)
        S, ng = self.stages, 3 if self.legs == "shared" else NJ
        G = S if self.gains == "per_stage" else 1
        names = (lambda n: stage_names(S, n)) if G > 1 else tuple
        lo, hi = angle_bounds(self.angle_max)
        blocks = [
            block("kp", names(gain_names(self.legs, "kp")), (G, ng), *self.kp_bounds),
            block("kd", names(gain_names(self.legs, "kd")), (G, ng), *self.kd_bounds),
            block("target", stage_names(S, TARGET_NAMES), (S, NJ), lo, hi),
            block("duration", stage_names(S, ["duration"]), (S,), *self.duration_bounds),
        ]
        if self.ramp == "gene":
            blocks.append(block("ramp", stage_names(S, ["ramp_fraction"]), (S,), 0.0, 1.0))
        if self.ankle_bias:
            names_b = stage_names(S, ["bias_ankle_l", "bias_ankle_r"])
            blocks.append(block("bias", names_b, (S, 2), -self.bias_max, self.bias_max))
        self.layout = Layout(blocks)

    def decode(self, genome: jnp.ndarray) -> Controller:
        S = self.stages
        p = self.layout.split(jnp.asarray(genome, jnp.float32))
        K = pd_matrix(gains6(p["kp"], self.legs), gains6(p["kd"], self.legs))
        duration = p["duration"]
        ramp = duration * p["ramp"] if self.ramp == "gene" else duration
        bias = jnp.zeros((S, NJ), jnp.float32)
        if self.ankle_bias:
            bias = bias.at[:, ANKLES].set(p["bias"])
        return Controller(
            K=jnp.broadcast_to(K, (S,) + K.shape[1:]),
            target=full_target(p["target"]),
            bias=bias,
            duration=duration,
            ramp=ramp,
            switch=self.switch,
            loop_to=self.loop_to,
        )

    def encode(self, controller: Controller) -> np.ndarray:
        S, mid = self.stages, float(np.mean(self.duration_bounds))
        c = host_stages("trajectory_pd", controller, S, self.switch, self.loop_to, mid)
        if controller.K.shape[0] == 1 and S > 1:  # lifted: the same law in every stage
            c["duration"] = np.full(S, mid)
            # under "full" it ramps to the same target, which from the standing start is no change
            c["ramp"] = c["duration"] if self.ramp == "full" else np.zeros(S)
        require(np.allclose(c["target"][:, NJ:], 0.0), "encode (trajectory_pd): rate targets must be zero")
        other = np.delete(c["bias"], ANKLES, axis=1)
        require(np.allclose(other, 0.0), "encode (trajectory_pd): only ankles may have a bias torque")
        if not self.ankle_bias:
            require(np.allclose(c["bias"], 0.0), "encode (trajectory_pd): bias torques need genome.ankle_bias")
        require(np.all(np.isfinite(c["duration"])), "encode (trajectory_pd): stage durations must be finite")
        gains = [host_gains(f"encode (trajectory_pd) stage {i}", K, self.legs) for i, K in enumerate(c["K"])]
        kp, kd = np.stack([g[0] for g in gains]), np.stack([g[1] for g in gains])
        if self.gains == "shared":
            require(
                np.allclose(kp, kp[:1]) and np.allclose(kd, kd[:1]),
                "encode (trajectory_pd): stages have different gains; use genome.gains = 'per_stage'",
            )
            kp, kd = kp[:1], kd[:1]
        frac = c["ramp"] / c["duration"]
        if self.ramp == "full":
            require(np.allclose(frac, 1.0), "encode (trajectory_pd): ramps differ from durations; use ramp = 'gene'")
        else:
            require(np.all((frac >= 0) & (frac <= 1 + 1e-6)), "encode (trajectory_pd): a ramp exceeds its duration")
        parts = {
            "kp": kp,
            "kd": kd,
            "target": c["target"][:, :NJ],
            "duration": c["duration"],
            "ramp": frac,
            "bias": c["bias"][:, ANKLES],
        }
        return self.layout.join(parts)
