"""Controllers over the seed state: PD, linear state feedback, N-stage switching, trajectories.

Every controller is one pytree, a stack of S stages, each a linear feedback law
    u = bias - K (x - x*(t)),   K: 6x12,  x*: 12 (angles then rates)
A PD stage is the K with diag(Kp) on the angles and diag(Kd) on the rates. A stage may move
its angle target linearly from the pose at which the stage began to `target` over `ramp`
seconds (the seed's "PD with trajectories"). Stages switch after `duration` seconds, on a
foot touching down, or on either (static `switch`); after the last stage the controller
holds it, or cycles back to stage `loop_to`. A touchdown is any foot's, unless the static
`switch_foot` names per stage the foot whose touchdown ends it (0 left, 1 right, -1 either):
a gait's swing phase ends when its swing foot lands, not when the stance foot bounces.
The static `successor` names per stage the stage a time or touchdown switch goes to (itself:
hold) in place of that order. A stage may also end on the state: with `trigger` weights
w_s (12,), w_s . x >= 1 goes to stage `trigger_up[s]` and w_s . x <= -1 to `trigger_down[s]`
(-1: no such switch), ahead of any other switch (a stander's step, one way or the other).
"""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.errors import ConfigError, ShapeError
from mjx_biped.struct import pytree, static_field

SWITCH_MODES = ("time", "touchdown", "either")
# a triggered controller's static per-stage switch tables (`with_triggers`), beside its `trigger` weights
SWITCH_TABLES = ("successor", "trigger_up", "trigger_down")
NJ, NX = 6, 12


@pytree
class Controller:
    """S stages of linear feedback; leaves may carry a leading population axis."""

    K: jnp.ndarray  # (S, 6, 12)
    target: jnp.ndarray  # (S, 12)
    bias: jnp.ndarray  # (S, 6) constant torque added to the stage's law
    duration: jnp.ndarray  # (S,) seconds before a time switch; inf = never
    ramp: jnp.ndarray  # (S,) seconds to reach the angle target; 0 = at once
    switch: str = static_field(default="time")
    loop_to: int = static_field(default=-1)  # -1: hold the last stage
    switch_foot: tuple[int, ...] = static_field(default=())  # per stage; () = either foot everywhere
    trigger: jnp.ndarray | None = None  # (S, 12) state weights of the triggers; None = no triggers
    successor: tuple[int, ...] = static_field(default=())  # per stage; () = the next, the last loop_to
    trigger_up: tuple[int, ...] = static_field(default=())  # per stage, the stage of w.x >= 1; -1 none
    trigger_down: tuple[int, ...] = static_field(default=())  # per stage, the stage of w.x <= -1; -1 none

    @property
    def n_stages(self) -> int:
        return self.K.shape[-3]

    @property
    def quiet_fields(self) -> tuple[str, ...]:
        """Fields a record leaves out: the triggers' of an untriggered controller (records as before them)."""
        return () if self.triggered else ("trigger", *SWITCH_TABLES)

    @property
    def triggered(self) -> bool:
        """Whether stages may end on the state, with their own successors (`with_triggers`; static)."""
        return self.trigger is not None


@pytree
class ControllerState:
    stage: jnp.ndarray  # int32 ()
    t0: jnp.ndarray  # time the stage began
    q_start: jnp.ndarray  # (6,) seed angles when the stage began


def pd_gains(kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """The 6x12 K of a PD law with per-joint gains kp, kd (6,)."""
    return np.concatenate([np.diag(kp), np.diag(kd)], axis=1)


def _per_joint(name: str, value, allow_three: bool = True) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0:
        a = np.full(NJ, float(a))
    elif a.shape == (3,) and allow_three:  # ankle, knee, hip, the same for both legs
        a = np.concatenate([a, a])
    if a.shape != (NJ,):
        raise ShapeError(f"{name}: expected a scalar, (3,) or (6,), got shape {a.shape}")
    return a


def _finite(name: str, a: np.ndarray) -> np.ndarray:
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name}: gains and targets must be finite, got {a.tolist()}")
    return a


def _stage_arrays(K, target, bias) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (NJ, NX):
        raise ShapeError(f"K: expected shape (6, 12), got {K.shape}")
    target = np.zeros(NX) if target is None else np.asarray(target, dtype=np.float64)
    if target.shape == (NJ,):
        target = np.concatenate([target, np.zeros(NJ)])
    if target.shape != (NX,):
        raise ShapeError(f"target: expected shape (6,) or (12,), got {target.shape}")
    bias = np.zeros(NJ) if bias is None else _per_joint("bias", bias, allow_three=False)
    return _finite("K", K), _finite("target", target), _finite("bias", bias)


def _build(stages, durations, ramps, switch: str, loop_to: int) -> Controller:
    if switch not in SWITCH_MODES:
        raise ConfigError(f"switch: unknown mode {switch!r}; valid: {', '.join(SWITCH_MODES)}")
    n = len(stages)
    if n == 0:
        raise ConfigError("a controller needs at least one stage")
    durations = np.asarray(durations, dtype=np.float64).reshape(-1)
    ramps = np.asarray(ramps, dtype=np.float64).reshape(-1)
    if durations.shape != (n,) or ramps.shape != (n,):
        raise ShapeError(f"durations and ramps: expected ({n},), got {durations.shape}, {ramps.shape}")
    if np.any(np.isnan(durations)) or np.any(durations <= 0):
        raise ConfigError(f"duration: every stage duration must be > 0, got {durations.tolist()}")
    if not np.all(np.isfinite(ramps)) or np.any(ramps < 0):
        raise ConfigError(f"ramp: every ramp must be finite and >= 0, got {ramps.tolist()}")
    if not -1 <= loop_to < n:
        raise ConfigError(f"loop_to: must be -1 or a stage index below {n}, got {loop_to}")
    K, target, bias = (np.stack(a) for a in zip(*stages, strict=True))
    f32 = lambda a: jnp.asarray(a, dtype=jnp.float32)  # noqa: E731
    return Controller(f32(K), f32(target), f32(bias), f32(durations), f32(ramps), switch, loop_to)


def pd(kp, kd, target=None, bias=None) -> Controller:
    """A one-stage PD controller; kp, kd: scalar, (3,) ankle/knee/hip or (6,)."""
    K = pd_gains(_finite("kp", _per_joint("kp", kp)), _finite("kd", _per_joint("kd", kd)))
    return _build([_stage_arrays(K, target, bias)], [np.inf], [0.0], "time", -1)


def linear(K, target=None, bias=None) -> Controller:
    """A one-stage linear state feedback u = bias - K (x - target); K: (6, 12)."""
    return _build([_stage_arrays(K, target, bias)], [np.inf], [0.0], "time", -1)


def staged(
    stages: Sequence[Controller],
    durations: Sequence[float],
    ramps: Sequence[float] | None = None,
    switch: str = "time",
    loop_to: int = -1,
) -> Controller:
    """An N-stage switching controller from one-stage controllers (pd or linear)."""
    parts = []
    for i, s in enumerate(stages):
        if s.n_stages != 1:
            raise ShapeError(f"stage {i}: expected a one-stage controller, got {s.n_stages}")
        parts.append((np.asarray(s.K[0]), np.asarray(s.target[0]), np.asarray(s.bias[0])))
    ramps = np.zeros(len(parts)) if ramps is None else ramps
    return _build(parts, durations, ramps, switch, loop_to)


def trajectory_pd(
    kp, kd, targets, durations, switch: str = "time", loop_to: int = -1, ramps=None, biases=None
) -> Controller:
    """PD through a list of target poses, each reached along a line over its stage.

    kp, kd: per stage (S, 6) or shared; targets: (S, 6); ramps default to the durations.
    """
    targets = np.asarray(targets, dtype=np.float64)
    if targets.ndim != 2 or targets.shape[1] != NJ:
        raise ShapeError(f"targets: expected shape (S, 6), got {targets.shape}")
    n = targets.shape[0]
    kp = np.broadcast_to(np.asarray(kp, dtype=np.float64), (n,) + np.shape(kp)[-1:] if np.ndim(kp) else (n,))
    kd = np.broadcast_to(np.asarray(kd, dtype=np.float64), (n,) + np.shape(kd)[-1:] if np.ndim(kd) else (n,))
    biases = [None] * n if biases is None else list(biases)
    stages = [pd(kp[i], kd[i], targets[i], biases[i]) for i in range(n)]
    ramps = np.asarray(durations, dtype=np.float64) if ramps is None else ramps
    ramps = np.where(np.isfinite(ramps), ramps, 0.0)
    return staged(stages, durations, ramps, switch, loop_to)


def with_triggers(
    ctrl: Controller, trigger, up: Sequence[int], down: Sequence[int], successor: Sequence[int] = ()
) -> Controller:
    """`ctrl` with state triggers (weights (S, 12); per stage the stages of w.x >= 1 and <= -1, -1
    none; never the stage itself) and optionally its own `successor` per stage (itself: hold)."""
    n = ctrl.n_stages
    if n < 2:
        raise ConfigError(f"trigger: a triggered controller needs at least 2 stages, got {n}")
    trigger = np.asarray(trigger, dtype=np.float64)
    if trigger.shape != (n, NX):
        raise ShapeError(f"trigger: expected shape ({n}, 12), got {trigger.shape}")
    if not np.all(np.isfinite(trigger)):
        raise ConfigError("trigger: the trigger weights must be finite")
    for name, seq, low in (("trigger_up", up, -1), ("trigger_down", down, -1), ("successor", successor, 0)):
        ok = isinstance(seq, (list, tuple)) and len(seq) in ((0, n) if name == "successor" else (n,))
        ok = ok and all(isinstance(i, (int, np.integer)) and not isinstance(i, bool) and low <= i < n for i in seq)
        if ok and name != "successor":
            ok = all(int(i) != s for s, i in enumerate(seq))  # a trigger into its own stage would restart it
        if not ok:
            raise ConfigError(f"{name}: expected {n} integer stage indices ({low} to {n - 1}, no stage its own "
                              f"trigger's), got {seq!r}")  # fmt: skip
    return ctrl.replace(
        trigger=jnp.asarray(trigger, jnp.float32),
        trigger_up=tuple(int(i) for i in up),
        trigger_down=tuple(int(i) for i in down),
        successor=tuple(int(i) for i in successor),
    )


def stack(controllers: Sequence[Controller]) -> Controller:
    """A population of controllers of the same structure (leading axis)."""
    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *controllers)


def init_state(x: jnp.ndarray, t: jnp.ndarray) -> ControllerState:
    return ControllerState(jnp.int32(0), jnp.asarray(t, jnp.float32), x[:NJ])


def act(
    ctrl: Controller, state: ControllerState, x: jnp.ndarray, t: jnp.ndarray, touchdown: jnp.ndarray
) -> tuple[jnp.ndarray, ControllerState]:
    """Torques (6,) for seed state x at time t; switches stage first when due.

    `touchdown`: a foot touched down this step, () for either foot or (2,) [left, right]."""
    n = ctrl.n_stages
    s = state.stage
    touchdown = jnp.asarray(touchdown)
    if touchdown.ndim == 1:
        if ctrl.switch_foot:
            feet = jnp.asarray(ctrl.switch_foot, jnp.int32)[s]
            touchdown = jnp.where(feet < 0, jnp.any(touchdown), touchdown[jnp.clip(feet, 0, 1)])
        else:
            touchdown = jnp.any(touchdown)
    if n > 1:
        elapsed = t - state.t0
        due = {
            "time": elapsed >= ctrl.duration[s],
            "touchdown": touchdown,
            "either": (elapsed >= ctrl.duration[s]) | touchdown,
        }[ctrl.switch]
        if ctrl.triggered and ctrl.successor:  # set with the triggers (with_triggers), saved with them
            nxt = jnp.asarray(ctrl.successor, jnp.int32)[s]
        else:
            nxt = jnp.where(s == n - 1, ctrl.loop_to if ctrl.loop_to >= 0 else s, s + 1)
        go = due & (nxt != s)
        if ctrl.triggered:
            w = ctrl.trigger[s] @ x
            up, down = jnp.asarray(ctrl.trigger_up, jnp.int32)[s], jnp.asarray(ctrl.trigger_down, jnp.int32)[s]
            rise, fall = (w >= 1.0) & (up >= 0), (w <= -1.0) & (down >= 0)
            nxt = jnp.where(rise, up, jnp.where(fall, down, nxt))
            go = go | rise | fall
        state = ControllerState(
            stage=jnp.where(go, nxt, s).astype(jnp.int32),
            t0=jnp.where(go, t, state.t0),
            q_start=jnp.where(go, x[:NJ], state.q_start),
        )
        s = state.stage
    target = ctrl.target[s]
    ramp = ctrl.ramp[s]
    alpha = jnp.where(ramp > 0, jnp.clip((t - state.t0) / jnp.where(ramp > 0, ramp, 1.0), 0, 1), 1.0)
    angles = state.q_start + alpha * (target[:NJ] - state.q_start)
    x_star = jnp.concatenate([angles, target[NJ:]])
    u = ctrl.bias[s] - ctrl.K[s] @ (x - x_star)
    return u, state


def manual_pd() -> Controller:
    """The seed's hand-tuned standing PD: Kp = 1000, Kd = 100 on every joint."""
    return pd(1000.0, 100.0)
