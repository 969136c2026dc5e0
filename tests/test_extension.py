"""Extension is adding a file: docs/architecture.md's worked encoder, written as a module beside the
shipped ones, is found by name and evolves; so are the registered GA operators and fitnesses."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fitness.base as fitness_registry
import genomes
import genomes.base as genome_registry
from mjx_biped.ga import operators

DOC = Path(__file__).parent.parent / "docs" / "architecture.md"


@pytest.fixture
def worked_example(tmp_path, monkeypatch):
    """The doc's encoder as a file of the `genomes` package (a folder on its search path)."""
    code = re.search(r"```python\n# genomes/(\w+)\.py\n(.*?)```", DOC.read_text(), re.S)
    name, text = code.group(1), code.group(2)
    (tmp_path / f"{name}.py").write_text(text)
    monkeypatch.setattr(genomes, "__path__", [*genomes.__path__, str(tmp_path)])
    monkeypatch.setattr(genome_registry._REGISTRY, "_loaded", False)
    yield name
    genome_registry.REGISTRY.pop("ankle_only_pd", None)
    sys.modules.pop(f"genomes.{name}", None)
    genome_registry._REGISTRY._loaded = False


def test_the_docs_worked_encoder_is_found_by_name_and_decodes(worked_example):
    enc = genome_registry.get("ankle_only_pd")
    assert enc.size == 2 and enc.gene_names == ("kp_ankle", "kd_ankle")
    genomes_ = jnp.asarray([[1500.0, 80.0], [200.0, 5.0]])
    ctrls = jax.vmap(enc.decode)(genomes_)
    assert ctrls.K.shape == (2, 1, 6, 12)
    np.testing.assert_allclose(enc.encode(jax.tree_util.tree_map(lambda a: a[0], ctrls)), [1500.0, 80.0])
    assert "pd" in genome_registry.REGISTRY  # the shipped ones are found beside it


def test_every_shipped_file_registers_what_it_names():
    genome_registry._REGISTRY.load_all()
    fitness_registry._REGISTRY.load_all()
    assert {"pd", "lqr", "staged_linear", "staged_pd", "trajectory_pd", "gait"} <= set(genome_registry.REGISTRY)
    assert {"standing", "standing_torque", "walking", "walking_cost", "walking_speed"} <= set(fitness_registry.REGISTRY)
    assert [n for n, c in fitness_registry.REGISTRY.items() if c.needs_push] == ["standing", "standing_torque"]
    assert set(operators.selections()) == {"tournament", "truncation"}
    assert set(operators.crossovers()) == {"uniform", "blx", "none"}
    assert set(operators.mutations()) == {"gaussian", "cauchy"}
