"""What a run hands to its loggers after each generation: the champion and the run's spec."""

from __future__ import annotations

import dataclasses

import numpy as np

from mjx_biped.problem.evaluate import Objective
from mjx_biped.problem.protocol import Resim
from mjx_biped.sim.controllers import Controller
from mjx_biped.sim.disturbance import Push
from mjx_biped.sim.model import BipedConfig
from mjx_biped.sim.perturb import Starts


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """Everything needed to rebuild a champion's episodes from a log alone."""

    name: str
    seed: int
    biped: BipedConfig
    objective: Objective  # episode config, fitness (name + weights), aggregate
    scenarios: Push  # (E, P) pushes each genome is scored under
    encoder: str  # genome encoder name
    encoder_options: dict
    gene_names: tuple[str, ...]
    starts: Starts | None = None  # (K, 7) starts every scenario runs from (None: the episode's own start)

    @property
    def starts_per_scenario(self) -> int:
        """K: episode e is scenario e // K from start e % K (scenario-major)."""
        return 1 if self.starts is None else self.starts.count

    @property
    def episodes(self) -> int:
        """E * K: the episodes each genome is scored over."""
        return int(self.scenarios.force.shape[0]) * self.starts_per_scenario

    @property
    def fresh_starts(self) -> bool:
        """Training starts drawn anew each generation: a champion's GA score is on other starts than `starts`."""
        return self.starts is not None and self.starts.fresh


@dataclasses.dataclass(frozen=True)
class ChampionRecord:
    """The best individual of one generation, as the GA scored it (host numpy values), and,
    when the run made it, its re-simulation alone (what logs, champion.json and replay report)."""

    generation: int
    genome: np.ndarray  # (size,)
    controller: Controller  # decoded, one controller (no batch axis), numpy leaves
    fitness: float  # as scored in the population (aggregate over scenarios)
    terms: dict[str, float]  # every fitness term (mean over scenarios)
    metrics: dict[str, np.ndarray]  # the champion's Metrics fields, (E, ...) per scenario
    best_ever_fitness: float  # the hall of fame's best (re-simulated, reproducing) fitness after this generation
    stats: dict[str, float]  # population best / mean / std of fitness and terms, steps/s, ...
    resim: Resim | None = None  # the run's re-simulation of this champion (a logger may make its own)


class GenerationSink:
    """A run's logger: told the spec once, then every generation's champion, then closed."""

    def start(self, spec: RunSpec, mjcf: str, config_toml: str, metadata: dict[str, str]) -> None: ...

    def generation(self, record: ChampionRecord) -> None: ...

    def close(self) -> None: ...
