"""`mjx-biped sweep` end to end on the toy problem (3 generations of 12 or 8 genomes: seconds).

One sweep of six members is run once (module fixture) and reused: its members differ in two GA
parameters and the toy's target (all traced: one program) and in the population (static: a
second program). Checked against it: each member run alone (bit-identical), the compiles
(counted as XLA backend compiles through `jax.monitoring`), the grouping and report, an
interrupted and resumed copy. A biped sweep's members log champions that replay
(tests/test_sweep_biped.py). Bad sweep files fail before anything compiles. Sharding over 4 forced
CPU devices and `jax.distributed` over 2 local processes run in subprocesses
(tests/sharded_sweep_check.py, tests/distributed_check.py).
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest
import suite_codegen
from test_run_loop import assert_same_run, deterministic

from mjx_biped.cli.main import main
from mjx_biped.problem import experiment
from mjx_biped.problem.history import TIMING
from mjx_biped.run import loop as run_loop
from mjx_biped.run.generation import Generations
from mjx_biped.sweep import report, spec
from mjx_biped.sweep.progress import SweepProgress
from mjx_biped.sweep.runner import SweepOptions, run_sweep

TESTS = Path(__file__).parent
ROOT = TESTS.parent

BASE = """
problem = "toy"

[run]
seed = 0
generations = 3
population = 12

[toy]
genes = 6
function = "rastrigin"

[log]
interval = 1
checkpoint_every = 2

[ga]
elitism = 4  # 8 children of 12: splits over 4 devices (tests/sharded_sweep_check.py)
"""

# m000 is the base; m002, m003, m005 each change one traced value (two GA params, the toy's target);
# m001 and m004 have another population, so another program: groups [m000 m002 m003 m005], [m001 m004]
SWEEP = """
base = "base.toml"

[zip]
"run.population" = [12, 8, 12, 12, 8, 12]
"ga.mutation_scale" = [0.5, 0.5, 1.0, 0.5, 1.0, 0.5]
"toy.target" = [0.5, 0.5, 0.5, 0.2, 0.5, 0.5]
"ga.blx_alpha" = [0.5, 0.5, 0.5, 0.5, 0.5, 0.1]
"""
GROUPS = [["m000", "m002", "m003", "m005"], ["m001", "m004"]]
VARIED = {"m002": "ga.mutation_scale", "m003": "toy.target", "m005": "ga.blx_alpha"}

# 4 members of one program for the 4-device subprocess: seeds x (GA param and target)
SHARDED_SWEEP = """
base = "base.toml"
seeds = [0, 1]

[zip]
"ga.mutation_scale" = [0.5, 1.0]
"toy.target" = [0.5, 0.2]
"""

COMPILE_EVENT = "/jax/core/compile/backend_compile_duration"  # jax._src.dispatch.BACKEND_COMPILE_EVENT
CHUNKS = ("jit(_run)", "jit(<lambda>)")  # Generations.run (one run) and the vmapped chunk (a group)
ALONE = "jit(_alone)"  # the toy's re-simulation alone


class Compiles:
    """Every XLA backend compile (an in-memory cache miss of jit/lower().compile()), by function name."""

    def __init__(self):
        self.names: list[str] = []

    def __call__(self, event: str, duration: float, **kw) -> None:
        if event == COMPILE_EVENT:
            self.names.append(str(kw.get("fun_name")))

    @contextlib.contextmanager
    def during(self):
        got: list[str] = []
        start = len(self.names)
        try:
            yield got
        finally:
            got.extend(self.names[start:])


class Display:
    """What SweepProgress needs of its display: every message kept."""

    def __init__(self):
        self.lines: list[str] = []

    def message(self, text: str) -> None:
        self.lines.append(text)

    def close(self) -> None:
        pass


class StopAfter(SweepProgress):
    """Ctrl-C once every member of group `group` has reported generation `generation` (the group's line)."""

    def __init__(self, display, group: int, generation: int):
        super().__init__(display)
        self.stop_group, self.stop_generation, self.seen = group, generation, set()

    def report(self, name, generation, best_ever, steps_per_s, eta_s):
        super().report(name, generation, best_ever, steps_per_s, eta_s)
        if self.group == self.stop_group and generation == self.stop_generation:
            self.seen.add(name)
            if len(self.seen) == len(self.names):
                raise KeyboardInterrupt


class SignalMidGroup(SweepProgress):
    """A real Ctrl-C (SIGINT to this process) while the first member of group `group` reports generation
    `generation`: the group's other members have not taken that chunk in yet."""

    def __init__(self, display, group: int, generation: int):
        super().__init__(display)
        self.stop_group, self.stop_generation, self.sent = group, generation, False

    def report(self, name, generation, best_ever, steps_per_s, eta_s):
        super().report(name, generation, best_ever, steps_per_s, eta_s)
        if self.group == self.stop_group and generation == self.stop_generation and not self.sent:
            self.sent = True
            os.kill(os.getpid(), signal.SIGINT)


def write_sweep(folder: Path, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "base.toml").write_text(BASE)
    (folder / "sw.toml").write_text(text)
    return folder / "sw.toml"


def member_files(folder: Path) -> dict:
    """What a member folder holds that must not depend on how it was run: its last checkpoint's arrays
    (GA state, history, champions; not the history's timing), history.csv but its timing, champion.json."""
    last = sorted((folder / "checkpoints").glob("gen_*.npz"))[-1]
    with np.load(last, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files if k != "meta" and k.removeprefix("history.") not in TIMING}
    with open(folder / "history.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    table = [{k: v for k, v in r.items() if k not in TIMING} for r in rows]
    return {"checkpoint": last.name, "arrays": arrays, "csv": table,
            "champion": json.loads((folder / "champion.json").read_text())}  # fmt: skip


def assert_same_files(a: dict, b: dict, what: str) -> None:
    assert a["checkpoint"] == b["checkpoint"], what
    assert sorted(a["arrays"]) == sorted(b["arrays"]), what
    for k in a["arrays"]:
        np.testing.assert_array_equal(a["arrays"][k], b["arrays"][k], err_msg=f"{what}: {k}")
    assert a["csv"] == b["csv"], what
    assert a["champion"] == b["champion"], what


def mtimes(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(autouse=True, scope="module")
def _keep_compiled_programs():
    """The sweep runner frees every compiled program after each group (`run_loop.clear_programs`,
    `jax.clear_caches`: a long CPU sweep would run out of memory mappings, tests/conftest.py); this
    module holds a handful, so it keeps them: a group, a run alone or a replay after another finds
    the re-simulation compiled (~20 s each here). conftest frees them after the module."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(run_loop, "clear_programs", lambda: None)
        mp.setattr(jax, "clear_caches", lambda: None)
        yield


@pytest.fixture(scope="module")
def compiles():
    c = Compiles()
    jax.monitoring.register_event_duration_secs_listener(c)
    yield c
    jax.monitoring.unregister_event_duration_listener(c)


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory) -> Path:
    return write_sweep(tmp_path_factory.mktemp("sweep"), SWEEP)


@pytest.fixture(scope="module")
def swept(sweep_file, compiles):
    """The whole sweep, uninterrupted, logging champions: (sweep, SweepResult, compiles, progress lines)."""
    sweep = spec.load(sweep_file, out=sweep_file.parent / "out")
    display = Display()
    with compiles.during() as names:
        result = run_sweep(sweep, SweepOptions(mcap=True), SweepProgress(display))
    return sweep, result, names, display.lines


@pytest.fixture(scope="module")
def alone(swept, compiles):
    """The first program's members, each run alone by run_evolution: {name: (RunResult, compiles)}."""
    sweep = swept[0]
    out = {}
    for m in sweep.members:
        if m.name in GROUPS[0]:
            with compiles.during() as names:
                res = run_loop.run_evolution(m.experiment, sweep.out.parent / "alone" / m.name)
            out[m.name] = (res, names)
    return out


def test_a_batched_member_equals_its_run_alone(swept, alone):
    sweep, result, _, _ = swept
    for name, (res, _) in alone.items():
        assert_same_run(result.results[name], res)  # history (but timing), champions, GA state, champion.json
        assert json.loads((sweep.out / name / "champion.json").read_text()) == res.champion
    # each varied member really differs from the base in its own run: all three traced paths carry data
    base = deterministic(result.results["m000"].history)
    for name, key in VARIED.items():
        other = deterministic(result.results[name].history)
        assert not np.array_equal(other["fitness_mean"], base["fitness_mean"]), key


def test_traced_changes_share_one_program_and_one_compiled_chunk(swept, alone):
    sweep, _, sweep_compiles, _ = swept
    exps = {m.name: m.experiment for m in sweep.members}
    keys = {run_loop.program_key(exps[n].settings(), exps[n].problem()) for n in GROUPS[0]}
    assert len(keys) == 1
    gens = run_loop.generations_for(exps["m000"].settings(), exps["m000"].problem())
    assert all(run_loop.generations_for(exps[n].settings(), exps[n].problem()) is gens for n in GROUPS[0])
    # one program per group, though group 1's members differ in two GA params and the target
    assert sorted(n for n in sweep_compiles if n in CHUNKS) == ["jit(<lambda>)", "jit(<lambda>)"]
    # run alone: the first member compiles the one-run chunk once; the others (a GA param, the target)
    # compile no chunk, nor the re-simulation (its target is traced too)
    names = [n for n, _ in alone.items()]
    assert names[0] == "m000"
    assert [c for c in alone["m000"][1] if c in CHUNKS] == ["jit(_run)"]
    for n in names[1:]:
        assert alone[n][1] == [], (n, VARIED[n], alone[n][1])
    one_run = [sig for sig in gens._compiled if sig[1] is False]  # Generations.compile's key: (k, batched, ...)
    assert len(one_run) == 1
    assert sweep_compiles.count(ALONE) <= 1  # one re-simulation program, whatever else varies


def _variant(base: Path, *overrides: str):
    return experiment.load(base, list(overrides))


@pytest.mark.parametrize(
    "override, same",
    [
        ("ga.mutation_scale=2.0", True),
        ("ga.mutation_rate=0.5", True),
        ("ga.crossover_rate=0.5", True),
        ("ga.blx_alpha=0.1", True),
        ("toy.target=0.1", True),
        ("run.seed=7", True),
        ("run.population=8", False),
        ("ga.elitism=2", False),
        ("ga.selection='truncation'", False),
        ("ga.tournament_size=5", False),
        ("toy.genes=5", False),
        ("toy.function='sphere'", False),
    ],
)
def test_program_key_static_and_traced(sweep_file, override, same):
    base_path = sweep_file.parent / "base.toml"
    a, b = _variant(base_path), _variant(base_path, override)
    key = lambda e: run_loop.program_key(e.settings(), e.problem())  # noqa: E731
    assert (key(a) == key(b)) is same
    program = lambda e: run_loop.generations_for(e.settings(), e.problem())  # noqa: E731
    assert (program(a) is program(b)) is same


def test_groups_run_one_after_another_and_the_report_lists_all(swept):
    sweep, result, _, lines = swept
    assert result.groups == GROUPS and result.kept == []
    assert sorted(result.results) == [m.name for m in sweep.members]
    starts = [i for i, line in enumerate(lines) if line.startswith("group ") and " of 2: members " in line]
    assert [lines[i] for i in starts] == [
        "group 1 of 2: members m000, m002, m003, m005; generations 0..2",
        "group 2 of 2: members m001, m004; generations 0..2",
    ]
    gen_lines = [(i, line) for i, line in enumerate(lines) if " gen " in line and line.startswith("group ")]
    assert [line.split()[0:4] for _, line in gen_lines] == [["group", f"{g}/2", "gen", str(n)] for g in (1, 2)
                                                            for n in range(3)]  # fmt: skip
    assert all(i < starts[1] for i, line in gen_lines if line.startswith("group 1/2"))  # group 1 done first
    # each group's first line has no ETA (no generation's time measured yet), later ones do
    etas = [("ETA" in line) for _, line in gen_lines]
    assert etas == [False, True, True] * 2 and all(" re-simulated best ever: top " in x for _, x in gen_lines)
    for name in GROUPS[1]:
        assert result.results[name].state.ga.pool.genomes.shape == (8, 6)
    rows = report.rows(sweep)
    assert [r["member"] for r in rows] == [m.name for m in sweep.members]
    assert all(r["status"] == "complete" and r["generations_done"] == 3 for r in rows)
    md = (sweep.out / "sweep.md").read_text()
    assert all(f"| {m.name} |" in md for m in sweep.members)
    assert {p.name for p in result.written} >= {"sweep.md", "sweep.csv"}


def test_an_interrupted_sweep_resumes_to_the_same_results(swept, tmp_path, capsys):
    full = swept[0]
    path = write_sweep(tmp_path, SWEEP)
    out = tmp_path / "out"
    sweep = spec.load(path, out=out)
    display = Display()
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, SweepOptions(mcap=False), StopAfter(display, group=2, generation=1))
    statuses = {r["member"]: r["status"] for r in report.rows(sweep)}
    assert statuses == {n: "complete" for n in GROUPS[0]} | {n: "interrupted" for n in GROUPS[1]}
    for name in GROUPS[1]:
        assert [p.name for p in (out / name / "checkpoints").glob("*.npz")] == ["gen_000002.npz"]
    before = {n: mtimes(out / n) for n in GROUPS[0]}

    assert main(["sweep", str(path), "--out", str(out), "--no-mcap"]) == 0
    printed = capsys.readouterr().out
    assert "kept 4 complete member(s) (same config and code): m000, m002, m003, m005" in printed
    for name in GROUPS[1]:
        assert f"[{name}] resuming sw.{name} at generation 2" in printed
    assert "group 1 of 1: members m001, m004; generations 2..2" in printed
    assert "2 member(s) run in 1 group(s), 4 kept" in printed
    assert {n: mtimes(out / n) for n in GROUPS[0]} == before  # kept members were not touched
    for m in sweep.members:
        assert_same_files(member_files(out / m.name), member_files(full.out / m.name), m.name)
    assert all(r["status"] == "complete" for r in report.rows(sweep))


def test_ctrl_c_mid_chunk_leaves_a_groups_members_at_one_generation(swept, tmp_path, capsys):
    # (the campaign's SIGINT once left one member a generation ahead of the other: they resumed apart)
    old = signal.signal(signal.SIGINT, signal.default_int_handler)  # Python's own, as in `mjx-biped sweep`
    try:
        path = write_sweep(tmp_path, SWEEP)
        out = tmp_path / "out"
        with pytest.raises(KeyboardInterrupt):
            progress = SignalMidGroup(Display(), group=2, generation=1)
            run_sweep(spec.load(path, out=out), SweepOptions(mcap=False), progress)
    finally:
        signal.signal(signal.SIGINT, old)
    for name in GROUPS[1]:
        assert [p.name for p in (out / name / "checkpoints").glob("*.npz")] == ["gen_000002.npz"], name
    assert main(["sweep", str(path), "--out", str(out), "--no-mcap"]) == 0
    assert "group 1 of 1: members m001, m004; generations 2..2" in capsys.readouterr().out
    for m in GROUPS[1]:
        assert_same_files(member_files(out / m), member_files(swept[0].out / m), m)


BAD = {
    "not a list": ('[grid]\n"ga.mutation_scale" = 0.5\n', "grid.ga.mutation_scale: expected a non-empty array"),
    "bad member": ('[grid]\n"ga.mutation_scale" = [0.5, -1.0]\n',
                   "member m001 (ga.mutation_scale=-1.0): ga.mutation_scale: must be >= 0"),
    "unknown key": ('[set]\n"ga.mutation_scal" = 1.0\n', "ga.mutation_scal"),
    "unknown top key": ('seed = [0, 1]\n', "seed"),
    "name in set": ('[set]\n"run.name" = "x"\n', "run.name"),
}  # fmt: skip


@pytest.fixture
def no_compile(monkeypatch):
    def boom(*args, **kwargs):
        raise AssertionError("compiled before the sweep file was checked")

    monkeypatch.setattr(run_loop, "generations_for", boom)
    monkeypatch.setattr(Generations, "compile", boom)
    monkeypatch.setattr(jax.stages.Lowered, "compile", boom)


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_sweep_file_is_one_line_exit_2_before_any_compile(tmp_path, capsys, no_compile, case):
    text, expected = BAD[case]
    path = write_sweep(tmp_path, 'base = "base.toml"\n' + text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert expected in err and str(path) in err, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("devices, expected", [("0", "--devices: must be >= 1, got 0"),
                                               ("99", "--devices: must be in 1..")])  # fmt: skip
def test_bad_devices_is_exit_2_before_any_member_is_touched(tmp_path, capsys, no_compile, devices, expected):
    path = write_sweep(tmp_path, SWEEP)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--devices", devices]) == 2
    err = capsys.readouterr().err
    assert expected in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("pair, expected", [("bogus", "--set 'bogus': expected table.key=value"),
                                            ("ga.elitism=-1", "member m000 (run.population=12, ")])  # fmt: skip
def test_a_bad_command_set_is_exit_2_before_any_member_is_touched(tmp_path, capsys, no_compile, pair, expected):
    path = write_sweep(tmp_path, SWEEP)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--set", pair]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and expected in err and err.count("\n") == 1, err
    assert not (tmp_path / "out").exists()


def test_dry_run_lists_members_and_programs(tmp_path, capsys, no_compile):
    path = write_sweep(tmp_path, SWEEP)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"sw: 6 member(s) of {tmp_path / 'base.toml'} in 2 program(s) -> {tmp_path / 'out'}"
    assert lines[1].startswith("  m000: run.population=12, ga.mutation_scale=0.5, toy.target=0.5, ")
    assert [line.split(":")[0].strip() for line in lines[1:7]] == [f"m{i:03d}" for i in range(6)]
    assert lines[7:] == ["  program 1: m000, m002, m003, m005", "  program 2: m001, m004"]
    assert not (tmp_path / "out").exists()


def _subprocess_env(devices: int) -> dict:
    env = suite_codegen.shipped_env(os.environ)  # what users run: their bits are the promise checked
    env["XLA_FLAGS"] = f"{env.get('XLA_FLAGS', '')} --xla_force_host_platform_device_count={devices}".strip()
    env["JAX_PLATFORMS"] = "cpu"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    return env


def test_sharded_over_4_devices_equals_one_device(tmp_path):
    path = write_sweep(tmp_path, SHARDED_SWEEP)
    proc = subprocess.run(
        [sys.executable, str(TESTS / "sharded_sweep_check.py"), str(path), str(tmp_path / "out")],
        env=_subprocess_env(4), cwd=tmp_path, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    got = json.loads(next(line for line in proc.stdout.splitlines() if line.startswith("RESULT "))[7:])
    assert got["devices"] == 4 and got["platform"] == "cpu"
    # the sweep: one group of 4 members, split 1 member per device; then the same on one device
    assert got["sweep_groups"] == [[["m000", "m001", "m002", "m003"]]] * 2
    (split,), (whole,) = got["sweep_placements"]
    assert split == {"batched": True, "members": 4, "arg_devices": 4, "arg_split": True, "compiled_devices": 4,
                     "children_split": False, "shards": [[1, 12, 6]]}  # fmt: skip
    assert whole["arg_devices"] == 1 and whole["compiled_devices"] == 1
    # whole members per device: nothing is reduced across devices, every number is bit-identical
    for name, diff in got["sweep"].items():
        assert diff == {"columns": {}, "champions": True, "state_differs": [], "champion_json": [],
                        "generations": [3, 3]}, name  # fmt: skip
    # one run, each generation's 8 children split 2 per device (the run state replicated)
    assert got["children"] == 8
    (split,) = got["population_placements"]
    assert split == {"batched": False, "members": None, "arg_devices": 4, "arg_split": False, "compiled_devices": 4,
                     "children_split": True, "shards": [[12, 6]]}  # fmt: skip
    pop = got["population"]  # against m000 of the one-device sweep (= m000 alone, unsharded)
    # bit for bit too: each genome's evaluation is its own (no library kernel whose blocking depends
    # on the batch: small_linalg, cpu_codegen), and the pool's statistics are summed in one fixed
    # pairwise order whatever the split (ga.stats.tree_sum), where XLA would add each device's part
    assert pop == {"columns": {}, "champions": True, "state_differs": [], "champion_json": [],
                   "generations": [3, 3]}  # fmt: skip


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def test_jax_distributed_two_local_processes(tmp_path):
    """Two processes of 2 CPU devices each, one `jax.distributed` cluster: `mjx_biped.run.sharding` places a
    tree over the 4 global devices and a jitted reduction over it agrees in both processes."""
    port = _free_port()
    cmd = [sys.executable, str(TESTS / "distributed_check.py"), f"localhost:{port}", "2"]
    procs = [
        subprocess.Popen(
            [*cmd, str(i)],
            env=_subprocess_env(2),
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )  # fmt: skip
        for i in range(2)
    ]
    outs = []
    try:
        for p in procs:
            outs.append(p.communicate(timeout=180)[0])
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    if any(p.returncode == 77 for p in procs):
        pytest.skip("this JAX's CPU backend refuses several processes: " + " | ".join(o.strip()[-300:] for o in outs))
    assert [p.returncode for p in procs] == [0, 0], outs
    results = [json.loads(next(x for x in o.splitlines() if x.startswith("RESULT "))[7:]) for o in outs]
    for i, r in enumerate(results):
        assert r["process_index"] == i and r["process_count"] == 2
        assert r["devices"] == 4 and r["local_devices"] == 2
        assert r["mesh"] == 4 and r["device_set"] == 4 and not r["fully_addressable"]
        assert r["local_shards"] == [[2, 3], [2, 3]]
    assert results[0]["sum"] == results[1]["sum"] == results[0]["expected_sum"]
    assert results[0]["gathered_ok"] and results[1]["gathered_ok"]
