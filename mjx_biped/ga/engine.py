"""The GA engine: init, ask, tell, and one generation (ask + evaluate + tell) as pure functions.

`evaluate(context, genomes (M, G)) -> (fitness (M,), terms {name: (M,)}, aux)` scores a batch;
`aux` is any pytree with a leading M axis or None (an `evaluate.output_shapes` of the same
signature, if there is one, stands in for it where only the output shapes are needed). The
engine knows nothing of what is evaluated: `context` carries the problem's arrays (a model,
scenarios, weights) as traced arguments, and `params` the GA's traced hyperparameters, so
neither recompiles when it changes. `run(state, params, context, k)` is k generations in one jitted `lax.scan`, the
per-generation stats stacked. A non-finite fitness, or a genome with a non-finite gene,
counts as -inf. With `host_hall_of_fame`, `tell` leaves the hall of fame to the caller.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.errors import ConfigError, ShapeError
from mjx_biped.ga import selection, variation
from mjx_biped.ga.hall_of_fame import update as update_hall_of_fame
from mjx_biped.ga.params import Params, Structure
from mjx_biped.ga.state import Elites, GAState, new_state
from mjx_biped.ga.stats import GenerationStats, diversity, finite_mean_std, tree_sum

EvaluateFn = Callable[[Any, jnp.ndarray], tuple[jnp.ndarray, dict[str, jnp.ndarray], Any]]
ChunkFn = Callable[[GAState, Params, Any], tuple[GAState, GenerationStats]]


def _take(tree: Any, idx: jnp.ndarray) -> Any:
    return jax.tree_util.tree_map(lambda a: a[idx], tree)


def _concat(a: Any, b: Any) -> Any:
    return jax.tree_util.tree_map(lambda x, y: jnp.concatenate([x, y]), a, b)


class Engine:
    """A GA of static `structure` over genomes in [lower, upper] with per-gene mutation scale `sigma` (G,)."""

    def __init__(
        self, structure: Structure, lower, upper, sigma, evaluate: EvaluateFn, host_hall_of_fame: bool = False
    ) -> None:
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
        if not (1 <= structure.truncation_count <= structure.population and structure.tournament_size >= 1):
            raise ConfigError(f"selection: truncation_count and tournament_size out of range in {structure}")
        self.structure = structure
        self.lower, self.upper, self.sigma = lower, upper, sigma
        self.evaluate = evaluate
        self.host_hall_of_fame = host_hall_of_fame
        self.run = jax.jit(self._run, static_argnames="k")
        self._compiled: dict = {}
        self._info: dict = {}  # the evaluation's (terms, aux) shapes per context shape: tracing it once

    @property
    def size(self) -> int:
        return self.structure.genes

    def init(self, key: jax.Array, population: jnp.ndarray, context: Any = None) -> GAState:
        """Generation 0 from an initial (N, G) population (put within bounds); `context` shapes the
        elites' slots for the evaluation's terms and aux (evaluated abstractly: nothing runs)."""
        population = jnp.asarray(population, jnp.float32)
        s = self.structure
        if population.shape != (s.population, s.genes):
            raise ShapeError(f"initial population: expected ({s.population}, {s.genes}), got {population.shape}")
        return new_state(key, self._bounded(population), s.elitism, s.hall_of_fame, self._info_shapes(context))

    def _info_shapes(self, context: Any) -> Any:
        """(terms, aux) of one individual as shapes (the evaluation traced abstractly, once per context shape)."""
        leaves, tree = jax.tree_util.tree_flatten(context)
        sig = (tree, tuple((np.shape(a), jnp.result_type(a)) for a in leaves))
        if sig not in self._info:
            batch = jax.ShapeDtypeStruct((self.structure.children, self.structure.genes), jnp.float32)
            _, terms, aux = jax.eval_shape(self._shapes(), context, batch)
            self._info[sig] = jax.tree_util.tree_map(lambda a: jax.ShapeDtypeStruct(a.shape[1:], a.dtype), (terms, aux))
        return self._info[sig]

    def _bounded(self, x: jnp.ndarray) -> jnp.ndarray:
        return variation.enforce_bounds(x, jnp.asarray(self.lower), jnp.asarray(self.upper), self.structure.bounds)

    def ask(self, state: GAState, params: Params | None = None) -> jnp.ndarray:
        """The genomes to evaluate next (N - E, G): the elites are not among them."""
        return state.population

    def tell(
        self, state: GAState, fitness: jnp.ndarray, terms: dict[str, jnp.ndarray], aux: Any, params: Params
    ) -> tuple[GAState, GenerationStats]:
        """Rank the pool (the elites and the evaluated batch) and breed the next generation: the E
        best of the pool, kept with their evaluation, and N - E selected, crossed, mutated children."""
        s = self.structure
        key, k_rank, k_a, k_b, k_cx, k_adapt, k_mut = jax.random.split(state.key, 7)
        ok = jnp.all(jnp.isfinite(state.population), axis=1) & jnp.isfinite(fitness)
        f_new = jnp.where(ok, fitness, -jnp.inf).astype(jnp.float32)
        el = state.elites
        pool = jnp.concatenate([el.genomes, state.population])
        sig = jnp.concatenate([el.sigma, state.sigma])
        f = jnp.concatenate([el.fitness, f_new])
        pool_terms = _concat(el.terms, terms)
        pool_aux = None if aux is None else _concat(el.aux, aux)
        order = selection.ranking(f, k_rank)  # ties at random: elites come first in the pool
        champ = order[0]
        hof = state.hall_of_fame if self.host_hall_of_fame else update_hall_of_fame(state.hall_of_fame, pool, f)

        m = s.children
        ia, ib = selection.select(k_a, f, m, s), selection.select(k_b, f, m, s)
        child, cs = variation.crossover(k_cx, pool[ia], pool[ib], sig[ia], sig[ib], s, params)
        cs = variation.adapt(k_adapt, cs, s, params)
        child = self._bounded(variation.mutate(k_mut, child, cs, jnp.asarray(self.sigma), params))
        best = order[: s.elitism]
        elites = Elites(
            genomes=pool[best],
            sigma=sig[best],
            fitness=f[best],
            terms=_take(pool_terms, best),
            aux=None if aux is None else _take(pool_aux, best),
        )
        new = state.replace(
            population=child, sigma=cs, elites=elites, key=key, generation=state.generation + 1, hall_of_fame=hof
        )
        mean, std = finite_mean_std(f)
        spread, on_bound = diversity(pool, jnp.asarray(self.lower), jnp.asarray(self.upper))
        term_stats = {k: finite_mean_std(v) for k, v in pool_terms.items()}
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
            evaluated=jnp.int32(m),
            champion=pool[champ],
            terms_champion={k: v[champ] for k, v in pool_terms.items()},
            terms_mean={k: v[0] for k, v in term_stats.items()},
            terms_std={k: v[1] for k, v in term_stats.items()},
            aux=None if aux is None else _take(pool_aux, champ),
        )
        return new, stats

    def step(self, state: GAState, params: Params, context: Any = None) -> tuple[GAState, GenerationStats]:
        """One generation: ask, evaluate, tell. Pure; vmappable over stacked states, params and contexts."""
        fitness, terms, aux = self.evaluate(context, self.ask(state, params))
        return self.tell(state, fitness, terms, aux, params)

    def compile(self, state: GAState, params: Params, context: Any, k: int, batched: bool = False) -> ChunkFn:
        """`run(., ., ., k)` compiled ahead of time for these argument shapes (cached on the engine), so
        a caller can time compilation apart from the generations. `batched`: the arguments are stacked
        along a leading member axis and the chunk is vmapped over it (one program for a sweep group);
        their shardings (`jax.sharding`) carry into the program."""
        leaves, tree = jax.tree_util.tree_flatten((state, params, context))
        shardings = tuple(getattr(a, "sharding", None) for a in leaves)
        sig = (k, batched, tree, tuple((np.shape(a), jnp.result_type(a)) for a in leaves), shardings)
        if sig not in self._compiled:
            fn = jax.jit(jax.vmap(lambda s, p, c: self._run(s, p, c, k))) if batched else self.run
            kw = {} if batched else {"k": k}
            self._compiled[sig] = fn.lower(state, params, context, **kw).compile()
        return self._compiled[sig]

    def chunk(self, k: int) -> ChunkFn:
        """`run(., ., ., k)` as a plain (unjitted) function, for callers that stage it themselves."""
        return lambda state, params, context: self._run(state, params, context, k)

    def abstract_run(self, state: GAState, params: Params, context: Any, k: int) -> tuple[GAState, GenerationStats]:
        """The shapes `run(state, params, context, k)` returns, traced through `evaluate.output_shapes`
        where it exists (cheaply: no evaluation traced)."""
        twin = copy.copy(self)
        twin.evaluate = self._shapes()
        return jax.eval_shape(twin.chunk(k), state, params, context)

    def _shapes(self) -> EvaluateFn:
        """The evaluation for shapes only: its `output_shapes` if it says them more cheaply than a whole trace."""
        return getattr(self.evaluate, "output_shapes", self.evaluate)

    def _run(self, state: GAState, params: Params, context: Any, k: int) -> tuple[GAState, GenerationStats]:
        return jax.lax.scan(lambda st, _: self.step(st, params, context), state, None, length=k)


def from_score(score: Callable[[jnp.ndarray], jnp.ndarray]) -> EvaluateFn:
    """An EvaluateFn from a plain `score(genomes (M, G)) -> fitness (M,)` (higher is better)."""
    return lambda context, genomes: (score(genomes), {}, None)
