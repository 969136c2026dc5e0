"""Every committed result was made under the pinned setting (docs/reproducibility.md), so it replays
bit for bit on any x86-64 CPU with AVX2: each champion log records it, and so does each run folder."""

from __future__ import annotations

import json
import os
from pathlib import Path

import jax
import pytest
import suite_codegen

from mjx_biped import cpu_codegen, provenance
from mjx_biped.log import read_log

RESULTS = Path(__file__).parent.parent / "results"
# run folders made on a GPU before the setting was recorded (a GPU is needed to make them again)
BEFORE_THE_PIN = {"runs/stand_ga_pd_h100"}
PINNED = {"cpu_machine": "x86_64", "cpu_isa": "AVX2", "cpu_ynn_fusions": "off", "cpu_fusion_emitters": "on",
          "cpu_onednn_isa": "AVX2", "cpu_pin_effective": "yes"}  # fmt: skip


def _logs() -> list[Path]:
    return sorted(RESULTS.rglob("*.mcap"))


def _summaries() -> list[Path]:
    return sorted(p for p in RESULTS.rglob("summary.json") if str(p.parent.relative_to(RESULTS)) not in BEFORE_THE_PIN)


def test_there_are_committed_results():
    assert len(_logs()) >= 20 and len(_summaries()) >= 40


@pytest.mark.parametrize("path", _logs(), ids=lambda p: str(p.relative_to(RESULTS)))
def test_every_committed_log_records_the_pinned_setting(path):
    bits = provenance.recorded_bits(read_log(path).metadata)
    assert {k: bits.get(k) for k in PINNED} == PINNED
    assert set(bits) == set(provenance.BITS_KEYS) - set(provenance.GPU_KEYS)  # made on CPUs


def test_every_committed_run_folder_records_the_pinned_setting():
    for path in _summaries():
        bits = json.loads(path.read_text()).get("bits")
        assert bits, f"{path}: no bits"
        resim = provenance.with_defaults(bits["resim"])
        assert {k: resim.get(k) for k in PINNED} == PINNED, path
        assert (path.parent / "config.toml").read_text().startswith(provenance.CONFIG_HEADER), path


_SHIPPED_BITS = """
import json
import jax
from mjx_biped import provenance
print("RESULT " + json.dumps(provenance.bits(jax.devices("cpu")[0])))
"""


def test_the_setting_a_log_records_is_what_replay_here_compares_with():
    """On an x86-64 CPU with AVX2, under the logs' versions, nothing differs from what users run (a child
    process under the shipped code generation): replay is bit for bit. The suite's own setting
    (tests/suite_codegen.py) differs in the emitters alone, which replay here says."""
    if cpu_codegen.setting()["machine"] not in cpu_codegen.X86:
        pytest.skip("not x86-64")
    logged = provenance.recorded_bits(read_log(RESULTS / "study" / "eval" / "manual_pd" / "champions.mcap").metadata)
    here = provenance.bits(jax.devices("cpu")[0])
    versions = [k for k in provenance.BITS_PACKAGES if logged[k] != here[k]]
    if versions:
        pytest.skip(f"other versions here: {versions}")
    assert provenance.differences(logged, suite_codegen.run_shipped(_SHIPPED_BITS)) == []
    emitters = {"shipped": [], "classic": ["cpu_fusion_emitters: on -> off"]}[os.environ[suite_codegen.VARIABLE]]
    assert provenance.differences(logged, here) == emitters
