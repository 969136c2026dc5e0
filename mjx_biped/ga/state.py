"""The GA's whole state as one pytree: no Python-side state, static shapes per experiment.

Ask/tell order: `population` is the batch to evaluate next; evaluating it and telling
the engine the fitness produces the next state. Several states of the same experiment
stack along a new leading axis, so a sweep can `vmap` the generation over them.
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

    @property
    def best_genome(self) -> jnp.ndarray:
        return self.genomes[..., 0, :]

    @property
    def best_fitness(self) -> jnp.ndarray:
        return self.fitness[..., 0]


@pytree
class GAState:
    """Population to evaluate, its step multipliers, the PRNG key, the generation, the hall of fame."""

    population: jnp.ndarray  # (N, G) float32, within bounds
    sigma: jnp.ndarray  # (N, G) self-adaptive step multipliers (all 1 when self-adaptation is off)
    key: jnp.ndarray  # (2,) uint32 raw PRNG key
    generation: jnp.ndarray  # int32: generations evaluated so far
    hall_of_fame: HallOfFame

    @property
    def size(self) -> int:
        return self.population.shape[-2]


def new_state(key: jax.Array, population: jnp.ndarray, hall_of_fame: int) -> GAState:
    """Generation 0: `population` (N, G) not yet evaluated, an empty hall of fame."""
    population = jnp.asarray(population, jnp.float32)
    g = population.shape[-1]
    return GAState(
        population=population,
        sigma=jnp.ones_like(population),
        key=jnp.asarray(key, jnp.uint32),
        generation=jnp.int32(0),
        hall_of_fame=HallOfFame(
            genomes=jnp.zeros((hall_of_fame, g), jnp.float32),
            fitness=jnp.full((hall_of_fame,), -jnp.inf, jnp.float32),
        ),
    )
