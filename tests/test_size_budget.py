"""The device machine receives the tracked tree plus the slim wheels, 64 MiB in all (issue 22): they
must stay under 60 MiB with room for the campaign's packed state (experiments/campaign/plan.toml's
state_budget_mib, docs/campaign.md). The wheels are .whl_slim where it exists, else the sizes
experiments/slim_wheels.sh recorded in experiments/wheels_slim.json."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

from mjx_biped.tools.campaign import plan

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 60 * 2**20


def _tracked() -> dict[str, int]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    names = [n for n in out.decode().split("\0") if n]
    return {n: (ROOT / n).stat().st_size for n in names if (ROOT / n).is_file()}


def _wheels() -> int:
    here = ROOT / ".whl_slim"
    if here.is_dir() and any(here.glob("*.whl")):
        return sum(p.stat().st_size for p in here.glob("*.whl"))
    manifest = json.loads((ROOT / "experiments" / "wheels_slim.json").read_text())
    assert manifest["total"] == sum(manifest["files"].values())
    return manifest["total"]


def test_the_tree_the_wheels_and_the_campaign_state_fit_the_device():
    tracked, wheels = sum(_tracked().values()), _wheels()
    budget = plan.load(ROOT / "experiments" / "campaign" / "plan.toml").state_budget_mib * 2**20
    total = tracked + wheels + budget
    assert total <= LIMIT, (
        f"tracked {tracked / 2**20:.2f} MiB + wheels {wheels / 2**20:.2f} MiB + campaign state budget "
        f"{budget / 2**20:.2f} MiB = {total / 2**20:.2f} MiB > 60 MiB: slim results/ (docs/campaign.md)"
    )


def test_the_recorded_wheels_are_the_slim_ones():
    manifest = json.loads((ROOT / "experiments" / "wheels_slim.json").read_text())
    assert any(n.startswith("mujoco-") for n in manifest["files"]) and 15 * 2**20 < manifest["total"] < 40 * 2**20
    here = ROOT / ".whl_slim"
    if here.is_dir() and any(here.glob("*.whl")):  # where they exist, the record must be theirs
        assert {p.name: p.stat().st_size for p in sorted(here.glob("*.whl"))} == manifest["files"], (
            "experiments/wheels_slim.json is stale: run experiments/slim_wheels.sh"
        )


def test_the_committed_campaign_state_is_a_few_mib():
    state = sum(s for n, s in _tracked().items() if n.startswith("results/campaign/"))
    assert state <= 4 * 2**20
