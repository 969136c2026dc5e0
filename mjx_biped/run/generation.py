"""The runner's program: a problem's generations as one jitted `lax.scan`, compiled ahead of time.

One generation is

    key, k_ask, k_tell = split(key, 3)
    children, ga = GA.ask(k_ask, ga, params)              # N - E genomes
    fitness, terms, aux = problem.evaluate(context, children)
    ga, stats = GA.tell(k_tell, children, fitness, ga, params)

and the runner keeps what the GA does not: the elites' evaluations (terms, aux: an elite is never
evaluated again), carried by `stats.elite_index`, from which each generation's record
(`GenerationRecord`: the champion's terms and aux, every term's pool mean and sd) is made. `params`
(the GA's traced options) and `context` (the problem's traced arrays) are arguments, so runs that
differ only in them share the program; `batched` compiles it vmapped over stacked members (a sweep
group), with the arguments' shardings (`run.sharding`) carried into it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.ga import GA, GAState, Params
from mjx_biped.ga.stats import finite_mean_std
from mjx_biped.problem.history import GenerationRecord
from mjx_biped.problem.protocol import Problem, RunSettings
from mjx_biped.struct import pytree

EVAL_STREAM = 0x45564C  # fold_in data of the evaluation's key ("EVL")
ChunkFn = Callable[[Any, Params, Any], tuple[Any, GenerationRecord]]


@pytree
class Evaluations:
    """What the problem's evaluation gave a batch of genomes besides fitness: terms, aux."""

    terms: dict  # {name: (M,)}
    aux: Any  # leading axis M (None if none)


@pytree
class RunState:
    """Everything a run carries from one generation to the next (and a checkpoint holds)."""

    ga: GAState
    key: jnp.ndarray  # (2,) uint32 raw PRNG key of the generations to come
    elites: Evaluations  # the elites' evaluations, in the GA's elite order

    @property
    def generation(self) -> jnp.ndarray:
        return self.ga.generation


def _take(tree: Any, idx: jnp.ndarray) -> Any:
    return jax.tree_util.tree_map(lambda a: a[idx], tree)


def _concat(a: Any, b: Any) -> Any:
    return jax.tree_util.tree_map(lambda x, y: jnp.concatenate([x, y]), a, b)


class Generations:
    """`ga`'s generations over `problem`'s evaluation: init, step, chunks of k, compiled."""

    def __init__(self, ga: GA, problem: Problem, constrain: Callable | None = None):
        self.ga, self.problem = ga, problem
        self.constrain = constrain  # applied to each batch of children (a sharding over devices)
        self.structure = ga.structure
        self.run = jax.jit(self._run, static_argnames="k")
        self._compiled: dict = {}

    def init(self, key: jax.Array, population: jnp.ndarray, context: Any) -> RunState:
        """Generation 0 from an initial (N, G) population; `key` drives every generation after it. The
        elites' slots are shaped by the problem's `evaluation_shapes` (nothing is evaluated)."""
        ga = self.ga.init(key, population)
        e = self.structure.elitism
        info = self.problem.evaluation_shapes(context)
        terms, aux = jax.tree_util.tree_map(lambda s: jnp.zeros((e, *s.shape), s.dtype), info)
        return RunState(ga, jnp.asarray(key, jnp.uint32), Evaluations(terms, aux))

    def step(self, rs: RunState, params: Params, context: Any) -> tuple[RunState, GenerationRecord]:
        """One generation: ask, evaluate, tell; the elites' evaluations kept. Pure; vmappable."""
        key, k_ask, k_tell = jax.random.split(rs.key, 3)
        children, ga = self.ga.ask(k_ask, rs.ga, params)
        if self.problem.draws_per_generation:
            ga, elites, fitness, terms, aux = self._with_elites(rs, ga, children, context)
        else:
            if self.constrain is not None:
                children = self.constrain(children)
            fitness, terms, aux = self.problem.evaluate(context, children)
            elites = rs.elites
        ga, stats = self.ga.tell(k_tell, children, fitness, ga, params)
        pool = Evaluations(_concat(elites.terms, terms), None if aux is None else _concat(elites.aux, aux))
        term_stats = {k: finite_mean_std(v) for k, v in pool.terms.items()}
        record = GenerationRecord(
            ga=stats,
            terms_champion=_take(pool.terms, stats.champion_index),
            terms_mean={k: v[0] for k, v in term_stats.items()},
            terms_std={k: v[1] for k, v in term_stats.items()},
            aux=None if aux is None else _take(pool.aux, stats.champion_index),
        )
        return RunState(ga, key, _take(pool, stats.elite_index)), record

    def _with_elites(self, rs: RunState, ga: GAState, children: jnp.ndarray, context: Any) -> tuple:
        """A problem that draws its evaluation from a key each generation (fresh perturbed starts) has
        the elites evaluated again with the children, on the same draws, in one batch: an elite's old
        score came from other draws, and a lucky one would otherwise stay on top."""
        k_eval = jax.random.fold_in(rs.key, EVAL_STREAM)  # its own stream: ask's and tell's keys unchanged
        e = ga.elites.genomes.shape[0]
        both = jnp.concatenate([ga.elites.genomes, children])
        if self.constrain is not None:
            both = self.constrain(both)
        fit, terms, aux = self.problem.evaluate(context, both, k_eval)
        head = lambda t: jax.tree_util.tree_map(lambda a: a[:e], t)  # noqa: E731
        tail = lambda t: jax.tree_util.tree_map(lambda a: a[e:], t)  # noqa: E731
        ga = ga.replace(elites=ga.elites.replace(fitness=fit[:e]))
        return ga, Evaluations(head(terms), head(aux)), fit[e:], tail(terms), tail(aux)

    def _run(self, rs: RunState, params: Params, context: Any, k: int) -> tuple[RunState, GenerationRecord]:
        return jax.lax.scan(lambda s, _: self.step(s, params, context), rs, None, length=k)

    def chunk(self, k: int) -> ChunkFn:
        """k generations as a plain (unjitted) function, for callers that stage it themselves."""
        return lambda rs, params, context: self._run(rs, params, context, k)

    def compile(self, rs: RunState, params: Params, context: Any, k: int, batched: bool = False) -> ChunkFn:
        """k generations compiled ahead of time for these arguments (cached), so a caller times the
        compile apart from the generations; `batched`: over a leading member axis (vmapped)."""
        leaves, tree = jax.tree_util.tree_flatten((rs, params, context))
        shardings = tuple(getattr(a, "sharding", None) for a in leaves)
        sig = (k, batched, tree, tuple((np.shape(a), jnp.result_type(a)) for a in leaves), shardings)
        if sig not in self._compiled:
            fn = jax.jit(jax.vmap(lambda s, p, c: self._run(s, p, c, k))) if batched else self.run
            kw = {} if batched else {"k": k}
            self._compiled[sig] = fn.lower(rs, params, context, **kw).compile()
        return self._compiled[sig]

    def abstract_run(self, rs: RunState, params: Params, context: Any, k: int) -> tuple[RunState, GenerationRecord]:
        """The shapes k generations return, without tracing the problem's evaluation."""
        twin = Generations(self.ga, _ShapesOnly(self.problem), self.constrain)
        return jax.eval_shape(twin.chunk(k), rs, params, context)


class _ShapesOnly:
    """A problem whose evaluation is zeros of the real one's shapes (for `abstract_run`)."""

    def __init__(self, problem: Problem):
        self.problem = problem
        self.draws_per_generation = problem.draws_per_generation

    def evaluate(self, context: Any, genomes: jnp.ndarray, key: Any = None) -> tuple[jnp.ndarray, dict, Any]:
        terms, aux = self.problem.evaluation_shapes(context)
        m = genomes.shape[0]
        zeros = lambda s: jnp.zeros((m, *s.shape), s.dtype)  # noqa: E731
        return jnp.zeros(m, jnp.float32), jax.tree_util.tree_map(zeros, terms), jax.tree_util.tree_map(zeros, aux)

    def evaluation_shapes(self, context: Any) -> tuple[dict, Any]:
        return self.problem.evaluation_shapes(context)


def program_key(settings: RunSettings, problem: Problem) -> tuple:
    """What fixes a run's compiled generations: runs with equal keys share one program (and run as one
    group of a sweep); everything else about them is traced."""
    return (
        problem.program_key(),
        settings.ga.structure(settings.population, problem.size),
        settings.generations,
        settings.log.interval,
        settings.log.checkpoint_every,
    )
