"""The suite's module order (tests/module_seconds.py): the longest modules first, each kept whole."""

from __future__ import annotations

import json

import module_seconds
from hypothesis import given
from hypothesis import strategies as st

LINES = """
============================= slowest durations =============================
12.50s call     tests/test_a.py::test_x[1]
0.50s setup    tests/test_a.py::test_x[1]
30.00s call     tests/test_b.py::TestK::test_y
(3 durations < 0.005s hidden.  Use -vv to show these durations.)
"""


def test_durations_lines_are_summed_per_module():
    assert module_seconds.parse(LINES) == {"tests/test_b.py": 30.0, "tests/test_a.py": 13.0}


@given(st.lists(st.tuples(st.sampled_from("abcde"), st.integers(0, 3)), max_size=30),
       st.dictionaries(st.sampled_from("abcdef"), st.floats(0, 100)))  # fmt: skip
def test_modules_longest_first_each_whole_and_in_order_unknown_last(tests, seconds):
    nodeids = [f"tests/test_{m}.py::t{i}" for m, i in tests]
    secs = {f"tests/test_{m}.py": s for m, s in seconds.items()}
    got = [nodeids[i] for i in module_seconds.order(nodeids, secs)]
    assert sorted(got) == sorted(nodeids)
    modules = [n.split("::")[0] for n in got]
    runs = [m for j, m in enumerate(modules) if j == 0 or modules[j - 1] != m]
    assert len(runs) == len(set(modules))  # each module's tests together
    for m in runs:  # in their own order
        assert [n for n in got if n.startswith(m)] == [n for n in nodeids if n.startswith(m)]
    weight = [secs.get(m, -1.0) for m in runs]
    assert weight == sorted(weight, reverse=True)  # unknown (-1) after every measured one


def test_a_missing_or_damaged_file_leaves_the_collection_order(tmp_path, monkeypatch):
    for text in (None, "{", json.dumps({"seconds": [1, 2]}), json.dumps({"seconds": {"a": "x"}})):
        f = tmp_path / "m.json"
        if text is not None:
            f.write_text(text)
        monkeypatch.setattr(module_seconds, "FILE", f)
        assert module_seconds.load() == {}
    ids = ["tests/test_b.py::x", "tests/test_a.py::y"]
    assert module_seconds.order(ids, {}) == [0, 1]
