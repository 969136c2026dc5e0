"""A symmetric gait: one step definition, mirrored for the two legs (our encoder, not the seed's).

A step is two phases of the stance leg S and swing leg W, each a linear law in seed
coordinates with its targets reached along a line (`ramp` of the phase's duration):
  lift   W's knee bends and its thigh swings forward (ends after `lift.duration`)
  swing  W's knee straightens, it reaches forward and lands (ends at W's touchdown, or after
         `swing.duration` at most)
In both phases (SIMBICON-style, every term linear in the seed state):
  stance hip  holds the torso pitch: u = kp_torso (pitch - pitch*) + kd_torso dpitch - u_swing_hip
  swing hip   servoes W's absolute thigh angle to  thigh* - c_d d - c_v dd  (foot placement:
              d ~ 0.773 ankle_S - 0.392 knee_S, the hip ahead of the stance foot)
  knees       PD to their phase targets;  stance ankle  PD on the calf plus the phase's bias
The other leg's step is the same with left and right swapped. Stage 0 is a launch (the first
lift, with its own duration and stance-ankle bias); a stage ends early only when its swing
foot lands (`Controller.switch_foot`). Option `steps`: 0 walks on (the 4 stages of a left and
a right step cycle); N >= 2 takes N steps and then holds the pose of the last landing with
the seed's manual PD gains (Kp 1000, Kd 100): a rigid double stance, feet apart, that stops
the body and stands.
Genes: 8 gains, 2 feedback, 2 launch, 2 x 7 per phase = 26.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from genomes.base import register
from genomes.layout import Layout, LayoutEncoder, block, bounds_option, durations_option, int_option, require
from mjx_biped.sim.controllers import NJ, NX, Controller
from mjx_biped.sim.model import CALF_LEN, THIGH_LEN

GAINS = ("kp_torso", "kd_torso", "kp_swing_hip", "kd_swing_hip", "kp_knee", "kd_knee", "kp_ankle", "kd_ankle")
FEEDBACK = ("c_d", "c_v")
LAUNCH = ("launch.duration", "launch.ankle_bias")
PHASES = ("lift", "swing")
PHASE_GENES = ("duration", "ramp", "pitch", "swing_thigh", "swing_knee", "stance_knee", "ankle_bias")
MIRROR = np.array([3, 4, 5, 0, 1, 2])  # seed angles (and torques) with left and right swapped
MIRROR12 = np.concatenate([MIRROR, MIRROR + NJ])
STAND_KP, STAND_KD = 1000.0, 100.0  # the seed's manual standing PD, the walker's last stage
HOLD_RAMP = 1e9  # s: the last stage's targets stay at the pose it began in
# Rows of the left-stance law: seed indices of the stance (left) and swing (right) joints.
A_S, K_S, H_S, A_W, K_W, H_W = range(NJ)
# d = hip ahead of the stance foot, linearised: calf and thigh at their absolute angles.
D_ANKLE, D_KNEE = CALF_LEN + THIGH_LEN, -THIGH_LEN


def _phase_bounds(pitch, thigh, knee, bias, dur):
    return [dur, (0.0, 1.0), pitch, thigh, knee, knee, bias]


def left_stance_law(gains, feedback, phase) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """(K (6, 12), target (12,), bias (6,)) of one phase with the left leg in stance (traced)."""
    kp_t, kd_t, kp_h, kd_h, kp_k, kd_k, kp_a, kd_a = (gains[i] for i in range(8))
    c_d, c_v = feedback[0], feedback[1]
    _, _, pitch, thigh, knee_w, knee_s, ankle_bias = (phase[i] for i in range(7))
    z = jnp.zeros(NX, gains.dtype)
    e = lambda i, v: z.at[i].set(v)  # noqa: E731
    pitch_row = e(A_S, 1.0) + e(K_S, -1.0) + e(H_S, -1.0)  # pitch = ankle - knee - hip of the stance leg
    thigh_w = e(A_W, 1.0) + e(K_W, -1.0)  # the swing thigh's absolute angle
    d_row = e(A_S, D_ANKLE) + e(K_S, D_KNEE)
    rates = lambda r: jnp.roll(r, NJ)  # noqa: E731  the same combination of rates
    k_swing_hip = kp_h * (thigh_w + c_d * d_row) + kp_h * c_v * rates(d_row) + kd_h * rates(thigh_w)
    k_torso = -kp_t * pitch_row - kd_t * rates(pitch_row)
    K = jnp.stack(
        [
            kp_a * e(A_S, 1.0) + kd_a * e(A_S + NJ, 1.0),
            kp_k * e(K_S, 1.0) + kd_k * e(K_S + NJ, 1.0),
            k_torso - k_swing_hip,  # the stance hip also cancels the swing hip's reaction on the torso
            z,  # the swing ankle: no torque (its foot is off the ground)
            kp_k * e(K_W, 1.0) + kd_k * e(K_W + NJ, 1.0),
            k_swing_hip,
        ]
    )
    # target pose: stance calf vertical, the phase's knees, pitch and swing thigh
    angles = jnp.stack([0.0 * pitch, knee_s, -knee_s - pitch, thigh + knee_w, knee_w, thigh - pitch])
    target = jnp.concatenate([angles, jnp.zeros(NJ, angles.dtype)])
    swing_hip_bias = -kp_h * c_d * jnp.dot(d_row[:NJ], angles)  # feedback on d itself, not on d - d(target)
    bias = jnp.zeros(NJ, gains.dtype).at[A_S].set(ankle_bias).at[H_W].set(swing_hip_bias).at[H_S].set(-swing_hip_bias)
    return K, target, bias


def mirror(K: jnp.ndarray, target: jnp.ndarray, bias: jnp.ndarray):
    """The same law with the legs swapped."""
    return K[MIRROR][:, MIRROR12], target[MIRROR12], bias[MIRROR]


def stand_law(dtype) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    eye = jnp.eye(NJ, dtype=dtype)
    return jnp.concatenate([STAND_KP * eye, STAND_KD * eye], axis=1), jnp.zeros(NX, dtype), jnp.zeros(NJ, dtype)


@register("gait")
class GaitEncoder(LayoutEncoder):
    """One mirrored step (lift, swing) with torso, foot-placement and knee laws; 26 genes."""

    def __init__(
        self,
        steps=0,
        kp_bounds=(0.0, 3000.0),
        kd_bounds=(0.0, 300.0),
        feedback_bounds=(-1.0, 1.0),
        pitch_bounds=(-0.3, 0.3),
        thigh_bounds=(-1.0, 0.5),
        knee_bounds=(-0.2, 1.5),
        bias_bounds=(-74.0, 74.0),
        duration_bounds=(0.05, 1.0),
    ):
        self.steps = int_option("steps", steps, 0)
        require(self.steps != 1, "genome.steps: 0 (walk on) or at least 2 (one step has no lift phase)")
        kp, kd = bounds_option("kp_bounds", kp_bounds), bounds_option("kd_bounds", kd_bounds)
        fb = bounds_option("feedback_bounds", feedback_bounds)
        pitch, thigh = bounds_option("pitch_bounds", pitch_bounds), bounds_option("thigh_bounds", thigh_bounds)
        knee, bias = bounds_option("knee_bounds", knee_bounds), bounds_option("bias_bounds", bias_bounds)
        dur = durations_option("duration_bounds", duration_bounds)
        pb = np.array(_phase_bounds(pitch, thigh, knee, bias, dur), np.float64)  # (7, 2)
        self.layout = Layout(
            [
                block("gains", GAINS, (8,), [kp[0], kd[0]] * 4, [kp[1], kd[1]] * 4),
                block("feedback", FEEDBACK, (2,), fb[0], fb[1]),
                block("launch", LAUNCH, (2,), [dur[0], bias[0]], [dur[1], bias[1]]),
                block(
                    "phases",
                    tuple(f"{p}.{g}" for p in PHASES for g in PHASE_GENES),
                    (2, 7),
                    np.tile(pb[:, 0], (2, 1)),
                    np.tile(pb[:, 1], (2, 1)),
                ),
            ]
        )

    @property
    def n_stages(self) -> int:
        return 5 if self.steps == 0 else 2 * self.steps + 1

    def decode(self, genome: jnp.ndarray) -> Controller:
        p = self.layout.split(jnp.asarray(genome, jnp.float32))
        gains, fb, launch, phases = p["gains"], p["feedback"], p["launch"], p["phases"]
        lift, swing = phases[0], phases[1]
        launch_phase = lift.at[0].set(launch[0]).at[6].set(launch[1])
        left = {
            "launch": left_stance_law(gains, fb, launch_phase),
            "lift": left_stance_law(gains, fb, lift),
            "swing": left_stance_law(gains, fb, swing),
        }
        right = {k: mirror(*v) for k, v in left.items()}
        dur = {"launch": launch[0], "lift": lift[0], "swing": swing[0]}
        frac = {"launch": lift[1], "lift": lift[1], "swing": swing[1]}
        # (law, phase) per stage: the launch and first swing are the left leg's stance
        seq = [(left, "launch"), (left, "swing")]
        if self.steps == 0:
            seq += [(right, "lift"), (right, "swing"), (left, "lift")]
        else:
            for i in range(1, self.steps):
                side = right if i % 2 else left
                seq += [(side, "lift"), (side, "swing")]
        laws = [s[ph] for s, ph in seq]
        swing_foot = [1 if s is left else 0 for s, _ in seq]  # a stage ends when its swing foot lands
        durations = [dur[ph] for _, ph in seq]
        ramps = [dur[ph] * frac[ph] for _, ph in seq]
        if self.steps:  # hold the pose of the last landing: a rigid double stance that stops
            laws.append(stand_law(gains.dtype))
            durations.append(jnp.float32(jnp.inf))
            ramps.append(jnp.float32(HOLD_RAMP))
            swing_foot.append(-1)
        K, target, bias = (jnp.stack(a) for a in zip(*laws, strict=True))
        return Controller(
            K=K,
            target=target,
            bias=bias,
            duration=jnp.stack(durations),
            ramp=jnp.stack(ramps),
            switch="either",
            loop_to=1 if self.steps == 0 else -1,
            switch_foot=tuple(swing_foot),
        )

    def encode(self, controller: Controller) -> np.ndarray:
        """Read the genes back from a controller of this space (decode's host inverse)."""
        K = np.asarray(controller.K, np.float64)
        require(K.ndim == 3 and K.shape == (self.n_stages, NJ, NX), f"encode (gait): expected {self.n_stages} stages")
        like = self.decode(jnp.asarray(self.lower, jnp.float32))
        switching = lambda c: (c.switch, c.loop_to, c.switch_foot)  # noqa: E731
        require(
            switching(controller) == switching(like),
            "encode (gait): switching differs from the space's (either, swing-foot touchdowns)",
        )
        target, bias = np.asarray(controller.target, np.float64), np.asarray(controller.bias, np.float64)
        duration, ramp = np.asarray(controller.duration, np.float64), np.asarray(controller.ramp, np.float64)
        k0 = K[0]
        kp_a, kd_a = k0[A_S, A_S], k0[A_S, A_S + NJ]
        kp_k, kd_k = k0[K_S, K_S], k0[K_S, K_S + NJ]
        kp_h, kd_h = k0[H_W, A_W], k0[H_W, A_W + NJ]
        c_d = k0[H_W, A_S] / (kp_h * D_ANKLE) if kp_h else 0.0
        c_v = k0[H_W, A_S + NJ] / (kp_h * D_ANKLE) if kp_h else 0.0
        torso = k0[H_S] + k0[H_W]  # the stance hip row less the swing hip's reaction
        kp_t, kd_t = torso[H_S], torso[H_S + NJ]

        def phase(s: int, mirrored: bool = False) -> list[float]:
            a = target[s][MIRROR12] if mirrored else target[s]
            b = bias[s][MIRROR] if mirrored else bias[s]
            pitch = a[A_S] - a[K_S] - a[H_S]
            frac = ramp[s] / duration[s] if duration[s] > 0 else 0.0
            return [duration[s], frac, pitch, a[A_W] - a[K_W], a[K_W], a[K_S], b[A_S]]

        launch, swing = phase(0), phase(1)
        lift = phase(4) if self.steps == 0 else phase(2, mirrored=True)  # stage 2: the right leg's lift
        genome = np.array(
            [kp_t, kd_t, kp_h, kd_h, kp_k, kd_k, kp_a, kd_a, c_d, c_v, launch[0], launch[6], *lift, *swing]
        )
        require(np.all(np.isfinite(genome)), "encode (gait): non-finite genes")
        g = np.clip(genome, self.lower, self.upper).astype(np.float32)
        back = self.decode(g)
        require(
            np.allclose(np.asarray(back.K), K, rtol=1e-4, atol=1e-3),
            "encode (gait): the controller is not a mirrored gait of this space",
        )
        return g
