"""A scenario's pushes as the pictures draw them: the arrow in a video, the mark in a joints plot."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

PUSH_SHOWN = 0.3  # s: a video shows a push's arrow for its length, and at least this long


@dataclasses.dataclass(frozen=True)
class Push:
    """One push of a scenario: `force` N along +x from `start` s for `length` s."""

    start: float
    length: float
    force: float

    @property
    def impulse(self) -> float:
        return self.force * self.length

    def shown(self, t: float) -> bool:
        return self.start - 1e-9 <= t <= self.start + max(self.length, PUSH_SHOWN) + 1e-9


def pushes_of(scenarios: Any, e: int) -> list[Push]:
    """Scenario e's pushes (of a `disturbance.Push` batch, leaves (E, P)), the empty ones left out."""
    force, start, length = (np.asarray(getattr(scenarios, k), np.float64)[e].reshape(-1)
                            for k in ("force", "start", "length"))  # fmt: skip
    return [Push(float(s), float(n), float(f)) for f, s, n in zip(force, start, length, strict=True) if f * n != 0]


def episode_pushes(spec: Any, e: int) -> list[Push]:
    """Episode e's pushes under a run spec: with K training starts, episode e is scenario e // K
    (`evaluate.with_starts`: scenario-major)."""
    return pushes_of(spec.scenarios, e // spec.starts_per_scenario)
