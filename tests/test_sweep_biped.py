"""A biped sweep: what the toy's (tests/test_sweep_run.py) cannot show. Its fitness weights and push
forces are traced (one program with the base), its episode and scenario count are not; two members
of one program log champions that replay bit for bit (CPU: 2 generations of 8 genomes, 0.3 s)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mjx_biped.cli.main import main
from mjx_biped.log import LOG_NAME
from mjx_biped.problem import experiment
from mjx_biped.run import loop as run_loop
from mjx_biped.sweep import spec
from mjx_biped.sweep.runner import SweepOptions, run_sweep

BASE = """
[run]
seed = 0
generations = 2
population = 8

[model]
motor_limit = inf  # the seed's unlimited motors, as experiments/stand_ga_pd.toml

[episode]
duration = 0.3

[disturbance]
scenarios = [[{ force = 20000.0, start = 0.1, length = 0.001 }]]

[genome]
encoder = "pd"
init = "random"

[fitness]
name = "standing"
"""

SWEEP = """
base = "base.toml"

[zip]
"fitness.weights.time" = [10.0, 5.0]
"disturbance.scenarios" = [
  [[{ force = 20000.0, start = 0.1, length = 0.001 }]],
  [[{ force = 15000.0, start = 0.1, length = 0.001 }]],
]
"""


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("biped_sweep")
    (folder / "base.toml").write_text(BASE)
    (folder / "sw.toml").write_text(SWEEP)
    return folder


@pytest.mark.parametrize(
    "override, same",
    [
        ("fitness.weights.time=3.0", True),
        ("disturbance.scenarios=[[{force=1000.0, start=0.2, length=0.01}]]", True),
        ("episode.duration=0.5", False),
        ("disturbance.scenarios=[[{force=1000.0}], [{force=2000.0}]]", False),  # 2 scenarios: another shape
        ("genome.encoder='lqr'", False),
    ],
)
def test_biped_program_key_static_and_traced(base, override, same):
    a, b = experiment.load(base / "base.toml"), experiment.load(base / "base.toml", [override])
    key = lambda e: run_loop.program_key(e.settings(), e.problem())  # noqa: E731
    assert (key(a) == key(b)) is same
    program = lambda e: run_loop.generations_for(e.settings(), e.problem())  # noqa: E731
    assert (program(a) is program(b)) is same


def test_each_member_logs_champions_that_replay(base, capsys):
    sweep = spec.load(base / "sw.toml", out=base / "out")
    result = run_sweep(sweep, SweepOptions(mcap=True))
    assert result.groups == [["m000", "m001"]]  # a weight and a push force apart: one program
    for m in sweep.members:
        assert (sweep.out / m.name / LOG_NAME).is_file()
        assert main(["replay", str(sweep.out / m.name)]) == 0, capsys.readouterr().out
        assert "compared bit for bit" in capsys.readouterr().out
