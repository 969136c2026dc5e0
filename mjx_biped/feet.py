"""Foot events: debounced touchdowns and steps.

A touchdown is a foot reaching the ground after at least `min_air_time` in the air, so
contact chatter after a landing is not another touchdown. A step is a touchdown ahead of
the other foot that also lands at least `min_step_length` ahead of where that foot last
landed, so tapping or bouncing in place is no step.
"""

from __future__ import annotations

import jax.numpy as jnp

from mjx_biped.struct import pytree


@pytree
class FootState:
    air: jnp.ndarray  # (2,) int32 steps since each foot left the ground (0 while on it)
    anchor: jnp.ndarray  # (2,) foot x where it last touched down (its start x before that)


def initial(feet_x: jnp.ndarray) -> FootState:
    return FootState(air=jnp.zeros(2, jnp.int32), anchor=feet_x)


def min_air_steps(min_air_time: float, dt: float) -> int:
    return max(0, round(min_air_time / dt))


def events(
    fs: FootState,
    prev_contact: jnp.ndarray,
    contacts: jnp.ndarray,
    feet_x: jnp.ndarray,
    min_air_steps: int,
    min_step_length: float,
) -> tuple[jnp.ndarray, jnp.ndarray, FootState]:
    """(touchdown (2,), step (2,), new state) for this step's contacts [left, right].

    Air time is counted in whole steps, so MJX (float32) and native (float64) agree exactly."""
    touchdown = contacts & ~prev_contact & (fs.air >= min_air_steps)
    ahead = feet_x - feet_x[::-1] > min_step_length
    moved = feet_x - fs.anchor > min_step_length
    step = touchdown & ahead & moved
    air = jnp.where(contacts, 0, fs.air + 1)
    # a foot that is on the ground and not landing keeps its anchor (chatter cannot reset it)
    return touchdown, step, FootState(air=air, anchor=jnp.where(touchdown, feet_x, fs.anchor))
