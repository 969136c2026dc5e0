"""A registry of classes by name, filled by the modules of a package as they are imported
(genome encoders, fitness functions)."""

from __future__ import annotations

import importlib
from collections.abc import Callable

from mjx_biped.errors import ConfigError


class Registry:
    """`register(name)` decorates a class; `lookup(name)` finds it or lists the valid names."""

    def __init__(self, package: str, modules: tuple[str, ...], kind: str, key: str):
        self.package, self.modules, self.kind, self.key = package, modules, kind, key
        self.classes: dict[str, type] = {}

    def register(self, name: str) -> Callable[[type], type]:
        def deco(cls: type) -> type:
            self.classes[name] = cls
            cls.name = name
            return cls

        return deco

    def load_all(self) -> None:
        """Import every module of the package, which registers its classes."""
        for mod in self.modules:
            importlib.import_module(f"{self.package}.{mod}")

    def lookup(self, name: str) -> type:
        self.load_all()
        if name not in self.classes:
            valid = ", ".join(sorted(self.classes))
            raise ConfigError(f"{self.key}: unknown {self.kind} {name!r}; valid: {valid}")
        return self.classes[name]
