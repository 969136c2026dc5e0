"""What the encoders share: option checks (host side, at construction), the gene layout
(named blocks of genes: `split` traced, `join` on the host), stage helpers, traced PD gain
matrices, and `LayoutEncoder`, an encoder whose genes are a `Layout`."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import jax.numpy as jnp
import numpy as np

from genomes.base import Encoder
from mjx_biped.errors import ConfigError, ShapeError
from mjx_biped.sim.controllers import NJ, NX, SWITCH_MODES, Controller, pd_gains

JOINTS = ("ankle", "knee", "hip")
# Target-angle bounds (rad, +-) per joint type for encoders that evolve targets.
DEFAULT_ANGLE_MAX = (0.6, 1.2, 1.2)


# ---- option checks shared by the encoders (host side, run once at construction) ----


def bounds_option(name: str, value) -> tuple[float, float]:
    """A (low, high) pair of finite floats with low < high; errors name `genome.<name>`."""
    try:
        if isinstance(value, str):
            raise TypeError
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"genome.{name}: expected [low, high], got {value!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ConfigError(f"genome.{name}: expected finite low < high, got [{lo}, {hi}]")
    return lo, hi


def durations_option(name: str, value) -> tuple[float, float]:
    """Stage-duration bounds: as `bounds_option`, and the low end > 0 (a stage of no time never ends)."""
    lo, hi = bounds_option(name, value)
    require(lo > 0, f"genome.{name}: durations must be > 0")
    return lo, hi


def positive_option(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"genome.{name}: expected a number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ConfigError(f"genome.{name}: must be finite and > 0, got {v}")
    return v


def _floats(value) -> np.ndarray | None:
    """`value` as a float64 array, or None where it is not numbers (strings, booleans, ragged lists, tables)."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        return None
    return a.astype(np.float64) if a.dtype.kind in "iuf" else None


def per_type_option(name: str, value) -> np.ndarray:
    """A positive number or one per joint type (ankle, knee, hip) -> (3,)."""
    a = _floats(value)
    if a is None or a.shape not in ((), (3,)) or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise ConfigError(f"genome.{name}: expected a positive number or [ankle, knee, hip], got {value!r}")
    return np.broadcast_to(a, (3,)).copy()


def angles_option(name: str, value) -> np.ndarray:
    """Six finite seed angles (rad) [ankle_l, knee_l, hip_l, ankle_r, knee_r, hip_r]."""
    if value is None:
        return np.zeros(NJ)
    a = _floats(value)
    if a is None or a.shape != (NJ,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"genome.{name}: expected 6 finite angles (rad), got {value!r}")
    return a


def int_option(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ConfigError(f"genome.{name}: expected an integer >= {low}, got {value!r}")
    return int(value)


def bool_option(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"genome.{name}: expected true or false, got {value!r}")
    return bool(value)


def choice_option(name: str, value, valid: Sequence[str]) -> str:
    if value not in valid:
        raise ConfigError(f"genome.{name}: {value!r}; valid: {', '.join(valid)}")
    return value


def switch_option(value) -> str:
    return choice_option("switch", value, SWITCH_MODES)


def loop_option(value, stages: int) -> int:
    """`loop_to`: "cycle" (back to stage 0), "hold" (stay in the last) or a stage index (-1 = hold)."""
    named = {"cycle": 0, "hold": -1}
    if isinstance(value, str):
        if value not in named:
            raise ConfigError(f"genome.loop_to: {value!r}; valid: cycle, hold or a stage index")
        return named[value]
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not -1 <= value < stages:
        raise ConfigError(f"genome.loop_to: expected cycle, hold, -1 or a stage index below {stages}, got {value!r}")
    return int(value)


# ---- gene layout: named blocks of genes, split (traced) and joined (host) ----


@dataclasses.dataclass(frozen=True)
class Block:
    """`shape` genes called `names` (row-major), each within [lower, upper] (broadcast)."""

    key: str
    shape: tuple[int, ...]
    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))


def block(key: str, names: Sequence[str], shape: tuple[int, ...], lower, upper) -> Block:
    n = int(np.prod(shape, dtype=np.int64))
    assert len(names) == n, (key, len(names), shape)
    lo = np.broadcast_to(np.asarray(lower, np.float64), shape).reshape(-1).copy()
    hi = np.broadcast_to(np.asarray(upper, np.float64), shape).reshape(-1).copy()
    return Block(key, tuple(shape), tuple(names), lo, hi)


class Layout:
    """A genome as consecutive blocks; `split` is pure JAX, `join` its host inverse."""

    def __init__(self, blocks: Sequence[Block]):
        self.blocks = tuple(blocks)
        self.gene_names = tuple(n for b in self.blocks for n in b.names)
        self.lower = np.concatenate([b.lower for b in self.blocks])
        self.upper = np.concatenate([b.upper for b in self.blocks])

    def split(self, genome: jnp.ndarray) -> dict[str, jnp.ndarray]:
        out, i = {}, 0
        for b in self.blocks:
            out[b.key] = genome[i : i + b.size].reshape(b.shape)
            i += b.size
        return out

    def join(self, parts: dict[str, np.ndarray]) -> np.ndarray:
        flat = [np.broadcast_to(np.asarray(parts[b.key], np.float64), b.shape).reshape(-1) for b in self.blocks]
        return np.clip(np.concatenate(flat), self.lower, self.upper).astype(np.float32)


def stage_names(stages: int, names: Sequence[str]) -> tuple[str, ...]:
    """`s0.name, ..., s{S-1}.name` for each name, stage-major."""
    return tuple(f"s{i}.{n}" for i in range(stages) for n in names)


# ---- stages: duration genes, and one-stage controllers lifted into an S-stage space ----


def duration_blocks(stages: int, switch: str, bounds: tuple[float, float]) -> list[Block]:
    """One duration gene per stage, none when stages switch on touchdown only."""
    if switch == "touchdown":
        return []
    return [block("duration", stage_names(stages, ["duration"]), (stages,), bounds[0], bounds[1])]


def stage_durations(parts: dict[str, jnp.ndarray], stages: int, switch: str) -> jnp.ndarray:
    if switch == "touchdown":
        return jnp.full((stages,), jnp.inf, jnp.float32)
    return parts["duration"]


def host_stages(
    name: str, controller: Controller, stages: int, switch: str, loop_to: int, lift_duration: float
) -> dict[str, np.ndarray]:
    """The controller's leaves with S stages; a one-stage controller is lifted into every
    stage (the same law throughout, durations `lift_duration`, ramps 0)."""
    c = host(controller)
    n = c["K"].shape[0]
    if n == 1 and stages > 1:
        rep = lambda a: np.repeat(a, stages, axis=0)  # noqa: E731
        return {
            "K": rep(c["K"]),
            "target": rep(c["target"]),
            "bias": rep(c["bias"]),
            "duration": np.full(stages, np.inf if switch == "touchdown" else lift_duration),
            "ramp": np.zeros(stages),
        }
    require(n == stages, f"encode ({name}): expected {stages} stages (or one, to lift), got {n}")
    require(controller.switch == switch, f"encode ({name}): switch {controller.switch!r}, the space's is {switch!r}")
    require(controller.loop_to == loop_to, f"encode ({name}): loop_to {controller.loop_to}, the space's is {loop_to}")
    return c


def plain_stages(name: str, c: dict[str, np.ndarray]) -> None:
    """Check that host stages `c` have no bias torque, no ramps and zero rate targets."""
    require(np.allclose(c["bias"], 0.0), f"encode ({name}): this space has no bias torque")
    require(np.allclose(c["ramp"], 0.0), f"encode ({name}): this space has no target ramps")
    require(np.allclose(c["target"][:, NJ:], 0.0), f"encode ({name}): rate targets must be zero")


def one_stage(K: jnp.ndarray, target: np.ndarray) -> Controller:
    """A one-stage controller (traced K (6, 12), host target angles (6,)) that never switches."""
    f32 = lambda a: jnp.asarray(a, jnp.float32)  # noqa: E731
    return Controller(
        K=K[None],
        target=f32(np.concatenate([target, np.zeros(NJ)]))[None],
        bias=jnp.zeros((1, NJ), jnp.float32),
        duration=f32([np.inf]),
        ramp=f32([0.0]),
        switch="time",
        loop_to=-1,
    )


def one_stage_gains(name: str, controller: Controller, target: np.ndarray) -> np.ndarray:
    """Host inverse of `one_stage`: the K (6, 12) of a one-stage, bias-free controller at `target`."""
    c = host(controller)
    require(c["K"].shape[0] == 1, f"encode ({name}): expected a one-stage controller, got {c['K'].shape[0]} stages")
    require(
        np.allclose(c["target"][0], np.concatenate([target, np.zeros(NJ)]), atol=1e-6),
        f"encode ({name}): target {c['target'][0].tolist()} differs from the space's genome.target",
    )
    require(np.allclose(c["bias"][0], 0.0), f"encode ({name}): this space has no bias torque")
    return c["K"][0]


def angle_bounds(angle_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(6,) lower and upper target-angle bounds from per-joint-type maxima (3,)."""
    hi = np.concatenate([angle_max, angle_max])
    return -hi, hi


# ---- traced helpers ----


def pd_matrix(kp: jnp.ndarray, kd: jnp.ndarray) -> jnp.ndarray:
    """The 6x12 K of a PD law from per-joint gains (..., 6) (traced; == controllers.pd_gains)."""
    eye = jnp.eye(NJ, dtype=kp.dtype)
    return jnp.concatenate([kp[..., :, None] * eye, kd[..., :, None] * eye], axis=-1)


def both_legs(g3: jnp.ndarray) -> jnp.ndarray:
    """(..., 3) ankle/knee/hip values -> (..., 6) the same for both legs."""
    return jnp.concatenate([g3, g3], axis=-1)


def full_target(angles: jnp.ndarray) -> jnp.ndarray:
    """(..., 6) angle targets -> (..., 12) with zero rate targets."""
    return jnp.concatenate([angles, jnp.zeros_like(angles)], axis=-1)


# ---- host helpers for encode ----


def host(controller: Controller) -> dict[str, np.ndarray]:
    """A single (unbatched) controller's leaves as float64 numpy, shape-checked."""
    K = np.asarray(controller.K, dtype=np.float64)
    if K.ndim != 3 or K.shape[1:] != (NJ, NX):
        raise ShapeError(f"encode: expected one controller with K of shape (S, 6, 12), got {K.shape}")
    return {
        "K": K,
        "target": np.asarray(controller.target, dtype=np.float64),
        "bias": np.asarray(controller.bias, dtype=np.float64),
        "duration": np.asarray(controller.duration, dtype=np.float64),
        "ramp": np.asarray(controller.ramp, dtype=np.float64),
    }


def pd_gains_of(name: str, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd) (6,) of a 6x12 K that is a PD law; ConfigError otherwise."""
    kp, kd = np.diag(K[:, :NJ]).copy(), np.diag(K[:, NJ:]).copy()
    if not np.allclose(K, pd_gains(kp, kd), rtol=0, atol=1e-6 * max(1.0, np.abs(K).max())):
        raise ConfigError(f"{name}: the controller's K has off-diagonal gains; this space holds PD laws only")
    return kp, kd


def legs_equal(name: str, a: np.ndarray) -> np.ndarray:
    """(..., 6) per-joint values that must be the same on both legs -> (..., 3)."""
    if not np.allclose(a[..., :3], a[..., 3:], rtol=1e-6, atol=1e-6):
        raise ConfigError(f"{name}: left and right legs differ ({a.tolist()}); this space shares them")
    return a[..., :3]


def require(cond: bool, message: str) -> None:
    if not cond:
        raise ConfigError(message)


class LayoutEncoder(Encoder):
    """An encoder whose genome is `self.layout` (set in the subclass's constructor)."""

    layout: Layout

    @property
    def gene_names(self) -> tuple[str, ...]:
        return self.layout.gene_names

    @property
    def lower(self) -> np.ndarray:
        return self.layout.lower

    @property
    def upper(self) -> np.ndarray:
        return self.layout.upper
