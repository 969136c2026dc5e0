"""The fitness contract and the registry of fitness functions by name.

A fitness is a weighted sum of named terms, each a function of an episode's `Metrics`
(higher is better). Every term is reported, so a run's history shows what drove it.
A diverged episode or a non-finite total is the worst fitness, -inf.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping

import jax.numpy as jnp

from mjx_biped.errors import ConfigError
from mjx_biped.registry import Registry
from mjx_biped.sim.episode import EpisodeConfig, Metrics

WORST = -jnp.inf
_REGISTRY = Registry("fitness", "fitness", "fitness.name")  # every module of the package but this one
REGISTRY = _REGISTRY.classes  # name -> class, filled as the modules are imported
register = _REGISTRY.register
_load_all = _REGISTRY.load_all


def get(name: str, weights: Mapping[str, float] | None = None) -> Fitness:
    """The fitness `name` with weights overriding its defaults (unknown term: error)."""
    return _REGISTRY.lookup(name)(weights or {})


class Fitness(abc.ABC):
    """sum_i weight_i * term_i(metrics); terms and default weights are per subclass."""

    name: str = ""
    default_weights: Mapping[str, float] = {}
    # a fitness that only measures departures from standing still: the biped starts at rest at its
    # standing equilibrium, so with nothing pushing it every controller that holds it scores alike
    needs_push: bool = False

    def __init__(self, weights: Mapping[str, float]):
        unknown = set(weights) - set(self.default_weights)
        if unknown:
            raise ConfigError(
                f"fitness.weights: unknown term(s) {sorted(unknown)} for {self.name!r}; "
                f"valid: {', '.join(self.default_weights)}"
            )
        self.weights = {**self.default_weights, **{k: float(v) for k, v in weights.items()}}

    @abc.abstractmethod
    def terms(self, m: Metrics, cfg: EpisodeConfig) -> dict[str, jnp.ndarray]:
        """Each named term (unweighted) of a (batch of) episode(s)."""

    def __call__(self, m: Metrics, cfg: EpisodeConfig) -> tuple[jnp.ndarray, dict[str, jnp.ndarray]]:
        """(total, terms): total = sum of weight x term; a diverged episode or a non-finite
        total is the worst, -inf (a genome that blows up in its first step has tiny, finite
        integrals and would otherwise outscore controllers that stand a while and fall)."""
        terms = self.terms(m, cfg)
        total = sum(self.weights[k] * v for k, v in terms.items())
        return jnp.where(jnp.isfinite(total) & ~m.diverged, total, WORST), terms
