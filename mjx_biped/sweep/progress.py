"""Progress of a sweep as a whole: one line per generation of a group, members' notes prefixed."""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence

from mjx_biped.run.progress import Progress, eta, number


class SweepProgress:
    """The sweep's display: group by group, a line once every member of the group has finished a generation."""

    def __init__(self, display: Progress):
        self.display, self.groups = display, 1  # the runner sets `groups` once it has planned them
        self.group, self.names, self.total = 0, [], 0
        self._pending: dict[int, dict[str, tuple[float, float]]] = {}

    def start_group(self, names: Sequence[str], generations: int, first: int) -> None:
        self.group += 1
        self.names, self.total, self._pending = list(names), generations, {}
        left = generations - first
        what = f"generations {first}..{generations - 1}" if left else "already complete"
        self.display.message(f"group {self.group} of {self.groups}: members {', '.join(self.names)}; {what}")

    def member(self, name: str) -> MemberProgress:
        return MemberProgress(self, name)

    def report(self, name: str, generation: int, best_ever: float, steps_per_s: float, eta_s: float) -> None:
        got = self._pending.setdefault(generation, {})
        got[name] = (best_ever, steps_per_s)
        if len(got) < len(self.names):
            return
        del self._pending[generation]
        ever = [v for v, _ in got.values()]
        finite = [v for v in ever if math.isfinite(v)]
        mid = statistics.median(finite) if finite else float("nan")
        sps = sum(s for _, s in got.values())
        w = len(str(self.total))
        self.display.message(
            f"group {self.group}/{self.groups} gen {generation:>{w}} ({generation + 1:>{w}} of {self.total})  "
            f"re-simulated best ever: top {number(max(ever))}  median {number(mid)}  {len(self.names)} members  "
            f"{sps:.3g} steps/s{eta(eta_s)}"
        )

    def message(self, text: str) -> None:
        self.display.message(text)

    def close(self) -> None:
        self.display.close()


class MemberProgress:
    """What a member run reports to (`Progress`'s interface), forwarded to the sweep's display."""

    def __init__(self, sweep: SweepProgress, name: str):
        self.shared, self.name = sweep, name

    def generation(self, generation: int, best: float, mean: float, best_ever: float, steps_per_s: float, eta_s: float):
        self.shared.report(self.name, generation, best_ever, steps_per_s, eta_s)

    def message(self, text: str) -> None:
        self.shared.message(f"[{self.name}] {text.strip()}")

    def close(self) -> None:
        pass
