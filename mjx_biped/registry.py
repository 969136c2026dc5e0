"""A registry of classes by name, filled by the modules of a package as they are imported
(genome encoders, fitness functions): every module of the package is imported the first time a
name is looked up, so adding an encoder or a fitness is adding a file (docs/architecture.md)."""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable

from mjx_biped.errors import ConfigError


class Registry:
    """`register(name)` decorates a class; `lookup(name)` finds it or lists the valid names."""

    def __init__(self, package: str, kind: str, key: str, skip: tuple[str, ...] = ("base",)):
        self.package, self.kind, self.key, self.skip = package, kind, key, skip
        self.classes: dict[str, type] = {}
        self._loaded = False

    def register(self, name: str) -> Callable[[type], type]:
        def deco(cls: type) -> type:
            self.classes[name] = cls
            cls.name = name
            return cls

        return deco

    def modules(self) -> list[str]:
        """The package's modules (not `skip`, not private), found on disk."""
        pkg = importlib.import_module(self.package)
        return sorted(m.name for m in pkgutil.iter_modules(pkg.__path__)
                      if m.name not in self.skip and not m.name.startswith("_"))  # fmt: skip

    def load_all(self) -> None:
        """Import every module of the package (once), which registers its classes."""
        if not self._loaded:
            for mod in self.modules():
                importlib.import_module(f"{self.package}.{mod}")
            self._loaded = True

    def lookup(self, name: str) -> type:
        self.load_all()
        if name not in self.classes:
            valid = ", ".join(sorted(self.classes))
            raise ConfigError(f"{self.key}: unknown {self.kind} {name!r}; valid: {valid}")
        return self.classes[name]
