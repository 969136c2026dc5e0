"""`run_evolution` on a tiny PD standing search in MJX (tests/data/e2e_stand.toml, the MJX end-to-end
tests' one experiment): the biped end to end (the run loop itself is tests/test_run_loop.py's, on the
toy). The search starts from random gains; its champion must stand through the seed's push, forwards
and backwards, in fresh episodes (the experiment's, scored by the GA's own scoring function too, and
0.85 s ones); the loggers get the biped's spec, model and controllers;
the MCAP log replays bit for bit, and says which champions did not reproduce their GA score alone.
"""

from __future__ import annotations

import json

import e2e_configs
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import sim_programs as sp

from mjx_biped.cli.main import main
from mjx_biped.log import LOG_NAME, ChampionLogger, read_log
from mjx_biped.problem.biped import BipedProblem
from mjx_biped.problem.evaluate import champion_episodes, score_jit
from mjx_biped.sim import model
from mjx_biped.sim.disturbance import impulse_sweep
from mjx_biped.sim.model import BipedConfig

UNLIMITED = BipedConfig(motor_limit=float("inf"))


@pytest.fixture(scope="module")
def full():
    """The 4-generation run of data/e2e_stand.toml, with a recording sink and the champion log (made once
    per process: tests/e2e_configs.py)."""
    return e2e_configs.stand_run()


def test_champion_stands_through_the_seed_push(full):
    result, _ = full
    exp = e2e_configs.stand()
    h = result.history.columns
    assert h["fitness_mean"][0] < h["fitness_best"][0] - 1.0  # the random start has fallers
    assert h["fitness_mean"][-1] > h["fitness_mean"][0]  # and selection removes them
    # the champion alone, in fresh episodes (the genome decoded here, the model, pushes and objective
    # from the experiment, not from the run's logged JSON): it stands through the seed's push both ways
    genome = np.asarray(result.champion["genome"], np.float32)

    def alone():
        with jax.default_device(jax.devices("cpu")[0]):  # where the run re-simulates its champions
            return champion_episodes(model.load(exp.biped), exp.encoder.decode(genome), exp.scenarios,
                                     exp.objective, exp.log.record_every, exp.starts)  # fmt: skip

    fit, _, metrics, _ = e2e_configs.fresh_thread(alone)  # a fresh trace: the run's re-simulation program
    assert metrics.alive.shape == (4,) and bool(np.all(metrics.alive)) and not bool(np.any(metrics.diverged))
    np.testing.assert_allclose(metrics.time_alive, exp.objective.episode.duration, rtol=1e-3)
    # the reported fitness is the champion alone, bit for bit (on the CPU, with the log's frames);
    # the GA's score beside it comes from a batch of its children, another XLA program: they agree to
    # float32 accumulation over the episode (measured: the same bits here; -0.0038037540 vs -0.0038039007
    # in a 0.6 s episode)
    assert float(fit) == result.champion["fitness"] and result.champion["reproduces"] is True
    assert float(fit) == pytest.approx(result.champion["ga_fitness"], rel=1e-3)


def test_the_ga_scoring_function_scores_the_champion_alone(full):
    """`evaluate.score_jit` (the GA's `score`, jitted alone: a program of its own) on the champion under the
    experiment's scenarios and starts: it stands through all 4 episodes, and scores what the GA scored it, to float32
    accumulation (the GA's batch of 16 is another XLA program)."""
    result, _ = full
    exp = e2e_configs.stand()
    ctrl = jax.tree_util.tree_map(
        lambda a: a[None], exp.encoder.decode(np.asarray(result.champion["genome"], np.float32))
    )
    fit, terms, metrics = score_jit(model.load(exp.biped), ctrl, exp.scenarios, exp.objective, exp.starts)
    assert metrics.alive.shape == (1, 4) and bool(np.all(metrics.alive)) and not bool(np.any(metrics.diverged))
    np.testing.assert_allclose(metrics.time_alive, exp.objective.episode.duration, rtol=1e-3)
    assert set(terms) == set(exp.objective.fitness.default_weights)
    assert float(fit[0]) == pytest.approx(result.champion["ga_fitness"], rel=1e-3)


def test_champion_stands_through_the_seed_push_for_long(full):
    """The experiment's episodes end 0.2 s after its push; the champion also stands through the seed's
    push (20 N s at 0.1 s, both ways) to 0.85 s: tests/sim_programs.py's `short` on the experiment's
    unlimited motors (the program tests/test_walking_metrics.py and test_native.py run)."""
    result, _ = full
    exp = e2e_configs.stand()
    assert exp.biped == UNLIMITED  # the model the champion was bred on, and the shared program's
    champ = exp.encoder.decode(np.asarray(result.champion["genome"], np.float32))
    m, _ = sp.short(model.load(exp.biped), [champ] * 2, impulse_sweep([20.0, -20.0], start=0.1))
    assert bool(np.all(m.alive)) and not bool(np.any(m.diverged))
    np.testing.assert_allclose(m.time_alive, sp.SHORT.duration, rtol=1e-3)


def test_sinks_are_told_everything(full):
    result, sink = full
    exp = e2e_configs.stand()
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
        assert r.controller.K.shape == (1, 6, 12) and r.metrics["alive"].shape == (4,)  # 2 pushes x 2 starts
        assert set(r.terms) == set(exp.objective.fitness.default_weights)
        assert r.stats["generation"] == r.generation and "steps_per_s" in r.stats


def test_the_log_replays_bit_for_bit_and_champion_json_is_its_resimulation(full, capsys):
    result, _ = full
    out = result.out_dir
    assert main(["replay", str(out / LOG_NAME)]) == 0
    assert "compared bit for bit" in capsys.readouterr().out
    champ = json.loads((out / "champion.json").read_text())
    logged = read_log(out).get(champ["generation"]).summary
    assert champ["fitness"] == logged["fitness"] and champ["ga_fitness"] == logged["ga_fitness"]
    assert champ["reproduces"] is logged["reproduces"] is True
    assert champ["gene_names"] == list(read_log(out).spec().gene_names) and len(champ["genome"]) == 6
    assert champ["encoder"] == "pd" and np.asarray(champ["controller"]["K"]).shape == (1, 6, 12)


# ---- champions that do not reproduce alone, in the log ----

BOOST = 1.0  # what the population program adds to every child's score (far beyond the 1 % tolerance)


class Boosted(BipedProblem):
    """The biped, except that its population program scores every genome not in the initial population
    BOOST higher than its re-simulation alone does (tests/test_run_loop.py checks the history's side)."""

    def program_key(self):
        return ("boosted", *super().program_key())

    def evaluate(self, context, genomes):
        fit, terms, metrics = super().evaluate(context, genomes)
        new = ~jnp.any(jnp.all(genomes[:, None, :] == self.first[None], axis=-1), axis=1)
        return fit + jnp.where(new, BOOST, 0.0), terms, metrics


class _Reusing(ChampionLogger):
    """A champion logger that notes whether it wrote the run's own re-simulation."""

    reused: list

    def _resimulated(self, record):
        mine = record.resim is not None and record.resim.program == self._resim.program
        self.reused = getattr(self, "reused", []) + [mine]
        return super()._resimulated(record)


class _BoostedExperiment:
    def __init__(self, exp):
        self.exp, self.problem_ = exp, Boosted(exp)
        k_init, _ = jax.random.split(jax.random.PRNGKey(exp.seed))
        self.problem_.first = exp.initial_population(k_init)

    def settings(self):
        return self.exp.settings()

    def problem(self):
        return self.problem_


@pytest.fixture(scope="module")
def boosted(tmp_path_factory):
    exp = e2e_configs.stand("run.generations=3")
    out = tmp_path_factory.mktemp("runs") / "boosted"
    logger = e2e_configs.logger(out, exp, _Reusing)
    return exp, e2e_configs.run_stand(_BoostedExperiment(exp), out, sinks=[logger]), logger


def test_the_log_says_which_champions_reproduce_and_replays_them(boosted, capsys):
    exp, result, logger = boosted
    h = result.history.columns
    assert logger.reused and all(logger.reused)  # the run's re-simulation, written as it is
    assert h["reproduces"][0] == 1 and not h["reproduces"].all()  # a boosted child took over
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
