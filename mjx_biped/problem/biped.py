"""The biped problem for the run loop: decode each genome, score it in MJX under every scenario.

The evaluation context is `(biped, scenarios, starts, weights)`: the model's arrays, the push
scenarios, the perturbed starts (the run's fixed K, or what fresh ones are drawn around; None: the
episode's own start) and the fitness weights, passed into the jitted generation as traced
arguments, so experiments that differ only in their values (and a sweep over them) share one
compiled program. What stays static is `ProblemKey` (the encoder, the episode, the fitness by name,
the aggregate), the model config and the scenarios' and starts' shapes. With fresh starts
(`starts.draws = "generation"`) each generation draws K starts from its key for the whole
population, elites included (`draws_per_generation`). Each generation's champion is re-simulated alone on the CPU
(`problem.resimulate`): what the logs hold and `mjx-biped replay` reproduces.
"""

from __future__ import annotations

import copy
import dataclasses
import json
from collections.abc import Hashable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped import provenance
from mjx_biped.problem.champion import RunSpec
from mjx_biped.problem.evaluate import Objective, score, scored
from mjx_biped.problem.protocol import Problem, RunSettings
from mjx_biped.problem.resimulate import Resimulator
from mjx_biped.problem.spec_io import loads, spec_from_dict
from mjx_biped.sim import model, perturb
from mjx_biped.sim.coords import STATE_NAMES
from mjx_biped.sim.disturbance import Push
from mjx_biped.sim.episode import Metrics
from mjx_biped.sim.episode_types import initial_metrics
from mjx_biped.sim.perturb import Starts, traced_starts
from mjx_biped.struct import pytree, static_field


@pytree
class FreshStarts:
    """What each generation's K fresh starts are drawn around: the base pose and the half-widths."""

    base: jnp.ndarray  # (7,) the unperturbed start
    widths: jnp.ndarray  # (4,) `StartNoise.widths()`
    count: int = static_field(default=1)


Context = tuple[model.Biped, Push, Starts | FreshStarts | None, dict[str, jnp.ndarray]]


@dataclasses.dataclass(frozen=True)
class ProblemKey:
    """What the compiled evaluation depends on besides its traced context."""

    encoder: str
    encoder_options: str  # JSON, sorted keys
    episode: object  # EpisodeConfig
    fitness: str
    aggregate: str

    @classmethod
    def of(cls, encoder: str, encoder_options: dict, objective: Objective) -> ProblemKey:
        return cls(encoder, json.dumps(encoder_options, sort_keys=True), objective.episode, objective.fitness.name,
                   objective.aggregate)  # fmt: skip


def weights_of(objective: Objective) -> dict[str, jnp.ndarray]:
    """The objective's fitness weights as float32 scalars (the traced part of the fitness)."""
    return {k: jnp.float32(v) for k, v in objective.fitness.weights.items()}


def with_weights(objective: Objective, weights: dict) -> Objective:
    """The objective with its fitness weighting by `weights` (traced values inside a jit)."""
    fit = copy.copy(objective.fitness)  # Fitness.__call__ reads self.weights: a shallow copy carries them
    fit.weights = dict(weights)
    return dataclasses.replace(objective, fitness=fit)


class BipedProblem(Problem):
    """An experiment's biped problem (`Experiment.problem()`)."""

    def __init__(self, exp: Any):  # a problem.experiment.Experiment (which builds it: `Experiment.problem()`)
        self.exp, self.encoder, self.objective = exp, exp.encoder, exp.objective
        self.name, self.timestep = exp.name, exp.biped.timestep
        self._decode = jax.vmap(exp.encoder.decode)
        self.starts = 0 if exp.starts is None else exp.starts.count
        self.draws_per_generation = self.starts > 0 and exp.starts.fresh
        self.episodes = int(exp.scenarios.force.shape[0]) * max(self.starts, 1)
        self.steps_per_genome = self.episodes * exp.objective.episode.n_steps(exp.biped.timestep)

    @property
    def gene_names(self) -> tuple[str, ...]:
        return tuple(self.encoder.gene_names)

    @property
    def lower(self) -> np.ndarray:
        return self.encoder.lower

    @property
    def upper(self) -> np.ndarray:
        return self.encoder.upper

    def sigma(self) -> np.ndarray:
        return self.encoder.sigma()

    def program_key(self) -> Hashable:
        e = self.exp
        return (ProblemKey.of(self.encoder.name, e.encoder_options, self.objective), e.biped,
                tuple(e.scenarios.force.shape), self.starts, self.draws_per_generation)  # fmt: skip

    def context(self) -> Context:
        e, biped = self.exp, model.load(self.exp.biped)
        starts: Starts | FreshStarts | None = e.starts
        if self.draws_per_generation:  # drawn around the start the fixed ones were (the model's settled pose)
            base = perturb.start_pose(biped.settled_qpos, self.objective.episode.start)
            starts = FreshStarts(jnp.asarray(base, jnp.float32), jnp.asarray(e.start_noise.widths()), self.starts)
        return (biped, e.scenarios, starts, weights_of(self.objective))

    def evaluate(
        self, context: Context, genomes: jnp.ndarray, key: jax.Array | None = None
    ) -> tuple[jnp.ndarray, dict, Metrics]:
        """(fitness (M,), terms, metrics (M, E * K)) of M genomes under every scenario from every start;
        fresh starts are drawn from `key` (the same for all M)."""
        biped, scenarios, starts, weights = context
        if isinstance(starts, FreshStarts):
            starts = traced_starts(key, starts.base, starts.widths, starts.count)
        return score(biped, self._decode(genomes), scenarios, with_weights(self.objective, weights), starts)

    def evaluation_shapes(self, context: Context) -> tuple[dict, Any]:
        """(terms, metrics (E * K,)) of one genome, from the episodes' starting metrics: no simulation traced."""
        _, scenarios, _, weights = context
        shape = (1, self.episodes)
        start = initial_metrics(jnp.bool_(True), self.objective.episode.duration, jnp.zeros(2),
                                jnp.zeros(len(STATE_NAMES)))  # fmt: skip

        def shapes():
            metrics = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, shape + jnp.shape(a)), start)
            return scored(metrics, with_weights(self.objective, weights))[1], metrics

        out = jax.eval_shape(shapes)
        return jax.tree_util.tree_map(lambda a: jax.ShapeDtypeStruct(a.shape[1:], a.dtype), out)

    def initial_population(self, key: jax.Array, n: int) -> jnp.ndarray:
        if n != self.exp.population:
            raise ValueError(f"the experiment's population is {self.exp.population}, not {n}")
        return self.exp.initial_population(key)

    def decode(self, genome: np.ndarray) -> Any:
        """The genome's controller, numpy leaves."""
        ctrl = self.encoder.decode(jnp.asarray(genome, jnp.float32))
        return jax.tree_util.tree_map(np.asarray, ctrl)

    def resimulator(self, record_every: int) -> Resimulator:
        return Resimulator(self.exp.spec(), model.mjcf(self.exp.biped), record_every)

    @staticmethod
    def from_recipe(recipe: tuple[str, str, int]) -> Resimulator:
        spec_json, mjcf, record_every = recipe
        return Resimulator(spec_from_dict(loads(spec_json, "run spec")), mjcf, record_every)

    def headline(self) -> str:
        e = self.exp
        how = "fresh each generation" if self.draws_per_generation else "fixed"
        starts = f" x {self.starts} perturbed start(s) ({how})" if self.starts else ""
        return (
            f"{self.encoder.name} genome ({self.size} genes), {self.objective.fitness.name} fitness, "
            f"{e.scenarios.force.shape[0]} scenario(s){starts} of {self.objective.episode.duration:g} s"
        )

    def title(self) -> str:
        return f"{self.objective.fitness.name}, {self.encoder.name} genome"

    def summary_info(self) -> dict:
        return {"scenarios": int(self.exp.scenarios.force.shape[0]), "starts": self.starts,
                "start_draws": self.exp.starts.draws if self.starts else None}  # fmt: skip

    def champion_info(self) -> dict:
        return {"encoder": self.encoder.name, "encoder_options": self.exp.encoder_options,
                "gene_names": list(self.gene_names)}  # fmt: skip

    def describe(self, settings: RunSettings) -> tuple[RunSpec, str, str]:
        return self.exp.spec(), model.mjcf(self.exp.biped), settings.toml

    def code_digest(self) -> str:
        return provenance.code_digest(type(self.objective.fitness).__module__)
