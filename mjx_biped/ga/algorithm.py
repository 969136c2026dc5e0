"""The GA as pure functions in the shape of evosax: `init`, `ask`, `tell`.

    state = ga.init(key, population)                          # (N, G): generation 0
    children, state = ga.ask(key, state, params)              # (N - E, G) to evaluate
    state, stats = ga.tell(key, children, fitness, state, params)

`params` are the traced options (`GAOptions.params`), so runs differing only in them share a
program; the structure (sizes, operators) is static. The GA knows genomes and fitness only: what
a problem's evaluation also returns (terms, episodes' metrics) stays with the caller, which keeps
the elites' part by `stats.elite_index` (`run.generation`). A non-finite fitness, or a genome with
a non-finite gene, counts as -inf. With `host_hall_of_fame`, `tell` leaves the hall of fame to
the caller.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.errors import ConfigError, ShapeError
from mjx_biped.ga import selection, variation
from mjx_biped.ga.hall_of_fame import update as update_hall_of_fame
from mjx_biped.ga.options import Params, Structure
from mjx_biped.ga.ranking import ranking
from mjx_biped.ga.state import GAState, Scored, new_state
from mjx_biped.ga.stats import GenerationStats, diversity, finite_mean_std, tree_sum


class GA:
    """A GA of static `structure` over genomes in [lower, upper] with per-gene mutation scale `sigma` (G,)."""

    def __init__(self, structure: Structure, lower, upper, sigma, host_hall_of_fame: bool = False) -> None:
        lower, upper, sigma = (np.asarray(a, np.float32).reshape(-1) for a in (lower, upper, sigma))
        if not (lower.shape == upper.shape == sigma.shape == (structure.genes,)):
            raise ShapeError(
                f"bounds and sigma: expected ({structure.genes},) each, got {lower.shape}, {upper.shape}, {sigma.shape}"
            )
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower <= upper)):
            raise ConfigError("genome bounds: every gene needs finite bounds with lower <= upper")
        if not (np.all(np.isfinite(sigma)) and np.all(sigma >= 0)):
            raise ConfigError("genome sigma: every gene's mutation scale must be finite and >= 0")
        if not 0 <= structure.elitism < structure.population:
            raise ConfigError(f"elitism: must be in [0, population), got {structure.elitism}")
        self.structure = structure
        self.lower, self.upper, self.sigma = lower, upper, sigma
        self.host_hall_of_fame = host_hall_of_fame

    @property
    def size(self) -> int:
        return self.structure.genes

    def init(self, key: jax.Array, population: jnp.ndarray) -> GAState:
        """Generation 0 from an initial (N, G) population (put within bounds). Nothing is drawn: `key`
        is the evosax signature's (this GA starts from the population it is given)."""
        del key
        population = jnp.asarray(population, jnp.float32)
        s = self.structure
        if population.shape != (s.population, s.genes):
            raise ShapeError(f"initial population: expected ({s.population}, {s.genes}), got {population.shape}")
        return new_state(self._bounded(population), s.elitism, s.hall_of_fame)

    def _bounded(self, x: jnp.ndarray) -> jnp.ndarray:
        return variation.enforce_bounds(x, jnp.asarray(self.lower), jnp.asarray(self.upper), self.structure.bounds)

    def ask(self, key: jax.Array, state: GAState, params: Params) -> tuple[jnp.ndarray, GAState]:
        """The N - E genomes to evaluate next: generation 0's start, else children of the last pool
        (selected, crossed, mutated, within bounds)."""
        s = self.structure
        k_a, k_b, k_cx, k_adapt, k_mut = jax.random.split(key, 5)
        pool, m = state.pool, s.children
        ia, ib = selection.select(k_a, pool.fitness, m, s), selection.select(k_b, pool.fitness, m, s)
        child, cs = variation.crossover(k_cx, pool.genomes[ia], pool.genomes[ib], pool.sigma[ia], pool.sigma[ib], s,
                                        params)  # fmt: skip
        cs = variation.adapt(k_adapt, cs, s, params)
        child = self._bounded(variation.mutate(k_mut, child, cs, jnp.asarray(self.sigma), s, params))
        first = state.generation == 0
        child = jnp.where(first, state.start, child)
        cs = jnp.where(first, jnp.ones_like(cs), cs)
        return child, state.replace(sigma=cs)

    def tell(
        self, key: jax.Array, population: jnp.ndarray, fitness: jnp.ndarray, state: GAState, params: Params
    ) -> tuple[GAState, GenerationStats]:
        """Rank the pool (the elites, then the evaluated `population` asked for) with ties in a random
        order drawn from `key`, keep its E best as the next elites; the generation's statistics."""
        del params  # the GA's traced options act in `ask`
        s = self.structure
        ok = jnp.all(jnp.isfinite(population), axis=1) & jnp.isfinite(fitness)
        f_new = jnp.where(ok, fitness, -jnp.inf).astype(jnp.float32)
        el = state.elites
        pool = jnp.concatenate([el.genomes, population])
        sig = jnp.concatenate([el.sigma, state.sigma])
        f = jnp.concatenate([el.fitness, f_new])
        order = ranking(f, key)  # elites come first in the pool: ties at random
        champ = order[0]
        hof = state.hall_of_fame if self.host_hall_of_fame else update_hall_of_fame(state.hall_of_fame, pool, f)
        best = order[: s.elitism]
        new = state.replace(
            pool=Scored(pool, sig, f),
            elites=Scored(pool[best], sig[best], f[best]),
            generation=state.generation + 1,
            hall_of_fame=hof,
        )
        mean, std = finite_mean_std(f)
        spread, on_bound = diversity(pool, jnp.asarray(self.lower), jnp.asarray(self.upper))
        stats = GenerationStats(
            generation=state.generation,
            best=f[champ],
            mean=mean,
            std=std,
            invalid=jnp.sum(~jnp.isfinite(f_new)).astype(jnp.int32),
            best_ever=hof.fitness[0],
            sigma_mean=tree_sum(jnp.ravel(sig)) / sig.size,
            diversity=spread,
            on_bound=on_bound,
            evaluated=jnp.int32(s.children),
            champion=pool[champ],
            champion_index=champ.astype(jnp.int32),
            elite_index=best.astype(jnp.int32),
        )
        return new, stats
