"""The GA engine: init, ask, tell, and one generation (ask + evaluate + tell) as a pure function.

`evaluate(context, genomes (N, G)) -> (fitness (N,), terms {name: (N,)}, aux)` scores a
population; `aux` is any pytree with a leading N axis (the MJX problem returns the
episodes' Metrics) or None. `context` carries the evaluation's arrays (model, scenarios)
as traced arguments rather than baked-in constants. `run(state, context, k)` is k
generations in one jitted `lax.scan`; the per-generation stats come back stacked.
A non-finite fitness, or a genome with a non-finite gene, counts as -inf.
With `host_hall_of_fame`, `tell` leaves the hall of fame to the caller (the biped run
admits only champions whose score reproduces when re-simulated alone: `ga.reproduce`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.errors import ConfigError, ShapeError
from mjx_biped.ga import selection, variation
from mjx_biped.ga.hall_of_fame import update as update_hall_of_fame
from mjx_biped.ga.options import GAOptions
from mjx_biped.ga.state import GAState, new_state
from mjx_biped.struct import pytree

EvaluateFn = Callable[[Any, jnp.ndarray], tuple[jnp.ndarray, dict[str, jnp.ndarray], Any]]
ChunkFn = Callable[[GAState, Any], tuple[GAState, "GenerationStats"]]


@pytree
class GenerationStats:
    """One generation's population statistics and its champion (stacked over a scan)."""

    generation: jnp.ndarray  # int32, 0 = the initial population
    best: jnp.ndarray  # max fitness (-inf if none finite)
    mean: jnp.ndarray  # mean / std over the finite fitness values (NaN if none)
    std: jnp.ndarray
    invalid: jnp.ndarray  # int32: individuals with non-finite fitness
    best_ever: jnp.ndarray  # the hall of fame's best fitness after it (with host_hall_of_fame: as it came in)
    sigma_mean: jnp.ndarray  # mean self-adaptive step multiplier of the population
    champion: jnp.ndarray  # (G,) the generation's best genome
    terms_champion: dict  # {term: ()} the champion's terms
    terms_mean: dict  # {term: ()} population mean / std over finite values
    terms_std: dict
    aux: Any  # the champion's slice of the evaluation's aux (None if none)


def _finite_mean_std(x: jnp.ndarray) -> tuple[jnp.ndarray, jnp.ndarray]:
    ok = jnp.isfinite(x)
    n = jnp.sum(ok)
    safe = jnp.where(ok, x, 0.0)
    mean = jnp.sum(safe) / jnp.maximum(n, 1)
    var = jnp.sum(jnp.where(ok, (x - mean) ** 2, 0.0)) / jnp.maximum(n, 1)
    nan = jnp.float32(jnp.nan)
    return jnp.where(n > 0, mean, nan), jnp.where(n > 0, jnp.sqrt(var), nan)


class Engine:
    """A GA over genomes in [lower, upper] with per-gene mutation scale `sigma` (G,).

    host_hall_of_fame: `tell` does not update the state's hall of fame; the caller does,
    between chunks (it never feeds selection, so the population is the same either way).
    """

    def __init__(
        self, options: GAOptions, lower, upper, sigma, evaluate: EvaluateFn, host_hall_of_fame: bool = False
    ) -> None:
        lower, upper, sigma = (np.asarray(a, np.float32).reshape(-1) for a in (lower, upper, sigma))
        if not (lower.shape == upper.shape == sigma.shape):
            raise ShapeError(f"bounds and sigma: shapes differ: {lower.shape}, {upper.shape}, {sigma.shape}")
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper)) and np.all(lower <= upper)):
            raise ConfigError("genome bounds: every gene needs finite bounds with lower <= upper")
        if not (np.all(np.isfinite(sigma)) and np.all(sigma >= 0)):
            raise ConfigError("genome sigma: every gene's mutation scale must be finite and >= 0")
        self.options = options
        self.lower, self.upper, self.sigma = lower, upper, sigma
        self.evaluate = evaluate
        self.host_hall_of_fame = host_hall_of_fame
        self.run = jax.jit(self._run, static_argnames="k")
        self._compiled: dict = {}

    @property
    def size(self) -> int:
        return self.lower.shape[0]

    def init(self, key: jax.Array, population: jnp.ndarray) -> GAState:
        """Generation 0 from an initial (N, G) population (put within bounds)."""
        population = jnp.asarray(population, jnp.float32)
        if population.ndim != 2 or population.shape[1] != self.size:
            raise ShapeError(f"initial population: expected (N, {self.size}), got {population.shape}")
        self.options.check_population(population.shape[0])
        return new_state(key, self._bounded(population), self.options.hall_of_fame)

    def _bounded(self, x: jnp.ndarray) -> jnp.ndarray:
        return variation.enforce_bounds(x, jnp.asarray(self.lower), jnp.asarray(self.upper), self.options.bounds)

    def ask(self, state: GAState) -> jnp.ndarray:
        """The genomes to evaluate next (N, G)."""
        return state.population

    def tell(
        self, state: GAState, fitness: jnp.ndarray, terms: dict[str, jnp.ndarray], aux: Any = None
    ) -> tuple[GAState, GenerationStats]:
        """Rank the evaluated population and breed the next: elites + selected, crossed, mutated children."""
        opts = self.options
        pop = state.population
        n = pop.shape[0]
        key, k_a, k_b, k_cx, k_adapt, k_mut = jax.random.split(state.key, 6)
        ok = jnp.all(jnp.isfinite(pop), axis=1) & jnp.isfinite(fitness)
        f = jnp.where(ok, fitness, -jnp.inf).astype(jnp.float32)
        order = selection.ranking(f)
        champ = order[0]
        hof = state.hall_of_fame if self.host_hall_of_fame else update_hall_of_fame(state.hall_of_fame, pop, f)

        m = n - opts.elitism
        ia, ib = selection.select(k_a, f, m, opts), selection.select(k_b, f, m, opts)
        child, s = variation.crossover(k_cx, pop[ia], pop[ib], state.sigma[ia], state.sigma[ib], opts)
        s = variation.adapt(k_adapt, s, opts)
        child = self._bounded(variation.mutate(k_mut, child, s, jnp.asarray(opts.mutation_scale * self.sigma), opts))
        elites = order[: opts.elitism]
        new = state.replace(
            population=jnp.concatenate([pop[elites], child]),
            sigma=jnp.concatenate([state.sigma[elites], s]),
            key=key,
            generation=state.generation + 1,
            hall_of_fame=hof,
        )
        mean, std = _finite_mean_std(f)
        term_stats = {k: _finite_mean_std(v) for k, v in terms.items()}
        stats = GenerationStats(
            generation=state.generation,
            best=f[champ],
            mean=mean,
            std=std,
            invalid=jnp.sum(~jnp.isfinite(f)).astype(jnp.int32),
            best_ever=hof.fitness[0],
            sigma_mean=jnp.mean(state.sigma),
            champion=pop[champ],
            terms_champion={k: v[champ] for k, v in terms.items()},
            terms_mean={k: v[0] for k, v in term_stats.items()},
            terms_std={k: v[1] for k, v in term_stats.items()},
            aux=None if aux is None else jax.tree_util.tree_map(lambda a: a[champ], aux),
        )
        return new, stats

    def step(self, state: GAState, context: Any = None) -> tuple[GAState, GenerationStats]:
        """One generation: evaluate the population, then tell. Pure; vmappable over stacked states."""
        fitness, terms, aux = self.evaluate(context, self.ask(state))
        return self.tell(state, fitness, terms, aux)

    def compile(self, state: GAState, context: Any, k: int) -> ChunkFn:
        """`run(., ., k)` compiled ahead of time for these argument shapes (cached on the engine),
        so a caller can time compilation apart from the generations."""
        leaves, tree = jax.tree_util.tree_flatten((state, context))
        sig = (k, tree, tuple((np.shape(a), jnp.result_type(a)) for a in leaves))
        if sig not in self._compiled:
            self._compiled[sig] = self.run.lower(state, context, k=k).compile()
        return self._compiled[sig]

    def _run(self, state: GAState, context: Any, k: int) -> tuple[GAState, GenerationStats]:
        return jax.lax.scan(lambda s, _: self.step(s, context), state, None, length=k)


def from_score(score: Callable[[jnp.ndarray], jnp.ndarray]) -> EvaluateFn:
    """An EvaluateFn from a plain `score(genomes (N, G)) -> fitness (N,)` (higher is better)."""
    return lambda context, genomes: (score(genomes), {}, None)
