"""Foot events: debounced touchdowns, and steps that alternate and travel.

A touchdown is a foot reaching the ground after at least `min_air_time` in the air, so
contact chatter after a landing is not another touchdown. A step is a touchdown of a foot
that
  - lands more than `min_step_length` ahead of the other foot,
  - lands more than `min_step_length` ahead of where it last landed (progress),
  - travelled more than `min_step_length` in the air (from where it left the ground, so a
    foot slid forward on the ground and then tapped down is no step), and
  - is not the foot that made the latest step: feet alternate (the first step may be
    either foot's), so one foot shuffling forward while the other stays put is one step.
Tapping, bouncing (one foot or both) and sliding in place are no steps.
With `stance` (the walking rule, `EpisodeConfig.steps = "walking"`) a step also needs the other
foot on the ground through the swing: no flight of both feet of `min_air_time` or more since the
stepping foot left the ground (a hop or a run's flight phase is no walking step).

`events` works on jax arrays (MJX episodes) and on numpy arrays with a leading batch axis
(`native.py`), so both backends count with the very same rules.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from mjx_biped.struct import pytree

NO_FOOT = -1  # FootState.last before any step


@pytree
class FootState:
    air: jnp.ndarray  # (..., 2) int steps since each foot left the ground (0 while on it)
    anchor: jnp.ndarray  # (..., 2) foot x where it last touched down (its start x before that)
    liftoff: jnp.ndarray  # (..., 2) foot x when it was last on the ground
    last: jnp.ndarray  # (...,) int the foot (0 left, 1 right) that made the latest step; NO_FOOT before
    flew: jnp.ndarray  # (..., 2) bool: since this foot left the ground, the other was off it min_air_time too


def _xp(a):
    return np if isinstance(a, np.ndarray) else jnp


def initial(feet_x: jnp.ndarray) -> FootState:
    """Both feet anchored where they are, no step made yet (jax or numpy, any batch shape)."""
    xp = _xp(feet_x)
    return FootState(
        air=xp.zeros(feet_x.shape, xp.int32),
        anchor=feet_x,
        liftoff=feet_x,
        last=xp.full(feet_x.shape[:-1], NO_FOOT, xp.int32),
        flew=xp.zeros(feet_x.shape, bool),
    )


def min_air_steps(min_air_time: float, dt: float) -> int:
    return max(0, round(min_air_time / dt))


def events(
    fs: FootState,
    prev_contact: jnp.ndarray,
    contacts: jnp.ndarray,
    feet_x: jnp.ndarray,
    min_air_steps: int,
    min_step_length: float,
    stance: bool = False,
) -> tuple[jnp.ndarray, jnp.ndarray, FootState]:
    """(touchdown (..., 2), step (..., 2), new state) for this step's contacts [left, right].

    Air time is counted in whole steps, so MJX (float32) and native (float64) agree exactly."""
    xp = _xp(contacts)
    touchdown = contacts & ~prev_contact & (fs.air >= min_air_steps)
    ahead = feet_x - feet_x[..., ::-1] > min_step_length
    progress = feet_x - fs.anchor > min_step_length
    swung = feet_x - fs.liftoff > min_step_length
    turn = fs.last[..., None] != xp.arange(2)  # the other foot made the latest step, or none has
    step = touchdown & ahead & progress & swung & turn  # `ahead` holds for one foot at most
    air = xp.where(contacts, 0, fs.air + 1).astype(xp.int32)
    # both feet off the ground long enough to be a flight, during this foot's swing (this step's
    # landing included: a foot landing from a flight of both is no walking step)
    flight = xp.all(air > 0, axis=-1, keepdims=True) & (air[..., ::-1] >= max(min_air_steps, 1))
    flew = fs.flew | (flight & (fs.air > 0))
    if stance:
        step = step & ~flew
    last = xp.where(step[..., 0], 0, xp.where(step[..., 1], 1, fs.last)).astype(xp.int32)
    new = FootState(
        air=air,
        # a foot that is on the ground and not landing keeps its anchor (chatter cannot reset it)
        anchor=xp.where(touchdown, feet_x, fs.anchor),
        liftoff=xp.where(contacts, feet_x, fs.liftoff),
        last=last,
        flew=xp.where(contacts, False, flew),
    )
    return touchdown, step, new
