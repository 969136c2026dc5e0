"""The seed's GA PD space: 6 genes, Kp and Kd for ankle, knee, hip, the same for both legs.

Genome `[kp_ankle, kp_knee, kp_hip, kd_ankle, kd_knee, kd_hip]` decodes to the one-stage
controller `controllers.pd(kp, kd, target)`: u = -Kp (q - q*) - Kd dq, q* standing by default.
Default bounds Kp in [0, 5000], Kd in [0, 300]: at the 1 ms step a knee or hip Kd much above
~150-300 N m s is unstable on its own (measured), so a wider Kd range is mostly dead space.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from genomes.base import Encoder, register
from genomes.layout import (
    JOINTS,
    angles_option,
    both_legs,
    bounds_option,
    legs_equal,
    one_stage,
    one_stage_gains,
    pd_gains_of,
    pd_matrix,
)  # fmt: skip
from mjx_biped.sim.controllers import Controller


@register("pd")
class PDEncoder(Encoder):
    """Kp, Kd per joint type (ankle, knee, hip), shared by both legs; one stage."""

    def __init__(self, kp_bounds=(0.0, 5000.0), kd_bounds=(0.0, 300.0), target=None):
        self.kp_bounds = bounds_option("kp_bounds", kp_bounds)
        self.kd_bounds = bounds_option("kd_bounds", kd_bounds)
        self.target = angles_option("target", target)

    @property
    def gene_names(self) -> tuple[str, ...]:
        return tuple(f"kp_{j}" for j in JOINTS) + tuple(f"kd_{j}" for j in JOINTS)

    @property
    def lower(self) -> np.ndarray:
        return np.array([self.kp_bounds[0]] * 3 + [self.kd_bounds[0]] * 3)

    @property
    def upper(self) -> np.ndarray:
        return np.array([self.kp_bounds[1]] * 3 + [self.kd_bounds[1]] * 3)

    def decode(self, genome: jnp.ndarray) -> Controller:
        g = jnp.asarray(genome, jnp.float32)
        return one_stage(pd_matrix(both_legs(g[:3]), both_legs(g[3:6])), self.target)

    def encode(self, controller: Controller) -> np.ndarray:
        kp, kd = pd_gains_of("encode (pd)", one_stage_gains("pd", controller, self.target))
        genome = np.concatenate([legs_equal("encode (pd): kp", kp), legs_equal("encode (pd): kd", kd)])
        return np.clip(genome, self.lower, self.upper).astype(np.float32)
