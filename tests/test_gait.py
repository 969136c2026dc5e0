"""The gait encoder's structure and the hand-made walker (experiments/hand_walker.json) in MJX.

The walker must take at least 10 real (alternating) steps and then stand still, with
load-limited ankles and 300 N m motors, and walk on for 20 s when its step cycles.
The ten-step walk is tests/sim_programs.py's `walk` program, which tests/test_solver_setting.py
also runs.
"""

import numpy as np
import pytest
import sim_programs as sp

import genomes
from genomes.gait import MIRROR, MIRROR12
from mjx_biped.sim import episode as E
from mjx_biped.sim import model
from mjx_biped.sim.gait_metrics import gait_metrics

hand_genome = sp.hand_genome  # asserts the file's gene names are the encoder's


def test_stages_mirror_each_other_and_switch_on_the_swing_foot():
    enc = genomes.get("gait", steps=4)
    c = enc.decode(hand_genome())
    assert c.n_stages == 2 * 4 + 1 and c.switch == "either" and c.loop_to == -1
    # stages 1 (left stance, swing) and 3 (right stance, swing) are the same law mirrored
    K, tgt, bias = (np.asarray(a) for a in (c.K, c.target, c.bias))
    np.testing.assert_array_equal(K[3], K[1][MIRROR][:, MIRROR12])
    np.testing.assert_array_equal(tgt[3], tgt[1][MIRROR12])
    np.testing.assert_array_equal(bias[3], bias[1][MIRROR])
    assert c.switch_foot == (1, 1, 0, 0, 1, 1, 0, 0, -1)  # the swing foot's landing ends a stage
    walk = genomes.get("gait").decode(hand_genome())
    assert walk.n_stages == 5 and walk.loop_to == 1  # the launch, then a left and a right step, cycling


@pytest.fixture(scope="module")
def load_biped():
    return model.load(sp.LOAD)


def run(biped, steps: int, duration: float):
    return sp.walk(biped, sp.walker(steps), E.EpisodeConfig(duration=duration))


def test_hand_walker_takes_ten_steps_and_stands(load_biped):
    assert load_biped.config.ankle == "load" and load_biped.config.motor_limit == 300.0
    assert sp.WALK.duration == 12.0
    m = run(load_biped, 10, 12.0)
    g = {k: float(v) for k, v in gait_metrics(m, 12.0).items()}
    assert m.alive and not m.diverged
    assert m.steps == 10  # every step is real: alternating, each landing ahead
    assert g["distance"] > 10 * 0.3 and g["step_length"] > 0.3
    assert np.all(np.abs(m.final_state[6:]) < 0.05)  # standing still at the end
    assert np.all(m.torque_peak[[1, 2, 4, 5]] <= 300.0 + 1e-3)
    # its landings load a foot with up to ~1.3 M g: the ankle still gets no more than 74 N m
    assert np.all(m.torque_peak[[0, 3]] <= 74.0 + 1e-3)


def test_hand_walker_walks_on_for_20_s(load_biped):
    m = run(load_biped, 0, 20.0)
    g = {k: float(v) for k, v in gait_metrics(m, 20.0).items()}
    assert m.alive and not m.diverged
    assert g["speed"] >= 0.5 and m.steps >= 25
    assert 0.3 < g["step_length"] < 0.6 and 0.2 < g["step_period"] < 1.0
