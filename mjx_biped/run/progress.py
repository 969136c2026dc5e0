"""Progress of a run: a line per generation (best, mean, steps/s, ETA); a live bar on a terminal."""

from __future__ import annotations

import math
import sys
from typing import TextIO


def duration(seconds: float) -> str:
    """Seconds as 42s, 3m05s or 2h07m."""
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


def number(x: float) -> str:
    """A fitness in 6 significant digits (-inf, nan as words)."""
    return "-inf" if x == -math.inf else "nan" if math.isnan(x) else f"{x:.6g}"


def eta(seconds: float) -> str:
    """`  ETA 42s`, or nothing while the time left is unknown (NaN: no generation's time measured yet)."""
    return f"  ETA {duration(seconds)}" if math.isfinite(seconds) else ""


class Progress:
    """Writes progress to `stream`; `live` (default: stream is a TTY) redraws one bar line in place."""

    def __init__(self, total: int, stream: TextIO | None = None, quiet: bool = False, live: bool | None = None):
        self.total = total
        self.stream = stream if stream is not None else sys.stdout
        self.quiet = quiet
        self.live = self.stream.isatty() if live is None else live
        self._drawn = False

    def _write(self, text: str) -> None:
        if self._drawn:  # end the bar before a plain line
            self.stream.write("\n")
            self._drawn = False
        self.stream.write(text + "\n")
        self.stream.flush()

    def message(self, text: str) -> None:
        if not self.quiet:
            self._write(text)

    def generation(self, generation: int, best: float, mean: float, best_ever: float, steps_per_s: float, eta_s: float):
        """Generation `generation` (0-based, as in history.csv, the MCAP log and checkpoints) is done:
        `gen 15 (16 of 16)`. `best` and `mean` are the GA's scores of this generation, `best_ever` the
        hall of fame's (champions re-simulated alone), so the two may differ in the last digits; no ETA
        while `eta_s` is NaN (no generation's time measured yet)."""
        if self.quiet:
            return
        done = generation + 1
        w = len(str(self.total))
        text = (
            f"gen {generation:>{w}} ({done:>{w}} of {self.total})  GA best {number(best)}  mean {number(mean)}  "
            f"re-simulated best ever {number(best_ever)}  {steps_per_s:.3g} steps/s{eta(eta_s)}"
        )
        if not self.live:
            self._write(text)
            return
        width = 20
        filled = round(width * done / max(self.total, 1))
        self.stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {text}\x1b[K")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
