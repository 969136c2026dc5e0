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
    """mjx_biped's modules and subpackages (one level), found on disk."""
    return {m.name for m in pkgutil.iter_modules([str(ROOT / "mjx_biped")])}


def test_ga_forbidden_contract_lists_every_other_module():
    forbidden = set(contracts()["ga-generic"]["forbidden_modules"])
    expected = {"genomes", "fitness"} | {f"mjx_biped.{m}" for m in modules() - GA_MAY_IMPORT}
    missing = sorted(expected - forbidden)
    assert not missing, f"add to the ga-generic contract's forbidden_modules in pyproject.toml: {missing}"
    extra = sorted(forbidden - expected)
    assert not extra, f"ga-generic forbids what ga may import, or modules that do not exist: {extra}"


def test_layers_contract_places_every_module():
    layers = contracts()["layers"]["layers"]
    placed = {name.strip() for layer in layers for name in re.split(r"[|:]", layer)}
    missing = sorted({f"mjx_biped.{m}" for m in modules()} - placed)
    assert not missing, f"put in a layer of the layers contract in pyproject.toml: {missing}"


def test_lint_imports_keeps_every_contract():
    beside = Path(sys.executable).with_name("lint-imports")
    exe = str(beside) if beside.is_file() else shutil.which("lint-imports")
    if exe is None:
        pytest.skip("lint-imports is not installed (pip install -e '.[test]' installs import-linter)")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    run = subprocess.run([exe, "--no-cache"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
