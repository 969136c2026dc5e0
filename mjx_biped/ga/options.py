"""The GA's options as an experiment names them, split into static `Structure` and traced `Params`.

Hashable; checked on construction so the engine never sees an out-of-range option. Messages
name the `ga.` key of an experiment file.
"""

from __future__ import annotations

import dataclasses

from mjx_biped.errors import ConfigError
from mjx_biped.ga.params import Params, Structure, default_taus, make_params

SELECTIONS = ("tournament", "truncation")
CROSSOVERS = ("uniform", "blx", "none")
BOUNDS = ("reflect", "clip")
# the options that are traced (Params): runs differing only in these share a compiled program
TRACED = ("mutation_rate", "mutation_scale", "crossover_rate", "blx_alpha", "sigma_min", "sigma_max")


@dataclasses.dataclass(frozen=True)
class GAOptions:
    """How one generation turns an evaluated population into the next one."""

    selection: str = "tournament"  # tournament | truncation
    tournament_size: int = 3  # individuals drawn per tournament (with replacement)
    truncation_fraction: float = 0.2  # truncation: parents drawn uniformly from this top fraction
    elitism: int = 2  # best individuals kept unchanged (and not evaluated again) into the next generation
    crossover: str = "blx"  # uniform | blx (BLX-alpha) | none
    crossover_rate: float = 0.9  # probability that a child is a crossover (else a copy of parent a)
    blx_alpha: float = 0.5  # BLX-alpha: children drawn from the parents' interval widened by alpha x its width
    mutation_rate: float = 0.2  # probability that each gene of a child is mutated
    mutation_scale: float = 1.0  # Gaussian sd of a mutation, times the encoder's per-gene sigma()
    self_adaptive: bool = False  # evolve a per-individual, per-gene step multiplier (log-normal rule)
    sigma_min: float = 1e-3  # bounds of the self-adaptive multiplier
    sigma_max: float = 10.0
    bounds: str = "reflect"  # out-of-range genes: reflect off the bound, or clip to it
    hall_of_fame: int = 10  # distinct best-ever genomes kept

    def __post_init__(self) -> None:
        checks = (
            ("selection", self.selection in SELECTIONS, f"must be one of {', '.join(SELECTIONS)}"),
            ("tournament_size", self.tournament_size >= 2, "must be >= 2"),
            ("truncation_fraction", 0 < self.truncation_fraction <= 1, "must be in (0, 1]"),
            ("elitism", self.elitism >= 0, "must be >= 0"),
            ("crossover", self.crossover in CROSSOVERS, f"must be one of {', '.join(CROSSOVERS)}"),
            ("crossover_rate", 0 <= self.crossover_rate <= 1, "must be in [0, 1]"),
            ("blx_alpha", 0 <= self.blx_alpha < 1e3, "must be >= 0"),
            ("mutation_rate", 0 <= self.mutation_rate <= 1, "must be in [0, 1]"),
            ("mutation_scale", 0 <= self.mutation_scale < 1e6, "must be >= 0"),
            ("sigma_min", 0 < self.sigma_min < 1e6, "must be > 0"),
            ("sigma_max", self.sigma_min <= self.sigma_max < 1e6, "must be >= ga.sigma_min"),
            ("bounds", self.bounds in BOUNDS, f"must be one of {', '.join(BOUNDS)}"),
            ("hall_of_fame", self.hall_of_fame >= 1, "must be >= 1"),
        )
        for key, ok, why in checks:
            if not ok:
                raise ConfigError(f"ga.{key}: {why}, got {getattr(self, key)!r}")

    def check_population(self, population: int) -> None:
        """Options that depend on the population size."""
        if population < 2:
            raise ConfigError(f"run.population: must be >= 2, got {population}")
        if self.elitism >= population:
            raise ConfigError(f"ga.elitism: must be < run.population ({population}), got {self.elitism}")
        if self.selection == "truncation" and round(self.truncation_fraction * population) < 1:
            raise ConfigError(
                f"ga.truncation_fraction: keeps no parent of a population of {population}, "
                f"got {self.truncation_fraction}"
            )

    def structure(self, population: int, genes: int) -> Structure:
        """The static part for a population of N genomes of G genes."""
        self.check_population(population)
        return Structure(
            population=population,
            genes=genes,
            elitism=self.elitism,
            selection=self.selection,
            tournament_size=self.tournament_size,
            truncation_count=max(1, round(self.truncation_fraction * population)),
            crossover=self.crossover,
            self_adaptive=self.self_adaptive,
            bounds=self.bounds,
            hall_of_fame=self.hall_of_fame,
        )

    def params(self, genes: int) -> Params:
        """The traced part (self-adaptation rates: Schwefel's for G genes)."""
        tau_common, tau_gene = default_taus(genes)
        return make_params(**{k: getattr(self, k) for k in TRACED}, tau_common=tau_common, tau_gene=tau_gene)

    def static(self) -> GAOptions:
        """These options with every traced one at its default: equal for runs that share a program."""
        return dataclasses.replace(self, **{k: getattr(GAOptions, k) for k in TRACED})
