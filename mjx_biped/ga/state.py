"""The GA's whole state as one pytree: genomes and their fitness only (no problem data).

`ask` breeds the next batch of N - E children from `pool` (the last ranked pool: elites and
children with their fitness); `tell` ranks the elites (E, kept with their fitness: episodes
are deterministic, so they are never evaluated again) with the evaluated children and keeps
the E best. Generation 0 evaluates the given population's first N - E genomes (`start`); its
last E wait as elites not yet evaluated (fitness -inf). Several states of one structure stack
along a new leading axis, so a sweep can `vmap` the generation over them.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from mjx_biped.struct import pytree


@pytree
class HallOfFame:
    """Up to k distinct best-ever genomes, best first; unused slots have fitness -inf."""

    genomes: jnp.ndarray  # (k, G)
    fitness: jnp.ndarray  # (k,)


@pytree
class Scored:
    """Genomes with their self-adaptive step multipliers and fitness (-inf: not evaluated yet)."""

    genomes: jnp.ndarray  # (M, G)
    sigma: jnp.ndarray  # (M, G)
    fitness: jnp.ndarray  # (M,)


@pytree
class GAState:
    """The pool to breed from, the elites, the children asked for, the generation, the hall of fame."""

    pool: Scored  # (N, G): the last pool told, parents of the next children
    elites: Scored  # (E, G): the E best of it, kept into the next pool
    start: jnp.ndarray  # (N - E, G): generation 0's genomes to evaluate
    sigma: jnp.ndarray  # (N - E, G): the step multipliers of the children last asked for
    generation: jnp.ndarray  # int32: generations told so far
    hall_of_fame: HallOfFame

    @property
    def size(self) -> int:
        """N: the pool, elites included."""
        return self.pool.genomes.shape[-2]


def new_state(population: jnp.ndarray, elitism: int, hall_of_fame: int) -> GAState:
    """Generation 0 from an (N, G) population: its first N - E genomes are asked for first, its
    last E wait as elites not yet evaluated (fitness -inf, so never preferred: a start genome
    seeded at row 0, as `Encoder.around` puts it, is among those evaluated)."""
    population = jnp.asarray(population, jnp.float32)
    n, g = population.shape
    first, last = population[: n - elitism], population[n - elitism :]
    return GAState(
        pool=Scored(population, jnp.ones_like(population), jnp.full((n,), -jnp.inf, jnp.float32)),
        elites=Scored(last, jnp.ones_like(last), jnp.full((elitism,), -jnp.inf, jnp.float32)),
        start=first,
        sigma=jnp.ones_like(first),
        generation=jnp.int32(0),
        hall_of_fame=HallOfFame(
            genomes=jnp.zeros((hall_of_fame, g), jnp.float32),
            fitness=jnp.full((hall_of_fame,), -jnp.inf, jnp.float32),
        ),
    )


def stack(states: list[GAState]) -> GAState:
    """States of one structure along a new leading (member) axis."""
    return jax.tree_util.tree_map(lambda *a: jnp.stack(a), *states)
