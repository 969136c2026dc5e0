"""What replay prints for many scenarios: the verdict, then a table by outcome; each scenario only
with --details; a standing scenario never also gets a "time to fall"."""

from mjx_biped.tools.replay import Check, ReplayResult
from mjx_biped.tools.replay_summary import gait_line, index_ranges, outcome_table, scenario_lines, verdict

TORQUES = {f"torque_{k}_{j}": 10.0 for k in ("peak", "rms") for j in ("ankle", "knee", "hip")}
GAIT = {"steps": 4.0, "distance": 1.25, "speed": 0.5, "step_length": 0.3, "step_period": 0.6, "time_to_fall": 2.0,
        "cost_of_transport": 0.8, **TORQUES}  # fmt: skip


def _scenarios(n: int, falls: dict[int, float]) -> list[dict]:
    return [{"alive": e not in falls, "fall_time": falls.get(e, 2.0), "steps": e % 5, "touchdowns": [1, 1],
             "gait": {**GAIT, "distance": 0.1 * e}} for e in range(n)]  # fmt: skip


def _result(ok: bool, scenarios: list[dict]) -> ReplayResult:
    checks = [Check("fitness", ok, "x"), Check("trajectory", True, "y"), Check("GA score", ok, "z")]
    return ReplayResult(3, "mjx", True, [], {}, 1.0, {}, scenarios, [], checks)


def test_index_ranges_compress_and_stop():
    assert index_ranges([0, 1, 2, 4, 7, 8]) == "0-2, 4, 7-8"
    assert index_ranges(list(range(0, 20, 2)), most=3) == "0, 2, 4, ..."


def test_82_scenarios_are_a_table_of_two_rows():
    sc = _scenarios(82, {3: 0.812, 7: 1.4331})
    rows = outcome_table(sc)
    assert len(rows) == 3  # the header, stands, falls
    head, stands, falls = rows
    assert head.split()[:3] == ["outcome", "count", "scenarios"] and "distance (m)" in head
    assert stands.split()[:6] == ["stands", "to", "the", "end", "80", "0-2,"] and "8-81" in stands
    assert "falls" in falls and " 2 " in falls and "3, 7" in falls and "0.812..1.433" in falls
    every = scenario_lines(sc)
    assert len(every) == 2 * 82 and every[3 * 2].startswith("  scenario 3: falls at 0.812 s")


def test_no_falls_no_falls_row_and_native_has_no_gait_columns():
    sc = [{"alive": True, "fall_time": 2.0} for _ in range(3)]
    rows = outcome_table(sc)
    assert len(rows) == 2 and "steps" not in rows[0] and "distance" not in rows[0]
    assert rows[1].split() == ["stands", "to", "the", "end", "3", "0-2"]


def test_a_standing_scenario_has_no_time_to_fall():
    line = gait_line(GAIT)
    assert "time to fall" not in line and "4 steps, distance 1.25 m" in line
    assert scenario_lines(_scenarios(1, {}))[0] == "  scenario 0: stands to the end, 0 steps, touchdowns L/R [1, 1]"


def test_the_verdict_names_what_failed():
    assert verdict(_result(True, _scenarios(2, {}))).startswith("  verdict: ok: the replay matches the log (bit")
    assert verdict(_result(False, _scenarios(2, {}))) == "  verdict: FAILED: fitness, GA score (the checks below)"
