"""A stander that steps: the seed's standing PD until a push tips it, then one recovery step,
forwards or backwards as the push went, then a stance with the feet apart.

Five stages (`controllers.with_triggers`):
    0 stand        PD to the standing pose; leaves when w . x >= 1 (to 1) or <= -1 (to 3)
    1 step forward swing leg to `fwd.target_*`; ends on its touchdown or after `fwd.duration`
    2 stand forward PD (the standing gains) to `fwd_stance.target_*`, for ever
    3, 4           the same backwards (`back.*`, `back_stance.*`)
w is per joint type, the same for both legs: `trigger.w_{joint}` on the angles, `trigger.wd_{joint}` on
the rates (a push forwards tips the calves forwards: positive ankle angles and rates). The steps share
their gains, per leg (`step.kp_{joint}_{l,r}`, `step.kd_...`); the swing leg is option `swing` ("left",
the default, or "right"). 6 + 6 + 12 + 2 x (6 + 1) + 2 x 6 = 50 genes.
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
    durations_option,
    full_target,
    host,
    legs_equal,
    pd_gains_of,
    pd_matrix,
    per_type_option,
    plain_stages,
    require,
)
from genomes.staged_linear import TARGET_NAMES
from genomes.staged_pd import SIDED_JOINTS
from mjx_biped.sim.controllers import NJ, NX, Controller

SWINGS = ("left", "right")
STAND, FWD, FWD_STANCE, BACK, BACK_STANCE = range(5)
SUCCESSOR = (STAND, FWD_STANCE, FWD_STANCE, BACK_STANCE, BACK_STANCE)  # a step ends in its stance
UP = (FWD, -1, -1, -1, -1)  # only standing triggers: one step
DOWN = (BACK, -1, -1, -1, -1)


def _names(prefix: str, names) -> tuple[str, ...]:
    return tuple(f"{prefix}.{n}" for n in names)


@register("stand_step")
class StandStepEncoder(LayoutEncoder):
    """Standing PD, a push-triggered step either way, then a wide stance."""

    def __init__(
        self,
        swing="left",
        kp_bounds=(0.0, 5000.0),
        kd_bounds=(0.0, 300.0),
        angle_max=DEFAULT_ANGLE_MAX,
        duration_bounds=(0.05, 1.0),
        trigger_bounds=(-20.0, 20.0),
        trigger_rate_bounds=(-5.0, 5.0),
    ):
        self.swing = choice_option("swing", swing, SWINGS)
        self.kp_bounds = bounds_option("kp_bounds", kp_bounds)
        self.kd_bounds = bounds_option("kd_bounds", kd_bounds)
        self.angle_max = per_type_option("angle_max", angle_max)
        self.duration_bounds = durations_option("duration_bounds", duration_bounds)
        self.trigger_bounds = bounds_option("trigger_bounds", trigger_bounds)
        self.trigger_rate_bounds = bounds_option("trigger_rate_bounds", trigger_rate_bounds)
        lo, hi = angle_bounds(self.angle_max)
        kp, kd, dur = self.kp_bounds, self.kd_bounds, self.duration_bounds
        self.layout = Layout(
            [
                block("stand_kp", _names("stand", [f"kp_{j}" for j in JOINTS]), (3,), *kp),
                block("stand_kd", _names("stand", [f"kd_{j}" for j in JOINTS]), (3,), *kd),
                block("w", _names("trigger", [f"w_{j}" for j in JOINTS]), (3,), *self.trigger_bounds),
                block("wd", _names("trigger", [f"wd_{j}" for j in JOINTS]), (3,), *self.trigger_rate_bounds),
                block("step_kp", _names("step", [f"kp_{j}" for j in SIDED_JOINTS]), (NJ,), *kp),
                block("step_kd", _names("step", [f"kd_{j}" for j in SIDED_JOINTS]), (NJ,), *kd),
                block("fwd", _names("fwd", TARGET_NAMES), (NJ,), lo, hi),
                block("fwd_duration", ("fwd.duration",), (1,), *dur),
                block("back", _names("back", TARGET_NAMES), (NJ,), lo, hi),
                block("back_duration", ("back.duration",), (1,), *dur),
                block("fwd_stance", _names("fwd_stance", TARGET_NAMES), (NJ,), lo, hi),
                block("back_stance", _names("back_stance", TARGET_NAMES), (NJ,), lo, hi),
            ]
        )

    @property
    def switch_foot(self) -> tuple[int, ...]:
        foot = SWINGS.index(self.swing)
        return (-1, foot, -1, foot, -1)

    def decode(self, genome: jnp.ndarray) -> Controller:
        p = self.layout.split(jnp.asarray(genome, jnp.float32))
        stand = pd_matrix(both_legs(p["stand_kp"]), both_legs(p["stand_kd"]))
        step = pd_matrix(p["step_kp"], p["step_kd"])
        zero = jnp.zeros(NJ, jnp.float32)
        angles = jnp.stack([zero, p["fwd"], p["fwd_stance"], p["back"], p["back_stance"]])
        inf = jnp.float32(jnp.inf)
        w = jnp.concatenate([both_legs(p["w"]), both_legs(p["wd"])])
        return Controller(
            K=jnp.stack([stand, step, stand, step, stand]),
            target=full_target(angles),
            bias=jnp.zeros((5, NJ), jnp.float32),
            duration=jnp.stack([inf, p["fwd_duration"][0], inf, p["back_duration"][0], inf]),
            ramp=jnp.zeros((5,), jnp.float32),
            switch="either",
            loop_to=-1,
            switch_foot=self.switch_foot,
            trigger=jnp.zeros((5, NX), jnp.float32).at[STAND].set(w),
            successor=SUCCESSOR,
            trigger_up=UP,
            trigger_down=DOWN,
        )

    def encode(self, controller: Controller) -> np.ndarray:
        c = host(controller)
        require(c["K"].shape[0] == 5, f"encode (stand_step): expected 5 stages, got {c['K'].shape[0]}")
        structure = (controller.switch, controller.loop_to, controller.switch_foot, controller.successor,
                     controller.trigger_up, controller.trigger_down)  # fmt: skip
        require(
            controller.triggered and structure == ("either", -1, self.switch_foot, SUCCESSOR, UP, DOWN),
            "encode (stand_step): the controller's stage structure is not this space's",
        )
        plain_stages("stand_step", c)  # no bias, ramps or rate targets
        K, trig, name = c["K"], np.asarray(controller.trigger, np.float64), "encode (stand_step)"
        same = lambda a, b: np.allclose(a, b, rtol=1e-6, atol=1e-6)  # noqa: E731
        require(same(K[STAND], K[FWD_STANCE]) and same(K[STAND], K[BACK_STANCE]),
                f"{name}: the stances hold the standing gains")  # fmt: skip
        require(same(K[FWD], K[BACK]), f"{name}: both steps have the same gains")
        require(same(c["target"][STAND], 0.0), f"{name}: the standing stage's target is the standing pose")
        require(same(trig[1:], 0.0), f"{name}: only the standing stage has a trigger")
        require(np.all(np.isinf(c["duration"][[STAND, FWD_STANCE, BACK_STANCE]])), f"{name}: the stances never end")
        w = np.concatenate([legs_equal(f"{name}: trigger w", trig[STAND, :NJ]),
                            legs_equal(f"{name}: trigger wd", trig[STAND, NJ:])])  # fmt: skip
        kp, kd = pd_gains_of(f"{name} stand", K[STAND])
        kp, kd = legs_equal(f"{name}: stand kp", kp), legs_equal(f"{name}: stand kd", kd)
        skp, skd = pd_gains_of(f"{name} step", K[FWD])
        parts = {
            "stand_kp": kp, "stand_kd": kd, "w": w[:3], "wd": w[3:],
            "step_kp": skp, "step_kd": skd,
            "fwd": c["target"][FWD, :NJ], "fwd_duration": c["duration"][FWD:FWD + 1],
            "back": c["target"][BACK, :NJ], "back_duration": c["duration"][BACK:BACK + 1],
            "fwd_stance": c["target"][FWD_STANCE, :NJ], "back_stance": c["target"][BACK_STANCE, :NJ],
        }  # fmt: skip
        return self.layout.join(parts)
