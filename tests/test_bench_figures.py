"""`mjx-biped bench --figures`: the figures' plumbing on a tiny run (the figures themselves are GPU
benchmarks: results/bench.md)."""

import pytest
from test_run_loop import TOY

from mjx_biped.errors import ConfigError
from mjx_biped.tools import bench_figures

TINY = ["run.generations=2", "run.population=8", "log.checkpoint_every=0"]


def test_a_child_run_reports_its_summary_and_fills_the_cache(tmp_path):
    """An experiment file (the run loop's toy: its plumbing is the biped's, tests/test_run_loop.py), tiny,
    in a child process with a fresh compile cache (a cached program is the program, the biped's too:
    tests/test_program_cache.py)."""
    toy = tmp_path / "toy.toml"
    toy.write_text(TOY)
    # the program cache on, as a user runs it (conftest turns it off for the suite); every compile goes into
    # XLA's cache (JAX's default keeps only those of 1 s or more, and the toy's may be quicker)
    on = {"MJX_BIPED_PROGRAM_CACHE": "on", "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0"}
    first = bench_figures.evolve(str(toy), tmp_path / "a", TINY, tmp_path / "cache", False, 600, env=on)
    assert first["generations_done"] == 2 and first["population"] == 8
    assert first["process_wall_s"] > first["wall_s"] > first["compile_s"] > 0
    assert "--no-mcap" in first["command"] and "run.population=8" in first["command"]
    assert any((tmp_path / "cache" / "mjx-biped-programs").iterdir()), "the child staged no program"
    assert any(p.name.endswith("-cache") for p in (tmp_path / "cache").iterdir()), "nor compiled one into the cache"


def test_a_failing_child_is_an_error_naming_its_command(tmp_path):
    with pytest.raises(RuntimeError, match="evolve"):
        bench_figures.evolve("default.toml", tmp_path / "x", ["run.population=-1"], None, False, 600)


def test_a_seed_scale_figure_projects_fewer_generations(monkeypatch):
    fake = {"process_wall_s": 40.0, "wall_s": 35.0, "compile_s": 15.0}
    monkeypatch.setattr(bench_figures, "evolve", lambda *a, **k: dict(fake))
    fig = bench_figures._seed_scale(bench_figures.FigureSpec(), "stand_ga_pd.toml", 20, 120.0)
    assert fig["projected"] and fig["per_generation_s"] == pytest.approx(1.0)
    assert fig["value"] == pytest.approx(40.0 + 180 * 1.0) and fig["met"] is False


def test_run_records_a_failed_figure_and_goes_on(monkeypatch):
    def broken(spec):
        raise RuntimeError("child exited 1")

    monkeypatch.setitem(bench_figures.FIGURES, "broken", broken)
    fine = {"value": 2.0, "unit": "x", "target": 1.0, "met": True}
    monkeypatch.setitem(bench_figures.FIGURES, "fine", lambda s: dict(fine))
    out = bench_figures.run(["broken", "fine"], bench_figures.FigureSpec())
    assert "child exited 1" in out["figures"]["broken"]["error"] and out["figures"]["fine"]["met"]
    text = bench_figures.table(out)
    assert "error: RuntimeError: child exited 1" in text and "yes" in text


def test_bad_names_and_settings_are_one_line_errors():
    with pytest.raises(ConfigError, match="unknown nope"):
        bench_figures.run(["nope"], bench_figures.FigureSpec())
    with pytest.raises(ConfigError, match="--generations"):
        bench_figures.FigureSpec(generations=0)
