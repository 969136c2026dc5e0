"""Replay from the log alone: bit-identical on MJX (CPU), within tolerance on native MuJoCo."""

import dataclasses
import shutil
from pathlib import Path

import jax
import numpy as np
import pytest
from mcap.reader import make_reader
from test_log import GAINS, shared_log, write_log

from mjx_biped import provenance
from mjx_biped.cli.main import main
from mjx_biped.errors import LogError
from mjx_biped.log import ChampionLogger, annotate, layout, read_log
from mjx_biped.problem import spec_io
from mjx_biped.sim import controllers as ctl
from mjx_biped.tools import native_compare, replay, replay_summary


@pytest.fixture(scope="module")
def log():
    return read_log(shared_log())


def test_mjx_replay_is_bit_identical(log):
    for g in (None, 0):
        r = replay.replay(log, g, "mjx")
        assert r.exact and r.ok, r.checks
        assert [c.name for c in r.checks] == ["fitness", "terms", "metrics", "gait", "trajectory", "GA score"]
        assert r.fitness == log.get(r.generation).summary["fitness"]
    assert r.generation == 0 and replay.replay(log).generation == 2  # default: the last complete one


def test_a_log_records_what_decides_its_bits(log):
    """The re-simulations' device, XLA:CPU's setting and versions, as `provenance.bits` gives them here."""
    assert provenance.recorded_bits(log.metadata) == provenance.bits(jax.devices("cpu")[0])
    assert replay.setting_differences(log, jax.devices("cpu")[0]) == []


def _other_setting(log, **changed):
    meta = {**log.metadata, **{provenance.BITS_PREFIX + k: v for k, v in changed.items()}}
    return dataclasses.replace(log, metadata=meta)


def test_under_another_setting_replay_compares_within_tolerance_and_says_why(log, capsys):
    other = _other_setting(log, cpu_isa="AVX512", jax="0.10.1")
    r = replay.replay(other, 1)
    assert not r.exact and r.ok, [c for c in r.checks if not c.ok]
    now = provenance.bits(jax.devices("cpu")[0])
    assert r.why == [f"cpu_isa: AVX512 -> {now['cpu_isa']}", f"jax: 0.10.1 -> {now['jax']}"]
    assert [c.name for c in r.checks][:2] == ["fitness", "outcomes"]
    lines = replay_summary.summary_lines(other, r)
    assert any(ln.startswith("  compared within tolerance, not bit for bit: cpu_isa: AVX512 -> ") for ln in lines)
    same = replay_summary.summary_lines(log, replay.replay(log, 1))
    assert any(ln.startswith("  compared bit for bit: replayed under the log's own setting (cpu") for ln in same)
    # a log written before the setting was recorded: within tolerance, with that reason
    bare = dataclasses.replace(log, metadata={k: v for k, v in log.metadata.items() if not k.startswith("bits.")})
    r = replay.replay(bare, 1)
    assert not r.exact and r.ok and "records no bit-deciding setting" in r.why[0]


def test_under_another_setting_a_different_outcome_still_fails(log):
    """Within tolerance is not 'anything goes': a scenario that stood in the log must stand, and take
    the same steps."""
    g = log.get(1)
    metrics = {**g.summary["metrics"], "steps": [int(v) + 1 for v in g.summary["metrics"]["steps"]]}
    tampered = dataclasses.replace(g, summary={**g.summary, "metrics": metrics})
    other = _other_setting(dataclasses.replace(log, generations={**log.generations, 1: tampered}), cpu_isa="AVX512")
    r = replay.replay(other, 1)
    assert [c.name for c in r.checks if not c.ok] == [
        "outcomes"
    ] and "s0: stands, 1 steps logged, stands, 0 steps replayed" in (r.checks[1].detail)
    metrics = {**g.summary["metrics"], "alive": [False] + list(g.summary["metrics"]["alive"][1:]),
               "fall_time": [0.05] + list(g.summary["metrics"]["fall_time"][1:])}  # fmt: skip
    tampered = dataclasses.replace(g, summary={**g.summary, "metrics": metrics})
    other = _other_setting(dataclasses.replace(log, generations={**log.generations, 1: tampered}), cpu_isa="AVX512")
    failed = [c for c in replay.replay(other, 1).checks if not c.ok]
    assert "outcomes" in [c.name for c in failed] and "s0: falls at 0.050 s, 0 steps logged, stands" in failed[0].detail


def test_replay_check_fails_when_the_log_disagrees(log):
    """The check can fail: a tampered summary, and a tampered controller."""
    g = log.get(1)
    wrong_fit = dataclasses.replace(g, summary={**g.summary, "fitness": g.summary["fitness"] + 1e-6})
    tampered = dataclasses.replace(log, generations={**log.generations, 1: wrong_fit})
    r = replay.replay(tampered, 1)
    assert not r.ok and [c.name for c in r.checks if not c.ok] == ["fitness"]
    # the gait metrics are checked too: one logged value off by one float32 ulp
    gait = {**g.summary["gait"]}
    gait["speed"] = [float(np.nextafter(np.float32(gait["speed"][0]), np.float32(1))), *gait["speed"][1:]]
    wrong_gait = dataclasses.replace(g, summary={**g.summary, "gait": gait})
    r = replay.replay(dataclasses.replace(log, generations={**log.generations, 1: wrong_gait}), 1)
    assert [c.name for c in r.checks if not c.ok] == ["gait"] and "speed" in r.checks[3].detail
    kp, kd = GAINS[1]
    other = spec_io.jsonable(spec_io.controller_to_dict(ctl.pd(kp, [kd[0] + 1.0] + kd[1:])))
    wrong_ctrl = dataclasses.replace(g, champion={**g.champion, "controller": other})
    tampered = dataclasses.replace(log, generations={**log.generations, 1: wrong_ctrl})
    failed = {c.name for c in replay.replay(tampered, 1).checks if not c.ok}
    assert {"trajectory", "metrics"} <= failed


def test_replay_says_when_the_code_changed(log):
    assert replay.version_notes(log) == []
    other = dataclasses.replace(log, metadata={**log.metadata, "code_sha256": "0" * 16, "numpy": "0.1"})
    notes = replay.version_notes(other)
    assert any("numpy 0.1" in n for n in notes) and any("code changed" in n for n in notes)


def test_native_replay_is_within_tolerance(log):
    r = replay.replay(log, 1, "native")
    assert not r.exact and r.ok, r.checks
    worst = max(np.abs(a["qpos"] - b["qpos"]).max() for a, b in zip(r.trajectories, log.trajectories(1), strict=True))
    # float32 MJX vs float64 native: close, but not the same program
    assert 0 < worst < native_compare.NATIVE_TOLERANCE["qpos"]
    assert [s["alive"] for s in r.scenarios] == [True] * 4  # 2 pushes x 2 starts


def test_native_window_ends_at_a_fall_or_a_contact_divergence():
    frames = 6
    a = {"alive": np.ones(frames, bool), "contacts": np.ones((frames, 2), bool)}
    b = {"alive": np.ones(frames, bool), "contacts": np.ones((frames, 2), bool)}
    b["contacts"][0] = False  # frame 0: MJX records contacts before the first step
    assert native_compare.window(a, b) == (frames, "end")
    b["contacts"][4, 1] = False
    assert native_compare.window(a, b) == (4, "contacts")
    a["alive"][2:] = False
    assert native_compare.window(a, b) == (2, "fall")


def test_replay_cli(log, capsys, tmp_path):
    assert main(["replay", str(shared_log().parent)]) == 0
    out = capsys.readouterr().out
    assert "generation 2" in out and "check trajectory (bit-identical): ok" in out and "scenario 1:" not in out
    assert out.splitlines()[1].startswith("  verdict: ok: the replay matches the log (bit for bit, mjx)")
    assert "check gait (bit-identical): ok: equal" in out and out.rstrip().endswith("gait: --details")
    assert main(["replay", str(shared_log().parent), "--details"]) == 0
    out = capsys.readouterr().out
    assert "scenario 1:" in out
    gait = [line for line in out.splitlines() if line.startswith("    gait: ")]
    assert len(gait) == 4 and "0 steps, distance" in gait[0] and "torque peak ankle/knee/hip" in gait[0]
    # a scenario that stands says so once: no "time to fall" of the episode's length beside it
    assert "stands to the end" in out and "time to fall" not in out
    assert main(["replay", str(shared_log()), "--backend", "native", "--generation", "0"]) == 0
    assert "check qpos (within tolerance): ok" in capsys.readouterr().out
    assert main(["replay", str(shared_log()), "--generation", "9"]) == 2
    assert "generation 9 is not complete" in capsys.readouterr().err
    assert main(["replay", str(shared_log()), "--plot", str(tmp_path / "j.png")]) == 0
    assert (tmp_path / "j.png").stat().st_size > 10_000


def _report(log) -> dict:
    """A robustness report of the shape `robust` writes (its numbers made up: no simulation here)."""
    spread = {"median": 1.0, "min": 0.0, "max": 2.0}
    one = {"steps": spread, "distance": spread, "speed": spread, "stands": 0.5, "fall_time": None}
    n = log.run["scenarios"]
    return {"generation": log.last(), "starts": 4, "seed": 3, "noise": {"angles": 0.01}, "steps_rule": "walking",
            "start": "exact", "scenarios": n, "duration": log.run["duration"], "logged_steps": [0] * n,
            "mjx": {"all": one, "per_scenario": [one] * n}}  # fmt: skip


def test_a_log_with_its_robustness_report_replays_as_before(tmp_path, capsys):
    """`robust`'s rewrite (`log.annotate`) keeps every message: replay still passes bit for bit."""
    path = Path(shutil.copy(shared_log(), tmp_path / layout.LOG_NAME))
    rep = _report(read_log(path))
    annotate.record_robustness(read_log(path), rep)
    assert read_log(path).robustness == rep and read_log(shared_log()).robustness is None
    assert main(["replay", str(path)]) == 0
    out = capsys.readouterr().out
    assert "check trajectory (bit-identical): ok" in out and "check GA score" in out
    line = next(x for x in out.splitlines() if "robustness (recorded by `robust`)" in x)
    assert "generation 2, 4 perturbed starts (seed 3)" in line and "mjx stands 50%, steps 1 [0-2]" in line
    with open(path, "rb") as f:  # the official reader: a summary, the four attachments
        reader = make_reader(f)
        assert reader.get_summary().statistics.message_count == len(list(reader.iter_messages()))
        assert [a.name for a in reader.iter_attachments()] == [*layout.ATTACHMENTS, layout.ROBUSTNESS]


class _WrongLogger(ChampionLogger):
    """Logs a re-simulated fitness that is off by one ulp-ish: replay must refuse it."""

    def _write_episodes(self, g, base, end, champion, r):
        out = super()._write_episodes(g, base, end, champion, r)
        return {**out, "fitness": float(np.nextafter(np.float32(out["fitness"]), np.float32(0)))}


def test_replay_cli_exits_1_on_a_mismatch(tmp_path, capsys):
    path = tmp_path / layout.LOG_NAME
    write_log(path, 1, logger=_WrongLogger)
    assert main(["replay", str(path)]) == 1
    captured = capsys.readouterr()
    assert "check fitness (bit-identical): FAILED" in captured.out
    assert captured.out.splitlines()[1] == "  verdict: FAILED: fitness (the checks below)"
    assert "replay does not match the log (fitness)" in captured.err


class _WrongGA(ChampionLogger):
    """Logs generation 0's GA score 0.5 above what its champion scores: a GA that lied."""

    def generation(self, record):
        wrong = record.fitness + 0.5 if record.generation == 0 else record.fitness
        super().generation(dataclasses.replace(record, fitness=wrong))


def test_replay_fails_when_the_ga_score_does_not_reproduce(tmp_path, capsys):
    path = tmp_path / layout.LOG_NAME
    write_log(path, 1, logger=_WrongGA)
    log = read_log(path)
    ga, resim = log.get(0).champion["fitness"], log.get(0).summary["fitness"]
    assert abs(ga - resim - 0.5) < 1e-6  # the writer logged both, and flagged it
    assert log.get(0).champion["reproduces"] is False
    assert main(["replay", str(path)]) == 1
    captured = capsys.readouterr()
    line = next(x for x in captured.out.splitlines() if "check GA score" in x)
    assert "FAILED" in line and "generation 0" in line and repr(ga) in line and repr(resim) in line
    assert "replay does not match the log (GA score)" in captured.err
    # the re-simulation itself replays bit for bit: accepted when the user says so
    assert main(["replay", str(path), "--allow-not-reproducing"]) == 0
    assert "accepted: --allow-not-reproducing" in capsys.readouterr().out


def test_replay_fails_when_the_ga_score_contradicts_its_flag(log):
    """A /champion score tampered after the run (its flag still says it reproduces) fails, flag or not."""
    g = log.get(1)
    ga = g.champion["fitness"]
    wrong = dataclasses.replace(g, champion={**g.champion, "fitness": ga - 0.02 * abs(ga) - 1e-3})
    tampered = dataclasses.replace(log, generations={**log.generations, 1: wrong})
    for allow in (False, True):
        c = replay.replay(tampered, 1, allow_not_reproducing=allow).checks[-1]
        assert c.name == "GA score" and not c.ok and "but the log says it does" in c.detail
    assert replay.replay(log, 1).checks[-1].ok  # untampered: within tolerance (here equal)


def test_plot_cli(tmp_path, capsys):
    assert main(["plot", str(shared_log()), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fitness_generations.png").stat().st_size > 10_000  # never evolve's fitness.png
    assert not (tmp_path / "fitness.png").exists()
    assert (tmp_path / "joints_g2_s0.png").stat().st_size > 10_000
    assert main(["plot", str(shared_log()), "--out", str(tmp_path / "new")]) == 0  # created, as evolve's --out
    assert (tmp_path / "new" / "fitness_generations.png").is_file()


def test_replay_rejects_unknown_backend(log):
    with pytest.raises(LogError, match="--backend"):
        replay.replay(log, None, "warp")


def test_replay_gif_marks_the_metrics_fall_time_not_a_frame():
    from mjx_biped.cli.replay import _fall

    assert _fall({"alive": False, "fall_time": 4.742}) == 4.742  # the frames are 20 ms apart: 4.76
    assert _fall({"alive": True, "fall_time": 5.0}) is None
