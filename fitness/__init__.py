"""Fitness functions: named terms times weights, one fitness per file, by name."""

from fitness.base import REGISTRY, Fitness, _load_all, get, register

__all__ = ["REGISTRY", "Fitness", "get", "register"]

_load_all()  # fill the registry: every fitness module registers itself
