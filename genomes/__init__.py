"""Genome encoders: flat float vectors <-> controllers, one encoder per file, by name."""

from genomes.base import REGISTRY, Encoder, _load_all, get, register

__all__ = ["REGISTRY", "Encoder", "get", "register"]

_load_all()  # fill the registry: every encoder module registers itself
