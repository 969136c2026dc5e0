"""What an episode takes and returns: `EpisodeConfig`, per-episode `Metrics`, `Trajectory` frames.

Re-exported by `mjx_biped.sim.episode`, which runs them.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from mjx_biped.errors import ConfigError
from mjx_biped.sim.model import CALF_RADIUS, HIP_HEIGHT, THIGH_RADIUS, BipedConfig
from mjx_biped.sim.settle import START_MODES
from mjx_biped.struct import pytree

STEP_RULES = ("seed", "walking")


@dataclasses.dataclass(frozen=True)
class EpisodeConfig:
    """Static episode options (part of the jit cache key)."""

    duration: float = 3.0  # seconds
    # "exact": the seed's start, feet exactly on the floor; "settled": at rest in the contact equilibrium
    # (`settle.py`), where float32 MJX and float64 native MuJoCo take the same first steps
    start: str = "exact"
    record_every: int = 0  # steps between trajectory frames; 0 = no trajectory
    min_hip_height: float = 0.45  # m: hip lower than this is a fall
    max_pitch: float = 1.0  # rad: torso pitched further is a fall
    min_body_height: float = 0.03  # m: a knee, hip or head this low is on the ground
    # a link other than a foot on the floor is a fall: a knee within its thigh capsule's radius of it
    # (a shin or thigh lying down), the torso's capsule or the head touching it
    link_fall: bool = False
    # s: both feet off the ground (no contact force) longer than this is a fall (a running
    # gait's flight phase lasts ~0.1 s); inf: off
    max_flight_time: float = 0.25
    # m: the hip (torso origin; HIP_HEIGHT + foot_radius above the floor standing) higher than
    # this is a fall: 0.10 m above standing with the default 1 cm feet; inf: off
    max_hip_height: float = HIP_HEIGHT + BipedConfig.foot_radius + 0.10
    settle_angle: float = 0.01  # rad: "settled" when every angle is this close to standing
    settle_rate: float = 0.05  # rad/s: ... and every rate this small
    min_step_length: float = 0.05  # m: a step lands this far ahead of the other foot and of its last landing
    # "seed": every landing that passes `feet.py`'s rules is a step; "walking": also with the other foot
    # on the ground through the swing (no hop), and held: the body still up step_hold later or at the end
    steps: str = "seed"
    step_hold: float = 0.3  # s
    min_air_time: float = 0.02  # s: a foot must be in the air this long for its landing to be a touchdown
    swing_clearance: float = 0.02  # m: the walking cost's swing-foot clearance
    target_speed: float = 1.0  # m/s: the walking cost's forward speed
    unroll: int = 1  # lax.scan unroll of the inner time loop
    exit_chunk: int = 100  # steps per chunk between "all fallen?" checks (no trajectory); 0: never stop early

    def __post_init__(self) -> None:
        if not (self.duration > 0 and self.duration < 1e4):
            raise ConfigError(f"episode.duration: must be > 0 seconds, got {self.duration!r}")
        if self.steps not in STEP_RULES:
            raise ConfigError(f"episode.steps: {self.steps!r}; valid: {', '.join(STEP_RULES)}")
        if not self.step_hold >= 0:
            raise ConfigError(f"episode.step_hold: must be >= 0 s, got {self.step_hold!r}")
        if self.start not in START_MODES:
            raise ConfigError(f"episode.start: {self.start!r}; valid: {', '.join(START_MODES)}")
        if self.record_every < 0:
            raise ConfigError(f"episode.record_every: must be >= 0, got {self.record_every}")
        if self.unroll < 1:
            raise ConfigError(f"episode.unroll: must be >= 1, got {self.unroll}")
        if self.exit_chunk < 0:
            raise ConfigError(f"episode.exit_chunk: must be >= 0, got {self.exit_chunk}")
        if not self.max_flight_time > 0:
            raise ConfigError(f"episode.max_flight_time: must be > 0 s (inf: off), got {self.max_flight_time!r}")
        if not self.max_hip_height > self.min_hip_height:
            raise ConfigError(f"episode.max_hip_height: must be > min_hip_height, got {self.max_hip_height!r}")
        for key in ("min_air_time", "min_step_length"):
            if not getattr(self, key) >= 0:
                raise ConfigError(f"episode.{key}: must be >= 0, got {getattr(self, key)!r}")

    def n_steps(self, timestep: float) -> int:
        return max(1, round(self.duration / timestep))

    def hold_steps(self, timestep: float) -> int:
        """Steps after a landing that a walking step must survive."""
        return round(self.step_hold / timestep)

    def max_flight_steps(self, timestep: float) -> float:
        """Steps with both feet off the ground that end the episode as fallen (inf: never)."""
        return self.max_flight_time if self.max_flight_time == float("inf") else round(self.max_flight_time / timestep)


def link_floor_heights() -> tuple[float, ...]:
    """m: the heights of [knee_l, knee_r, mid-calf_l, mid-calf_r, hip, head] below which a link other
    than a foot touches the floor (`link_fall`): a thigh capsule's radius at its knee, a calf capsule's
    at its middle (the shin lying down; near the ankle the capsule meets the foot), the torso capsule
    (from 5 cm above the hip, radius 10 cm) and the head sphere (5 cm) for an upright-enough torso."""
    return (THIGH_RADIUS, THIGH_RADIUS, CALF_RADIUS, CALF_RADIUS, 0.15, 0.1)


@pytree
class Metrics:
    """Per-episode results; sums are time integrals (x dt) over the steps alive."""

    alive: jnp.ndarray  # still standing at the end
    fall_time: jnp.ndarray  # s; the duration if it never fell
    diverged: jnp.ndarray  # the simulation produced a non-finite state
    time_alive: jnp.ndarray  # s standing (= fall_time)
    torque_sq: jnp.ndarray  # (6,) integral of torque^2
    torque_peak: jnp.ndarray  # (6,) max |torque|
    pose_err_sq: jnp.ndarray  # integral of |angles - standing|^2
    vel_sq: jnp.ndarray  # integral of |rates|^2
    pitch_rate_sq: jnp.ndarray  # integral of torso pitch rate^2
    speed_err_sq: jnp.ndarray  # integral of (target_speed - com vx)^2
    swing_clear_sq: jnp.ndarray  # integral of swing-foot clearance shortfall^2
    grf_h_sq: jnp.ndarray  # integral of horizontal ground force^2 (the contact solution's, on the feet)
    grf_v_err_sq: jnp.ndarray  # integral of (vertical ground force - body weight)^2
    contact_time: jnp.ndarray  # (2,) s each foot on the ground
    touchdowns: jnp.ndarray  # (2,) int
    steps: jnp.ndarray  # int: alternating steps (`feet.py`: ahead of the other foot, swung, progressing)
    com0: jnp.ndarray  # (2,) COM x, z at the start
    com: jnp.ndarray  # (2,) COM x, z at the end (or at the fall)
    com_max_dev: jnp.ndarray  # max |COM x - COM x at start|
    com_path: jnp.ndarray  # COM x path length
    foot_slip: jnp.ndarray  # max sliding of a foot on the ground since its touchdown (rolling excluded)
    last_unsettled: jnp.ndarray  # last time the pose was not settled
    final_state: jnp.ndarray  # (12,) seed state at the end (or at the fall)
    work: jnp.ndarray  # J: integral of sum_j |torque_j x rate_j| (seed rates: ankle = absolute calf rate)
    first_step_time: jnp.ndarray  # s: time of the first step (0 if none)
    last_step_time: jnp.ndarray  # s: time of the latest step (0 if none)
    step_length_sum: jnp.ndarray  # m: sum over steps of how far the landing foot is ahead of the other
    flight_time: jnp.ndarray  # s with both feet off the ground (a hop's, a run's flight phases)

    @property
    def distance(self) -> jnp.ndarray:
        return self.com[..., 0] - self.com0[..., 0]


@pytree
class Trajectory:
    """Decimated frames (F, ...) of an episode: frame 0 is the initial state."""

    time: jnp.ndarray
    qpos: jnp.ndarray  # (F, 7)
    qvel: jnp.ndarray  # (F, 7)
    state: jnp.ndarray  # (F, 12) seed state
    torque: jnp.ndarray  # (F, 6) torques acting (last step of the frame)
    contacts: jnp.ndarray  # (F, 2) feet on the ground (normal force above contact_force)
    forces: jnp.ndarray  # (F, 2) feet's normal forces (N) in the frame's step: they acted with `torque`
    com: jnp.ndarray  # (F, 2)
    alive: jnp.ndarray  # (F,)
    stage: jnp.ndarray  # (F,)


def initial_metrics(ok: jnp.ndarray, duration: float, com: jnp.ndarray, x: jnp.ndarray) -> Metrics:
    """Metrics at t = 0: alive unless the initial state was not finite (`ok`), nothing summed."""
    f = jnp.float32
    return Metrics(
        alive=ok, fall_time=jnp.where(ok, f(duration), f(0)), diverged=~ok,
        time_alive=f(0), torque_sq=jnp.zeros(6), torque_peak=jnp.zeros(6), pose_err_sq=f(0),
        vel_sq=f(0), pitch_rate_sq=f(0), speed_err_sq=f(0), swing_clear_sq=f(0), grf_h_sq=f(0), grf_v_err_sq=f(0),
        contact_time=jnp.zeros(2), touchdowns=jnp.zeros(2, jnp.int32), steps=jnp.int32(0),
        com0=com, com=com, com_max_dev=f(0), com_path=f(0), foot_slip=f(0),
        last_unsettled=f(0), final_state=x, work=f(0), first_step_time=f(0), last_step_time=f(0),
        step_length_sum=f(0), flight_time=f(0),
    )  # fmt: skip
