"""Genome encoders: flat float vectors <-> controllers, one encoder per file, by name."""

from genomes.base import REGISTRY, Encoder, get, register

__all__ = ["REGISTRY", "Encoder", "get", "register"]
