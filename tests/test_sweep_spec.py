"""Sweep files: members expand in order (seeds x grid x zip), and every bad file is one ConfigError line naming
the sweep file and the key, before anything runs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import e2e_configs
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mjx_biped.errors import ConfigError
from mjx_biped.sweep import spec

SWEEPS = Path(__file__).parent.parent / "experiments" / "sweeps"
# small and quick to resolve; pushed, so the standing fitness can rank genomes (no warning)
BASE = """
[run]
name = "base_name"
generations = 3
population = 8
[disturbance]
scenarios = [[{ force = 20000.0 }]]
[ga]
elitism = 1
"""


def sweep_file(tmp_path: Path, text: str, name: str = "sweep.toml", base: str = BASE) -> Path:
    (tmp_path / "base.toml").write_text(base)
    p = tmp_path / name
    p.write_text('base = "base.toml"\n' + text)
    return p


def error(path: Path) -> str:
    with pytest.raises(ConfigError) as e:
        spec.load(path)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{path}: "), msg
    return msg


def test_members_are_seeds_x_grid_x_zip_in_file_order(tmp_path):
    p = sweep_file(
        tmp_path,
        """seeds = [0, 1]
[set]
"run.generations" = 5
[grid]
"ga.mutation_scale" = [0.25, 0.5, 1.0]
"ga.elitism" = [1, 2]
[zip]
"fitness.weights.time" = [10.0, 5.0]
"fitness.weights.pose" = [1.0, 2.0]
""",
    )
    s = spec.load(p)
    assert (s.name, s.path, s.base, s.out, s.target) == (
        "sweep",
        p,
        tmp_path / "base.toml",
        Path("results/sweeps/sweep"),
        None,
    )
    assert s.fixed == {"run.generations": 5}
    assert len(s.members) == 2 * 3 * 2 * 2
    assert [m.index for m in s.members] == list(range(24)) and s.members[13].name == "m013"
    first, last = s.members[0], s.members[-1]
    assert list(first.overrides) == ["run.seed", "ga.mutation_scale", "ga.elitism", "fitness.weights.time",
                                     "fitness.weights.pose"]  # fmt: skip
    assert list(first.overrides.values()) == [0, 0.25, 1, 10.0, 1.0]
    assert list(s.members[1].overrides.values()) == [0, 0.25, 1, 5.0, 2.0]  # zip fastest
    assert list(s.members[2].overrides.values()) == [0, 0.25, 2, 10.0, 1.0]  # then the last grid key
    assert list(s.members[12].overrides.values()) == [1, 0.25, 1, 10.0, 1.0]  # seeds outermost
    assert list(last.overrides.values()) == [1, 1.0, 2, 5.0, 2.0]
    exp = s.members[13].experiment
    assert (exp.name, exp.seed, exp.generations, exp.ga.mutation_scale, exp.ga.elitism) == ("sweep.m013", 1, 5, 0.25, 1)
    assert exp.objective.fitness.weights["time"] == 5.0 and exp.objective.fitness.weights["pose"] == 2.0
    assert exp.population == 8  # from the base


def test_nested_tables_and_quoted_keys_are_the_same(tmp_path):
    quoted = spec.load(
        sweep_file(tmp_path, '[set]\n"run.generations" = 4\n[grid]\n"fitness.weights.time" = [1.0, 2.0]')
    )
    nested = spec.load(sweep_file(tmp_path, "[set.run]\ngenerations = 4\n[grid.fitness.weights]\ntime = [1.0, 2.0]"))
    mixed = spec.load(
        sweep_file(tmp_path, '[set]\nrun = {generations = 4}\n[grid.fitness]\n"weights.time" = [1.0, 2.0]')
    )
    for s in (nested, mixed):
        assert s.fixed == quoted.fixed == {"run.generations": 4}
        assert [m.overrides for m in s.members] == [{"fitness.weights.time": 1.0}, {"fitness.weights.time": 2.0}]
        assert [m.experiment.config for m in s.members] == [m.experiment.config for m in quoted.members]


def test_no_grid_is_one_member_and_header_keys(tmp_path):
    s = spec.load(sweep_file(tmp_path, 'name = "mine"\nout = "elsewhere/x"\ntarget = 9\n', name="file.toml"))
    assert (s.name, s.out, s.target, len(s.members)) == ("mine", Path("elsewhere/x"), 9.0, 1)
    m = s.members[0]
    assert (m.name, m.overrides, m.experiment.name, m.experiment.generations) == ("m000", {}, "mine.m000", 3)
    assert spec.load(s.path, out=tmp_path / "o").out == tmp_path / "o"


def test_candidates_may_be_whole_values(tmp_path):
    s = spec.load(sweep_file(tmp_path, '[grid]\n"disturbance.scenarios" = [[[{force = 1.0}]], [[{force = -1.0}], []]]'))
    assert [len(m.experiment.config["disturbance"]["scenarios"]) for m in s.members] == [1, 2]
    assert spec.describe(s.members[0].overrides) == "disturbance.scenarios=[[{force = 1.0}]]"


MANY = (
    f'[grid]\n"ga.mutation_scale" = [{", ".join(f"{i}.5" for i in range(101))}]\n'
    f'"run.seed" = [{", ".join(map(str, range(100)))}]'
)
BAD = {
    "unknown top key": ("grids = 1", "grids: unknown key; valid: base, name, out, target, seeds, set, grid, zip"),
    "not a list": (
        '[grid]\n"ga.mutation_scale" = 0.5',
        "grid.ga.mutation_scale: expected a non-empty array of values, got 0.5",
    ),
    "nested not a list": ("[grid.ga]\nmutation_scale = 0.5", "grid.ga.mutation_scale: expected a non-empty array"),
    "empty list": ('[zip]\n"ga.elitism" = []', "zip.ga.elitism: expected a non-empty array of values, got []"),
    "empty seeds": ("seeds = []", "seeds: expected a non-empty array of values, got []"),
    "grid not a table": ("grid = [1]", "grid: expected a table of dotted keys, got [1]"),
    "zip lengths": (
        '[zip]\n"ga.elitism" = [1, 2]\n"ga.mutation_scale" = [1.0]',
        "zip: zip.ga.elitism has 2 values but zip.ga.mutation_scale has 1",
    ),
    "set and grid": (
        '[set]\n"ga.elitism" = 1\n[grid]\n"ga.elitism" = [1, 2]',
        "grid.ga.elitism: also given as set.ga.elitism",
    ),
    "grid and zip": (
        '[grid]\n"ga.elitism" = [1]\n[zip]\n"ga.elitism" = [2]',
        "zip.ga.elitism: also given as grid.ga.elitism",
    ),
    "seeds and grid": ('seeds = [0]\n[grid]\n"run.seed" = [1]', "grid.run.seed: also given as seeds"),
    "seeds and set": ('seeds = [0]\n[set]\n"run.seed" = 1', "seeds: also given as set.run.seed"),
    "overlap": (
        '[set]\n"fitness.weights.time" = 1.0\n[grid]\n"fitness.weights" = [{pose = 1.0}]',
        "grid.fitness.weights: overlaps set.fitness.weights.time",
    ),
    "twice": ('[set]\n"ga.elitism" = 1\n[set.ga]\nelitism = 2', "set.ga.elitism: given twice"),
    "run.name set": (
        '[set]\n"run.name" = "x"',
        "set.run.name: run.name cannot be set or varied: members are named by the sweep",
    ),
    "run.name varied": ("[grid.run]\nname = ['a', 'b']", "grid.run.name: run.name cannot be set or varied"),
    "not dotted": ("[set]\nga = 1", "set.ga: expected a dotted key table.key"),
    "empty part": ('[set]\n"ga..elitism" = 1', "set.ga..elitism: expected a dotted key"),
    "duplicates": (
        '[grid]\n"ga.mutation_scale" = [0.5, 1.0, 0.5]',
        "grid.ga.mutation_scale: duplicate value 0.5 (entries 0 and 2)",
    ),
    "int and float alike": ('[grid]\n"ga.mutation_scale" = [1, 1.0]', "grid.ga.mutation_scale: duplicate value 1.0"),
    "duplicate seeds": ("seeds = [0, 1, 0]", "seeds: duplicate value 0"),
    "duplicate zip rows": (
        '[zip]\n"ga.elitism" = [1, 2, 1]\n"ga.mutation_scale" = [1.0, 2.0, 1.0]',
        "zip (ga.elitism, ga.mutation_scale): duplicate value [1, 1.0] (entries 0 and 2)",
    ),
    "target inf": ("target = inf", "target: must be finite, got inf"),
    "target nan": ("target = nan", "target: must be finite, got nan"),
    "target string": ('target = "high"', 'target: expected a number, got "high"'),
    "target bool": ("target = true", "target: expected a number, got true"),
    "name": ('name = "a b"', 'name: "a b" is not a run name'),
    "out": ("out = 3", "out: expected a directory (a string), got 3"),
    "too many": (MANY, "10100 members (101 x 100 x 1); at most 10000"),
    "member fails": (
        '[grid]\n"ga.mutation_scale" = [1.0, -1.0]',
        "member m001 (ga.mutation_scale=-1.0): ga.mutation_scale: must be >= 0, got -1.0",
    ),
    "member unknown key": (
        '[grid]\n"ga.mutaton" = [1]',
        "member m000 (ga.mutaton=1): ga.mutaton: unknown key; valid: selection",
    ),
    "set fails every member": ('[set]\n"ga.elitism" = -1', "member m000: ga.elitism: must be >= 0, got -1"),
    "set into a value": ('[set]\n"run.generations.x" = 1', "set: run.generations.x: generations is not a table"),
}


@pytest.mark.parametrize("text,expected", BAD.values(), ids=BAD.keys())
def test_bad_sweep_files(tmp_path, text, expected):
    assert expected in error(sweep_file(tmp_path, text))


def test_bad_files(tmp_path):
    assert error(tmp_path / "none.toml") == f"{tmp_path / 'none.toml'}: no such sweep file"
    p = tmp_path / "s.toml"
    p.write_text("seeds = [0, 1")
    assert error(p).startswith(f"{p}: damaged TOML: ")
    p.write_bytes(b'base = "\xff"')
    assert error(p).startswith(f"{p}: not UTF-8 text: ")
    p.write_text("seeds = [0]")
    assert error(p) == f"{p}: base: missing (the base experiment file, relative to the sweep file)"
    p.write_text("base = 1")
    assert error(p) == f"{p}: base: expected a path (a string), got 1"
    p.write_text('base = "nope.toml"')
    assert error(p) == f"{p}: base: {tmp_path / 'nope.toml'}: no such experiment file"
    p.write_text('base = "."')
    assert error(p) == f"{p}: base: {tmp_path}: no such experiment file"
    damaged = sweep_file(tmp_path, "", base="[run\n")
    assert error(damaged).startswith(f"{damaged}: base: {tmp_path / 'base.toml'}: damaged TOML: ")
    bad_stem = sweep_file(tmp_path, "", name="my sweep.toml")
    assert 'name: the file\'s stem "my sweep" is not a run name' in error(bad_stem)


def test_warnings_once_per_distinct_warning(tmp_path, capsys):
    s = spec.load(sweep_file(tmp_path, "seeds = [0, 1, 2]", base="[run]\npopulation = 4\n[ga]\nelitism = 1\n"))
    err = capsys.readouterr().err.splitlines()
    assert len(s.members) == 3 and len(err) == 1
    assert err[0].startswith("warning: ") and "disturbance.scenarios: no scenario pushes" in err[0]
    assert err[0].endswith("(3 of 3 members)")


def test_shipped_sweeps_load():
    stand = spec.load(SWEEPS / "sweep_stand_ga_pd.toml")
    assert len(stand.members) == 16 and stand.target is not None
    assert {m.experiment.population for m in stand.members} == {1000}
    assert stand.members[5].overrides == {"run.seed": 1, "ga.mutation_scale": 0.5}
    walk = spec.load(SWEEPS / "sweep_walk_weights.toml")
    assert walk.members[0].experiment.objective.fitness.name == "walking" and len(walk.members) == 8


def toml(v) -> str:
    """A TOML value (inline tables and arrays) for the property test."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml(x)}" for k, x in v.items()) + "}"
    return str(v)


KEYS = ["run.seed", "run.generations", "run.name", "ga.mutation_scale", "ga.elitism", "ga.selection", "ga",
        "fitness.weights", "fitness.weights.time", "fitness.name", "disturbance.scenarios", "genome.encoder",
        "genome.stages", "model.motor_limit", "episode.duration", "nope.x", "ga..x", "", "run.seed.x"]  # fmt: skip
SCALARS = st.one_of(
    st.booleans(), st.integers(-3, 5), st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(["pd", "x", ""])
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.sampled_from(["force", "time", "a"]), inner, max_size=2)
    ),
    max_leaves=6,
)  # noqa: E501
TABLES = st.dictionaries(st.sampled_from(KEYS), VALUES | st.lists(VALUES, min_size=1, max_size=3), max_size=3)


def mostly(valid: st.SearchStrategy, odd: st.SearchStrategy = VALUES) -> st.SearchStrategy:
    """`valid` three times in four: most odd files then get as far as resolving members."""
    return st.integers(0, 3).flatmap(lambda i: odd if i == 0 else valid)


DOCS = st.fixed_dictionaries(
    {"base": mostly(st.just("base.toml"), st.sampled_from(["missing.toml", "", "."]) | VALUES)},
    optional={
        "name": mostly(st.sampled_from(["ok", "a.b-c_1"]), st.sampled_from(["a b", "", ".x"]) | VALUES),
        "out": mostly(st.just("out"), VALUES),
        "target": mostly(st.floats(-10, 10)),
        "seeds": mostly(st.lists(st.integers(0, 5), min_size=1, max_size=3)),
        "set": mostly(TABLES),
        "grid": mostly(TABLES),
        "zip": mostly(TABLES),
    },
)
FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def loads_or_config_error(path: Path) -> None:
    try:
        spec.load(path)
    except ConfigError as e:
        assert "\n" not in str(e) and str(e).startswith(f"{path}: ")


@FAST
@given(doc=DOCS)
def test_odd_sweep_files_load_or_raise_config_error(tmp_path, doc):
    (tmp_path / "base.toml").write_text(BASE)
    p = tmp_path / "odd.toml"
    p.write_text("".join(f"{k} = {toml(v)}\n" for k, v in doc.items()))
    loads_or_config_error(p)


@FAST
@given(data=st.binary(max_size=200) | st.text(alphabet='base="toml.[]{},=\n 01', max_size=80))
def test_random_bytes_load_or_raise_config_error(tmp_path, data):
    (tmp_path / "base.toml").write_text(BASE)
    p = tmp_path / "bytes.toml"
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    loads_or_config_error(p)


def test_command_sets_join_the_file_set(tmp_path):
    """`mjx-biped sweep --set k=v`: added to [set] for every member, replacing a [set] key of that name;
    a key the file varies is refused, naming it."""
    p = sweep_file(tmp_path, 'seeds = [0, 1]\n[set]\n"run.generations" = 5\n"ga.elitism" = 2\n')
    s = spec.load(p, sets=[(["run", "generations"], 2), (["run", "population"], 12)])
    assert s.fixed == {"ga.elitism": 2, "run.generations": 2, "run.population": 12}
    assert [(m.experiment.generations, m.experiment.population, m.experiment.ga.elitism) for m in s.members] == [
        (2, 12, 2),
        (2, 12, 2),
    ]
    with pytest.raises(ConfigError, match=r"sweep.toml: seeds: also given as --set run.seed"):
        spec.load(p, sets=[(["run", "seed"], 3)])
    with pytest.raises(ConfigError, match=r"member m000 \(run.seed=0\): run.population: must be >= 2, got -1"):
        spec.load(p, sets=[(["run", "population"], -1)])


def test_study_sweeps_are_five_seeds_with_seed_0_first():
    """experiments/sweeps/study_*.toml (experiments/study.py): every GA row of the seed study, 5 seeds."""
    files = sorted(SWEEPS.glob("study_*.toml"))
    assert len(files) == 7
    for f in files:
        with e2e_configs.compiling("lqr_study"):  # GA LQR from the analytic LQR: tests/test_study_rows.py's too
            s = spec.load(f)
        seeds = [m.experiment.seed for m in s.members]
        assert seeds[0] == 0 and sorted(set(seeds)) == [0, 1, 2, 3, 4], f.name
        assert {m.experiment.population for m in s.members} == {1000}, f.name
        assert {m.experiment.generations for m in s.members} == {200}, f.name
