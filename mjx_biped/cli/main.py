"""Entry point of `mjx-biped`. Every module in this package that defines `add_parser` and
`run` is a subcommand named after the module (registry by discovery)."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

import mjx_biped.cli as cli_pkg
from mjx_biped.errors import BipedError


def commands() -> dict[str, object]:
    """Subcommand modules by name."""
    found = {}
    for info in pkgutil.iter_modules(cli_pkg.__path__):
        if info.name in ("main", "common") or info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"mjx_biped.cli.{info.name}")
        if hasattr(mod, "add_parser") and hasattr(mod, "run"):
            found[info.name] = mod
    return dict(sorted(found.items()))


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mjx-biped", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, mod in commands().items():
        sp = mod.add_parser(sub, name)
        sp.set_defaults(_run=mod.run)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except BipedError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except FileNotFoundError as e:
        print(f"error: file not found: {e.filename}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
