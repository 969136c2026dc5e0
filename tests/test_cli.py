"""The CLI: subcommands are discovered; bad input is one line with exit code 2; --help shows
every default; stdout stays data (no warp notice, a closed pipe ends quietly); MUJOCO_GL
that cannot work crashes nothing."""

import argparse
import io
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from mjx_biped import gl
from mjx_biped.cli import stand
from mjx_biped.cli.main import BROKEN_PIPE, HelpFormatter, commands, main, parser
from mjx_biped.run.progress import Progress
from mjx_biped.tools.push_sweep import StandingReport

COMMANDS = sorted(commands())
CLI = [sys.executable, "-m", "mjx_biped.cli.main"]


def _subparser(name: str) -> argparse.ArgumentParser:
    action = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices[name]


def test_registry_holds_every_command():
    assert {"bench", "evolve", "info", "lqr", "plot", "replay", "stand"} <= set(COMMANDS)


@pytest.mark.parametrize("cmd", COMMANDS)
def test_argument_error_is_one_line(cmd, capsys):
    with pytest.raises(SystemExit) as e:
        main([cmd, "--no-such-option"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"mjx-biped {cmd}: error: ")


def test_top_level_errors_are_one_line(capsys):
    for argv in ([], ["no-such-command"]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        err = capsys.readouterr().err
        assert e.value.code == 2 and err.count("\n") == 1 and err.startswith("mjx-biped: error: ")


def test_top_level_help_says_what_the_tool_does(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert e.value.code == 0 and "genetic algorithms" in out and "COMMAND --help" in out
    assert "add_parser" not in out and all(cmd in out for cmd in COMMANDS)  # no developer docstring


@pytest.mark.parametrize("cmd", COMMANDS)
def test_help_has_a_description_and_every_default(cmd):
    sp = _subparser(cmd)
    assert sp.description and len(sp.description) > 20
    text = " ".join(sp.format_help().split())
    assert "None" not in text  # an unset option's default is no help
    for a in sp._actions:
        d = a.default
        if not a.option_strings or d in (None, False, argparse.SUPPRESS):
            continue
        shown = HelpFormatter("x")._get_help_string(a)
        assert "default" in shown, f"{cmd} {a.option_strings[0]}: no default in its help"
        assert " ".join(shown.split()).replace("%%", "%") in text


@pytest.mark.parametrize("cmd", COMMANDS)
def test_help_into_a_closed_pipe_ends_quietly(cmd, monkeypatch, capsys):
    class Closed(io.StringIO):
        """A pipe whose reader left: stdout is buffered, so the write fails when it is flushed."""

        def flush(self):
            if self.getvalue():
                raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", Closed())
    assert main([cmd, "--help"]) == BROKEN_PIPE
    assert capsys.readouterr().err == ""


def test_info_into_a_closed_pipe_ends_quietly():
    p = subprocess.Popen([*CLI, "info"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()  # the reader is gone before the first line (the imports take seconds)
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == BROKEN_PIPE
    assert "Traceback" not in err and "BrokenPipe" not in err


@pytest.mark.parametrize("backend", ["", "osmesa", "no-such-gl"])
def test_info_mjcf_stdout_is_the_model_alone(backend):
    """`info --mjcf > model.xml` under any MUJOCO_GL: XML on stdout, no warp notice, no traceback."""
    env = {**os.environ, "MUJOCO_GL": backend}
    done = subprocess.run([*CLI, "info", "--mjcf"], env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-500:]
    assert ET.fromstring(done.stdout).tag == "mujoco"
    assert "warp" not in done.stdout.lower() and "Traceback" not in done.stderr


def test_gl_problem_names_the_missing_library():
    missing, present = (lambda name: None), (lambda name: f"lib{name}.so.1")
    assert gl.problem({"MUJOCO_GL": "osmesa"}, missing) == (
        "MUJOCO_GL=osmesa needs libOSMesa, which is not installed (try MUJOCO_GL=egl)"
    )
    assert "libEGL" in gl.problem({"MUJOCO_GL": "EGL"}, missing)
    assert gl.problem({"MUJOCO_GL": "osmesa"}, present) is None
    assert gl.problem({"MUJOCO_GL": "vulkan"}, present).startswith("MUJOCO_GL='vulkan' is not a backend")
    for ok in ({}, {"MUJOCO_GL": ""}, {"MUJOCO_GL": "glfw"}, {"MUJOCO_GL": "disable"}):
        assert gl.problem(ok, missing) is None


def test_unknown_controller_is_one_line_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["stand", "--controller", "fuzzy"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1 and "--controller" in err


@pytest.mark.parametrize(
    "args", [["stand", "--duration", "-1"], ["stand", "--kp", "nan"], ["stand", "--push-length", "0"]]
)
def test_bad_numbers_are_exit_2(args, capsys):
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert args[1] in err and err.count("\n") == 1


def test_push_after_episode_end_is_exit_2(capsys):
    assert main(["stand", "--duration", "1", "--push-time", "2"]) == 2
    assert "--push-time" in capsys.readouterr().err


def _report(first_fall, settling) -> StandingReport:
    seed = {"impulse_Ns": 20.0, "survived": settling is not None, "settling_time_s": settling,
            "foot_slip_m": 0.0012345678, "com_max_dev_m": 0.050612345,
            "peak_torque_Nm": {"ankle_l": 46.2345, "knee_l": 111.3, "hip_l": 71.8}}  # fmt: skip
    return StandingReport(np.arange(1.0, 31.0), np.ones(30, bool), 29.000000000000004, first_fall, seed)


@pytest.mark.parametrize("first_fall, settling", [(None, None), (30.000000000000004, 0.29900000000000004)])
def test_stand_prints_no_none_and_no_unrounded_float(first_fall, settling):
    args = stand.add_parser(argparse.ArgumentParser().add_subparsers(), "stand").parse_args([])
    text = "\n".join(stand.report_lines(args, _report(first_fall, settling), np.arange(1.0, 31.0)))
    assert "None" not in text and not re.search(r"\d\.\d{4,}", text)
    assert "29 N s" in text and "slip 1.23 mm" in text and "ankle_l 46.2," in text
    if first_fall is None:
        assert "(no fall in 1..30 N s)" in text and "settling never" in text and "fell" in text
    else:
        assert "first fall at 30 N s" in text and "settling 0.299 s" in text and "survived" in text


def test_progress_numbers_generations_from_0():
    buf = io.StringIO()
    Progress(16, stream=buf, live=False).generation(15, 1.0, 0.5, 2.0, 1e5, 0.0)
    assert buf.getvalue().startswith("gen 15 (16 of 16)  GA best 1  mean 0.5  re-simulated best ever 2")


def test_lqr_writes_nothing_by_default_and_creates_its_out_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # a plain `mjx-biped lqr` once rewrote the tracked results/lqr_gains.json
    assert main(["lqr"]) == 0
    assert "(not saved: --out FILE" in capsys.readouterr().out and list(tmp_path.iterdir()) == []
    out = tmp_path / "new" / "sub" / "gains.json"
    assert main(["lqr", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out and out.stat().st_size > 1000


def test_info_runs(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "75.1424" in out and "ankle = calf angle from vertical" in out
