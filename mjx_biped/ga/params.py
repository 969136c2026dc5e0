"""What a GA run keeps static (shapes, kinds: part of the compiled program) and what it traces.

`Structure` is hashable and fixes the program: population and genome sizes, the selection
and crossover kinds, elitism, bounds handling. `Params` is a pytree of float32 scalars
passed into the jitted generation, so runs that differ only in these share one compiled
program (and a sweep can stack and vmap them).
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp

from mjx_biped.struct import pytree


@dataclasses.dataclass(frozen=True)
class Structure:
    """The static shape of a GA: what changing recompiles."""

    population: int  # N: the selection pool, elites included
    genes: int  # G
    elitism: int = 0  # E best of the pool kept unchanged (never re-evaluated); N - E children per generation
    selection: str = "tournament"  # tournament | truncation
    tournament_size: int = 3
    truncation_count: int = 1  # truncation: parents drawn uniformly from the best this many
    crossover: str = "blx"  # uniform | blx | none
    self_adaptive: bool = False
    bounds: str = "reflect"  # reflect | clip
    hall_of_fame: int = 10

    @property
    def children(self) -> int:
        """Genomes evaluated per generation (ask's batch)."""
        return self.population - self.elitism


@pytree
class Params:
    """The GA's numeric hyperparameters, traced: changing one does not recompile."""

    mutation_rate: jnp.ndarray  # probability that each gene of a child is mutated
    mutation_scale: jnp.ndarray  # Gaussian sd of a mutation, times the per-gene scale
    crossover_rate: jnp.ndarray  # probability that a child is a crossover (else a copy of parent a)
    blx_alpha: jnp.ndarray  # BLX-alpha widening of the parents' interval
    sigma_min: jnp.ndarray  # bounds of the self-adaptive step multipliers
    sigma_max: jnp.ndarray
    tau_common: jnp.ndarray  # log-normal self-adaptation rates (Schwefel: 1/sqrt(2G), 1/sqrt(2 sqrt(G)))
    tau_gene: jnp.ndarray


def default_taus(genes: int) -> tuple[float, float]:
    """Schwefel's self-adaptation learning rates for G genes: (1/sqrt(2G), 1/sqrt(2 sqrt(G)))."""
    return 1.0 / math.sqrt(2.0 * genes), 1.0 / math.sqrt(2.0 * math.sqrt(genes))


def make_params(**values: float) -> Params:
    """Params from plain numbers (each as a float32 scalar)."""
    return Params(**{k: jnp.float32(v) for k, v in values.items()})
