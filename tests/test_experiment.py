"""Experiment files: every shipped one resolves; bad ones fail before anything runs, naming the key."""

from __future__ import annotations

import json
import re
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

import jax
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjx_biped import provenance
from mjx_biped.cli.main import main
from mjx_biped.errors import ConfigError
from mjx_biped.problem import experiment

EXPERIMENTS = sorted((Path(__file__).parent.parent / "experiments").glob("*.toml"))
SMALL = {
    "run": {"name": "small", "population": 8, "generations": 2},
    "episode": {"duration": 0.2},
    "genome": {"encoder": "pd"},
}


def write(tmp_path: Path, text: str, name: str = "exp.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("path", EXPERIMENTS, ids=[p.stem for p in EXPERIMENTS])
def test_shipped_experiments_resolve_and_round_trip(path):
    exp = experiment.load(path)
    assert exp.name == path.stem
    again = experiment.resolve(tomllib.loads(exp.toml()))
    assert again.toml() == exp.toml()
    assert again.fingerprint() == exp.fingerprint()
    assert exp.encoder.size == len(exp.encoder.gene_names) > 0


ROOT = Path(__file__).parent.parent
# committed runs made under every option of today's but those added since (GA options marked quiet)
CURRENT_RUNS = sorted([*(ROOT / "results" / "walking").glob("*_rules_cpu"), ROOT / "results" / "walking" /
                       "walk_robust_staged_pd_cpu", ROOT / "results" / "standing" / "stand_robust_pd_cpu",
                       ROOT / "results" / "standing" / "stand_step_cpu"])  # fmt: skip


@pytest.mark.parametrize("run", CURRENT_RUNS, ids=[p.name for p in CURRENT_RUNS])
def test_a_committed_run_keeps_its_config_text_and_fingerprint(run):
    """An option added later (ga.mutation) leaves a recorded run's resolved config and fingerprint as they
    were, so resume, `evolve`'s finished-run check and sweep reports still know it; set off its default,
    it is recorded."""
    exp = experiment.load(run / "config.toml")
    assert exp.toml() == provenance.strip_config_header((run / "config.toml").read_text())
    assert exp.fingerprint() == json.loads((run / "summary.json").read_text())["fingerprint"]
    other = experiment.load(run / "config.toml", ["ga.mutation=cauchy"])
    assert other.config["ga"]["mutation"] == "cauchy" and other.fingerprint() != exp.fingerprint()


def test_seed_scale_and_the_seed_push():
    by_name = {p.stem: experiment.load(p) for p in EXPERIMENTS}
    for name in ("stand_ga_lqr", "stand_ga_pd", "stand_ga_pd_torque", "walk_ga_staged_linear", "walk_ga_staged_pd"):
        assert (by_name[name].population, by_name[name].generations) == (1000, 200), name
    for name in ("stand_ga_lqr", "stand_ga_pd", "stand_ga_pd_torque", "default"):
        s = by_name[name].scenarios
        assert float(s.force[0, 0]) == 20_000.0 and float(s.length[0, 0]) == pytest.approx(0.001), name
    assert by_name["stand_ga_lqr"].encoder.size == 72
    assert by_name["stand_ga_pd_torque"].objective.fitness.name == "standing_torque"


def test_defaults_are_filled():
    exp = experiment.resolve(SMALL)
    cfg = exp.config
    assert cfg["ga"]["tournament_size"] == 3 and cfg["model"]["timestep"] == 0.001
    assert cfg["genome"]["kp_bounds"] == [0.0, 5000.0]  # the encoder's own defaults
    assert set(cfg["fitness"]["weights"]) == set(exp.objective.fitness.default_weights)
    assert cfg["disturbance"]["scenarios"] == [[]]


def test_scenarios_are_padded_to_the_same_number_of_pushes():
    raw = {**SMALL, "disturbance": {"scenarios": [[{"force": 100.0}], [{"force": 1.0, "start": 0.1}, {"force": -2}]]}}
    s = experiment.resolve(raw).scenarios
    assert s.force.shape == (2, 2)
    np.testing.assert_array_equal(np.asarray(s.force), [[100.0, 0.0], [1.0, -2.0]])
    assert float(s.start[0, 0]) == 1.0 and float(s.length[1, 1]) == pytest.approx(0.001)


def test_overrides():
    raw = experiment.apply_overrides(
        SMALL,
        experiment.parse_overrides(
            ["ga.elitism=3", "genome.encoder=lqr", "fitness.weights.time=2.5", "ga.self_adaptive=true"]
        ),
    )
    exp = experiment.resolve(raw)
    assert exp.ga.elitism == 3 and exp.encoder.name == "lqr" and exp.ga.self_adaptive
    assert exp.objective.fitness.weights["time"] == 2.5
    assert SMALL["genome"]["encoder"] == "pd"  # the input is not modified
    with pytest.raises(ConfigError, match="expected table.key=value"):
        experiment.parse_overrides(["elitism=3"])


def test_init_around_a_controller_or_a_genome_file(tmp_path):
    exp = experiment.resolve({**SMALL, "genome": {"encoder": "pd", "init": "manual_pd"}})
    pop = np.asarray(exp.initial_population(jax.random.PRNGKey(0)))
    np.testing.assert_array_equal(pop[0], [1000, 1000, 1000, 100, 100, 100])
    assert np.all(pop >= exp.encoder.lower) and np.all(pop <= exp.encoder.upper) and np.ptp(pop[:, 0]) > 0
    f = tmp_path / "champion.json"
    f.write_text(json.dumps({"genome": [10, 20, 30, 1, 2, 3], "gene_names": list(exp.encoder.gene_names)}))
    exp = experiment.resolve({**SMALL, "genome": {"encoder": "pd", "init": "file", "init_file": str(f)}})
    np.testing.assert_array_equal(np.asarray(exp.initial_population(jax.random.PRNGKey(0)))[0], [10, 20, 30, 1, 2, 3])


BAD = [
    ({"rnu": {}}, r"rnu: unknown table; valid: run, model"),
    ({"ga": {"tournement_size": 3}}, r"ga\.tournement_size: unknown key; valid: selection, tournament_size"),
    ({"ga": {"tournament_size": 1}}, r"ga\.tournament_size: must be >= 2, got 1"),
    ({"ga": {"tournament_size": "3"}}, r"ga\.tournament_size: expected an integer, got str"),
    ({"ga": {"elitism": True}}, r"ga\.elitism: expected an integer, got bool"),
    ({"ga": {"mutation_rate": 1.5}}, r"ga\.mutation_rate: must be in \[0, 1\], got 1.5"),
    ({"ga": {"selection": "roulette"}}, r"ga\.selection: must be one of tournament, truncation"),
    ({"ga": {"elitism": 8}}, r"ga\.elitism: must be < run\.population \(8\), got 8"),
    ({"run": {"population": 1}}, r"run\.population: must be >= 2, got 1"),
    ({"run": {"name": "a/b"}}, r"run\.name: must be letters"),
    ({"model": {"timestep": "fast"}}, r"model\.timestep: expected a number, got str"),
    ({"model": {"timestep": -1.0}}, r"model\.timestep"),
    ({"episode": {"duration": 0.0}}, r"episode\.duration"),
    ({"log": {"interval": 3, "checkpoint_every": 10}}, r"log\.checkpoint_every: must be a multiple of log\.interval"),
    ({"disturbance": {"scenarios": [[{"force": 1.0, "strat": 0.5}]]}}, r"disturbance\.scenarios\[0\]\[0\]\.strat"),
    ({"disturbance": {"scenarios": [[{"start": 0.5}]]}}, r"disturbance\.scenarios\[0\]\[0\]\.force: missing"),
    ({"disturbance": {"scenarios": [[{"force": 1.0, "length": -1.0}]]}}, r"\.length: must be finite and >= 0"),
    ({"disturbance": {"scenarios": []}}, r"disturbance\.scenarios: needs at least one scenario"),
    ({"genome": {"encoder": "nope"}}, r"genome\.encoder: unknown encoder 'nope'; valid: .*pd"),
    ({"genome": {"encoder": "pd", "kp_bound": [0, 1]}}, r"genome\.kp_bound: unknown key for encoder 'pd'; valid:"),
    ({"genome": {"encoder": "pd", "kp_bounds": [5, 1]}}, r"genome\.kp_bounds"),
    ({"genome": {"encoder": "pd", "target": ["a", "b", "c", "d", "e", "f"]}}, r"genome\.target: expected 6 finite"),
    ({"genome": {"encoder": "staged_pd", "angle_max": [[1.0], [1.0, 2.0]]}}, r"genome\.angle_max: expected a pos"),
    ({"genome": {"init": "file"}}, r"genome\.init_file: needed"),
    ({"genome": {"init": "file", "init_file": "/no/such.json"}}, r"genome\.init_file: no such file"),
    ({"genome": {"init": "lucky"}}, r"genome\.init: must be one of random, manual_pd"),
    ({"fitness": {"name": "nope"}}, r"fitness\.name: unknown fitness 'nope'"),
    ({"fitness": {"weights": {"tiem": 1.0}}}, r"fitness\.weights: unknown term"),
    ({"fitness": {"weights": {"time": "a lot"}}}, r"fitness\.weights\.time: expected a number"),
    ({"fitness": {"aggregate": "median"}}, r"fitness\.aggregate: must be one of mean, min"),
]


@pytest.mark.parametrize("change,message", BAD, ids=[m.split(":")[0].replace("\\", "") for _, m in BAD])
def test_bad_config_names_the_key(change, message):
    raw = {k: dict(v) for k, v in SMALL.items()}
    for table, keys in change.items():
        raw.setdefault(table, {}).update(keys)
    with pytest.raises(ConfigError, match=message):
        experiment.resolve(raw)


def test_genome_file_of_the_wrong_space(tmp_path):
    f = tmp_path / "g.json"
    f.write_text(json.dumps({"genome": [1.0, 2.0]}))
    with pytest.raises(ConfigError, match=r"genome\.init_file: .*expected 6 finite genes"):
        experiment.resolve({**SMALL, "genome": {"init": "file", "init_file": str(f)}})
    f.write_text("{not json")
    with pytest.raises(ConfigError, match=r"genome\.init_file: .*not a genome file"):
        experiment.resolve({**SMALL, "genome": {"init": "file", "init_file": str(f)}})


GENES = ("a", "b", "c")
BAD_GENOME_FILES = [
    ("g.npy", lambda f: np.savez(f.with_suffix(".tmp"), genome=np.zeros(3)), r"not a genome file \(an \.npz archive"),
    ("g.npy", lambda f: np.save(f, np.array(["x", "y", "z"])), r"expected numeric genes, got dtype <U1"),
    ("g.npy", lambda f: f.write_bytes(b""), r"not a genome file \(EOFError"),
    ("g.npy", lambda f: f.write_bytes(b"\x93NUMPY garbage"), r"not a genome file"),
    (
        "g.json",
        lambda f: f.write_text('{"genome": [1, 2, 3], "gene_names": 5}'),
        r"gene_names: expected a list of strings",
    ),
    ("g.json", lambda f: f.write_text('{"genome": [1, 2, 3], "gene_names": "abc"}'), r"gene_names: expected a list"),
    ("g.json", lambda f: f.write_text('{"genome": [1, 2, 3], "gene_names": ["a", "b", 3]}'), r"gene_names: expected"),
    ("g.json", lambda f: f.write_text('{"genome": [1, 2, 3], "gene_names": ["a", "b", "d"]}'), r"gene names differ"),
    ("g.json", lambda f: f.write_text("[1, 2, 3]"), r"not a genome file \(TypeError"),
    ("g.json", lambda f: f.write_text('{"genome": [[1], [2, 3]]}'), r"not a genome file \(ValueError"),
]


@pytest.mark.parametrize(
    "name,make,message", BAD_GENOME_FILES, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(BAD_GENOME_FILES)]
)
def test_damaged_genome_files_name_the_file(tmp_path, name, make, message):
    f = tmp_path / name
    make(f)
    if f.with_suffix(".tmp.npz").exists():  # np.savez appends .npz: give the archive the .npy name
        f.with_suffix(".tmp.npz").rename(f)
    with pytest.raises(ConfigError, match=r"genome\.init_file: " + re.escape(str(f)) + ": " + message):
        experiment.load_genome(str(f), GENES)


def test_good_genome_files_load(tmp_path):
    np.save(tmp_path / "g.npy", np.array([1, 2, 3], np.int64))
    np.testing.assert_array_equal(experiment.load_genome(str(tmp_path / "g.npy"), GENES), [1, 2, 3])
    (tmp_path / "g.json").write_text('{"genome": [1, 2, 3], "gene_names": ["a", "b", "c"]}')
    assert experiment.load_genome(str(tmp_path / "g.json"), GENES).dtype == np.float32


@settings(max_examples=25, deadline=None)
@given(st.integers(-5, 40))
def test_tournament_size_range(size):
    raw = {**SMALL, "ga": {"tournament_size": size}}
    if size >= 2:
        assert experiment.resolve(raw).ga.tournament_size == size
    else:
        with pytest.raises(ConfigError, match=rf"ga\.tournament_size: must be >= 2, got {size}$"):
            experiment.resolve(raw)


@pytest.mark.parametrize(
    "text,args,message",
    [
        ("[ga]\ntournament_size = 1\n", [], "ga.tournament_size: must be >= 2, got 1"),
        ("[ga]\nmutaton_rate = 0.1\n", [], "ga.mutaton_rate: unknown key"),
        ("[ga]\nelitism = 'two'\n", [], "ga.elitism: expected an integer"),
        ("[ga\nelitism = 2\n", [], "damaged TOML"),
        ("", ["--set", "ga.crossover_rate=2"], "ga.crossover_rate: must be in [0, 1], got 2.0"),
        ("", ["--set", "ga.bogus=1"], "ga.bogus: unknown key"),
    ],
)
def test_cli_exits_2_naming_the_key(tmp_path, capsys, text, args, message):
    p = write(tmp_path, text)
    assert main(["evolve", str(p), "--out", str(tmp_path / "run"), "--quiet", *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "run").exists()  # nothing written


def test_cli_missing_experiment_file(tmp_path, capsys):
    assert main(["evolve", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml: no such experiment file" in capsys.readouterr().err


@pytest.mark.parametrize(
    "fitness, scenarios, warns",
    [
        ("standing", "[[]]", True),  # no push at all: every genome standing still scores alike
        ("standing_torque", "[[{ force = 0.0, start = 0.1 }], []]", True),  # a zero force pushes nothing
        ("standing", "[[], [{ force = 500.0, start = 0.1 }]]", False),
        ("walking", "[[]]", False),  # walking ranks by distance, pushes or not
    ],
)
def test_an_experiment_that_cannot_rank_warns_once(tmp_path, capsys, fitness, scenarios, warns):
    text = f'[run]\npopulation = 8\n[genome]\nencoder = "pd"\n[fitness]\nname = "{fitness}"\n'
    experiment.load(write(tmp_path, text + f"[disturbance]\nscenarios = {scenarios}\n"))
    err = capsys.readouterr().err
    if warns:
        assert err.count("\n") == 1 and err.startswith("warning: disturbance.scenarios: no scenario pushes")
        assert "cannot rank" in err
    else:
        assert err == ""


def test_shipped_standing_experiments_do_not_warn(capsys):
    for name in ("default", "stand_ga_pd", "stand_ga_pd_torque", "stand_ga_lqr"):
        experiment.load(Path(__file__).parent.parent / "experiments" / f"{name}.toml")
    assert capsys.readouterr().err == ""
