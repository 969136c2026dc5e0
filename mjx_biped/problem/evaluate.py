"""Fitness of a population: every genome's controller under every disturbance scenario.

Shared by the GA, the champion logger and replay, so all three compute a champion's
fitness with the very same program.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp

from fitness.base import Fitness
from mjx_biped.errors import ConfigError
from mjx_biped.sim.controllers import Controller
from mjx_biped.sim.disturbance import Push
from mjx_biped.sim.episode import EpisodeConfig, Metrics, Trajectory, simulate
from mjx_biped.sim.model import Biped
from mjx_biped.sim.perturb import Starts

AGGREGATES = ("mean", "min")


@dataclasses.dataclass(frozen=True)
class Objective:
    """What a genome is scored on: the episode, its E scenarios, the fitness, the aggregate."""

    episode: EpisodeConfig
    fitness: Fitness = dataclasses.field(hash=False, compare=False)
    aggregate: str = "mean"  # over scenarios: mean, or min (the worst scenario)

    def __post_init__(self) -> None:
        if self.aggregate not in AGGREGATES:
            raise ConfigError(f"fitness.aggregate: {self.aggregate!r}; valid: {', '.join(AGGREGATES)}")

    def __hash__(self) -> int:  # jit cache key: the fitness by name and weights
        return hash((self.episode, self.fitness.name, tuple(sorted(self.fitness.weights.items())), self.aggregate))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Objective) and hash(self) == hash(other)


def _reduce(objective: Objective, a: jnp.ndarray) -> jnp.ndarray:
    # a diverged scenario (-inf or NaN) makes the genome worst under both aggregates
    a = jnp.where(jnp.isnan(a), -jnp.inf, a)
    return jnp.mean(a, axis=-1) if objective.aggregate == "mean" else jnp.min(a, axis=-1)


def with_starts(scenarios: Push, starts: Starts | None) -> tuple[Push, tuple | None]:
    """(E * K pushes, (qpos, qvel) (E * K, 7) or None): every scenario from each of K starts,
    scenario-major (episode e * K + i is scenario e from start i); no starts: the episode's own."""
    if starts is None:
        return scenarios, None
    e, k = scenarios.force.shape[0], starts.count
    pushes = jax.tree_util.tree_map(lambda a: jnp.repeat(a, k, axis=0), scenarios)
    return pushes, (jnp.tile(starts.qpos, (e, 1)), jnp.tile(starts.qvel, (e, 1)))


def score(
    biped: Biped, ctrls: Controller, scenarios: Push, objective: Objective, starts: Starts | None = None
) -> tuple[jnp.ndarray, dict[str, jnp.ndarray], Metrics]:
    """(fitness (N,), terms {name: (N,)}, metrics (N, E * K)) for N controllers x E scenarios x K
    starts (K = 1 without `starts`: the episode's own start).

    Not jitted: call it inside the caller's jit (the GA's generation, `score_jit`).
    """
    # the N x E grid: scenarios inside genomes, the time loops outside both
    grid = lambda f: jax.vmap(jax.vmap(f, in_axes=(None, 0, 0)), in_axes=(0, None, 0))  # noqa: E731
    pushes, q = with_starts(scenarios, starts)
    if q is not None:
        n = jax.tree_util.tree_leaves(ctrls)[0].shape[0]
        q = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (n, *a.shape)), q)
    metrics = simulate(biped, ctrls, pushes, objective.episode, grid, *(q or ()))[0]
    return (*scored(metrics, objective), metrics)


def scored(metrics: Metrics, objective: Objective) -> tuple[jnp.ndarray, dict[str, jnp.ndarray]]:
    """(fitness (N,), terms {name: (N,)}) of metrics (N, E)."""
    total, terms = objective.fitness(metrics, objective.episode)
    return _reduce(objective, total), {k: jnp.mean(v, axis=-1) for k, v in terms.items()}  # terms: mean over E


score_jit = jax.jit(score, static_argnames=("objective",))


@functools.partial(jax.jit, static_argnames=("objective", "record_every"))
def champion_episodes(
    biped: Biped,
    ctrl: Controller,
    scenarios: Push,
    objective: Objective,
    record_every: int,
    starts: Starts | None = None,
) -> tuple[jnp.ndarray, dict[str, jnp.ndarray], Metrics, Trajectory]:
    """One controller under all E scenarios (x K starts), with trajectories: what logs and replay run."""
    cfg = dataclasses.replace(objective.episode, record_every=record_every)
    pushes, q = with_starts(scenarios, starts)
    metrics, traj = simulate(biped, ctrl, pushes, cfg, lambda f: jax.vmap(f, in_axes=(None, 0, 0)), *(q or ()))
    total, terms = objective.fitness(metrics, objective.episode)
    return _reduce(objective, total), {k: jnp.mean(v) for k, v in terms.items()}, metrics, traj
