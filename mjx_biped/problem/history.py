"""A run's per-generation history on the host: named columns plus each generation's champion genome.

Built from the stacked `GenerationRecord`s of each compiled chunk; the same columns go to
history.csv, to checkpoints (so a resumed run has the whole history) and to the sinks.
Timing columns (`steps_per_s`, `wall_s`) are host wall-clock; all others are deterministic.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mjx_biped.ga.stats import GenerationStats
from mjx_biped.problem.reproduce import Reproduction
from mjx_biped.struct import pytree

TIMING = ("steps_per_s", "wall_s")


@pytree
class GenerationRecord:
    """One generation as the run loop records it (stacked over a chunk): the GA's statistics, and the
    problem's evaluation of the pool (the elites' kept, the children's new): its champion's terms, each
    term's mean and sd over the pool, the champion's aux (None if the problem gives none)."""

    ga: GenerationStats
    terms_champion: dict
    terms_mean: dict
    terms_std: dict
    aux: Any


def stats_columns(record: GenerationRecord, reproduction: Reproduction | None = None) -> dict[str, np.ndarray]:
    """The deterministic columns of k stacked generations (host numpy, each (k,)).

    With the champions' `reproduction`: `fitness_resim`, `reproduces` (0/1) and every
    `<term>_resim`, and `best_ever` is the host hall of fame's (re-simulated, reproducing)."""
    stats = record.ga
    cols = {
        "generation": np.asarray(stats.generation, np.int64),
        "fitness_best": np.asarray(stats.best, np.float64),
        "fitness_mean": np.asarray(stats.mean, np.float64),
        "fitness_std": np.asarray(stats.std, np.float64),
        "invalid": np.asarray(stats.invalid, np.int64),
        "best_ever": np.asarray(stats.best_ever, np.float64),
    }
    if reproduction is not None:
        cols["best_ever"] = np.asarray(reproduction.best_ever, np.float64)
        cols["fitness_resim"] = np.asarray(reproduction.fitness, np.float64)
        cols["reproduces"] = np.asarray(reproduction.reproduces, np.int64)
    cols["sigma_mean"] = np.asarray(stats.sigma_mean, np.float64)
    cols["diversity"] = np.asarray(stats.diversity, np.float64)
    cols["on_bound"] = np.asarray(stats.on_bound, np.float64)
    cols["evaluated"] = np.asarray(stats.evaluated, np.int64)
    for name in record.terms_champion:
        cols[f"{name}_champion"] = np.asarray(record.terms_champion[name], np.float64)
        if reproduction is not None:
            cols[f"{name}_resim"] = np.asarray(reproduction.terms[name], np.float64)
        cols[f"{name}_mean"] = np.asarray(record.terms_mean[name], np.float64)
        cols[f"{name}_std"] = np.asarray(record.terms_std[name], np.float64)
    return cols


class History:
    """Columns (g,) and champions (g, G) of the generations run so far."""

    def __init__(self, columns: dict[str, np.ndarray] | None = None, champions: np.ndarray | None = None):
        self.columns = {k: np.asarray(v) for k, v in (columns or {}).items()}
        self.champions = champions

    def __len__(self) -> int:
        return 0 if self.champions is None else self.champions.shape[0]

    def extend(
        self, record: GenerationRecord, steps_per_s: float, wall_s: np.ndarray, reproduction: Reproduction | None = None
    ) -> dict[str, np.ndarray]:
        """Append k generations (and their champions' reproduction checks); returns their columns."""
        cols = stats_columns(record, reproduction)
        k = cols["generation"].shape[0]
        cols["steps_per_s"] = np.full(k, steps_per_s, np.float64)
        cols["wall_s"] = np.asarray(wall_s, np.float64)
        champions = np.asarray(record.ga.champion)
        if self.champions is not None and set(cols) != set(self.columns):
            raise ValueError(f"history columns differ: {sorted(set(cols) ^ set(self.columns))}")
        if self.champions is None:
            self.columns, self.champions = cols, champions
        else:
            self.columns = {c: np.concatenate([self.columns[c], cols[c]]) for c in cols}
            self.champions = np.concatenate([self.champions, champions])
        return cols

    def arrays(self) -> dict[str, np.ndarray]:
        """Everything, flat, for a checkpoint (history.champion holds the genomes)."""
        return {} if self.champions is None else {**self.columns, "champion": self.champions}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> History:
        arrays = dict(arrays)
        champions = arrays.pop("champion", None)
        return cls(arrays, champions)

    def best_index(self) -> int:
        """The generation whose champion is the best ever (the first of equals): by re-simulated
        fitness among the champions that reproduce, where checked and any does; else by GA score."""
        f = self.columns["fitness_best"]
        among = np.arange(len(f))
        if "reproduces" in self.columns and np.any(self.columns["reproduces"]):
            among = np.flatnonzero(self.columns["reproduces"])
            f = self.columns["fitness_resim"]
        f = f[among]
        return int(among[np.argmax(np.where(np.isnan(f), -np.inf, f))])

    def terms(self) -> list[str]:
        """The fitness terms (from the `<term>_champion` columns)."""
        return [c[: -len("_champion")] for c in self.columns if c.endswith("_champion")]

    def row(self, i: int) -> dict[str, float]:
        return {k: v[i].item() for k, v in self.columns.items()}
