"""Walking steps are steps the body survives: a landing counts once the episode is still alive
`step_hold` seconds later, or alive at its end (`EpisodeConfig.steps = "walking"`).

A step during a fall (the seed's champions' last "steps" came 44-69 ms before their falls) is
never counted. Landings wait in a few slots until they are held; steps land at most every
`min_air_time`, alternating, so `SLOTS` landings within `step_hold` never happen in a walk.
Counted in whole steps, so MJX and native (`native.py`, the same rule on its step indices) agree.
"""

from __future__ import annotations

import jax.numpy as jnp

from mjx_biped.struct import pytree

SLOTS = 8
EMPTY = jnp.iinfo(jnp.int32).max  # a free slot's step index


@pytree
class Pending:
    """Landings not yet held, per slot: the step index, the time and the step length."""

    at: jnp.ndarray  # (SLOTS,) int32, EMPTY where free
    time: jnp.ndarray  # (SLOTS,) s
    length: jnp.ndarray  # (SLOTS,) m


@pytree
class Held:
    """The steps held in one simulation step (or flushed at the end): how many, their summed
    length, and the earliest and latest of their landing times (0 when none)."""

    count: jnp.ndarray
    length: jnp.ndarray
    first: jnp.ndarray
    last: jnp.ndarray


def initial() -> Pending:
    return Pending(at=jnp.full(SLOTS, EMPTY, jnp.int32), time=jnp.zeros(SLOTS), length=jnp.zeros(SLOTS))


def _take(p: Pending, due: jnp.ndarray) -> tuple[Pending, Held]:
    held = Held(
        count=jnp.sum(due).astype(jnp.int32),
        length=jnp.sum(jnp.where(due, p.length, 0.0)),
        first=jnp.where(jnp.any(due), jnp.min(jnp.where(due, p.time, jnp.inf)), 0.0),
        last=jnp.where(jnp.any(due), jnp.max(jnp.where(due, p.time, -jnp.inf)), 0.0),
    )
    return p.replace(at=jnp.where(due, EMPTY, p.at)), held


def update(p: Pending, n: jnp.ndarray, live: jnp.ndarray, stepped: jnp.ndarray, t: jnp.ndarray,
           length: jnp.ndarray, hold: int) -> tuple[Pending, Held]:  # fmt: skip
    """At step index n (alive at its start: `live`): hold the landings `hold` steps old, then queue
    this step's landing (`stepped`) with its time and length."""
    p, held = _take(p, (p.at != EMPTY) & (n - p.at >= hold) & live)
    slot = jnp.argmax(p.at)  # a free slot (EMPTY is the largest index)
    queue = live & stepped
    p = Pending(
        at=jnp.where(queue, p.at.at[slot].set(n.astype(jnp.int32)), p.at),
        time=jnp.where(queue, p.time.at[slot].set(t), p.time),
        length=jnp.where(queue, p.length.at[slot].set(length), p.length),
    )
    return p, held


def flush(p: Pending, alive: jnp.ndarray) -> Held:
    """At the episode's end: an episode still alive holds every landing it has queued."""
    return _take(p, (p.at != EMPTY) & alive)[1]
