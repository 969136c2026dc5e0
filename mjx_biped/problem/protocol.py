"""What the run loop asks of what it optimises: a `Problem`, and the `RunSettings` of one run.

The run loop (`mjx_biped.run`) is generic over problems: it breeds flat genomes with the GA,
has them evaluated in one compiled program, re-simulates each generation's champion alone on
the host, and writes the run's folder. Two problems implement it: the biped
(`problem.biped.BipedProblem`, from an experiment file) and a toy (`problem.toy`, a sphere or Rastrigin
function with nothing to simulate), on which the run loop's own tests run.
"""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Hashable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.ga import GAOptions


@dataclasses.dataclass(frozen=True)
class LogOptions:
    interval: int  # generations per compiled chunk (and between host round trips)
    checkpoint_every: int  # generations between checkpoints (0: only at the end)
    keep_checkpoints: int
    record_every: int  # simulation steps between recorded frames of a champion's episodes


@dataclasses.dataclass(frozen=True)
class RunSettings:
    """One run's settings apart from its problem: what the run loop, checkpoints and resume read."""

    name: str
    seed: int
    generations: int
    population: int
    ga: GAOptions
    log: LogOptions
    fingerprint: str  # a hash of everything that shapes the results but run.generations and [log]
    toml: str  # the resolved config, as the run's config.toml holds it


@dataclasses.dataclass(frozen=True)
class Resim:
    """One champion re-simulated alone (host values): what logs, champion.json and replay report.
    `metrics` and `trajectory` are the problem's (None where it has none)."""

    fitness: float
    terms: dict[str, float]
    metrics: Any
    trajectory: Any
    program: str  # which re-simulator made it (a logger re-uses a record's re-simulation of its own program)


class Problem(abc.ABC):
    """A flat-genome problem: bounds, an evaluation the GA's program calls, a re-simulation alone."""

    name: str = ""
    steps_per_genome: int = 1  # simulated steps per evaluated genome (steps/s in the history)
    timestep: float | None = None  # s per simulated step: a problem with episodes to log (MCAP) has one
    # True: `evaluate(context, genomes, key)` draws from a key of each generation (the runner passes
    # one, and evaluates the elites again on the same draws)
    draws_per_generation: bool = False

    @property
    @abc.abstractmethod
    def gene_names(self) -> tuple[str, ...]: ...

    @property
    def size(self) -> int:
        return len(self.gene_names)

    @property
    @abc.abstractmethod
    def lower(self) -> np.ndarray: ...

    @property
    @abc.abstractmethod
    def upper(self) -> np.ndarray: ...

    @abc.abstractmethod
    def sigma(self) -> np.ndarray:
        """(G,) the per-gene mutation scale."""

    @abc.abstractmethod
    def program_key(self) -> Hashable:
        """What fixes the compiled evaluation besides its traced `context()` (problems with equal keys
        share one program, and run as one group of a sweep)."""

    @abc.abstractmethod
    def context(self) -> Any:
        """The evaluation's traced arrays (a model, scenarios, weights): changing them does not recompile."""

    @abc.abstractmethod
    def evaluate(self, context: Any, genomes: jnp.ndarray) -> tuple[jnp.ndarray, dict[str, jnp.ndarray], Any]:
        """Pure JAX, inside the GA's program: (fitness (M,), terms {name: (M,)}, aux with a leading M
        axis or None) of M genomes (G,) each. Higher is better; non-finite is the worst."""

    def evaluation_shapes(self, context: Any) -> tuple[dict, Any]:
        """(terms, aux) of one genome as `jax.ShapeDtypeStruct`s (by default traced abstractly)."""
        batch = jax.ShapeDtypeStruct((1, self.size), jnp.float32)
        key = (jax.random.PRNGKey(0),) if self.draws_per_generation else ()
        _, terms, aux = jax.eval_shape(self.evaluate, context, batch, *key)
        return jax.tree_util.tree_map(lambda a: jax.ShapeDtypeStruct(a.shape[1:], a.dtype), (terms, aux))

    @abc.abstractmethod
    def initial_population(self, key: jax.Array, n: int) -> jnp.ndarray:
        """(n, G) genomes within bounds."""

    @abc.abstractmethod
    def decode(self, genome: np.ndarray) -> Any:
        """The host form of one genome (the biped's controller): what champion records carry."""

    @abc.abstractmethod
    def resimulator(self, record_every: int) -> Any:
        """A callable `(decoded genome) -> Resim` that runs one genome alone on the host, with attributes
        `program` (str) and `recipe`: picklable data from which `from_recipe` builds it again in a
        worker process (None: the run re-simulates in-process), and a method `prepare(decoded genome)`,
        called before the run traces its chunk, that returns a call giving that genome's `Resim` (the
        biped traces its program in `prepare`; the call compiles and runs it)."""

    @staticmethod
    def from_recipe(recipe: Any) -> Any:
        """The re-simulator a worker process builds from `resimulator(...).recipe`."""
        raise NotImplementedError

    def headline(self) -> str:
        """What a run says it optimises when it starts."""
        return f"{self.title()} ({self.size} genes)"

    def title(self) -> str:
        """A few words for plots: what is evaluated, and how."""
        return self.name

    def summary_info(self) -> dict:
        """Fields summary.json adds about the problem (the biped's scenario count)."""
        return {}

    def champion_info(self) -> dict:
        """Fields champion.json adds about the genome (its encoder, names)."""
        return {"gene_names": list(self.gene_names)}

    @abc.abstractmethod
    def describe(self, settings: RunSettings) -> tuple[Any, str, str]:
        """(spec, model text, config text): what a run's loggers are started with."""

    @abc.abstractmethod
    def code_digest(self) -> str:
        """A digest of the code its evaluation runs: a resume refuses another one."""
