"""A toy problem: a few genes scored by the sphere or the Rastrigin function, nothing to simulate.

It implements `Problem` as the biped does, so the run loop, checkpoints, resume, sweeps, the
interrupt path and the CLI are tested on it in seconds (tests/test_run_*.py): an experiment file
with `problem = "toy"` (`resolve` below) runs through `mjx-biped evolve` and `sweep` like any other,
without MCAP logs (a toy champion has no episodes to draw).

    problem = "toy"
    [run]  name, seed, generations, population
    [toy]  genes = 4, function = "sphere" | "rastrigin", target = 0.5   (fitness = -f(x - target))
    [ga]   as for the biped;  [log]  interval, checkpoint_every, keep_checkpoints
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.errors import ConfigError
from mjx_biped.ga import GAOptions
from mjx_biped.ga.stats import tree_sum
from mjx_biped.problem.protocol import LogOptions, Problem, Resim, RunSettings
from mjx_biped.problem.toml_text import to_toml

FUNCTIONS = ("sphere", "rastrigin")
DEFAULTS = {
    "run": {"name": "toy", "seed": 0, "generations": 6, "population": 16},
    "toy": {"genes": 4, "function": "sphere", "target": 0.5},
    "log": {"interval": 2, "checkpoint_every": 2, "keep_checkpoints": 3},
}


def _f(function: str, d: jnp.ndarray) -> jnp.ndarray:
    # sums in one fixed order (`tree_sum`): the same bits alone, in a batch or vmapped over sweep members
    if function == "sphere":
        return tree_sum(d**2, axis=-1)
    return 10.0 * d.shape[-1] + tree_sum(d**2 - 10.0 * jnp.cos(2 * jnp.pi * d), axis=-1)


class ToyProblem(Problem):
    """fitness = -f(x - target) over genes in [-1, 1]; terms: `distance` (|x - target|) and `f`."""

    def __init__(self, genes: int = 4, function: str = "sphere", target: float = 0.5, name: str = "toy"):
        self.genes, self.function, self.target, self.name = int(genes), function, float(target), name

    @property
    def gene_names(self) -> tuple[str, ...]:
        return tuple(f"x{i}" for i in range(self.genes))

    @property
    def lower(self) -> np.ndarray:
        return np.full(self.genes, -1.0, np.float32)

    @property
    def upper(self) -> np.ndarray:
        return np.full(self.genes, 1.0, np.float32)

    def sigma(self) -> np.ndarray:
        return np.full(self.genes, 0.2, np.float32)

    def program_key(self) -> Hashable:
        return ("toy", self.function, self.genes)

    def context(self) -> Any:
        return {"target": jnp.float32(self.target)}  # traced: a sweep over targets shares one program

    def evaluate(self, context: Any, genomes: jnp.ndarray) -> tuple[jnp.ndarray, dict, Any]:
        d = genomes - context["target"]
        f = _f(self.function, d)
        return -f, {"distance": jnp.sqrt(tree_sum(d**2, axis=-1)), "f": f}, None

    def initial_population(self, key: jax.Array, n: int) -> jnp.ndarray:
        return jax.random.uniform(key, (n, self.genes), jnp.float32, -1.0, 1.0)

    def decode(self, genome: np.ndarray) -> Any:
        return np.asarray(genome, np.float32)

    def resimulator(self, record_every: int) -> ToyResimulator:
        return ToyResimulator(self)

    @staticmethod
    def from_recipe(recipe: tuple) -> ToyResimulator:
        return ToyResimulator(ToyProblem(*recipe))

    def title(self) -> str:
        return f"toy {self.function}"

    def describe(self, settings: RunSettings) -> tuple[Any, str, str]:
        return None, "", settings.toml

    def code_digest(self) -> str:
        return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]


@functools.partial(jax.jit, static_argnames="function")
def _alone(context: Any, genome: jnp.ndarray, function: str) -> tuple:
    return ToyProblem(genome.shape[0], function).evaluate(context, genome[None])


class ToyResimulator:
    """One toy genome scored alone (its own one-genome program, as the biped's champion is)."""

    def __init__(self, problem: ToyProblem):
        self.problem = problem
        self.recipe = (problem.genes, problem.function, problem.target, problem.name)
        self.program = hashlib.sha256(repr(self.recipe).encode()).hexdigest()[:16]

    def prepare(self, genome: Any) -> Callable[[], Resim]:
        """What the run calls before its chunk compiles (the biped's traces here): the call returned runs it."""
        return lambda: self(genome)

    def __call__(self, genome: Any) -> Resim:
        g = jnp.asarray(genome, jnp.float32)
        fit, terms, _ = jax.device_get(_alone(self.problem.context(), g, self.problem.function))
        return Resim(float(fit[0]), {k: float(v[0]) for k, v in terms.items()}, None, None, self.program)


@dataclasses.dataclass(frozen=True)
class ToyExperiment:
    """A toy experiment file, resolved (what `experiment.load` returns for `problem = "toy"`)."""

    name: str
    seed: int
    generations: int
    population: int
    toy: ToyProblem
    ga: GAOptions
    log: LogOptions
    config: dict = dataclasses.field(compare=False)

    def toml(self) -> str:
        return to_toml(self.config)

    def fingerprint(self) -> str:
        cfg = {**self.config, "run": {**self.config["run"], "generations": 0}, "log": {}}
        return hashlib.sha256(to_toml(cfg).encode()).hexdigest()

    def settings(self) -> RunSettings:
        return RunSettings(self.name, self.seed, self.generations, self.population, self.ga, self.log,
                           self.fingerprint(), self.toml())  # fmt: skip

    def problem(self) -> ToyProblem:
        return self.toy


def _section(raw: dict, name: str) -> dict:
    given = raw.get(name, {})
    if not isinstance(given, dict):
        raise ConfigError(f"{name}: expected a table, got {type(given).__name__}")
    out = dict(DEFAULTS.get(name, {}))
    for k, v in given.items():
        if name in DEFAULTS and k not in out:
            raise ConfigError(f"{name}.{k}: unknown key; valid: {', '.join(out)}")
        want = out.get(k)
        if want is not None and not isinstance(v, type(want)) and not (isinstance(want, float) and isinstance(v, int)):
            raise ConfigError(f"{name}.{k}: expected {type(want).__name__}, got {type(v).__name__} {v!r}")
        out[k] = float(v) if isinstance(want, float) else v
    return out


def resolve(raw: dict, name: str = "toy") -> ToyExperiment:
    """A toy experiment from its raw TOML dict (every key checked, one-line errors naming it)."""
    unknown = sorted(set(raw) - {"problem", "run", "toy", "ga", "log"})
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown section of a toy experiment; valid: problem, run, toy, ga, log")
    run = _section({"run": {"name": name, **raw.get("run", {})}}, "run")
    toy, log = _section(raw, "toy"), _section(raw, "log")
    every = log["checkpoint_every"]
    for key, ok in (("run.generations", run["generations"] >= 1), ("run.population", run["population"] >= 2),
                    ("toy.genes", toy["genes"] >= 1), ("log.interval", log["interval"] >= 1),
                    ("log.checkpoint_every", every >= 0 and every % max(log["interval"], 1) == 0),
                    ("toy.target", math.isfinite(toy["target"]))):  # fmt: skip
        if not ok:
            raise ConfigError(f"{key}: out of range, got {dict(run, **toy, **log)[key.split('.')[1]]!r}")
    if toy["function"] not in FUNCTIONS:
        raise ConfigError(f"toy.function: {toy['function']!r}; valid: {', '.join(FUNCTIONS)}")
    given = raw.get("ga", {})
    unknown = sorted(set(given) - set(GAOptions.__dataclass_fields__)) if isinstance(given, dict) else []
    if unknown or not isinstance(given, dict):
        what = f"ga.{unknown[0]}: unknown key" if unknown else "ga: expected a table"
        raise ConfigError(f"{what}; valid: {', '.join(GAOptions.__dataclass_fields__)}")
    ga = GAOptions(**given)
    ga.check_population(run["population"])
    config = {"problem": "toy", "run": run, "toy": toy, "ga": GAOptions.recorded(dataclasses.asdict(ga)), "log": log}
    problem = ToyProblem(toy["genes"], toy["function"], toy["target"], run["name"])
    logs = LogOptions(log["interval"], log["checkpoint_every"], log["keep_checkpoints"], 1)
    return ToyExperiment(run["name"], run["seed"], run["generations"], run["population"], problem, ga, logs, config)
