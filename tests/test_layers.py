"""The import-linter contracts in pyproject.toml: they cover every module, and `lint-imports` keeps them."""

from __future__ import annotations

import os
import pkgutil
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
GA_MAY_IMPORT = {"ga", "errors", "struct"}  # the GA library and what it may import


def contracts() -> dict[str, dict]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return {c["id"]: c for c in config["contracts"]}


def modules() -> set[str]:
    """mjx_biped's top-level modules and packages (the layers' folders), found on disk."""
    return {m.name for m in pkgutil.iter_modules([str(ROOT / "mjx_biped")])}


def _placed() -> list[set[str]]:
    """The layers contract's layers, top first, each as the set of names it holds."""
    return [{n.strip() for n in re.split(r"[|:]", layer)} for layer in contracts()["layers"]["layers"]]


def test_layers_contract_places_every_package_and_module():
    """The folders are the layers: a new module inside one needs no edit here, a new folder or
    top-level module does."""
    placed = set().union(*_placed())
    missing = sorted({f"mjx_biped.{m}" for m in modules()} - placed)
    assert not missing, f"put in a layer of the layers contract in pyproject.toml: {missing}"
    assert len(contracts()["layers"]["layers"]) <= 12


def test_the_ga_may_import_only_errors_and_struct():
    """Everything above the GA is forbidden to it by the layers; of what lies below, only these."""
    layers = _placed()
    below = set().union(*layers[[i for i, layer in enumerate(layers) if "mjx_biped.ga" in layer][0] + 1 :])
    forbidden = set(contracts()["ga-generic"]["forbidden_modules"])
    allowed = {f"mjx_biped.{m}" for m in GA_MAY_IMPORT - {"ga"}}
    assert below - forbidden == allowed, f"ga-generic must forbid {sorted(below - forbidden - allowed)}"


def test_lint_imports_keeps_every_contract():
    beside = Path(sys.executable).with_name("lint-imports")
    exe = str(beside) if beside.is_file() else shutil.which("lint-imports")
    if exe is None:
        pytest.skip("lint-imports is not installed (pip install -e '.[test]' installs import-linter)")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    run = subprocess.run([exe, "--no-cache"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
