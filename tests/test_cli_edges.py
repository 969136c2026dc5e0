"""The CLI's small edges: a long compile is announced before it starts; resume into a missing
folder says so; the end-of-run line says what ran in this process."""

import numpy as np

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
