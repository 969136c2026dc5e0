"""`run_evolution` and `mjx-biped evolve` on a tiny PD standing search in MJX (one compile, reused).

The search starts from random gains; its champion must stand through the seed's push in a
fresh episode. Same seed -> bit-identical run; resumed or interrupted runs -> bit-identical
to an uninterrupted one; sinks are told everything; an existing run is never replaced.
"""

from __future__ import annotations

import io
import json
import shutil

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from mjx_biped.cli.main import main
from mjx_biped.errors import ConfigError
from mjx_biped.ga.engine import Engine
from mjx_biped.ga.state import new_state
from mjx_biped.log import LOG_NAME, ChampionLogger, read_log
from mjx_biped.problem import experiment
from mjx_biped.problem.biped import biped_evaluate
from mjx_biped.problem.evaluate import champion_episodes, score_jit
from mjx_biped.problem.history import TIMING
from mjx_biped.run import checkpoint
from mjx_biped.run import loop as run_loop
from mjx_biped.run.folder import RunDir
from mjx_biped.run.loop import run_evolution
from mjx_biped.run.progress import Progress
from mjx_biped.sim import model

TINY = """
[run]
name = "tiny"
seed = 0
generations = 4
population = 16

[model]
motor_limit = inf  # the seed's unlimited motors, as experiments/stand_ga_pd.toml: random high-Kd PDs fall

[episode]
duration = 0.6

[disturbance]
scenarios = [[{ force = 20000.0, start = 0.2, length = 0.001 }]]

[genome]
encoder = "pd"
init = "random"

[fitness]
name = "standing"

[log]
checkpoint_every = 2
"""


class Recorder:
    """A GenerationSink that keeps what it was told; optionally fails at a generation."""

    def __init__(self, fail_at: int | None = None, error: type[BaseException] = RuntimeError):
        self.started, self.records, self.closed = [], [], 0
        self.fail_at, self.error = fail_at, error

    def start(self, spec, mjcf, config_toml, metadata):
        self.started.append((spec, mjcf, config_toml, metadata))

    def generation(self, record):
        self.records.append(record)
        if record.generation == self.fail_at:
            raise self.error("sink stops here")

    def close(self):
        self.closed += 1


def deterministic(history) -> dict:
    return {k: v for k, v in history.columns.items() if k not in TIMING}


def assert_same_run(a, b) -> None:
    da, db = deterministic(a.history), deterministic(b.history)
    assert list(da) == list(db)
    for k in da:
        np.testing.assert_array_equal(da[k], db[k], err_msg=k)
    np.testing.assert_array_equal(a.history.champions, b.history.champions)
    for x, y in zip(jax.tree_util.tree_leaves(a.state), jax.tree_util.tree_leaves(b.state), strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    assert a.champion == b.champion


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("exp") / "tiny.toml"
    p.write_text(TINY)
    return p


@pytest.fixture(scope="module")
def full(tiny_file, tmp_path_factory):
    """The uninterrupted 4-generation run, with a recording sink."""
    sink = Recorder()
    out = tmp_path_factory.mktemp("runs") / "full"
    return run_evolution(experiment.load(tiny_file), out, sinks=[sink]), sink


def test_champion_stands_through_the_seed_push(full, tiny_file):
    result, _ = full
    exp = experiment.load(tiny_file)
    h = result.history.columns
    assert h["fitness_mean"][0] < h["fitness_best"][0] - 1.0  # the random start has fallers
    assert h["fitness_mean"][-1] > h["fitness_mean"][0]  # and selection removes them
    genome = np.asarray(result.champion["genome"], np.float32)
    ctrl = jax.tree_util.tree_map(lambda a: a[None], exp.encoder.decode(genome))
    fit, terms, metrics = score_jit(model.load(exp.biped), ctrl, exp.scenarios, exp.objective)
    assert bool(metrics.alive[0, 0]) and not bool(metrics.diverged[0, 0])
    assert float(metrics.time_alive[0, 0]) == pytest.approx(exp.objective.episode.duration, rel=1e-3)
    # the reported fitness is the champion alone, bit for bit (on the CPU, with the log's frames);
    # the GA's score beside it comes from its batch of 16, another XLA program: they agree to
    # float32 accumulation over the episode (measured: -0.0038037540 vs -0.0038039007)
    alone = champion_episodes(model.load(exp.biped), exp.encoder.decode(genome), exp.scenarios, exp.objective,
                              exp.log.record_every)  # fmt: skip
    assert float(alone[0]) == result.champion["fitness"] and result.champion["reproduces"] is True
    assert float(fit[0]) == pytest.approx(result.champion["ga_fitness"], rel=1e-3)


def test_same_seed_is_bit_identical(full, tiny_file, tmp_path):
    again = run_evolution(experiment.load(tiny_file), tmp_path / "again")
    assert_same_run(full[0], again)
    read = lambda d, f: (d / f).read_text()  # noqa: E731
    assert read(full[0].out_dir, "champion.json") == read(tmp_path / "again", "champion.json")


def test_resume_is_bit_identical(full, tiny_file, tmp_path):
    half = experiment.load(tiny_file, ["run.generations=2"])
    run_evolution(half, tmp_path / "r")
    resumed = run_evolution(experiment.load(tiny_file), tmp_path / "r", resume=True)
    assert_same_run(full[0], resumed)
    assert resumed.summary["resumed_from"] == 2
    # a run cut at its last checkpoint (gen 2 of 4) resumes to the same end
    cut = tmp_path / "cut"
    shutil.copytree(full[0].out_dir, cut)
    (cut / "checkpoints" / "gen_000004.npz").unlink()
    assert_same_run(full[0], run_evolution(experiment.load(tiny_file), cut, resume=True))


def test_interrupted_run_checkpoints_and_resumes(full, tiny_file, tmp_path):
    sink = Recorder(fail_at=2, error=KeyboardInterrupt)
    with pytest.raises(KeyboardInterrupt):
        run_evolution(experiment.load(tiny_file), tmp_path / "i", sinks=[sink])
    assert sink.closed == 1
    summary = json.loads((tmp_path / "i" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["generations_done"] == 3
    after = Recorder()
    resumed = run_evolution(experiment.load(tiny_file), tmp_path / "i", sinks=[after], resume=True)
    assert_same_run(full[0], resumed)
    assert [r.generation for r in after.records] == [3]
    assert after.started[0][3]["resumed_from"] == "3"


def test_sinks_are_told_everything(full, tiny_file):
    result, sink = full
    exp = experiment.load(tiny_file)
    assert len(sink.started) == 1 and sink.closed == 1
    spec, mjcf, config_toml, metadata = sink.started[0]
    assert spec.gene_names == exp.encoder.gene_names and spec.objective == exp.objective and spec.seed == 0
    assert "<mujoco" in mjcf and config_toml == exp.toml()
    assert all(isinstance(v, str) for v in metadata.values()) and metadata["fingerprint"] == exp.fingerprint()
    assert [r.generation for r in sink.records] == [0, 1, 2, 3]
    h = result.history.columns
    for r in sink.records:
        assert r.fitness == h["fitness_best"][r.generation]
        assert r.resim.fitness == h["fitness_resim"][r.generation] and h["reproduces"][r.generation] == 1
        assert r.resim.terms == {t: h[f"{t}_resim"][r.generation] for t in r.terms}
        assert r.best_ever_fitness == h["best_ever"][r.generation]
        np.testing.assert_array_equal(r.genome, result.history.champions[r.generation])
        assert r.controller.K.shape == (1, 6, 12) and r.metrics["alive"].shape == (1,)
        assert set(r.terms) == set(exp.objective.fitness.default_weights)
        assert r.stats["generation"] == r.generation and "steps_per_s" in r.stats


def test_a_failing_sink_still_closes_every_sink(tiny_file, tmp_path):
    good, bad = Recorder(), Recorder(fail_at=0)
    with pytest.raises(RuntimeError, match="sink stops here"):
        run_evolution(experiment.load(tiny_file), tmp_path / "f", sinks=[good, bad])
    assert good.closed == 1 and bad.closed == 1


def test_cli_writes_the_run_and_never_replaces_it(tiny_file, tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["evolve", str(tiny_file), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "gen 3 (4 of 4)  best" in printed and "steps/s  ETA" in printed
    assert "re-simulated alone; GA score" in printed and "does not reproduce" not in printed
    names = {p.name for p in out.iterdir()}
    assert {"config.toml", "history.csv", "champion.json", "summary.json", "fitness.png", "checkpoints"} <= names
    assert "champions.mcap" in names
    # the CLI's MCAP log replays from the file alone, bit-identically, for the last champion
    assert main(["replay", str(out / "champions.mcap")]) == 0
    assert "bit-identical" in capsys.readouterr().out.lower()
    assert not [n for n in names if n.startswith(".")]  # no temp files
    exp = experiment.load(tiny_file)
    written = experiment.resolve(tomllib.loads((out / "config.toml").read_text()))
    assert written.fingerprint() == exp.fingerprint()
    rows = (out / "history.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[0].startswith("generation,fitness_best,fitness_mean,fitness_std")
    assert ",best_ever,fitness_resim,reproduces," in rows[0]
    champ = json.loads((out / "champion.json").read_text())
    # champion.json reports what the log's re-simulation of that generation holds (what replay reproduces)
    logged = read_log(out).get(champ["generation"]).summary
    assert champ["fitness"] == logged["fitness"] and champ["ga_fitness"] == logged["ga_fitness"]
    assert champ["reproduces"] is logged["reproduces"] is True
    assert champ["gene_names"] == list(exp.encoder.gene_names) and len(champ["genome"]) == 6
    assert np.asarray(champ["controller"]["K"]).shape == (1, 6, 12)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    # the same run again (the README's main job twice): a no-op that says where the results are
    assert main(["evolve", str(tiny_file), "--out", str(out), "--quiet"]) == 0
    assert "already holds this run, complete" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert main(["evolve", str(tiny_file), "--out", str(out), "--quiet", "--set", "ga.elitism=3"]) == 2
    capsys.readouterr()
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert main(["evolve", str(tiny_file), "--out", str(out), "--quiet", "--set", "ga.elitism=3", "--resume"]) == 2
    assert "--resume: the experiment differs" in capsys.readouterr().err
    assert main(["evolve", str(tiny_file), "--out", str(out), "--quiet", "--overwrite"]) == 0
    assert (out / "history.csv").read_text() != before["history.csv"].decode()  # rewritten (wall times)
    # --resume where nothing was saved yet starts afresh, and says so
    assert main(["evolve", str(tiny_file), "--out", str(tmp_path / "none"), "--resume"]) == 0
    assert "holds no checkpoint" in "".join(capsys.readouterr()) and (tmp_path / "none" / "summary.json").is_file()


def test_resume_and_overwrite_together_is_an_error(tiny_file, tmp_path):
    with pytest.raises(ConfigError, match="choose one"):
        run_evolution(experiment.load(tiny_file), tmp_path, resume=True, overwrite=True)


def test_overwrite_removes_every_file_of_the_previous_run(tmp_path):
    run = RunDir(tmp_path / "run")
    run.path.mkdir()
    (run.path / "notes.txt").write_text("mine")
    run.prepare(resume=False, overwrite=False)  # other files alone are not a run
    (run.path / "joints_g3_s0.png").write_bytes(b"png")
    with pytest.raises(ConfigError, match="already holds a run"):  # a plot alone is one
        run.prepare(resume=False, overwrite=False)
    (run.path / LOG_NAME).write_bytes(b"mcap")
    (run.path / "joints_g12_s1.png").write_bytes(b"png")
    (run.path / "history.csv").write_text("generation\n")
    checkpoint.save(checkpoint.path_for(run.checkpoints, 2), _tiny_state(), {}, {})
    run.prepare(resume=False, overwrite=True)
    assert sorted(p.name for p in run.path.iterdir()) == ["checkpoints", "notes.txt"]
    assert not run.holds_run() and checkpoint.generations(run.checkpoints) == []


def _tiny_state():
    return new_state(jax.random.PRNGKey(0), np.zeros((2, 3), np.float32), 0, 1, ({}, None))


def test_progress_bar_and_lines():
    buf = io.StringIO()
    p = Progress(10, stream=buf, live=True)
    p.generation(4, 1.5, 0.5, 2.0, 1e5, 75.0)
    p.message("note")
    p.close()
    text = buf.getvalue()
    assert text.startswith("\r[##########..........] gen  4 ( 5 of 10)  best 1.5  mean 0.5") and "ETA 1m15s" in text
    assert "\nnote\n" in text
    buf = io.StringIO()
    Progress(3, stream=buf, live=False).generation(2, -float("inf"), float("nan"), 1.0, 10.0, 0.0)
    assert buf.getvalue() == "gen 2 (3 of 3)  best -inf  mean nan  best ever 1  10 steps/s  ETA 0s\n"


# ---- champions that do not reproduce alone ----

BOOST = 1.0  # what the fake population program adds to every child's score (far beyond the 1 % tolerance)


def _boosting_engine(exp) -> Engine:
    """The biped engine, except that the population program scores every genome that is not in
    the initial population BOOST higher than it scores alone: from generation 1 on, a child that
    stands is the GA's champion, and re-simulated alone it does not reproduce."""
    enc = exp.encoder
    structure = exp.ga.structure(exp.population, enc.size)
    eng = Engine(
        structure, enc.lower, enc.upper, enc.sigma(), biped_evaluate(enc, exp.objective), host_hall_of_fame=True
    )
    k_init, k_ga = jax.random.split(jax.random.PRNGKey(exp.seed))
    first = eng.init(k_ga, exp.initial_population(k_init), run_loop.context_for(exp)).population
    real = eng.evaluate

    def evaluate(context, genomes):
        fit, terms, metrics = real(context, genomes)
        new = ~jnp.any(jnp.all(genomes[:, None, :] == first[None], axis=-1), axis=1)
        return fit + jnp.where(new, BOOST, 0.0), terms, metrics

    eng.evaluate = evaluate
    return eng


class _Reusing(ChampionLogger):
    """A champion logger that notes whether it wrote the run's own re-simulation."""

    reused: list

    def _resimulated(self, record):
        mine = record.resim is not None and record.resim.program == self._resim.program
        self.reused = getattr(self, "reused", []) + [mine]
        return super()._resimulated(record)


@pytest.fixture(scope="module")
def boosted(tiny_file, tmp_path_factory):
    exp = experiment.load(tiny_file)
    eng = _boosting_engine(exp)
    out = tmp_path_factory.mktemp("runs") / "boosted"
    logger = _Reusing(out / LOG_NAME, record_dt=exp.log.record_every * exp.biped.timestep)
    buf = io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(run_loop, "engine_for", lambda e: eng)
        result = run_evolution(exp, out, sinks=[logger], progress=Progress(exp.generations, stream=buf, live=False))
    return exp, eng, result, logger, buf.getvalue()


def test_a_champion_that_does_not_reproduce_is_flagged_and_kept_out(boosted):
    exp, eng, result, logger, printed = boosted
    h, champions = result.history.columns, result.history.champions
    k_init, k_ga = jax.random.split(jax.random.PRNGKey(exp.seed))
    first = np.asarray(eng.init(k_ga, exp.initial_population(k_init), run_loop.context_for(exp)).population)
    child = np.array([not np.any(np.all(c == first, axis=1)) for c in champions])
    assert not child[0] and child.any()  # generation 0 reproduces; a boosted child takes over later
    np.testing.assert_array_equal(h["reproduces"], ~child)
    gap = h["fitness_best"] - h["fitness_resim"]
    assert np.all(np.abs(gap[child] - BOOST) < 1e-3) and np.all(np.abs(gap[~child]) <= 1e-4)
    # the hall of fame holds only champions that reproduce, with their re-simulated fitness, best first
    hof = result.state.hall_of_fame
    members = np.isfinite(np.asarray(hof.fitness))
    assert members.any()
    for genome, fit in zip(np.asarray(hof.genomes)[members], np.asarray(hof.fitness)[members], strict=True):
        g = [i for i in range(len(champions)) if np.array_equal(champions[i], genome)]
        assert g and not child[g[0]] and fit == np.float32(h["fitness_resim"][g[0]])
    assert np.all(np.diff(np.asarray(hof.fitness)[members]) <= 0)
    ok = h["reproduces"] == 1
    np.testing.assert_array_equal(h["best_ever"], np.maximum.accumulate(np.where(ok, h["fitness_resim"], -np.inf)))
    # champion.json: the best reproducing champion, its re-simulated result, the GA's beside it
    champ = result.champion
    best = int(np.flatnonzero(ok)[np.argmax(h["fitness_resim"][ok])])
    assert champ["generation"] == best and champ["reproduces"] is True
    assert champ["fitness"] == h["fitness_resim"][best] == float(hof.fitness[0])
    assert champ["ga_fitness"] == h["fitness_best"][best] and champ["fitness"] < h["fitness_best"].max()
    assert champ["terms"]["time"] == h["time_resim"][best] and champ["ga_terms"]["time"] == h["time_champion"][best]
    summary = json.loads((result.out_dir / "summary.json").read_text())
    assert summary["reproduction"]["not_reproducing"] == [int(g) for g in np.flatnonzero(child)]
    assert summary["best_fitness"] == champ["fitness"] and summary["best_ga_fitness"] == champ["ga_fitness"]
    header = (result.out_dir / "history.csv").read_text().splitlines()[0].split(",")
    assert {"fitness_resim", "reproduces", "time_resim"} <= set(header)
    bad = int(np.flatnonzero(child)[0])
    assert f"gen {bad}: the champion does not reproduce alone: GA" in printed
    assert f"gen {best}: the champion does not" not in printed


def test_the_log_says_which_champions_reproduce_and_replays_them(boosted, capsys):
    exp, _, result, logger, _ = boosted
    h = result.history.columns
    assert logger.reused and all(logger.reused)  # the run's re-simulation, written as it is
    log = read_log(result.out_dir / LOG_NAME)
    for g in range(exp.generations):
        gen = log.get(g)
        ok = bool(h["reproduces"][g])
        assert gen.summary["reproduces"] is ok and gen.fitness["reproduces"] is ok and gen.champion["reproduces"] is ok
        assert gen.summary["fitness"] == gen.fitness["resim_fitness"] == h["fitness_resim"][g]
        assert gen.champion["fitness"] == gen.summary["ga_fitness"] == h["fitness_best"][g]
        assert gen.champion["best_ever_fitness"] == h["best_ever"][g]
    bad = int(np.flatnonzero(h["reproduces"] == 0)[0])
    assert main(["replay", str(result.out_dir), "--generation", str(bad)]) == 1  # flagged at run time: refused
    assert "does not reproduce (flagged at run time" in "".join(capsys.readouterr())
    # the re-simulation (what the run reports) replays when the flag is accepted explicitly
    assert main(["replay", str(result.out_dir), "--generation", str(bad), "--allow-not-reproducing"]) == 0
    out = capsys.readouterr().out
    assert "check fitness (bit-identical): ok" in out and "does not reproduce the GA's score" in out
    assert main(["replay", str(result.out_dir), "--generation", str(result.champion["generation"])]) == 0
    out = capsys.readouterr().out
    assert f"replayed {result.champion['fitness']!r}" in out and "does not reproduce" not in out


def test_resume_keeps_the_checked_hall_of_fame(boosted, tiny_file, tmp_path):
    exp, eng, result, _, _ = boosted
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(run_loop, "engine_for", lambda e: eng)
        run_evolution(experiment.load(tiny_file, ["run.generations=2"]), tmp_path / "r")
        resumed = run_evolution(exp, tmp_path / "r", resume=True)
    assert_same_run(result, resumed)
