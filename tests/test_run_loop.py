"""The run loop on the toy problem (no simulation: seconds): `run_evolution` and `mjx-biped evolve`.

Same seed -> bit-identical run; resumed or interrupted runs -> bit-identical to an uninterrupted
one; sinks are told everything; an existing run is never replaced; a champion whose GA score its
re-simulation alone does not reproduce is flagged and kept out of the hall of fame.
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
from mjx_biped.ga.state import new_state
from mjx_biped.problem import experiment
from mjx_biped.problem.history import TIMING
from mjx_biped.problem.toy import ToyProblem
from mjx_biped.run import checkpoint
from mjx_biped.run.folder import RunDir
from mjx_biped.run.loop import run_evolution
from mjx_biped.run.progress import Progress

TOY = """
problem = "toy"

[run]
name = "toy"
seed = 0
generations = 6
population = 12

[toy]
genes = 3
function = "rastrigin"

[log]
interval = 1
checkpoint_every = 2
"""


class Recorder:
    """A GenerationSink that keeps what it was told; optionally fails at a generation."""

    def __init__(self, fail_at: int | None = None, error: type[BaseException] = RuntimeError):
        self.started, self.records, self.closed = [], [], 0
        self.fail_at, self.error = fail_at, error

    def start(self, spec, model_text, config_toml, metadata):
        self.started.append((spec, model_text, config_toml, metadata))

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
def toy_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("exp") / "toy.toml"
    p.write_text(TOY)
    return p


@pytest.fixture(scope="module")
def full(toy_file, tmp_path_factory):
    """The uninterrupted run, with a recording sink."""
    sink = Recorder()
    out = tmp_path_factory.mktemp("runs") / "full"
    return run_evolution(experiment.load(toy_file), out, sinks=[sink]), sink


def test_the_toy_improves_and_its_champion_is_its_resimulation(full, toy_file):
    result, _ = full
    h = result.history.columns
    assert h["fitness_best"][-1] > h["fitness_best"][0] and np.all(np.diff(h["best_ever"]) >= 0)
    exp = experiment.load(toy_file)
    genome = np.asarray(result.champion["genome"], np.float32)
    fit, terms, _ = exp.problem().evaluate(exp.problem().context(), jnp.asarray(genome)[None])
    assert result.champion["fitness"] == pytest.approx(float(fit[0]), abs=1e-6) and result.champion["reproduces"]
    assert result.champion["terms"]["distance"] == pytest.approx(float(terms["distance"][0]), abs=1e-6)
    assert "controller" not in result.champion and result.champion["gene_names"] == ["x0", "x1", "x2"]


def test_same_seed_is_bit_identical(full, toy_file, tmp_path):
    again = run_evolution(experiment.load(toy_file), tmp_path / "again")
    assert_same_run(full[0], again)
    read = lambda d, f: (d / f).read_text()  # noqa: E731
    assert read(full[0].out_dir, "champion.json") == read(tmp_path / "again", "champion.json")
    other = run_evolution(experiment.load(toy_file, ["run.seed=1"]), tmp_path / "other")
    assert not np.array_equal(other.history.champions, full[0].history.champions)


def test_resume_is_bit_identical(full, toy_file, tmp_path):
    half = experiment.load(toy_file, ["run.generations=2"])
    run_evolution(half, tmp_path / "r")
    resumed = run_evolution(experiment.load(toy_file), tmp_path / "r", resume=True)
    assert_same_run(full[0], resumed)
    assert resumed.summary["resumed_from"] == 2
    # a run cut at its last checkpoint (gen 4 of 6) resumes to the same end
    cut = tmp_path / "cut"
    shutil.copytree(full[0].out_dir, cut)
    (cut / "checkpoints" / "gen_000006.npz").unlink()
    assert_same_run(full[0], run_evolution(experiment.load(toy_file), cut, resume=True))


def test_interrupted_run_checkpoints_and_resumes(full, toy_file, tmp_path):
    sink = Recorder(fail_at=2, error=KeyboardInterrupt)
    with pytest.raises(KeyboardInterrupt):
        run_evolution(experiment.load(toy_file), tmp_path / "i", sinks=[sink])
    assert sink.closed == 1
    summary = json.loads((tmp_path / "i" / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["generations_done"] == 3
    after = Recorder()
    resumed = run_evolution(experiment.load(toy_file), tmp_path / "i", sinks=[after], resume=True)
    assert_same_run(full[0], resumed)
    assert [r.generation for r in after.records] == [3, 4, 5]
    assert after.started[0][3]["resumed_from"] == "3"


def test_sinks_are_told_everything(full, toy_file):
    result, sink = full
    exp = experiment.load(toy_file)
    assert len(sink.started) == 1 and sink.closed == 1
    _, _, config_toml, metadata = sink.started[0]
    assert config_toml == exp.toml()
    assert all(isinstance(v, str) for v in metadata.values()) and metadata["fingerprint"] == exp.fingerprint()
    assert [r.generation for r in sink.records] == list(range(6))
    h = result.history.columns
    for r in sink.records:
        assert r.fitness == h["fitness_best"][r.generation]
        assert r.resim.fitness == h["fitness_resim"][r.generation] and h["reproduces"][r.generation] == 1
        assert r.resim.terms == {t: h[f"{t}_resim"][r.generation] for t in r.terms}
        assert r.best_ever_fitness == h["best_ever"][r.generation]
        np.testing.assert_array_equal(r.genome, result.history.champions[r.generation])
        np.testing.assert_array_equal(r.controller, r.genome)  # the toy's decoded genome is itself
        assert set(r.terms) == {"distance", "f"} and r.metrics == {}
        assert r.stats["generation"] == r.generation and "steps_per_s" in r.stats


def test_a_failing_sink_still_closes_every_sink(toy_file, tmp_path):
    good, bad = Recorder(), Recorder(fail_at=0)
    with pytest.raises(RuntimeError, match="sink stops here"):
        run_evolution(experiment.load(toy_file), tmp_path / "f", sinks=[good, bad])
    assert good.closed == 1 and bad.closed == 1


def test_cli_writes_the_run_and_never_replaces_it(toy_file, tmp_path, capsys):
    out = tmp_path / "cli"
    assert main(["evolve", str(toy_file), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "gen 5 (6 of 6)  GA best" in printed and "steps/s  ETA" in printed
    # the first chunk's own time holds one-time costs: no ETA until a generation's time is measured
    first = next(line for line in printed.splitlines() if line.startswith("gen 0 "))
    assert "ETA" not in first and first.endswith("steps/s")
    assert "re-simulated alone; GA score" in printed and "does not reproduce" not in printed
    names = {p.name for p in out.iterdir()}
    assert {"config.toml", "history.csv", "champion.json", "summary.json", "fitness.png", "checkpoints"} <= names
    assert "champions.mcap" not in names  # a toy champion has no episodes to log
    assert not [n for n in names if n.startswith(".")]  # no temp files
    exp = experiment.load(toy_file)
    written = experiment.resolve(tomllib.loads((out / "config.toml").read_text()))
    assert written.fingerprint() == exp.fingerprint()
    rows = (out / "history.csv").read_text().splitlines()
    assert len(rows) == 7 and rows[0].startswith("generation,fitness_best,fitness_mean,fitness_std")
    assert ",best_ever,fitness_resim,reproduces," in rows[0]
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    # the same run again (the README's main job twice): a no-op that says where the results are
    assert main(["evolve", str(toy_file), "--out", str(out), "--quiet"]) == 0
    assert "already holds this run, complete" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert main(["evolve", str(toy_file), "--out", str(out), "--quiet", "--set", "ga.elitism=3"]) == 2
    capsys.readouterr()
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert main(["evolve", str(toy_file), "--out", str(out), "--quiet", "--set", "ga.elitism=3", "--resume"]) == 2
    assert "--resume: the experiment differs" in capsys.readouterr().err
    assert main(["evolve", str(toy_file), "--out", str(out), "--quiet", "--overwrite"]) == 0
    assert (out / "history.csv").read_text() != before["history.csv"].decode()  # rewritten (wall times)
    # --resume where nothing was saved yet (a folder left before a first generation) starts afresh, and says so
    (tmp_path / "none").mkdir()
    assert main(["evolve", str(toy_file), "--out", str(tmp_path / "none"), "--resume"]) == 0
    assert "holds no checkpoint" in "".join(capsys.readouterr()) and (tmp_path / "none" / "summary.json").is_file()


def test_resume_and_overwrite_together_is_an_error(toy_file, tmp_path):
    with pytest.raises(ConfigError, match="choose one"):
        run_evolution(experiment.load(toy_file), tmp_path, resume=True, overwrite=True)


def test_overwrite_removes_every_file_of_the_previous_run(tmp_path):
    run = RunDir(tmp_path / "run")
    run.path.mkdir()
    (run.path / "notes.txt").write_text("mine")
    run.prepare(resume=False, overwrite=False)  # other files alone are not a run
    (run.path / "joints_g3_s0.png").write_bytes(b"png")
    with pytest.raises(ConfigError, match="already holds a run"):  # a plot alone is one
        run.prepare(resume=False, overwrite=False)
    (run.path / "champions.mcap").write_bytes(b"mcap")
    (run.path / "joints_g12_s1.png").write_bytes(b"png")
    (run.path / "history.csv").write_text("generation\n")
    checkpoint.save(checkpoint.path_for(run.checkpoints, 2), new_state(np.zeros((2, 3), np.float32), 0, 1), {}, {})
    run.prepare(resume=False, overwrite=True)
    assert sorted(p.name for p in run.path.iterdir()) == ["checkpoints", "notes.txt"]
    assert not run.holds_run() and checkpoint.generations(run.checkpoints) == []


def test_progress_bar_and_lines():
    buf = io.StringIO()
    p = Progress(10, stream=buf, live=True)
    p.generation(4, 1.5, 0.5, 2.0, 1e5, 75.0)
    p.message("note")
    p.close()
    text = buf.getvalue()
    assert text.startswith("\r[##########..........] gen  4 ( 5 of 10)  GA best 1.5  mean 0.5") and "ETA 1m15s" in text
    assert "\nnote\n" in text
    buf = io.StringIO()
    Progress(3, stream=buf, live=False).generation(2, -float("inf"), float("nan"), 1.0, 10.0, 0.0)
    assert buf.getvalue() == "gen 2 (3 of 3)  GA best -inf  mean nan  re-simulated best ever 1  10 steps/s  ETA 0s\n"
    buf = io.StringIO()
    Progress(3, stream=buf, live=False).generation(0, 1.0, 0.5, 1.0, 10.0, float("nan"))
    assert buf.getvalue() == "gen 0 (1 of 3)  GA best 1  mean 0.5  re-simulated best ever 1  10 steps/s\n"


# ---- champions that do not reproduce alone ----

BOOST = 1.0  # what the population program adds to every child's score (far beyond the 1 % tolerance)


class Boosted(ToyProblem):
    """The toy, except that its population program scores every genome not in the initial population
    BOOST higher than its re-simulation alone does: from generation 1 on, a child is the GA's champion,
    and alone it does not reproduce."""

    first: jnp.ndarray

    def program_key(self):
        return ("boosted", *super().program_key())  # never the plain toy's program

    def resimulator(self, record_every):  # alone, the plain toy's score
        return ToyProblem(self.genes, self.function, self.target, self.name).resimulator(record_every)

    def evaluate(self, context, genomes):
        fit, terms, aux = super().evaluate(context, genomes)
        new = ~jnp.any(jnp.all(genomes[:, None, :] == self.first[None], axis=-1), axis=1)
        return fit + jnp.where(new, BOOST, 0.0), terms, aux


@pytest.fixture(scope="module")
def boosted(toy_file, tmp_path_factory):
    exp = experiment.load(toy_file)
    problem = Boosted(exp.toy.genes, exp.toy.function, exp.toy.target, exp.name)
    k_init, _ = jax.random.split(jax.random.PRNGKey(exp.seed))
    problem.first = problem.initial_population(k_init, exp.population)
    exp = type(exp)(**{**exp.__dict__, "toy": problem})
    out = tmp_path_factory.mktemp("runs") / "boosted"
    buf = io.StringIO()
    result = run_evolution(exp, out, progress=Progress(exp.generations, stream=buf, live=False))
    return exp, problem, result, buf.getvalue()


def test_a_champion_that_does_not_reproduce_is_flagged_and_kept_out(boosted):
    exp, problem, result, printed = boosted
    h, champions = result.history.columns, result.history.champions
    first = np.asarray(problem.first)
    child = np.array([not np.any(np.all(c == first, axis=1)) for c in champions])
    assert not child[0] and child.any()  # generation 0 reproduces; a boosted child takes over later
    np.testing.assert_array_equal(h["reproduces"], ~child)
    gap = h["fitness_best"] - h["fitness_resim"]
    assert np.all(np.abs(gap[child] - BOOST) < 1e-5) and np.all(np.abs(gap[~child]) <= 1e-6)
    # the hall of fame holds only champions that reproduce, with their re-simulated fitness, best first
    hof = result.state.ga.hall_of_fame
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
    assert champ["terms"]["f"] == h["f_resim"][best] and champ["ga_terms"]["f"] == h["f_champion"][best]
    summary = json.loads((result.out_dir / "summary.json").read_text())
    assert summary["reproduction"]["not_reproducing"] == [int(g) for g in np.flatnonzero(child)]
    assert summary["best_fitness"] == champ["fitness"] and summary["best_ga_fitness"] == champ["ga_fitness"]
    bad = int(np.flatnonzero(child)[0])
    assert f"gen {bad}: the champion does not reproduce alone: GA" in printed
    assert f"gen {best}: the champion does not" not in printed


def test_resume_keeps_the_checked_hall_of_fame(boosted, tmp_path):
    exp, _, result, _ = boosted
    half = type(exp)(**{**exp.__dict__, "generations": 2})
    run_evolution(half, tmp_path / "r")
    assert_same_run(result, run_evolution(exp, tmp_path / "r", resume=True))
