"""Entry point of `mjx-biped`. Every module in this package that defines `add_parser` and
`run` is a subcommand named after the module (registry by discovery)."""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

import mjx_biped.cli as cli_pkg
from mjx_biped.errors import BipedError
from mjx_biped.run import compile_cache

BROKEN_PIPE = 141  # 128 + SIGPIPE: what a C tool's exit status is when its reader goes away


class HelpFormatter(argparse.HelpFormatter):
    """Appends an option's default to its help unless the help already names it, or the default
    is None/False (an unset option or a flag: Python's `None` is no help)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if "default" in text or not _has_default(action):
            return text
        return f"{text} {_default_text(action)}".strip()


def _default_text(action: argparse.Action) -> str:
    """`(default 1000)`, `(default 1000 4096)`: as typed on a command line, %-escaped for argparse."""
    d = action.default
    shown = (" ".join(_show(v) for v in d) or "none") if isinstance(d, (list, tuple)) else _show(d)
    return f"(default {shown})".replace("%", "%%")


def _has_default(action: argparse.Action) -> bool:
    """Whether --help should show the action's default (not for None, flags, --help)."""
    d = action.default
    return not (d is None or d is False or d is argparse.SUPPRESS or action.required)


def _show(v: object) -> str:
    """A default as a user types it: 1000 not 1000.0."""
    return f"{v:g}" if isinstance(v, float) else str(v)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (`mjx-biped stand: error: ...`, exit 2) and defaults in --help;
    subcommand parsers are of this class too (add_subparsers uses the parent's class)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    subcommands: dict[str, argparse.ArgumentParser] = {}  # set by `parser()`

    def add_argument(self, *args, **kwargs) -> argparse.Action:
        action = super().add_argument(*args, **kwargs)
        if not action.help and action.option_strings and _has_default(action):
            action.help = _default_text(action)  # argparse shows nothing for an option without help
        return action

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")

    def parse_args(self, args=None, namespace=None):
        """As argparse's, but a subcommand's stray argument is that subcommand's error (its prog)."""
        ns, extra = self.parse_known_args(args, namespace)
        if extra:
            self.subcommands.get(getattr(ns, "command", None), self).error(f"unrecognized arguments: {' '.join(extra)}")
        return ns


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


def parser() -> Parser:
    """The parser of every subcommand; each has a description (its module's first line if none)."""
    p = Parser(prog="mjx-biped", description="Evolve controllers for the seed's planar biped in MuJoCo MJX: "
               "GPU/JAX genetic algorithms, batched episodes, MCAP champion logs and replay. "
               "`mjx-biped COMMAND --help` for each command.")  # fmt: skip
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p.subcommands = {}
    for name, mod in commands().items():
        sp = p.subcommands[name] = mod.add_parser(sub, name)
        if not sp.description:
            sp.description = (mod.__doc__ or name).strip().split("\n")[0]
        sp.set_defaults(_run=mod.run)
    return p


def _quiet_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so that the exit's flush raises nothing."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (a test's stdout)
        pass


def main(argv: list[str] | None = None) -> int:
    """Run one subcommand; exit status 0 ok, 2 bad input, 141 stdout closed by its reader."""
    compile_cache.configure()
    try:
        try:
            args = parser().parse_args(argv)
        except SystemExit:  # --help, or an argument error: its output may meet a closed pipe too
            sys.stdout.flush()
            raise
        try:
            code = int(args._run(args) or 0)
        except BipedError as e:
            print(f"error: {e}", file=sys.stderr)
            code = 2
        except FileNotFoundError as e:
            print(f"error: file not found: {e.filename}", file=sys.stderr)
            code = 2
        sys.stdout.flush()  # here, not at exit, where a broken pipe would print a traceback
        return code
    except BrokenPipeError:
        _quiet_stdout()
        return BROKEN_PIPE


if __name__ == "__main__":
    sys.exit(main())
