"""Fitness functions: named terms times weights, one fitness per file, by name."""

from fitness.base import REGISTRY, Fitness, get, register

__all__ = ["REGISTRY", "Fitness", "get", "register"]
