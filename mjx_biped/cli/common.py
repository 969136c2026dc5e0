"""Argument helpers shared by subcommands."""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from pathlib import Path

from mjx_biped.errors import ConfigError


def _number(name: str, strict: bool):
    """An argparse type: a finite number > 0 (strict) or >= 0, named in its error."""
    bound = "> 0" if strict else ">= 0"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: not a number: {text!r}") from None
        if not (v > 0 if strict else v >= 0) or v == float("inf"):
            raise argparse.ArgumentTypeError(f"{name}: must be a finite number {bound}, got {text}")
        return v

    return parse


def positive(name: str):
    return _number(name, strict=True)


def non_negative(name: str):
    return _number(name, strict=False)


def write_json_atomic(path: str | os.PathLike, obj) -> None:
    """Write JSON to `path` via a temp file + rename: never a half-written file."""
    path = Path(path)
    if path.parent and not path.parent.exists():
        raise ConfigError(f"--out: directory {str(path.parent)!r} does not exist")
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
