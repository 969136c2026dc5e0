"""The GA's options, one dataclass: each field is static (part of the compiled program) or traced.

`structure(N, G)` is the static part, hashable (what changing recompiles); `params(G)` the traced
part, a pytree of float32 scalars passed into the jitted generation (runs differing only in
these share one program, and a sweep stacks and vmaps them). Which is which is each field's
`option(...)` marking: nothing else lists them. Checked on construction: a message names the
`ga.` key of an experiment file. Selections, crossovers and mutations are the registered operators
(`ga.operators`: a file each).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax.numpy as jnp

from mjx_biped.errors import ConfigError
from mjx_biped.ga import operators
from mjx_biped.struct import pytree

BOUNDS = ("reflect", "clip")


def option(default: Any, traced: bool = False, quiet: bool = False) -> Any:
    """A GA option: static (fixes the program) unless `traced` (a Params value). `quiet`: added after runs
    were recorded, so a run's resolved config leaves it out at its default (`recorded`), and the config
    text and fingerprint of every earlier run stay what they were (resume, finished-run and sweep-report
    checks compare them)."""
    return dataclasses.field(default=default, metadata={"traced": traced, "quiet": quiet})


@dataclasses.dataclass(frozen=True)
class GAOptions:
    """How one generation turns an evaluated population into the next one."""

    selection: str = option("tournament")  # a registered selection (ga.operators): tournament | truncation
    tournament_size: int = option(3)  # individuals drawn per tournament (with replacement)
    truncation_fraction: float = option(0.2)  # truncation: parents drawn uniformly from this top fraction
    elitism: int = option(2)  # best individuals kept unchanged (and not evaluated again) into the next generation
    crossover: str = option("blx")  # a registered crossover: uniform | blx (BLX-alpha) | none
    crossover_rate: float = option(0.9, traced=True)  # probability that a child is a crossover (else a copy of a)
    blx_alpha: float = option(0.5, traced=True)  # BLX-alpha: the parents' interval widened by alpha x its width
    mutation: str = option("gaussian", quiet=True)  # a registered mutation: gaussian | cauchy
    mutation_rate: float = option(0.2, traced=True)  # probability that each gene of a child is mutated
    mutation_scale: float = option(1.0, traced=True)  # a mutation's scale (Gaussian: sd), times the per-gene sigma
    self_adaptive: bool = option(False)  # evolve a per-individual, per-gene step multiplier (log-normal rule)
    sigma_min: float = option(1e-3, traced=True)  # bounds of the self-adaptive multiplier
    sigma_max: float = option(10.0, traced=True)
    bounds: str = option("reflect")  # out-of-range genes: reflect off the bound, or clip to it
    hall_of_fame: int = option(10)  # distinct best-ever genomes kept

    def __post_init__(self) -> None:
        sel, cx, mut = sorted(operators.selections()), sorted(operators.crossovers()), sorted(operators.mutations())
        checks = (
            ("selection", self.selection in sel, f"must be one of {', '.join(sel)}"),
            ("tournament_size", self.tournament_size >= 2, "must be >= 2"),
            ("truncation_fraction", 0 < self.truncation_fraction <= 1, "must be in (0, 1]"),
            ("elitism", self.elitism >= 0, "must be >= 0"),
            ("crossover", self.crossover in cx, f"must be one of {', '.join(cx)}"),
            ("crossover_rate", 0 <= self.crossover_rate <= 1, "must be in [0, 1]"),
            ("blx_alpha", 0 <= self.blx_alpha < 1e3, "must be >= 0"),
            ("mutation", self.mutation in mut, f"must be one of {', '.join(mut)}"),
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

    @classmethod
    def recorded(cls, values: dict[str, Any]) -> dict[str, Any]:
        """`values` (a resolved [ga] table) as a run's config records it: quiet options at their default left out."""
        quiet = {f.name: f.default for f in dataclasses.fields(cls) if f.metadata["quiet"]}
        return {k: v for k, v in values.items() if not (k in quiet and v == quiet[k])}

    @classmethod
    def traced_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls) if f.metadata["traced"])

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

    def static(self) -> GAOptions:
        """These options with every traced one at its default: equal for runs that share a program."""
        return dataclasses.replace(self, **{k: getattr(GAOptions, k) for k in self.traced_names()})

    def structure(self, population: int, genes: int) -> Structure:
        """The static part for a population of N genomes of G genes."""
        self.check_population(population)
        return Structure(population, genes, self.static())

    def params(self, genes: int) -> Params:
        """The traced part, with Schwefel's self-adaptation rates for G genes."""
        tau_common, tau_gene = default_taus(genes)
        values = {k: getattr(self, k) for k in self.traced_names()}
        return make_params(**values, tau_common=tau_common, tau_gene=tau_gene)


@dataclasses.dataclass(frozen=True)
class Structure:
    """The static shape of a GA: N, G and the static options (read through: `structure.elitism`)."""

    population: int  # N: the selection pool, elites included
    genes: int  # G
    options: GAOptions = GAOptions()

    def __getattr__(self, name: str) -> Any:  # the static options, read through
        if name.startswith("__") or name not in GAOptions.__dataclass_fields__ or name in GAOptions.traced_names():
            raise AttributeError(name)
        return getattr(self.options, name)

    @property
    def children(self) -> int:
        """Genomes evaluated per generation (ask's batch): the pool less its elites."""
        return self.population - self.options.elitism

    @property
    def truncation_count(self) -> int:
        """Truncation selection: parents are drawn from the best this many."""
        return max(1, round(self.options.truncation_fraction * self.population))


@pytree
class Params:
    """The traced options as float32 scalars (`params.mutation_rate`), plus the self-adaptation rates."""

    values: dict

    def __getattr__(self, name: str) -> jnp.ndarray:
        values = self.__dict__.get("values")
        if values is None or name not in values:
            raise AttributeError(name)
        return values[name]


def default_taus(genes: int) -> tuple[float, float]:
    """Schwefel's self-adaptation learning rates for G genes: (1/sqrt(2G), 1/sqrt(2 sqrt(G)))."""
    return 1.0 / math.sqrt(2.0 * genes), 1.0 / math.sqrt(2.0 * math.sqrt(genes))


def make_params(**values: float) -> Params:
    """Params from plain numbers (each as a float32 scalar)."""
    return Params({k: jnp.float32(v) for k, v in values.items()})
