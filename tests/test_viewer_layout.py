"""The shipped Foxglove layout (mjx_biped/log/foxglove_layout.json) names only topics, message paths
and frames that a champions log has: in the log `evolve` writes (data/e2e_stand.toml's run, shared
with the other end-to-end modules) and in the committed logs. `replay --layout` writes it."""

from __future__ import annotations

import json
from pathlib import Path

import e2e_configs
import pytest

from mjx_biped.cli.main import main
from mjx_biped.log import LOG_NAME, read_log, viewer_layout

RESULTS = Path(__file__).parent.parent / "results"
COMMITTED = [RESULTS / "walking" / "walk_hand" / LOG_NAME, RESULTS / "videos" / "evolved_pd.mcap"]


@pytest.fixture(scope="module")
def evolve_log() -> Path:
    """The champions log of the shared 4-generation e2e run (made once per process)."""
    result, _ = e2e_configs.stand_run()
    return Path(result.out_dir) / LOG_NAME


def test_the_layout_shows_what_it_promises():
    lay = viewer_layout.load()
    kinds = {panel.split("!")[0] for panel in lay["configById"]}
    assert {"3D", "Plot", "RawMessages", "StateTransitions"} <= kinds
    d3 = lay["configById"]["3D!biped"]
    assert d3["followTf"] == "s0/torso" and d3["followMode"] == "follow-position" and d3["topics"]["/scene"]["visible"]
    paths = viewer_layout.message_paths(lay)
    assert {"/fitness.fitness", "/fitness.best_ever_fitness", "/summary.terms"} <= set(paths)
    for field in ("angles", "torque"):
        assert {f"/s0/joints.{field}.{j}_{s}" for j in ("ankle", "knee", "hip") for s in "lr"} <= set(paths)

    # every panel the tree names is configured, and every configured panel is in the tree
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(lay["layout"])) == sorted(lay["configById"])


def test_every_name_in_the_layout_exists_in_a_log_evolve_writes(evolve_log):
    log = read_log(evolve_log)
    assert viewer_layout.problems(viewer_layout.load(), log) == []
    assert all(viewer_layout.problems(viewer_layout.load(), log, g) == [] for g in log.generations)


@pytest.mark.parametrize("path", COMMITTED, ids=lambda p: str(p.relative_to(RESULTS)))
def test_every_name_in_the_layout_exists_in_committed_logs(path):
    assert viewer_layout.problems(viewer_layout.load(), read_log(path)) == []


def test_a_name_the_log_lacks_is_reported():
    log = read_log(COMMITTED[0])
    lay = viewer_layout.load()
    lay["configById"]["Plot!angles"]["paths"][0]["value"] = "/s0/joints.angles.toe_l"
    lay["configById"]["RawMessages!terms"]["topicPath"] = "/terms.effort"
    lay["configById"]["3D!biped"]["followTf"] = "s0/pelvis"
    bad = viewer_layout.problems(lay, log)
    assert len(bad) == 3, bad
    assert bad[0].startswith("topic /terms: not in the log")
    assert "/s0/joints.angles.toe_l" in bad[1] and "frame s0/pelvis" in bad[2]


def test_replay_layout_writes_it_and_says_how_to_open_it(tmp_path, capsys):
    out = tmp_path / "biped.json"
    assert main(["replay", str(COMMITTED[0]), "--layout", str(out)]) == 0
    text = capsys.readouterr().out
    assert json.loads(out.read_text()) == viewer_layout.load()
    assert f"wrote {out} (Foxglove layout)" in text and "Import from file" in text and "note:" not in text
    assert "fitness:" not in text  # it wrote the layout and did not replay


@pytest.mark.parametrize(("where", "why"), [("a.txt", "expected a .json path"), ("no/such/a.json", "does not exist")])
def test_replay_layout_bad_target_is_exit_2(tmp_path, capsys, where, why):
    assert main(["replay", str(COMMITTED[0]), "--layout", str(tmp_path / where)]) == 2
    err = capsys.readouterr().err
    assert why in err and len(err.strip().splitlines()) == 1
