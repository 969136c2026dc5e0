"""Argument helpers shared by subcommands."""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

from mjx_biped.errors import ConfigError

# mjx_biped.log.LOG_NAME, for --help texts (the log package imports JAX; tests/test_cli_help.py checks they agree)
LOG_NAME = "champions.mcap"


def _number(name: str, strict: bool):
    """An argparse type: a finite number > 0 (strict) or >= 0, named in its error."""
    bound = "> 0" if strict else ">= 0"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not (v > 0 if strict else v >= 0) or v == float("inf"):  # argparse names the option
            raise argparse.ArgumentTypeError(f"must be a finite number {bound}, got {text}")
        return v

    return parse


def positive(name: str):
    return _number(name, strict=True)


def non_negative(name: str):
    return _number(name, strict=False)


def out_folder(path: str | os.PathLike, flag: str = "--out") -> Path:
    """Create the folder `path` (and its parents) as `evolve` creates its run folder; returns it.
    Call it before the long work, so that a path through a file fails at once."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise ConfigError(f"{flag}: {str(path)!r} is not a directory (a file is in the way)") from None
    except PermissionError:
        raise ConfigError(f"{flag}: cannot create directory {str(path)!r} (permission denied)") from None
    return path


def write_json_atomic(path: str | os.PathLike, obj) -> None:
    """Write JSON to `path` via a temp file + rename (its folder created): never a half-written file."""
    path = Path(path)
    out_folder(path.parent)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
