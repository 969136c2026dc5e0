"""The campaign (mjx_biped.tools.campaign, docs/campaign.md) end to end on the CPU at a tiny scale: a
toy sweep (the run loop, sweep, SIGINT and checkpoint plumbing are the biped's: tests/test_run_loop.py)
stopped by its box, packed, resumed from the packed state to the same bits as an uninterrupted run."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from mjx_biped.problem.history import TIMING
from mjx_biped.tools.campaign import cli, pack

GENERATIONS = 10**7  # more than any box runs: the first piece always stops it mid-run
MORE = 30  # generations the second piece runs past where the first stopped
TOY = """
problem = "toy"
[run]
name = "toy"
seed = 0
generations = {generations}
population = 16
[toy]
genes = 3
function = "rastrigin"
[log]
interval = 1
checkpoint_every = 0
"""
FAKE = "import json, sys; json.dump({'figures': {'fake': {'value': 1.5, 'unit': 'x', 'target': 2, 'met': False}}}, open(sys.argv[1], 'w'))"  # noqa: E501
PLAN = """
[campaign]
name = "tiny"
jobs = 1
min_start_s = 1
grace_s = 10
pack_s = 5
figure_share = 0.5
state_budget_mib = 1
[[sweep]]
name = "toy"
file = "sweep.toml"
estimate_s = 30
state_mib = 0.01
[[figure]]
name = "fake"
argv = ["{python}", "-c", "FAKE", "{dir}/f.json"]
result = "f.json"
estimate_s = 1
[[figure]]
name = "too_long"
argv = ["{python}", "-c", "pass"]
result = "never.json"
estimate_s = 100000
""".replace("FAKE", FAKE.replace('"', '\\"'))


@pytest.fixture
def campaign(tmp_path: Path) -> Path:
    (tmp_path / "toy.toml").write_text(TOY.format(generations=GENERATIONS))
    (tmp_path / "sweep.toml").write_text('base = "toy.toml"\nseeds = [0, 1]\n')
    (tmp_path / "campaign.toml").write_text(PLAN)
    return tmp_path


def _piece(root: Path, box: float, out: str, *extra: str) -> int:
    return cli.main(["--plan", str(root / "campaign.toml"), "--state", str(root / "state"), "piece", str(box),
                     "--out", str(root / out), "--work", str(root / "work"), *extra])  # fmt: skip


def _history(path: Path) -> list[dict]:
    with open(path) as f:
        return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(f)]


def test_a_campaign_stops_at_its_box_packs_and_resumes_to_the_bits_of_an_uninterrupted_run(campaign, capsys):
    root = campaign
    # the sweep gets SIGINT at 32 - 10 - 5 = 17 s: room to start and run a generation on a loaded CPU (its
    # start takes 3-6 s here; 40 s made this the suite's longest test, near the 60 s bound). The
    # piece ignores SIGINT, as one started by `nohup ... &` does: its sweep must not inherit that (it ran on
    # to the kill, and every generation since its last checkpoint was lost)
    ignored = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        assert _piece(root, 32, "out1", "--fresh") == 0
    finally:
        signal.signal(signal.SIGINT, ignored)
    out1 = root / "out1"
    pack.check_limits(out1)
    assert sorted(p.name for p in out1.iterdir()) == ["figures.json", "piece.log", "progress.json", "progress.md",
                                                      "state"]  # fmt: skip
    rep = json.loads((out1 / "progress.json").read_text())
    toy = rep["sweeps"]["toy"]
    assert toy["status"] == "running" and 0 < toy["generations_done"] < GENERATIONS, toy  # stopped by the box
    assert rep["figures"]["fake"]["status"] == "measured" and rep["figures"]["too_long"]["status"] == "left"
    assert "toy" in rep["left"] and "too_long" in rep["left"] and rep["device_s_left"] > 0
    assert json.loads((out1 / "figures.json").read_text())["fake"]["result"]["figures"]["fake"]["value"] == 1.5
    assert "| fake | measured | 1.5 | 2 | False |" in (out1 / "progress.md").read_text()
    assert cli.main(["--state", str(root / "state"), "ingest", str(out1)]) == 0
    # the run continues to a total the second piece can finish whatever this machine's speed (a run's
    # generations are not in its fingerprint: a resume may change them)
    total = toy["generations_done"] + MORE
    (root / "toy.toml").write_text(TOY.format(generations=total))

    assert _piece(root, 240, "out2") == 0  # from the ingested state
    rep2 = json.loads((root / "out2" / "progress.json").read_text())
    assert rep2["sweeps"]["toy"]["status"] == "complete" and rep2["finished"] is False  # too_long is left
    first, second = rep2["pieces"]
    assert second["sweeps"]["toy"] == [toy["generations_done"], total] and second["figures"] == []
    assert cli.main(["--state", str(root / "state"), "ingest", str(root / "out2")]) == 0
    done = root / "unpacked"
    assert cli.main(["--state", str(root / "state"), "unpack", str(done)]) == 0
    assert not list(done.rglob("*.npz")), "a complete sweep's checkpoints are left out of the pack"

    ref = root / "reference"
    # the uninterrupted run in chunks of 1000 generations (a run's [log] shapes none of its bits): seconds,
    # where the piece's chunks of one took most of its box
    subprocess.run([sys.executable, "-m", "mjx_biped.cli.main", "sweep", str(root / "sweep.toml"), "--out", str(ref),
                    "--no-mcap", "--quiet", "--set", "log.interval=1000"], check=True)  # fmt: skip
    for m in ("m000", "m001"):
        summary = json.loads((done / "study" / "toy" / m / "summary.json").read_text())
        assert summary["resumed_from"] == toy["generations_done"]  # continued, not restarted
        assert _history(done / "study" / "toy" / m / "history.csv") == _history(ref / m / "history.csv")
        got, want = (json.loads((d / m / "champion.json").read_text()) for d in (done / "study" / "toy", ref))
        assert got["genome"] == want["genome"] and got["fitness"] == want["fitness"]


def test_missing_or_damaged_state_is_a_one_line_error(campaign, capsys):
    root = campaign
    assert _piece(root, 60, "out") == 2  # no state and no --fresh
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "manifest.json is missing" in err
    work = root / "w"
    (work / "study").mkdir(parents=True)
    (work / "study" / "x.bin").write_bytes(os.urandom(700_000))  # incompressible: 3 parts
    state = root / "state" / "state"
    m = pack.pack(work, state, part_bytes=300_000)
    assert len(m["parts"]) >= 2
    part = state / m["parts"][1]["name"]
    data = bytearray(part.read_bytes())
    data[10] ^= 1
    part.write_bytes(bytes(data))
    assert cli.main(["--state", str(root / "state"), "unpack", str(root / "u")]) == 2
    assert "damaged" in capsys.readouterr().err
    part.unlink()
    assert cli.main(["--state", str(root / "state"), "unpack", str(root / "u")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is missing" in err
    (state / "manifest.json").write_text("{not json")
    assert cli.main(["--state", str(root / "state"), "unpack", str(root / "u")]) == 2
    assert "not a readable manifest" in capsys.readouterr().err


def test_packing_respects_the_device_limits(tmp_path):
    work = tmp_path / "w"
    (work / "a" / "b").mkdir(parents=True)
    (work / "a" / "b" / "c.bin").write_bytes(b"x" * 1000)
    (work / "a" / "plot.png").write_bytes(b"png")  # plots are left out: regenerated
    m = pack.pack(work, tmp_path / "out" / "state")
    assert m["files"] == ["a/b/c.bin"] and len(m["parts"]) == 1
    assert pack.unpack(tmp_path / "out" / "state", tmp_path / "u") == ["a/b/c.bin"]
    pack.check_limits(tmp_path / "out")
    (work / "r.bin").write_bytes(os.urandom(50_000))  # incompressible: several parts of 20 kB
    with pytest.raises(pack.StateError, match="more than the 2"):
        pack.pack(work, tmp_path / "o2", max_parts=2, part_bytes=20_000)
    deep = tmp_path / "deep" / "a" / "b" / "c"
    deep.mkdir(parents=True)
    (deep / "f").write_text("x")
    with pytest.raises(pack.StateError, match="folders deep"):
        pack.check_limits(tmp_path / "deep")
    many = tmp_path / "many"
    many.mkdir()
    for i in range(9):
        (many / f"{i}").write_text("x")
    with pytest.raises(pack.StateError, match="9 files"):
        pack.check_limits(many)


def test_a_sweep_that_fails_is_reported_with_its_error_and_the_piece_exits_1(campaign):
    plan = campaign / "campaign.toml"
    plan.write_text(plan.read_text().replace('name = "tiny"', 'name = "tiny"\nsets = ["ga.elitism=100"]'))
    assert _piece(campaign, 40, "out", "--fresh") == 1
    rep = json.loads((campaign / "out" / "progress.json").read_text())
    assert rep["sweeps"]["toy"]["status"] == "error" and "ga.elitism" in rep["sweeps"]["toy"]["error"]
    assert "| toy | error (exited 2: error:" in (campaign / "out" / "progress.md").read_text()


def test_the_device_script_hands_its_plan_to_the_piece(campaign, tmp_path):
    """experiments/campaign.sh with PLAN: the piece reads that plan (its grace_s + pack_s, 15 s, refuse a
    1 s box), not plan.toml's (70 s). The script once put --plan after `piece`, which argparse refused, and
    the first device machine in five sessions ran nothing."""
    root = Path(__file__).resolve().parents[1]
    path = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])  # this python3 first
    env = {**os.environ, "PATH": path, "PLAN": str(campaign / "campaign.toml"), "OUT": str(tmp_path / "out")}
    r = subprocess.run(["bash", "experiments/campaign.sh", "1"], cwd=root, env=env, capture_output=True, text=True,
                       timeout=120)  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines()[-1] == "error: box 1 s: must exceed grace_s + pack_s (15 s)"
