"""Walking metrics that a GA cannot game: gait_metrics, and scripted episodes in MJX.

Episodes (0.85 s, every step recorded) of three scripted controllers on three models: the
default (fixed 74 N m stance ankles, 300 N m motors), load-limited ankles with the
stance-only rule off (so only the load limit can zero an unloaded ankle), unlimited motors.
They are tests/sim_programs.py's `short` batch (the default model's program is the one
tests/test_native.py, test_ground_measures.py and test_episode.py run; the unlimited one
test_native.py's divergence case). Step-counting holes are scripted event sequences in tests/test_feet.py.
"""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest
import sim_programs as sp

from mjx_biped.sim import controllers as ctl
from mjx_biped.sim.episode import GRAVITY, Metrics
from mjx_biped.sim.gait_metrics import MIN_DISTANCE, UNITS, gait_metrics
from mjx_biped.sim.model import HIP_HEIGHT, TOTAL_MASS, BipedConfig, load

CFG = sp.SHORT_TRACE
WEIGHT = TOTAL_MASS * GRAVITY
LEVER = 74.0 / WEIGHT  # load mode: |tau| <= F_n * LEVER
CROUCH = np.array([0.6, 1.2, -0.6, 0.6, 1.2, -0.6])  # thighs forward, knees bent, torso upright


def ankle_pusher() -> ctl.Controller:
    """Knees and hips held straight, both ankles pushed forward with 200 N m."""
    a = ctl.pd([0, 1000, 1000], [0, 100, 100], bias=[200.0, 0, 0, 200.0, 0, 0])
    return ctl.staged([a, a], [0.4, np.inf])


def lifter() -> ctl.Controller:
    """Stands 0.2 s, then lifts the right foot (thigh forward, knee bent); the right ankle is
    pushed with 200 N m throughout, so whatever torque it gets is the ankle rule's doing."""
    kp, kd, bias = [1000, 1000, 1000, 0, 1000, 1000], [100, 100, 100, 0, 100, 100], [0, 0, 0, 200.0, 0, 0]
    up = np.concatenate([[0, 0, 0, 0.5, 1.0, -0.5], np.zeros(6)])
    return ctl.staged([ctl.pd(kp, kd, bias=bias), ctl.pd(kp, kd, target=up, bias=bias)], [0.2, np.inf])


def thrower() -> ctl.Controller:
    """Crouch for 0.4 s, then Kp 5000 at once to straight legs: a throw, if the motors allow."""
    crouch = ctl.pd(1000.0, 100.0, target=np.concatenate([CROUCH, np.zeros(6)]))
    return ctl.staged([crouch, ctl.pd(5000.0, 100.0)], [0.4, np.inf])


MODELS = {"fixed": BipedConfig(), "load": BipedConfig(ankle="load", stance_only_ankle=False),
          "unlimited": BipedConfig(motor_limit=float("inf"))}  # fmt: skip


def _run(biped):
    """(metrics, trajectory) for [ankle_pusher, lifter, thrower], as numpy."""
    return sp.short(biped, [ankle_pusher(), lifter(), thrower()], cfg=CFG)


@pytest.fixture(scope="module")
def fixed(biped):
    return _run(biped)


@pytest.fixture(scope="module")
def load_ankles():
    return _run(load(MODELS["load"]))


@pytest.fixture(scope="module")
def unlimited():
    return _run(load(MODELS["unlimited"]))


@pytest.fixture
def runs(fixed, load_ankles, unlimited):
    """{model: (metrics, trajectory)}; one module fixture per model, so a test's setup compiles at most one."""
    return {"fixed": fixed, "load": load_ankles, "unlimited": unlimited}


def _ankles(tr, e):
    """(acting |ankle torque| of step k, the normal forces its limit came from: step k - 1), (F-1, 2)."""
    return np.abs(np.asarray(tr.torque)[e, 1:][:, [0, 3]]), np.asarray(tr.forces)[e, :-1]


def test_double_support_ankle_torque_fixed_is_148(fixed):
    _, tr = fixed
    tau, _ = _ankles(tr, 0)
    both = np.asarray(tr.contacts)[0, :-1].all(axis=1)
    assert both.sum() > 600 and np.all(tau[both].sum(axis=1) == 148.0)


def test_double_support_ankle_torque_load_shares_74(load_ankles):
    """Load mode: each ankle within its load x LEVER exactly, so both together within
    (F_l + F_r) x LEVER. The feet's total load is the weight plus M a_z: 1.12 M g at most
    here, while the body settles onto the contact in the first 0.15 s, and below M g after
    (it sinks): so the total is <= 74 x 1.12 throughout and <= 74 after 0.2 s."""
    _, tr = load_ankles
    tau, forces = _ankles(tr, 0)
    assert np.all(tau <= forces * LEVER * (1 + 1e-6) + 1e-5)
    assert np.all(tau <= 74.0)  # and never more than a fully loaded foot (a landing spike buys nothing)
    total, load_ = tau.sum(axis=1), forces.sum(axis=1)
    assert load_.max() <= 1.12 * WEIGHT and total.max() <= 74.0 * 1.12
    assert total[200:].max() <= 74.0 and total[100:300].min() > 70.0  # the limit binds


def test_an_unloaded_foot_gets_no_ankle_torque_in_load_mode(fixed, load_ankles):
    """The lifted right foot: in load mode ~0 in the air (<= 1 N x LEVER = 0.1 N m) and a few
    N m while it skims off; the fixed (stance-only) rule gives a skimming foot all 74 N m."""
    tau, forces = _ankles(load_ankles[1], 1)
    air, skim = forces[:, 1] < 1.0, (forces[:, 1] >= 1.0) & (forces[:, 1] < 30.0)
    assert air.sum() > 500 and tau[air, 1].max() <= 0.1 and skim.any() and tau[skim, 1].max() <= 3.0
    tau, forces = _ankles(fixed[1], 1)
    skim = (forces[:, 1] > 1.0) & (forces[:, 1] < 30.0)
    assert skim.any() and np.all(tau[skim, 1] == 74.0)


def test_a_throw_is_capped_by_motor_limits_and_ended_by_the_flight_test(runs):
    """300 N m motors make the throw a hop of < 0.3 m; unlimited ones (6000 N m at the knees)
    throw the body > 0.9 m up. Either way the hip rising 0.1 m above standing ends it as fallen
    at that step."""
    for name, rise in (("fixed", (0.1, 0.3)), ("load", (0.1, 0.3)), ("unlimited", (0.9, 10.0))):
        m, tr = runs[name]
        peak = np.asarray(m.torque_peak)[2]
        assert (peak[[1, 2, 4, 5]].max() == 300.0) == (name != "unlimited"), name
        z = np.asarray(tr.qpos)[2, :, 1]
        assert rise[0] < z.max() < rise[1], name
        hip = z + HIP_HEIGHT + BipedConfig.foot_radius  # the hip site: the torso origin
        first_above = np.asarray(tr.time)[2][np.argmax(hip > CFG.max_hip_height)]
        assert not m.alive[2] and 0 <= m.fall_time[2] - first_above <= 0.0015, name
    assert np.asarray(runs["unlimited"][0].torque_peak)[2, 1] > 5000.0


def test_gait_metrics_of_episodes_are_finite(runs):
    for m, _ in runs.values():
        g = gait_metrics(m, CFG.duration)
        assert all(np.all(np.isfinite(np.asarray(v))) for v in g.values())
        assert np.all(np.asarray(g["steps"]) == 0) and np.all(np.asarray(g["cost_of_transport"]) > 0)


_SHAPES = {"torque_sq": (6,), "torque_peak": (6,), "contact_time": (2,), "touchdowns": (2,), "com0": (2,),
           "com": (2,), "final_state": (12,)}  # fmt: skip


def _metrics(**values) -> Metrics:
    """A Metrics of zeros (alive, nothing happened) with `values` set."""
    base = {f.name: jnp.zeros(_SHAPES.get(f.name, ())) for f in dataclasses.fields(Metrics)}
    base.update(alive=jnp.bool_(True), diverged=jnp.bool_(False), steps=jnp.int32(0))
    base.update({k: jnp.asarray(v, jnp.float32) if k != "steps" else jnp.int32(v) for k, v in values.items()})
    return Metrics(**base)


def test_gait_metrics_of_a_walk():
    m = _metrics(steps=4, com0=[0.0, 0.8], com=[1.2, 0.8], time_alive=2.0, fall_time=2.0, step_length_sum=1.0,
                 first_step_time=0.5, last_step_time=1.7, work=300.0,
                 torque_peak=[10, 20, 30, 40, 5, 6], torque_sq=[2, 8, 0, 6, 0, 0])  # fmt: skip
    g = {k: float(v) for k, v in gait_metrics(m, 2.0).items()}
    assert set(g) == set(UNITS)
    assert g["steps"] == 4 and g["distance"] == pytest.approx(1.2) and g["speed"] == pytest.approx(0.6)
    assert g["step_length"] == pytest.approx(0.25) and g["step_period"] == pytest.approx(0.4)
    assert g["cost_of_transport"] == pytest.approx(300.0 / (TOTAL_MASS * GRAVITY * 1.2))
    assert (g["torque_peak_ankle"], g["torque_peak_knee"], g["torque_peak_hip"]) == (40, 20, 30)
    assert g["torque_rms_ankle"] == pytest.approx(np.sqrt(8 / 4)) and g["torque_rms_knee"] == pytest.approx(np.sqrt(2))


def test_gait_metrics_are_finite_when_nothing_happened():
    """No steps, no time alive, no distance (or backwards): zeros and a large finite cost."""
    stood = _metrics(work=5.0, com0=[0.0, 0.8], com=[-0.3, 0.8])
    dead = _metrics(alive=False, fall_time=0.0)
    one_step = _metrics(steps=1, first_step_time=0.4, last_step_time=0.4, step_length_sum=0.2, time_alive=1.0)
    for m in (stood, dead, one_step):
        g = gait_metrics(m, 3.0)
        assert all(np.isfinite(np.asarray(v)).all() for v in g.values())
    g_stood, g_dead, g_one = (gait_metrics(m, 3.0) for m in (stood, dead, one_step))
    assert float(g_stood["cost_of_transport"]) == pytest.approx(5.0 / (TOTAL_MASS * GRAVITY * MIN_DISTANCE))
    assert float(g_dead["time_to_fall"]) == 0.0 and float(g_stood["time_to_fall"]) == 3.0
    assert float(g_one["step_period"]) == 0.0 and float(g_one["step_length"]) == pytest.approx(0.2)


def test_a_real_walk_counts_every_step_on_mjx_and_native():
    """The hand-made walker (experiments/walk_hand.toml, load-limited ankles) for 2 s: every
    touchdown is a step, the feet alternate, and native MuJoCo counts the same.

    (Not the 12 s of the experiment: its ten steps end in a stand whose landings are no steps.) The MJX
    half used to run in a fresh process: late in the full suite XLA's CPU compiler aborted compiling
    it, the per-process memory-mapping limit that tests/conftest.py's `_free_compiled_programs` now
    keeps the suite under."""
    from mjx_biped.problem import experiment
    from mjx_biped.sim import disturbance, model, native
    from mjx_biped.sim.episode import broadcast

    exp = experiment.load(sp.ROOT / "experiments" / "walk_hand.toml", ["episode.duration=2.0"])
    cfg = exp.objective.episode
    ctrl = exp.encoder.decode(jnp.asarray(exp.start_genome(), jnp.float32))
    m = sp.walk(model.load(exp.biped), ctrl, cfg)
    g = gait_metrics(m, cfg.duration)
    alive, steps, td = bool(m.alive), int(m.steps), np.asarray(m.touchdowns).tolist()
    assert alive and steps == sum(td) >= 2 and abs(td[0] - td[1]) <= 1
    assert float(g["step_length"]) > 0.2 and float(g["speed"]) > 0.2
    c, p = broadcast(ctl.stack([ctrl]), disturbance.none())
    nr = native.rollout(model.native_model(exp.biped), exp.biped, c, p, cfg)
    assert nr.steps[0] == steps and nr.touchdowns[0].tolist() == td
