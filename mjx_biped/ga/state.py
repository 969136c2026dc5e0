"""The GA's whole state as one pytree: no Python-side state, static shapes per structure.

Ask/tell order: `population` (N - E, G) is the batch to evaluate next; the elites (E, G) were
evaluated before and keep their fitness, terms and aux (episodes are deterministic, so
evaluating them again would only repeat work). Several states of one structure stack along
a new leading axis, so a sweep can `vmap` the generation over them.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp

from mjx_biped.struct import pytree


@pytree
class HallOfFame:
    """Up to k distinct best-ever genomes, best first; unused slots have fitness -inf."""

    genomes: jnp.ndarray  # (k, G)
    fitness: jnp.ndarray  # (k,)


@pytree
class Elites:
    """The E best of the last pool with what their evaluation gave (fitness -inf: not evaluated yet)."""

    genomes: jnp.ndarray  # (E, G)
    sigma: jnp.ndarray  # (E, G)
    fitness: jnp.ndarray  # (E,)
    terms: dict  # {name: (E,)}
    aux: Any  # the evaluation's aux, leading axis E (None if none)


@pytree
class GAState:
    """Population to evaluate, its step multipliers, the elites, the PRNG key, the generation, the hall of fame."""

    population: jnp.ndarray  # (N - E, G) float32, within bounds
    sigma: jnp.ndarray  # (N - E, G) self-adaptive step multipliers (all 1 when self-adaptation is off)
    elites: Elites
    key: jnp.ndarray  # (2,) uint32 raw PRNG key
    generation: jnp.ndarray  # int32: generations evaluated so far
    hall_of_fame: HallOfFame

    @property
    def size(self) -> int:
        """N: the pool, elites included."""
        return self.population.shape[-2] + self.elites.genomes.shape[-2]


def new_state(key: jax.Array, population: jnp.ndarray, elitism: int, hall_of_fame: int, info: Any) -> GAState:
    """Generation 0 from an (N, G) population: its first N - E genomes are evaluated first, its last E
    wait as elites not yet evaluated (fitness -inf, so never preferred: a start genome seeded at row 0,
    as `Encoder.around` puts it, is among those evaluated). `info` is
    (terms, aux) of one individual as shapes (`jax.ShapeDtypeStruct`s), for the elites' slots."""
    population = jnp.asarray(population, jnp.float32)
    g = population.shape[-1]
    first, last = population[: population.shape[0] - elitism], population[population.shape[0] - elitism :]
    terms, aux = jax.tree_util.tree_map(lambda s: jnp.zeros((elitism, *s.shape), s.dtype), info)
    return GAState(
        population=first,
        sigma=jnp.ones_like(first),
        elites=Elites(
            genomes=last,
            sigma=jnp.ones_like(last),
            fitness=jnp.full((elitism,), -jnp.inf, jnp.float32),
            terms=terms,
            aux=aux,
        ),
        key=jnp.asarray(key, jnp.uint32),
        generation=jnp.int32(0),
        hall_of_fame=HallOfFame(
            genomes=jnp.zeros((hall_of_fame, g), jnp.float32),
            fitness=jnp.full((hall_of_fame,), -jnp.inf, jnp.float32),
        ),
    )
