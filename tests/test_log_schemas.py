"""Log schemas viewers parse, the wire form of our messages, the time base, format-1 logs.

Reuses `test_log.shared_log()` (written once per session) and a small format-1 log made by
the code before format 2 (`data/legacy_v1_champions.mcap`: 2 generations, 1 scenario, 0.2 s,
no per-frame views, a -inf and a nan in its stats).
"""

import copy
import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np
import pytest
import test_log
from jsonschema import Draft202012Validator
from mcap.reader import make_reader

from mjx_biped.errors import LogError
from mjx_biped.ga.stats import GenerationStats
from mjx_biped.log import ChampionLogger, embedded, layout, read_log, schema_check, wire
from mjx_biped.problem.history import GenerationRecord, History
from mjx_biped.problem.reproduce import Reproduction
from mjx_biped.problem.resimulate import controller_json
from mjx_biped.problem.spec_io import controller_from_dict
from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import model
from mjx_biped.tools import replay

ROOT = Path(__file__).resolve().parents[1]
LEGACY = Path(__file__).parent / "data" / "legacy_v1_champions.mcap"


def _embedded(path: Path) -> dict[str, dict]:
    """{schema name: the JSON Schema embedded in the MCAP file}, from its summary."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None, f"{path}: no MCAP summary"
    return {s.name: json.loads(s.data) for s in summary.schemas.values() if s.encoding == "jsonschema"}


# ---- the viewers' rule ----


@pytest.mark.parametrize("name", sorted(set(layout.SCHEMAS.values())))
def test_every_vendored_schema_is_one_viewers_parse(name):
    Draft202012Validator.check_schema(layout.schema(name))
    assert schema_check.viewer_problems(layout.schema(name)) == []


def test_viewer_rule_rejects_what_their_parser_rejects():
    def problems(field: dict, embedded: bool = False) -> list[str]:
        return schema_check.viewer_problems({"type": "object", "properties": {"f": field}}, "$", embedded)

    cases = {
        "type must be one type name": {"type": ["number", "string"]},
        'type "null"': {"type": "null"},
        "anyOf": {"anyOf": [{"type": "number"}, {"type": "string"}]},
        "numeric const": {"oneOf": [{"type": "number"}, {"type": "string"}]},
        "arrays of arrays": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
        "contentEncoding": {"type": "string", "contentEncoding": "base16"},
        "on array items": {"type": "array", "items": {"type": "string", "contentEncoding": "base64"}},
        'needs "properties"': {"type": "object"},
        "$ref": {"$ref": "#/definitions/x"},
    }
    for want, field in cases.items():
        found = problems(field)
        assert found and want in found[0], (want, found)
    assert problems({"oneOf": [{"title": "A", "const": 0}, {"title": "B", "const": 1}]}) == []
    assert problems({"type": "array", "items": {"type": "object", "properties": {"x": {"type": "integer"}}}}) == []
    assert problems({"type": "string", "contentEncoding": "base64"}) == []
    # a map of values described by additionalProperties alone: valid, but in a log its keys are not shown
    only = {"type": "object", "properties": {}, "additionalProperties": {"type": "number"}}
    assert problems(only) == [] and "$.f: a map with only additionalProperties" in problems(only, True)[0]
    assert problems({**only, "properties": {"time": {"type": "number"}}}, True) == []
    in_list = {"type": "array", "items": {"type": "object", "properties": {"m": only}}}
    assert "$.f[].m: a map" in problems(in_list, True)[0]
    # the format-1 schemas broke it: union types for non-finite floats, K/target/bias nested
    old = "\n".join(schema_check.viewer_problems(layout.schema("mjx_biped.Champion", layout.LEGACY_FORMAT)))
    for what in ("$.fitness: type must be one type name", "$.controller.K: arrays of arrays", "$.genome[]"):
        assert what in old, what


def test_a_fresh_log_embeds_only_schemas_viewers_parse():
    got = _embedded(test_log.shared_log())
    assert set(got) == set(layout.SCHEMAS.values())
    assert {n: schema_check.viewer_problems(s, embedded=True) for n, s in got.items()} == {n: [] for n in got}
    # the vendored schemas leave their maps to additionalProperties: the log declares the keys
    assert schema_check.viewer_problems(layout.schema("mjx_biped.Fitness"), embedded=True)
    assert "fitness_mean" in got["mjx_biped.Fitness"]["properties"]["stats"]["properties"]
    assert "time" in got["mjx_biped.EpisodeSummary"]["properties"]["terms"]["properties"]
    assert "fall_time" in got["mjx_biped.Champion"]["properties"]["metrics"]["properties"]


def test_committed_logs_embed_only_schemas_viewers_parse():
    """Every results/**/*.mcap. Fails on logs written before format 2 until they are regenerated."""
    files = sorted(ROOT.glob("results/**/*.mcap"))
    assert files, "no committed logs found"
    bad = {f"{f.relative_to(ROOT)}: {n}": p for f in files for n, s in _embedded(f).items()
           if (p := schema_check.viewer_problems(s, embedded=True))}  # fmt: skip
    assert not bad, "\n".join(f"{k}: {v[0]} (+{len(v) - 1})" for k, v in bad.items())


# ---- every key a message carries is declared in its channel's embedded schema ----

_PY = {"boolean": (bool,), "integer": (int,), "number": (int, float), "string": (str,), "object": (dict,),
       "array": (list,)}  # fmt: skip


def _undeclared(value, schema: dict, path: str, out: set[str]) -> None:
    """Add to `out` each path of `value` its schema lacks or types otherwise (indices as [])."""
    if "oneOf" in schema:  # the viewers' numeric enum
        if isinstance(value, bool) or value not in [a["const"] for a in schema["oneOf"]]:
            out.add(f"{path}: {value!r} is none of the enum")
        return
    t = schema.get("type")
    if not isinstance(value, _PY.get(t, ())) or (isinstance(value, bool) and t != "boolean"):
        out.add(f"{path}: {type(value).__name__} is not {t!r}")
    elif t == "object":
        props = schema.get("properties", {})
        for k, v in value.items():
            _undeclared(v, props[k], f"{path}.{k}", out) if k in props else out.add(f"{path}.{k}: not declared")
    elif t == "array":
        for v in value:
            _undeclared(v, schema["items"], f"{path}[]", out)


def test_every_key_of_every_message_is_declared_with_its_type():
    bad, topics = set(), set()
    with open(test_log.shared_log(), "rb") as f:
        reader = make_reader(f)
        channels = {c.topic for c in reader.get_summary().channels.values()}
        parsed = {}
        for schema, channel, message in reader.iter_messages():
            s = parsed.get(schema.id) or parsed.setdefault(schema.id, json.loads(schema.data))
            _undeclared(json.loads(message.data), s, channel.topic, bad)
            topics.add(channel.topic)
    assert topics == channels and layout.FITNESS in topics and "/s1/joints" in topics
    assert not bad, sorted(bad)[:20]


def test_the_declared_stats_are_those_a_run_hands_its_loggers():
    terms = tuple(test_log.make_spec().objective.fitness.weights)
    z = np.zeros(1)
    scalars = {f.name: z for f in dataclasses.fields(GenerationStats) if f.name != "champion"}
    per_term = {k: {t: z for t in terms} for k in ("terms_champion", "terms_mean", "terms_std")}
    record = GenerationRecord(GenerationStats(**{**scalars, "champion": np.zeros((1, 3))}), **per_term, aux=None)
    cols = History().extend(record, 1.0, z, Reproduction(z, z.astype(bool), {t: z for t in terms}, z))
    assert tuple(cols) == embedded.stats_keys(terms)


def test_the_writer_refuses_a_key_its_schema_lacks(tmp_path):
    spec = test_log.make_spec()
    rec = test_log.make_record(0, spec, model.load(spec.biped))
    lg = ChampionLogger(tmp_path / layout.LOG_NAME, record_dt=test_log.RECORD_DT, scene_scenarios=0)
    lg.start(spec, model.mjcf(spec.biped), "", {})
    with pytest.raises(LogError, match=r"/champion: \$\.stats\.typo not declared in the log's schema"):
        lg.generation(dataclasses.replace(rec, stats={**rec.stats, "typo": 1.0}))
    with pytest.raises(LogError, match="map stats has no known keys"):
        embedded.specialized(layout.schema("mjx_biped.Champion"), {"terms": ()})


# ---- validation with jsonschema ----


def test_validation_is_strict_and_checks_base64():
    log = read_log(test_log.shared_log())
    traj = log.messages(0, layout.TRAJECTORY)[0][2]
    name = layout.SCHEMAS[layout.TRAJECTORY]
    schema_check.check(traj, name)
    bad = copy.deepcopy(traj)
    bad["fields"]["qpos"]["data"] = "not base64!"
    bad["fields"]["qpos"]["dtype"] = "float64"
    bad["fields"]["qpos"]["shape"][0] = 31.0  # JSON Schema would count it an integer; a shape is not
    bad["extra"] = 1
    found = "\n".join(schema_check.errors(bad, layout.schema(name)))
    assert "$.fields.qpos.shape[0]: 31.0 is not of type 'integer' (type)" in found
    assert "$.fields.qpos.data: not valid base64 (contentEncoding)" in found
    assert "$.fields.qpos.dtype: 'float64' is not one of" in found and "'extra' was unexpected" in found
    assert "extra" not in "\n".join(schema_check.errors(bad, layout.schema(name), strict=False))
    with pytest.raises(LogError, match="mjx_biped.Trajectory: .*base64"):
        schema_check.check(bad, name)


# ---- the wire form ----


def _logical() -> dict:
    """A /champion as the writer builds it, with every kind of non-finite value."""
    c = ctl.staged([ctl.pd(1000.0 / 3, 0.1), ctl.pd(7.0, 1e-7)], [0.25, np.inf], [0.0, 0.1], switch="either")
    gait = {k: [0.5, 1.5] for k in layout.schema("mjx_biped.Champion")["properties"]["gait"]["required"]}
    return {
        "generation": 3, "genome": [1.0, "nan", 3.0], "gene_names": ["a", "b", "c"],
        "controller": controller_json(c), "fitness": "-inf", "reproduces": False,
        "terms": {"time": 1.0, "pose/x": "inf"}, "best_ever_fitness": 2.5,
        "stats": {"fitness_mean": "-inf", "fitness_std": "nan"},
        "metrics": {"alive": [True, False], "fall_time": [1.5, "inf"], "touchdowns": [[0, 2], [1, 3]],
                    "com": [[0.1, "-inf"], [0.3, 0.4]]},
        "gait": gait,
    }  # fmt: skip


def test_wire_form_round_trips_exactly_and_is_single_typed():
    msg, name = _logical(), "mjx_biped.Champion"
    text = json.dumps(wire.encode(name, msg), allow_nan=False)
    written = json.loads(text)
    schema_check.check(written, name)  # every number a number, no nested arrays
    assert written["fitness"] == 0 and written["controller"]["stages"][1]["duration"] == 0
    assert written["controller"]["K_shape"] == [ctl.NJ, ctl.NX] and len(written["controller"]["stages"][0]["K"]) == 72
    assert written["metrics"]["touchdowns"] == {"type": "integer", "shape": [2, 2], "values": [0, 2, 1, 3]}
    assert written["metrics"]["alive"]["values"] == [1, 0]
    assert {e["pointer"]: e["value"] for e in written["non_finite"]} == {
        "/genome/1": "nan", "/controller/stages/1/duration": "inf", "/fitness": "-inf", "/terms/pose~1x": "inf",
        "/stats/fitness_mean": "-inf", "/stats/fitness_std": "nan", "/metrics/fall_time/values/1": "inf",
        "/metrics/com/values/1": "-inf",
    }  # fmt: skip
    back = wire.decode(name, written, layout.FORMAT, "x")
    assert json.dumps(back) == json.dumps(msg)  # same values, same key order (the writer compares them)
    # and the controller decodes to the same float32 bits, the infinite duration included
    c, d = controller_from_dict(msg["controller"]), controller_from_dict(back["controller"])
    for k in ("K", "target", "bias", "duration", "ramp"):
        assert np.array_equal(np.asarray(getattr(c, k)), np.asarray(getattr(d, k)))
    assert math.isinf(float(np.asarray(d.duration)[1]))


def test_a_triggered_controller_round_trips_on_the_wire():
    """A stepping stander's controller (state triggers, successors) keeps every field through the wire
    form and the schema; an untriggered one's wire form has none of those keys (logs as before)."""
    w = np.zeros((3, 12))
    w[0, 6], w[0, 0] = 1.0 / 3, -2.5
    c = ctl.with_triggers(ctl.staged([ctl.manual_pd()] * 3, [np.inf, 0.3, np.inf], switch="either"), w,
                          up=[1, -1, -1], down=[2, -1, -1], successor=[0, 2, 2])  # fmt: skip
    msg, name = {**_logical(), "controller": controller_json(c)}, "mjx_biped.Champion"
    written = json.loads(json.dumps(wire.encode(name, msg), allow_nan=False))
    schema_check.check(written, name)
    assert (
        written["controller"]["trigger_up"] == [1, -1, -1] and len(written["controller"]["stages"][0]["trigger"]) == 12
    )
    back = wire.decode(name, written, layout.FORMAT, "x")
    assert json.dumps(back) == json.dumps(msg)
    d = controller_from_dict(back["controller"])
    assert (d.successor, d.trigger_up, d.trigger_down, d.switch) == ((0, 2, 2), (1, -1, -1), (2, -1, -1), "either")
    assert np.array_equal(np.asarray(d.trigger), np.asarray(c.trigger))
    plain = json.loads(json.dumps(wire.encode(name, _logical()), allow_nan=False))["controller"]
    assert not {"successor", "trigger_up", "trigger_down"} & set(plain) and "trigger" not in plain["stages"][0]


@pytest.mark.parametrize("pointer", ["/generation/x", "/best_ever_fitness", "/nope", "", "/genome/9"])
def test_a_non_finite_entry_must_point_at_a_placeholder(pointer):
    written = json.loads(json.dumps(wire.encode("mjx_biped.Champion", _logical())))
    written["non_finite"].append({"pointer": pointer, "value": "inf"})
    with pytest.raises(LogError, match="non_finite pointer"):
        wire.decode("mjx_biped.Champion", written, layout.FORMAT, "x")


def test_a_logged_champion_decodes_to_what_was_logged():
    log = read_log(test_log.shared_log())
    spec = test_log.make_spec()
    rec = test_log.make_record(1, spec, model.load(spec.biped))
    assert log.format == layout.FORMAT
    assert log.get(1).champion["controller"] == controller_json(rec.controller)  # duration inf included
    written = log.messages(1, layout.CHAMPION)[0][2]
    assert written["non_finite"] == [{"pointer": "/controller/stages/0/duration", "value": "inf"}]
    r = replay.replay(log, 1)  # from the format-2 log alone, bit for bit
    assert r.ok and r.exact, [c for c in r.checks if not c.ok]


# ---- the time base ----


def test_log_times_start_at_the_runs_wall_clock_start():
    path = test_log.shared_log()
    log = read_log(path)
    start, span = log.start_time_ns, log.run["generation_span_ns"]
    assert test_log.WRITTEN["before"] <= start <= test_log.WRITTEN["after"]
    assert int(log.metadata["start_time_ns"]) == start and log.metadata["log_format"] == layout.FORMAT
    assert abs(start - time.time_ns()) < 3600e9  # 2020s, not 1970
    with open(path, "rb") as f:
        times = [m.log_time for _, _, m in make_reader(f).iter_messages()]
    assert min(times) == start  # /run
    duration_ns = round(log.run["duration"] * 1e9)
    for g in log.generations:
        got = log.raw_messages(g)
        champion = [ns for t, ns, _ in got if t == layout.CHAMPION]
        assert champion == [start + g * span]
        assert all(start + g * span <= ns <= start + g * span + duration_ns for _, ns, _ in got)
        tf = [(ns, json.loads(d)) for t, ns, d in got if t == layout.TRANSFORMS]
        for ns, msg in tf[:3]:  # Foxglove's stamps are the log times
            assert msg["transforms"][0]["timestamp"] == {"sec": ns // 10**9, "nsec": ns % 10**9}


def test_the_start_time_can_be_given_and_must_be_valid(tmp_path):
    for bad in (-1, 1.5, True):
        with pytest.raises(LogError, match="start_time_ns"):
            ChampionLogger(tmp_path / "x.mcap", start_time_ns=bad)


# ---- format-1 logs ----


def test_a_format_1_log_still_reads_and_replays():
    log = read_log(LEGACY)
    assert log.format == layout.LEGACY_FORMAT and log.start_time_ns == 0 and sorted(log.generations) == [0, 1]
    g1 = log.get(1)
    assert g1.champion["stats"]["fitness_mean"] == "-inf" and g1.champion["stats"]["fitness_std"] == "nan"
    assert g1.champion["controller"]["duration"] == ["inf"] and log.trajectories(1)[0]["qpos"].shape == (5, 7)
    got, want = replay.champion_controller(log, 1), ctl.pd([1200.0, 900.0, 700.0], [110.0, 90.0, 70.0])
    for k in ("K", "target", "bias", "duration", "ramp"):
        assert np.array_equal(np.asarray(getattr(got, k)), np.asarray(getattr(want, k))), k
    # it records no bit-deciding setting (written before them, unpinned): replayed within tolerance, with
    # the same outcomes, and replay says why
    r = replay.replay(log, 1)
    assert not r.exact and r.ok, [c for c in r.checks if not c.ok]
    assert r.why == ["the log records no bit-deciding setting (written before mjx-biped recorded them)"]


def test_a_format_1_log_is_not_resumed(tmp_path):
    path = tmp_path / layout.LOG_NAME
    path.write_bytes(LEGACY.read_bytes())
    log = read_log(path)
    spec = log.spec()
    with pytest.raises(LogError, match=f"cannot resume a log of format {layout.LEGACY_FORMAT}"):
        ChampionLogger(path, resume=True, record_dt=0.05, scene_scenarios=0).start(spec, log.mjcf, "", {})
    assert path.read_bytes() == LEGACY.read_bytes()


def test_an_unknown_format_is_a_one_line_log_error(tmp_path):
    data = test_log.shared_log().read_bytes()
    i = data.index(layout.FORMAT.encode())  # the metadata record (uncompressed, before every chunk)
    p = tmp_path / "future.mcap"
    p.write_bytes(data[:i] + b"mjx-biped/log/9" + data[i + len(layout.FORMAT) :])
    with pytest.raises(LogError, match=r"log format 'mjx-biped/log/9' is not supported") as e:
        read_log(p)
    assert "\n" not in str(e.value)
