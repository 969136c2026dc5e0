"""The seed's GA LQR space: the whole 6x12 gain matrix K as 72 genes, row-major.

Gene `K[hip_l,dknee_r]` is the gain from the right knee rate to the left hip torque; the
genome decodes to the one-stage `controllers.linear(K, target)`: u = -K (x - x*), x* standing
by default. Bounds are symmetric, +-k_angle_max on the angle columns and +-k_rate_max on the
rate columns (defaults 3000 N m/rad, 300 N m s/rad: they hold the manual PD's 1000 / 100).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from genomes.base import Encoder, register
from genomes.layout import angles_option, one_stage, one_stage_gains, positive_option
from mjx_biped.sim.controllers import NJ, NX, Controller
from mjx_biped.sim.coords import SEED_NAMES, STATE_NAMES

K_NAMES = tuple(f"K[{row},{col}]" for row in SEED_NAMES for col in STATE_NAMES)


def k_bound(k_angle_max: float, k_rate_max: float) -> np.ndarray:
    """(72,) the symmetric bound of each entry of a row-major K."""
    row = np.concatenate([np.full(NJ, k_angle_max), np.full(NJ, k_rate_max)])
    return np.tile(row, NJ)


@register("lqr")
class LQREncoder(Encoder):
    """Full linear state feedback: 72 genes, one per entry of K."""

    def __init__(self, k_angle_max=3000.0, k_rate_max=300.0, target=None):
        self.k_angle_max = positive_option("k_angle_max", k_angle_max)
        self.k_rate_max = positive_option("k_rate_max", k_rate_max)
        self.target = angles_option("target", target)

    @property
    def gene_names(self) -> tuple[str, ...]:
        return K_NAMES

    @property
    def lower(self) -> np.ndarray:
        return -k_bound(self.k_angle_max, self.k_rate_max)

    @property
    def upper(self) -> np.ndarray:
        return k_bound(self.k_angle_max, self.k_rate_max)

    def decode(self, genome: jnp.ndarray) -> Controller:
        return one_stage(jnp.asarray(genome, jnp.float32).reshape(NJ, NX), self.target)

    def encode(self, controller: Controller) -> np.ndarray:
        K = one_stage_gains("lqr", controller, self.target)
        return np.clip(K.reshape(-1), self.lower, self.upper).astype(np.float32)
