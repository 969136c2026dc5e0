"""The CLI's small edges: a long compile is announced before it starts; resume into a missing
folder says so; the end-of-run line says what ran in this process."""

import re

import numpy as np
import pytest
from test_run_loop import TOY

from mjx_biped.cli.main import main
from mjx_biped.tools import push_sweep


def test_stand_says_it_is_compiling_before_the_silent_part(monkeypatch, capsys):
    """`stand` prints nothing for a minute on a cold cache unless it says first that it compiles."""
    seen: dict = {}

    def fake_sweep(biped, ctrl, impulses, cfg, push_time, push_length):
        seen["before"] = capsys.readouterr()  # what the user had read when the compile began
        seed = {"impulse_Ns": 20.0, "survived": True, "settling_time_s": 0.3, "foot_slip_m": 0.0,
                "com_max_dev_m": 0.0, "peak_torque_Nm": {"ankle_l": 1.0}}  # fmt: skip
        return push_sweep.StandingReport(np.asarray(impulses), np.ones(len(impulses), bool), 2.0, None, seed)

    monkeypatch.setattr(push_sweep, "sweep", fake_sweep)
    assert main(["stand", "--controller", "pd", "--max-impulse", "2", "--duration", "2"]) == 0
    before = seen["before"]
    assert "compiling" in before.err and "3 pushed episodes of 2000 steps" in before.err
    assert before.out == ""  # stdout is the report alone
    assert "largest 1 ms push survived: 2 N s" in capsys.readouterr().out


@pytest.fixture(scope="module")
def toy_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("exp") / "toy.toml"
    p.write_text(TOY)  # 6 generations, checkpoints every 2
    return p


def test_resume_into_a_folder_that_never_existed_says_so(toy_file, tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["evolve", str(toy_file), "--out", str(out), "--resume", "--no-mcap"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--resume: {out} does not exist" in err
    assert f"start it with: mjx-biped evolve {toy_file} --no-mcap --out {out}" in err
    assert not out.exists()  # nothing created


def test_after_a_resume_the_last_line_says_what_ran_in_this_process(toy_file, tmp_path, capsys):
    out = tmp_path / "run"
    args = ["evolve", str(toy_file), "--out", str(out), "--no-mcap"]
    assert main([*args, "--set", "run.generations=2"]) == 0
    assert capsys.readouterr().out.splitlines()[-1].startswith("2 generations in ")
    assert main([*args, "--resume"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert re.match(r"resumed at generation 2: 4 generations \(2\.\.5\) in \d+s in this process \(compile ", last)
    assert "; the run: 6 generations in " in last and last.endswith(f"; wrote {out}")
    assert main([*args, "--resume"]) == 0
    assert "resumed at generation 6: nothing left to run; the run: 6 generations" in capsys.readouterr().out
