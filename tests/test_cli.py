"""The CLI: subcommands are discovered; bad input is a clear error with exit code 2."""

import pytest

from mjx_biped.cli.main import commands, main


def test_issue_two_commands_exist():
    assert {"stand", "info"} <= set(commands())


def test_unknown_controller_is_exit_2(capsys):
    assert main(["stand", "--controller", "fuzzy"]) == 2
    assert "--controller" in capsys.readouterr().err


@pytest.mark.parametrize(
    "args", [["stand", "--duration", "-1"], ["stand", "--kp", "nan"], ["stand", "--push-length", "0"]]
)
def test_bad_numbers_are_exit_2(args, capsys):
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 2
    assert args[1] in capsys.readouterr().err


def test_push_after_episode_end_is_exit_2(capsys):
    assert main(["stand", "--duration", "1", "--push-time", "2"]) == 2
    assert "--push-time" in capsys.readouterr().err


def test_info_runs(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    assert "75.1424" in out and "ankle = calf angle from vertical" in out
