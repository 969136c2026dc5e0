"""Run folders that never trap the user: a rerun of a finished run, an interrupt during compile,
and resume checks (population, code digest) before anything compiles."""

from __future__ import annotations

import json
import shutil

import jax
import pytest
from test_run_loop import TOY

from mjx_biped import provenance
from mjx_biped.cli.main import main
from mjx_biped.problem import experiment
from mjx_biped.problem.toy import ToyProblem
from mjx_biped.run import checkpoint
from mjx_biped.run import loop as run_loop
from mjx_biped.run.folder import RunDir
from mjx_biped.run.generation import Generations


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("exp") / "tiny.toml"
    p.write_text(TOY)
    return p


def evolve(tiny_file, out, *extra: str) -> int:
    return main(["evolve", str(tiny_file), "--out", str(out), "--quiet", "--no-mcap", *extra])


@pytest.fixture(scope="module")
def finished(tiny_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "tiny"
    assert evolve(tiny_file, out) == 0
    return out


def files(d) -> dict:
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


def test_the_same_run_twice_in_a_row_succeeds_and_keeps_the_results(finished, tiny_file, capsys):
    before = files(finished)
    capsys.readouterr()
    assert evolve(tiny_file, finished) == 0
    out = capsys.readouterr().out
    assert "already holds this run, complete" in out and f"results in {finished}/summary.json" in out
    assert files(finished) == before  # nothing rewritten, nothing lost


def test_a_finished_run_of_other_code_or_config_is_not_taken_for_it(finished, tiny_file, tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    before = files(out)
    assert evolve(tiny_file, out, "--set", "ga.elitism=3") == 2
    assert "already holds a run of another config; replace it: add --overwrite" in capsys.readouterr().err
    monkeypatch.setattr(ToyProblem, "code_digest", lambda self: "0" * 16)
    assert evolve(tiny_file, out) == 2
    assert "complete, but written by other simulation or fitness code" in capsys.readouterr().err
    assert files(out) == before


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def test_an_interrupt_during_compile_leaves_a_folder_a_rerun_and_resume_handle(
    tiny_file, tmp_path, capsys, monkeypatch
):
    out = tmp_path / "cut"
    with monkeypatch.context() as m:
        m.setattr(Generations, "compile", _interrupt)
        assert evolve(tiny_file, out) == 130
    err = capsys.readouterr().err
    assert f"nothing saved; start again with: mjx-biped evolve {tiny_file} --quiet --no-mcap --out {out}" in err
    assert [p.name for p in out.iterdir()] == ["config.toml"]
    assert evolve(tiny_file, out) == 0  # the plain rerun the hint names
    assert checkpoint.generations(out / "checkpoints")[-1] == 6
    cut2 = tmp_path / "cut2"
    with monkeypatch.context() as m:
        m.setattr(Generations, "compile", _interrupt)
        assert evolve(tiny_file, cut2) == 130
    capsys.readouterr()
    assert main(["evolve", str(tiny_file), "--out", str(cut2), "--no-mcap", "--resume"]) == 0
    assert "holds no checkpoint (stopped before its first generation): starting afresh" in capsys.readouterr().out
    assert files(cut2)["history.csv"].count(b"\n") == 7


def test_an_interrupt_after_a_checkpoint_names_the_resume_command(finished, tiny_file, tmp_path, capsys):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    (out / "summary.json").unlink()
    checkpoint.path_for(out / "checkpoints", 6).unlink()  # back at generation 4: unfinished
    assert evolve(tiny_file, out) == 2
    assert f"holds this run, unfinished; continue it: mjx-biped evolve {tiny_file} --resume --quiet" in (
        capsys.readouterr().err
    )
    assert evolve(tiny_file, out, "--resume") == 0


def _without_digest(path, exp) -> None:
    """Write the checkpoint again as a checkpoint of before code digests (no meta.code_sha256)."""
    settings, problem = exp.settings(), exp.problem()
    k_init, k_ga = jax.random.split(jax.random.PRNGKey(exp.seed))
    pop = problem.initial_population(k_init, exp.population)
    template = run_loop.generations_for(settings, problem).init(k_ga, pop, problem.context())
    state, history, meta = checkpoint.load(path, template)
    meta = {k: v for k, v in meta.items() if k not in ("format", "code_sha256")}
    checkpoint.save(path, state, history, meta)


def test_resume_refuses_changed_or_unknown_code_unless_allowed(finished, tiny_file, tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    last = checkpoint.path_for(out / "checkpoints", 6)
    exp = experiment.load(tiny_file)
    assert checkpoint.peek(last)[0]["code_sha256"] == exp.problem().code_digest()
    with monkeypatch.context() as m:
        m.setattr(ToyProblem, "code_digest", lambda self: "f" * 16)
        assert evolve(tiny_file, out, "--resume") == 2
    err = capsys.readouterr().err
    assert "--resume: the simulation or fitness code changed since the checkpoint" in err and "f" * 16 in err
    assert "pass --allow-code-change to continue it anyway" in err
    _without_digest(last, exp)
    assert evolve(tiny_file, out, "--resume") == 2
    assert "predates code digests: whether the simulation or fitness code changed is unknown" in capsys.readouterr().err
    assert main(["evolve", str(tiny_file), "--out", str(out), "--no-mcap", "--resume", "--allow-code-change"]) == 0
    assert "--allow-code-change: the checkpoint" in capsys.readouterr().out


def test_a_run_records_what_decides_its_bits(finished, tiny_file):
    """summary.json, the checkpoint and config.toml's header hold `provenance.run_bits`; config.toml is
    still the experiment (its header is comments)."""
    bits = provenance.run_bits()
    assert json.loads((finished / "summary.json").read_text())["bits"] == bits
    last = checkpoint.path_for(finished / "checkpoints", checkpoint.generations(finished / "checkpoints")[-1])
    assert checkpoint.peek(last)[0]["bits"] == bits
    text = (finished / "config.toml").read_text()
    assert text.startswith(provenance.CONFIG_HEADER + "\n")
    assert f'#   resim.cpu_isa = "{bits["resim"]["cpu_isa"]}"' in text and f'#   ga.jax = "{bits["ga"]["jax"]}"' in text
    assert experiment.load(finished / "config.toml").fingerprint() == experiment.load(tiny_file).fingerprint()
    assert RunDir(finished).config_text() == experiment.load(tiny_file).toml()


def _another_setting(monkeypatch, **changed):
    other = provenance.run_bits()
    other = {"ga": {**other["ga"], **changed}, "resim": other["resim"]}
    monkeypatch.setattr(provenance, "run_bits", lambda ga_device=None: other)


def test_resume_refuses_another_setting_unless_allowed(finished, tiny_file, tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    checkpoint.path_for(out / "checkpoints", 6).unlink()  # back at generation 4: unfinished
    before = files(out)
    isa = provenance.run_bits()["ga"]["cpu_isa"]
    with monkeypatch.context() as m:
        _another_setting(m, cpu_isa="AVX512", device_kind="NVIDIA H100 80GB HBM3")
        assert evolve(tiny_file, out, "--resume") == 2
        err = capsys.readouterr().err
        assert f"was made under another setting (ga.device_kind: cpu -> NVIDIA H100 80GB HBM3; ga.cpu_isa: {isa} -> " \
            "AVX512)" in err and "pass --allow-setting-change to continue it anyway" in err  # fmt: skip
        assert files(out) == before
        assert (
            main(["evolve", str(tiny_file), "--out", str(out), "--no-mcap", "--resume", "--allow-setting-change"]) == 0
        )
        assert "--allow-setting-change: the checkpoint" in capsys.readouterr().out
    # a finished run of another setting is not taken for this one
    exp = experiment.load(tiny_file)
    assert not RunDir(out).finished(exp.toml(), exp.problem().code_digest())


def test_a_population_change_on_resume_is_a_config_error_before_any_compile(finished, tiny_file, tmp_path, capsys,
                                                                             monkeypatch):  # fmt: skip
    out = tmp_path / "run"
    shutil.copytree(finished, out)
    monkeypatch.setattr(run_loop, "generations_for", lambda *a: pytest.fail("built a program"))
    assert evolve(tiny_file, out, "--resume", "--set", "run.population=32") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        err[-1].startswith("error: run.population: the checkpoint") and "holds 12 genomes, the experiment 32" in err[-1]
    )
