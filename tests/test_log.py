"""Champion logs: spec JSON, write/read, Foxglove schemas, crash safety, damaged files.

The log used here (`shared_log`) is written once per session by driving `ChampionLogger`
directly: manual PD, a stiffer PD, and that PD again (an unchanged champion).
"""

import dataclasses
import functools
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import e2e_configs
import jax
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer

from mjx_biped import provenance
from mjx_biped.cli.main import main
from mjx_biped.errors import ConfigError, LogError
from mjx_biped.log import ChampionLogger, RunLog, embedded, frames, layout, read_log, schema_check
from mjx_biped.problem import evaluate, spec_io
from mjx_biped.problem.champion import ChampionRecord, RunSpec
from mjx_biped.problem.resimulate import Resimulator
from mjx_biped.provenance import code_digest
from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import gait_metrics as gait
from mjx_biped.sim import model
from mjx_biped.tools import replay, replay_summary

RECORD_DT = 0.01
GENE_NAMES = ("kp_ankle", "kp_knee", "kp_hip", "kd_ankle", "kd_knee", "kd_hip")
GAINS = [([1000.0] * 3, [100.0] * 3), ([1200.0, 900.0, 700.0], [110.0, 90.0, 70.0])]
GAINS.append(GAINS[1])  # generation 2: the same champion again


def make_spec() -> RunSpec:
    """The MJX end-to-end tests' experiment (data/e2e_stand.toml: 0.3 s episodes under the seed's push,
    20 N s at 0.1 s, forwards and backwards, from 2 drawn starts) with the time weighted 5, as a run of its
    own: its champions' episodes are the same program as tests/test_sweep_biped.py's second member's
    (compiled once a session)."""
    e2e = e2e_configs.stand(e2e_configs.TIME_5).spec()
    return RunSpec(
        "test-log", 7, e2e.biped, e2e.objective, e2e.scenarios, "pd", {"kd_max": 300.0}, GENE_NAMES, e2e.starts
    )


def make_record(g: int, spec: RunSpec, biped) -> ChampionRecord:
    kp, kd = GAINS[g % len(GAINS)]
    c = ctl.pd(kp, kd)
    with jax.default_device(jax.devices("cpu")[0]):  # as the logger's re-simulation: the same compiled program
        out = evaluate.champion_episodes(
            biped, c, spec.scenarios, spec.objective, round(RECORD_DT / 0.001), spec.starts
        )
    fit, terms, m, _ = jax.device_get(out)
    metrics = {k: np.asarray(getattr(m, k)) for k in m.__dataclass_fields__}
    stats = {"fitness_best": float(fit), "fitness_mean": float(fit) - 1.0 - g, "fitness_std": 0.5}
    return ChampionRecord(g, np.array(kp + kd, np.float32), jax.device_get(c), float(fit),
                          {k: float(v) for k, v in terms.items()}, metrics, float(fit), stats)  # fmt: skip


def write_log(path: Path, generations: int, delay: float = 0.0, announce: bool = False, logger=ChampionLogger):
    spec = make_spec()
    biped = model.load(spec.biped)
    lg = logger(path, record_dt=RECORD_DT)
    lg.start(spec, model.mjcf(spec.biped), "[run]\nname = 'test-log'\n", {"git_commit": "0123abc"})
    for g in range(generations):
        lg.generation(make_record(g, spec, biped))
        if announce:
            print(f"done {g}", flush=True)
        time.sleep(delay)
    lg.close()


WRITTEN: dict[str, int] = {}  # wall-clock ns just before and after shared_log() was written


@functools.cache
def shared_log() -> Path:
    path = Path(tempfile.mkdtemp(prefix="mjx-biped-log-")) / layout.LOG_NAME
    WRITTEN["before"] = time.time_ns()
    with e2e_configs.compiling("time_5"):  # its re-simulation, tests/test_sweep_biped.py's second member's
        e2e_configs.fresh_thread(write_log, path, 3)  # traced as in every module (e2e_configs.fresh_thread)
    WRITTEN["after"] = time.time_ns()
    return path


# ---- spec JSON ----


def test_spec_round_trips_exactly():
    spec = make_spec()
    back = spec_io.spec_from_dict(spec_io.loads(spec_io.dumps(spec_io.spec_to_dict(spec)), "spec"))
    assert back.biped == spec.biped and back.objective == spec.objective and back.gene_names == GENE_NAMES
    assert back.objective.fitness.weights == spec.objective.fitness.weights
    for k in ("force", "start", "length"):
        assert np.array_equal(np.asarray(getattr(back.scenarios, k)), np.asarray(getattr(spec.scenarios, k)))
    # a staged controller with float32 gains that are not short decimals, and an infinite duration
    c = ctl.staged([ctl.pd(1000.0 / 3, 0.1), ctl.pd(7.0, 1e-7, target=np.full(6, 0.3))], [0.25, np.inf],
                   [0.0, 0.1], switch="either", loop_to=0)  # fmt: skip
    text = spec_io.dumps(spec_io.controller_to_dict(c))
    assert "Infinity" not in text and '"inf"' in text
    back = spec_io.controller_from_dict(json.loads(text))
    assert (back.switch, back.loop_to) == ("either", 0)
    for k in ("K", "target", "bias", "duration", "ramp"):
        a, b = np.asarray(getattr(c, k)), np.asarray(getattr(back, k))
        assert a.dtype == b.dtype == np.float32 and np.array_equal(a, b)


def _triggered_dict() -> dict:
    w = np.zeros((2, 12))
    w[0, 6] = 1.0
    c = ctl.with_triggers(ctl.staged([ctl.manual_pd()] * 2, [np.inf, np.inf]), w, [1, -1], [-1, -1], [0, 1])
    return json.loads(spec_io.dumps(spec_io.controller_to_dict(c)))


def test_a_triggered_controller_round_trips_and_a_plain_one_has_no_trigger_keys():
    back = spec_io.controller_from_dict(_triggered_dict())
    assert (back.trigger_up, back.trigger_down, back.successor) == ((1, -1), (-1, -1), (0, 1))
    assert np.asarray(back.trigger)[0, 6] == 1.0 and back.triggered
    plain = spec_io.controller_to_dict(ctl.manual_pd())
    assert not {"trigger", "successor", "trigger_up", "trigger_down"} & set(plain)


@pytest.mark.parametrize(
    "edit, where",
    [
        (lambda d: d.update(trigger_up=[1]), "trigger_up"),
        (lambda d: d.update(trigger_up=[1.5, -1]), "trigger_up[0]"),
        (lambda d: d.update(trigger_down="no"), "trigger_down"),
        (lambda d: d.update(trigger=[[0.0] * 11] * 2), "trigger"),
        (lambda d: d.update(trigger=[["x"] * 12] * 2), "trigger[0][0]"),
        (lambda d: d.pop("trigger"), "missing field"),
        (lambda d: (d.pop("trigger_up"), d.pop("trigger_down")), "unknown field"),  # a successor alone
        (lambda d: d.update(successor=[0, 5]), "successor"),
    ],
)
def test_bad_trigger_fields_are_one_line_errors_naming_them(edit, where):
    d = _triggered_dict()
    edit(d)
    with pytest.raises(ConfigError, match=re.escape(where)) as e:
        spec_io.controller_from_dict(d)
    assert "\n" not in str(e.value) and str(e.value).count("controller") == 1, str(e.value)


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: d["biped"].update(timestep="0.001"), "spec.biped.timestep"),
        (lambda d: d["biped"].update(timestep=-1.0), "spec.biped"),
        (lambda d: d["biped"].update(colour=1), "colour"),
        (lambda d: d["objective"]["episode"].update(record_every=1.5), "spec.objective.episode.record_every"),
        (lambda d: d["objective"]["fitness"].update(name="no_such_fitness"), "no_such_fitness"),
        (lambda d: d["objective"]["fitness"]["weights"].update(time="inf"), "weights.time"),
        (lambda d: d["scenarios"].update(start=[[1.0]]), "spec.scenarios.start"),
        (lambda d: d["scenarios"].update(force=[[1.0], [2.0, 3.0]]), "spec.scenarios.force"),
        (lambda d: d.pop("seed"), "seed"),
        (lambda d: d.update(format="other/1"), "spec.format"),
        (lambda d: d.update(gene_names=[1, 2]), "spec.gene_names[0]"),
    ],
)
def test_spec_errors_name_the_field(edit, field):
    d = json.loads(spec_io.dumps(spec_io.spec_to_dict(make_spec())))
    edit(d)
    with pytest.raises(ConfigError, match=field.replace("[", r"\[").replace("]", r"\]")):
        spec_io.spec_from_dict(d)


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: d.update(K=d["K"][0]), "controller.K"),
        (lambda d: d.update(target=[[0.0] * 11]), "controller.target"),
        (lambda d: d.update(switch="sometimes"), "switch"),
        (lambda d: d.update(duration=[-1.0]), "duration"),
        (lambda d: d["K"][0][0].__setitem__(0, "nan"), "K"),
        (lambda d: d["K"][0][0].__setitem__(0, True), r"controller.K\[0\]\[0\]\[0\]"),
        (lambda d: d.update(extra=1), "unknown field"),
    ],
)
def test_controller_errors_name_the_field(edit, field):
    d = json.loads(spec_io.dumps(spec_io.controller_to_dict(ctl.manual_pd())))
    edit(d)
    with pytest.raises(ConfigError, match=field):
        spec_io.controller_from_dict(d)


def test_json_is_strict():
    with pytest.raises(ConfigError, match="not valid JSON"):
        spec_io.loads('{"a": NaN}', "x")
    with pytest.raises(ConfigError, match="not valid JSON"):
        spec_io.loads(b"\xff\xfe", "x")


# ---- what a log holds ----


def test_log_holds_the_run_and_every_generation():
    log = read_log(shared_log())
    spec = make_spec()
    assert log.complete and not log.damage and sorted(log.generations) == [0, 1, 2]
    assert log.mjcf == model.mjcf(spec.biped) and "name = 'test-log'" in log.config_toml
    assert log.spec().objective == spec.objective
    meta = log.metadata
    for key in ("seed", "timestep", "git_commit", "backend", "device", "jax", "jaxlib", "mujoco", "mujoco-mjx",
                "numpy", "mcap"):  # fmt: skip
        assert meta.get(key), key
    assert meta["seed"] == "7" and meta["git_commit"] == "0123abc" and meta["backend"] == "cpu"
    assert meta["code_sha256"] == code_digest("fitness.standing")
    # what decides the re-simulations' bits: the CPU device, XLA:CPU's setting, the packages
    assert provenance.recorded_bits(meta) == provenance.bits(jax.devices("cpu")[0])
    assert set(provenance.recorded_bits(meta)) == set(provenance.BITS_KEYS) - set(provenance.GPU_KEYS)  # a CPU run
    g1 = log.get(1)
    terms = set(spec.objective.fitness.default_weights)
    assert g1.champion["gene_names"] == list(GENE_NAMES) and set(g1.champion["terms"]) == terms == {
        "time",
        "pose",
        "velocity",
        "com",
        "settle",
    }
    assert g1.champion["genome"] == GAINS[1][0] + GAINS[1][1]
    assert set(g1.summary["metrics"]) == set(evaluate.Metrics.__dataclass_fields__)
    # the gait metrics of the re-simulated (summary) and the GA's (champion) episodes, per episode
    rec = make_record(1, spec, model.load(spec.biped))
    m = evaluate.Metrics(**rec.metrics)
    duration = spec.objective.episode.duration  # 0.3 s
    assert g1.summary["gait"] == g1.champion["gait"] == frames.gait_dict(m, duration)
    got = g1.summary["gait"]
    assert list(got) == list(gait.UNITS) and all(len(v) == 4 for v in got.values())  # 2 pushes x 2 starts
    stood = float(np.float32(duration))
    assert got["time_to_fall"] == [stood] * 4 and got["steps"] == [0.0] * 4  # it stands, it does not walk
    assert got["torque_peak_ankle"] == [float(x) for x in np.maximum(m.torque_peak[:, 0], m.torque_peak[:, 3])]
    assert got["distance"] == [float(x) for x in m.com[:, 0] - m.com0[:, 0]] and got["torque_rms_hip"][0] > 0
    assert g1.summary["frames"] == round(duration / RECORD_DT) + 1
    # the GA's number and the logged re-simulation agree here (same program on CPU)
    assert g1.fitness["fitness"] == g1.fitness["resim_fitness"] == g1.summary["fitness"]
    assert g1.summary["reproduces"] is g1.fitness["reproduces"] is g1.champion["reproduces"] is True
    # generation 2 repeats generation 1's controller: its episodes are generation 1's
    assert log.get(2).summary["trajectory_generation"] == 1 and log.get(0).summary["trajectory_generation"] == 0
    assert log.get(2).summary["fitness"] == g1.summary["fitness"]
    traj = log.trajectories(2)
    assert len(traj) == 4 and traj[0]["qpos"].shape == (g1.summary["frames"], 7)
    assert np.abs(traj[0]["qpos"][-1]).max() > 1e-3  # the push moved it


def test_log_says_whether_the_champion_reproduces_and_writes_the_runs_resimulation(tmp_path):
    spec, biped = make_spec(), model.load(make_spec().biped)
    lg = ChampionLogger(tmp_path / layout.LOG_NAME, record_dt=RECORD_DT)
    lg.start(spec, model.mjcf(spec.biped), "", {})
    rec = make_record(0, spec, biped)
    lg.generation(dataclasses.replace(rec, fitness=rec.fitness + 0.5))  # a GA score the champion alone misses
    ours = Resimulator(spec, model.mjcf(spec.biped), round(RECORD_DT / spec.biped.timestep))
    mine = ours(rec.controller)
    assert mine.program == lg._resim.program
    # a record that carries this program's re-simulation is written as it is (here: marked by a changed fitness)
    rec1 = make_record(1, spec, biped)
    lg.generation(dataclasses.replace(rec1, resim=dataclasses.replace(ours(rec1.controller), fitness=-0.25)))
    other = dataclasses.replace(ours(rec.controller), fitness=-0.5, program="another program")
    lg.generation(dataclasses.replace(make_record(3, spec, biped), generation=2, resim=other))  # re-simulated
    lg.close()
    log = read_log(tmp_path / layout.LOG_NAME)
    g0, g1, g2 = (log.get(g) for g in range(3))
    assert g0.summary["reproduces"] is g0.fitness["reproduces"] is g0.champion["reproduces"] is False
    assert g0.summary["fitness"] == mine.fitness == rec.fitness and g0.summary["ga_fitness"] == rec.fitness + 0.5
    assert g1.summary["fitness"] == -0.25 and g1.summary["reproduces"] is False
    assert g2.summary["fitness"] == mine.fitness and g2.summary["reproduces"] is True
    assert any("does not reproduce" in line for line in replay_lines(log, 0))
    assert not any("does not reproduce" in line for line in replay_lines(log, 2))


def replay_lines(log, g):
    return replay_summary.summary_lines(log, replay.replay(log, g))


def test_every_message_matches_its_schema():
    """Every message of every channel, validated against the vendored schema its channel names."""
    log = read_log(shared_log())
    counts: dict[str, int] = {}
    names = dict(log._topics.values())
    for g in log.generations:
        for topic, _, msg in log.messages(g):
            schema_check.check(msg, names[topic])
            counts[topic] = counts.get(topic, 0) + 1
    frames = log.get(0).summary["frames"]
    assert counts[layout.SCENE] == counts[layout.TRANSFORMS] == counts["/s1/joints"] == 2 * frames  # gens 0 and 1
    assert counts[layout.TRAJECTORY] == 2 * 4 and counts[layout.CHAMPION] == 3 and counts[layout.GENERATION_END] == 3
    schema_check.check(log.run, "mjx_biped.Run")
    scene = next(m for t, _, m in log.messages(0) if t == layout.SCENE)
    biped = {e["id"]: e for e in scene["entities"]}["s1/biped"]
    assert biped["frame_id"] == "s1" and len(biped["cylinders"]) == 5 and len(biped["spheres"]) == 4  # + COM
    # the official reader agrees: exact Foxglove schema names, JSON encodings, a summary
    with open(shared_log(), "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == sum(counts.values()) + 1
        seen = {}
        for schema, channel, message in reader.iter_messages():
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            # the vendored schema with this run's map keys declared (embedded.py)
            assert schema.data.decode() == embedded.schema_texts(make_spec().objective.fitness.weights)[schema.name]
            seen[channel.topic] = schema.name
            json.loads(message.data)
        assert seen[layout.SCENE] == "foxglove.SceneUpdate" and seen[layout.TRANSFORMS] == "foxglove.FrameTransforms"
        assert {a.name for a in reader.iter_attachments()} == set(layout.ATTACHMENTS)


def test_validator_rejects_what_the_schemas_forbid():
    scene = next(m for t, _, m in read_log(shared_log()).messages(0) if t == layout.SCENE)
    assert schema_check.errors(scene, layout.schema("foxglove.SceneUpdate")) == []
    bad = json.loads(json.dumps(scene))
    e = bad["entities"][1]
    e["timestamp"]["nsec"] = 1_000_000_000  # over the maximum
    e["lines"][0]["type"] = 7  # no such LineType
    e["cylinders"][0]["size"]["x"] = "wide"
    del e["frame_id"]
    e["colour"] = 1
    found = "\n".join(schema_check.errors(bad, layout.schema("foxglove.SceneUpdate")))
    for what in ("nsec", "oneOf", "size.x", "'frame_id'", "'colour'"):
        assert what in found, what
    with pytest.raises(LogError, match="foxglove.SceneUpdate"):
        schema_check.check(bad, "foxglove.SceneUpdate")


def test_existing_log_is_never_overwritten(tmp_path):
    path = tmp_path / layout.LOG_NAME
    path.write_bytes(b"keep")
    with pytest.raises(LogError, match="exists"):
        ChampionLogger(path).start(make_spec(), model.mjcf(), "", {})
    assert path.read_bytes() == b"keep"


# ---- crash safety ----

_WRITE_50 = """
import sys
sys.path.insert(0, {tests!r})
import e2e_configs, test_log
e2e_configs.fresh_thread(test_log.write_log, test_log.Path({path!r}), 50, delay=0.05, announce=True)
"""
# the writer loads the session's compiled re-simulation (shared_log's): its generations start at once
_WRITER = e2e_configs.SESSION_CACHE + _WRITE_50


def test_killed_run_keeps_every_completed_generation(tmp_path):
    """A real writer process, SIGKILLed while writing; the reader gets every generation it finished."""
    shared_log()  # its program compiled (or loaded) here first, as the writer's
    path = tmp_path / layout.LOG_NAME
    script = _WRITER.format(tests=str(Path(__file__).parent), path=str(path))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(Path(__file__).parent.parent),
                                                                      os.environ.get("PYTHONPATH")]))}  # fmt: skip
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=tmp_path, env=env)
    done = []
    try:
        for line in proc.stdout:
            if line.startswith("done "):
                done.append(int(line.split()[1]))
            if len(done) == 4:
                time.sleep(0.03)  # into the next generation's simulation or writing
                break
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL and done == [0, 1, 2, 3]
    log = read_log(path)
    got = sorted(log.generations)
    assert not log.complete
    # every announced generation, and nothing but whole generations from 0 (one more may have
    # completed between its announcement and the kill)
    assert got[:4] == done and got == list(range(len(got))) and len(got) < 50, got
    assert log.get().generation == got[-1] and log.trajectories(got[-1])[0]["qpos"].shape[1] == 7


def test_truncated_log_keeps_the_generations_before_the_cut(tmp_path):
    data = shared_log().read_bytes()
    log = read_log(shared_log())
    start_g2 = log.get(2).chunks[0]
    cases = {start_g2: [0, 1], start_g2 + 100: [0, 1], log.get(1).chunks[0] + 5: [0]}
    for cut, want in cases.items():
        p = tmp_path / f"cut{cut}.mcap"
        p.write_bytes(data[:cut])
        got = read_log(p)
        assert sorted(got.generations) == want and not got.complete
        assert got.get().champion == log.get(want[-1]).champion


def test_resume_continues_the_complete_generations(tmp_path):
    """A killed run's log (generations 0, 1 complete), resumed from a checkpoint at generation 1."""
    full = read_log(shared_log())
    path = tmp_path / layout.LOG_NAME
    path.write_bytes(shared_log().read_bytes()[: full.get(2).chunks[0] + 50])
    spec, biped = make_spec(), model.load(make_spec().biped)
    other = dataclasses.replace(spec, seed=8)
    with pytest.raises(LogError, match="cannot resume a log of another run: its run spec"):
        ChampionLogger(path, resume=True).start(other, model.mjcf(spec.biped), "", {})
    assert read_log(path).generations.keys() == {0, 1}  # untouched
    lg = ChampionLogger(path, resume=True, record_dt=RECORD_DT)
    lg.start(spec, model.mjcf(spec.biped), "resumed", {"resumed_from": "0"})
    for g in (1, 2, 3):  # the GA re-runs generation 1 from its checkpoint
        lg.generation(make_record(g, spec, biped))
    with pytest.raises(LogError, match="generations must increase"):
        lg.generation(make_record(3, spec, biped))
    lg.close()
    log = read_log(path)
    assert log.complete and sorted(log.generations) == [0, 1, 2, 3] and log.metadata["resumed_from"] == "0"
    for g in (0, 1, 2):
        assert log.get(g).champion == full.get(g).champion and log.get(g).summary == full.get(g).summary
    assert log.get(2).summary["trajectory_generation"] == 1  # the carried-over champion, not re-simulated
    assert not (tmp_path / f".{layout.LOG_NAME}.resuming").exists()
    # the resumed log keeps the original's time base: generation 3 lies where the original run puts it
    assert log.start_time_ns == full.start_time_ns == int(log.metadata["start_time_ns"]) > 0
    span = log.run["generation_span_ns"]
    assert min(ns for _, ns, _ in log.raw_messages(3)) == full.start_time_ns + 3 * span


# ---- bad files are clear errors ----


def _foreign_mcap(path: Path) -> None:
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        cid = w.register_channel("/x", "json", sid)
        w.add_message(cid, log_time=0, data=b"{}", publish_time=0)
        w.finish()


def test_bad_files_are_log_errors(tmp_path, capsys):
    data = shared_log().read_bytes()
    cases = {
        "truncated.mcap": (data[:200], "before its first generation"),
        "random.mcap": (np.random.default_rng(0).bytes(5000), "not an MCAP file"),
        "empty.mcap": (b"", "not an MCAP file"),
        "foreign.mcap": (None, "not an mjx-biped champions log"),
        "missing.mcap": (False, "no such log file"),
    }
    for name, (content, message) in cases.items():
        p = tmp_path / name
        if content is None:
            _foreign_mcap(p)
        elif content is not False:
            p.write_bytes(content)
        with pytest.raises(LogError, match=message):
            read_log(p)
        for cmd in (["replay", str(p)], ["plot", str(p)]):
            assert main(cmd) == 2
            err = capsys.readouterr().err
            assert err.startswith("error: ") and message in err and "Traceback" not in err


def test_a_log_without_generations_says_so(tmp_path):
    data = shared_log().read_bytes()
    first = read_log(shared_log()).get(0).chunks[0]
    p = tmp_path / "preamble.mcap"
    p.write_bytes(data[:first])
    log = read_log(p)
    assert log.generations == {}
    with pytest.raises(LogError, match="no complete generation"):
        log.get()


@functools.cache
def _undamaged() -> tuple[bytes, RunLog]:
    """The shared log's bytes and its reading, once (each read is ~20 ms: 300 examples)."""
    return shared_log().read_bytes(), read_log(shared_log())


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_damaged_bytes_only_ever_raise_log_error(data):
    original, full = _undamaged()
    kind = data.draw(st.sampled_from(["truncate", "flip", "overwrite"]))
    b = bytearray(original)
    if kind == "truncate":
        b = b[: data.draw(st.integers(0, len(b)))]
    elif kind == "flip":
        for i in data.draw(st.lists(st.integers(0, len(b) - 1), min_size=1, max_size=8)):
            b[i] ^= data.draw(st.integers(1, 255))
    else:
        i = data.draw(st.integers(0, len(b) - 1))
        junk = data.draw(st.binary(min_size=1, max_size=64))
        b[i : i + len(junk)] = junk
    with tempfile.NamedTemporaryFile(suffix=".mcap", delete=False) as f:
        f.write(bytes(b))
    try:
        log = read_log(f.name)
        log.spec()
        for g, gen in log.generations.items():
            # chunks are CRC-checked: whatever survives is what was written
            assert gen.champion == full.get(g).champion and gen.summary == full.get(g).summary
        if log.generations:
            log.trajectories()
            log.messages(log.last())
    except LogError:
        pass
    finally:
        os.unlink(f.name)
