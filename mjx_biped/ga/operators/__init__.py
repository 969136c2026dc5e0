"""The GA's operators by name: parent selections, crossovers and mutations, a file each in this package.

A module here registers its operator with `@selection("name")`, `@crossover("name")` or `@mutation("name")`; every
module of the package is imported the first time the names are asked for, so adding an operator
is adding a file (docs/architecture.md). Signatures:

- selection: `f(key, fitness (N,), n, structure) -> (n,) parent indices` (higher fitness is better);
- crossover: `f(key, a, b, sa, sb, params) -> (children, their step multipliers)` for (M, G) parents
  `a`, `b` and their multipliers; `GA.ask` applies it to a `crossover_rate` share of the children;
- mutation: `f(key, x, sigma, scale, params) -> x'` for (M, G) children `x`, their step multipliers
  `sigma` and the per-gene scales `scale` (G,); genes go back within bounds after it.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable

_SELECTIONS: dict[str, Callable] = {}
_CROSSOVERS: dict[str, Callable] = {}
_MUTATIONS: dict[str, Callable] = {}
_loaded = False


def _registrar(table: dict[str, Callable]) -> Callable[[str], Callable[[Callable], Callable]]:
    def named(name: str) -> Callable[[Callable], Callable]:
        def register(fn: Callable) -> Callable:
            table[name] = fn
            return fn

        return register

    return named


selection = _registrar(_SELECTIONS)  # @selection("name")
crossover = _registrar(_CROSSOVERS)  # @crossover("name")
mutation = _registrar(_MUTATIONS)  # @mutation("name")


def _load() -> None:
    global _loaded
    if not _loaded:
        _loaded = True
        for m in pkgutil.iter_modules(__path__):
            if not m.name.startswith("_"):
                importlib.import_module(f"{__name__}.{m.name}")


def selections() -> dict[str, Callable]:
    """Every registered selection, by name."""
    _load()
    return _SELECTIONS


def crossovers() -> dict[str, Callable]:
    """Every registered crossover, by name ("none" copies parent a)."""
    _load()
    return _CROSSOVERS


def mutations() -> dict[str, Callable]:
    """Every registered mutation, by name."""
    _load()
    return _MUTATIONS
