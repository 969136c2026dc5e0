"""A biped sweep: what the toy's (tests/test_sweep_run.py) cannot show. Its fitness weights and push
forces are traced (one program with the base), its episode and scenario count are not; two members
of one program log champions that replay bit for bit (CPU: 2 generations of tests/data/e2e_stand.toml, the
MJX end-to-end tests' experiment, and the same with another weight and push force)."""

from __future__ import annotations

from pathlib import Path

import e2e_configs
import jax
import pytest

from mjx_biped.cli.main import main
from mjx_biped.log import LOG_NAME
from mjx_biped.run import loop as run_loop
from mjx_biped.sweep import spec
from mjx_biped.sweep.runner import SweepOptions, run_sweep

# m000 is data/e2e_stand.toml itself (2 generations), m001 weights time 5 (e2e_configs.TIME_5): their champions'
# re-simulations are the other end-to-end tests' programs (tests/test_log.py's for m001)
SWEEP = f"""
base = "{e2e_configs.STAND}"

[set]
"run.generations" = 2

[zip]
"fitness.weights.time" = [10.0, 5.0]
"disturbance.scenarios" = [
  [[{{ force = 20000.0, start = 0.1, length = 0.001 }}], [{{ force = -20000.0, start = 0.1, length = 0.001 }}]],
  [[{{ force = 15000.0, start = 0.1, length = 0.001 }}], [{{ force = -15000.0, start = 0.1, length = 0.001 }}]],
]
"""


@pytest.fixture(autouse=True, scope="module")
def _keep_compiled_programs():
    """The sweep runner frees every compiled program after its group (tests/test_sweep_run.py says why);
    here the replays after it find the members' re-simulations compiled. conftest frees them after the
    module."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(run_loop, "clear_programs", lambda: None)
        mp.setattr(jax, "clear_caches", lambda: None)
        yield


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("biped_sweep")
    (folder / "sw.toml").write_text(SWEEP)
    return folder


@pytest.mark.parametrize(
    "override, same",
    [
        ("fitness.weights.time=3.0", True),
        ("disturbance.scenarios=[[{force=1000.0, start=0.2, length=0.01}], [{force=-5.0}]]", True),
        ("episode.duration=0.5", False),
        ("disturbance.scenarios=[[{force=1000.0}]]", False),  # 1 scenario, not 2: another shape
        ("genome.encoder='lqr'", False),
    ],
)
def test_biped_program_key_static_and_traced(override, same):
    a, b = e2e_configs.stand(), e2e_configs.stand(override)
    key = lambda e: run_loop.program_key(e.settings(), e.problem())  # noqa: E731
    assert (key(a) == key(b)) is same
    program = lambda e: run_loop.generations_for(e.settings(), e.problem())  # noqa: E731
    assert (program(a) is program(b)) is same


def test_each_member_logs_champions_that_replay(base, capsys):
    sweep = spec.load(base / "sw.toml", out=base / "out")
    m000, m001 = (m.experiment for m in sweep.members)
    e2e, e2e_5 = e2e_configs.stand(), e2e_configs.stand(e2e_configs.TIME_5)  # their re-simulations: other tests'
    assert m000.problem().program_key() == e2e.problem().program_key()
    assert (m000.objective, m001.objective) == (e2e.objective, e2e_5.objective)
    for exp, program in ((m000, "stand"), (m001, "time_5")):  # each re-simulation compiled (or loaded) alone
        with e2e_configs.compiling(program):
            e2e_configs.fresh_thread(e2e_configs.warm_resimulation, exp)
    result = e2e_configs.fresh_thread(run_sweep, sweep, SweepOptions(mcap=True))
    assert result.groups == [["m000", "m001"]]  # a weight and a push force apart: one program
    for m in sweep.members:
        assert (sweep.out / m.name / LOG_NAME).is_file()
        assert main(["replay", str(sweep.out / m.name)]) == 0, capsys.readouterr().out
        assert "compared bit for bit" in capsys.readouterr().out
