"""Genome encoders: layout, bounds, both round trips, vmapped decode, bad input, non-finite genes."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import sim_programs as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import fitness
import genomes
from fitness.base import _load_all as _load_fitness
from genomes.base import _load_all
from mjx_biped.errors import BipedError, ConfigError, ShapeError
from mjx_biped.sim import controllers as C
from mjx_biped.sim import disturbance as D
from mjx_biped.sim import episode as E

_load_all()
_load_fitness()
NAMES = sorted(genomes.REGISTRY)
LEAVES = ("K", "target", "bias", "duration", "ramp")
# Options that change each encoder's layout, beside its defaults.
VARIANTS = [(n, {}) for n in NAMES] + [
    ("pd", {"target": [0.1, -0.2, 0.1, -0.1, 0.2, 0.0]}),
    ("staged_linear", {"targets": True, "switch": "either", "loop_to": "hold"}),
    ("staged_linear", {"stages": 2, "switch": "touchdown"}),
    ("staged_pd", {"legs": "per_leg", "loop_to": 1}),
    ("staged_pd", {"switch": "touchdown"}),
    ("trajectory_pd", {"gains": "per_stage", "legs": "per_leg", "ramp": "full", "ankle_bias": False}),
    ("trajectory_pd", {"stages": 3, "switch": "touchdown", "loop_to": 1}),
    ("gait", {"steps": 4}),
]
IDS = [f"{n}-{'-'.join(f'{k}={v}' for k, v in o.items()) or 'default'}" for n, o in VARIANTS]
ENCODERS = {i: genomes.get(n, **o) for i, (n, o) in zip(IDS, VARIANTS, strict=True)}


def test_registry_has_every_encoder():
    assert NAMES == ["gait", "lqr", "pd", "staged_linear", "staged_pd", "stand_step", "trajectory_pd"]


def test_default_sizes():
    sizes = {n: genomes.get(n).size for n in NAMES}
    assert sizes == {"pd": 6, "lqr": 72, "staged_linear": 219, "staged_pd": 39, "trajectory_pd": 46, "gait": 26,
                     "stand_step": 50}  # fmt: skip
    assert sizes["staged_linear"] > 200  # the seed's "over 200 elements"


@pytest.fixture(scope="module", params=IDS)
def enc(request):
    return ENCODERS[request.param]


@functools.cache
def _jit_decode(enc):
    return jax.jit(jax.vmap(enc.decode))


def one(ctrls, i):
    return jax.tree_util.tree_map(lambda a: a[i], ctrls)


def assert_same(a: C.Controller, b: C.Controller):
    assert a.switch == b.switch and a.loop_to == b.loop_to
    assert (a.successor, a.trigger_up, a.trigger_down) == (b.successor, b.trigger_up, b.trigger_down)
    assert a.triggered == b.triggered
    for f in LEAVES + (("trigger",) if a.triggered else ()):
        x, y = np.asarray(getattr(a, f), np.float64), np.asarray(getattr(b, f), np.float64)
        assert x.shape == y.shape, f
        np.testing.assert_allclose(x, y, rtol=2e-6, atol=1e-5, err_msg=f)


def test_names_and_bounds(enc):
    assert enc.size == len(enc.gene_names) == len(set(enc.gene_names))
    assert enc.lower.shape == enc.upper.shape == (enc.size,)
    assert np.all(enc.lower < enc.upper)
    assert np.all(enc.sigma() > 0) and enc.sigma().shape == (enc.size,)


def test_init_within_bounds_and_round_trip(enc):
    pop = np.asarray(enc.init(jax.random.PRNGKey(0), 16))
    assert np.all(pop >= enc.lower.astype(np.float32)) and np.all(pop <= enc.upper.astype(np.float32))
    ctrls = _jit_decode(enc)(jnp.asarray(pop))
    back = np.stack([enc.encode(one(ctrls, i)) for i in range(16)])
    np.testing.assert_allclose(back, pop, rtol=1e-5, atol=1e-5 * (enc.upper - enc.lower).max())


def test_decode_vmaps_to_a_controller_of_the_space(enc):
    ctrls = jax.vmap(enc.decode)(enc.init(jax.random.PRNGKey(1), 4))
    ref = C.stack([in_space(enc, np.random.default_rng(i)) for i in range(4)])  # host constructors
    assert isinstance(ctrls, C.Controller)
    assert jax.tree_util.tree_structure(ctrls) == jax.tree_util.tree_structure(ref)  # incl. switch, loop_to
    for f in LEAVES:
        a, b = getattr(ctrls, f), getattr(ref, f)
        assert a.shape == b.shape and a.dtype == b.dtype == jnp.float32, f
    S = ctrls.n_stages
    assert ctrls.K.shape == (4, S, 6, 12) and ctrls.target.shape == (4, S, 12) and ctrls.ramp.shape == (4, S)


def test_decoded_stages_trace_through_rollout(biped):  # pd runs for real below
    enc = ENCODERS["trajectory_pd-default"]
    ctrls = jax.vmap(enc.decode)(enc.init(jax.random.PRNGKey(1), 4))
    pushes = D.push(np.zeros((4, 1)), np.zeros((4, 1)), np.zeros((4, 1)))
    m, _ = jax.eval_shape(E.rollout, biped, ctrls, pushes, E.EpisodeConfig(duration=0.01))
    assert m.alive.shape == (4,) and m.final_state.shape == (4, 12)


def in_space(enc, rng: np.random.Generator) -> C.Controller:
    """A controller of `enc`'s space built with the host constructors (not `decode`)."""
    u = lambda lo, hi, shape=(): rng.uniform(lo, hi, shape)  # noqa: E731
    name = enc.name
    if name == "pd":
        return C.pd(u(0, 5000, 3), u(0, 300, 3), target=enc.target)
    if name == "lqr":
        return C.linear(u(-300, 300, (6, 12)), target=enc.target)
    if name in ("gait", "stand_step"):  # its laws exist only as decoded genes: a random genome, on the host
        genome = jnp.asarray(u(enc.lower, enc.upper, enc.size), jnp.float32)
        return jax.tree_util.tree_map(np.asarray, enc.decode(genome))
    S, sw, lp = enc.stages, enc.switch, enc.loop_to
    dur = np.full(S, np.inf) if sw == "touchdown" else u(0.05, 1.0, S)
    if name == "staged_linear":
        tg = (lambda: u(-0.5, 0.5, 6)) if enc.targets else (lambda: None)
        return C.staged([C.linear(u(-300, 300, (6, 12)), tg()) for _ in range(S)], dur, switch=sw, loop_to=lp)
    if name == "staged_pd":
        n = 3 if enc.legs == "shared" else 6
        return C.staged(
            [C.pd(u(0, 5000, n), u(0, 300, n), u(-0.5, 0.5, 6)) for _ in range(S)], dur, switch=sw, loop_to=lp
        )
    if name == "trajectory_pd":
        n = 3 if enc.legs == "shared" else 6
        shape = (S, n) if enc.gains == "per_stage" else (n,)
        dur = u(0.05, 1.0, S)
        ramps = dur * u(0, 1, S) if enc.ramp == "gene" else None
        biases = [np.array([b[0], 0, 0, b[1], 0, 0]) for b in u(-74, 74, (S, 2))] if enc.ankle_bias else None
        return C.trajectory_pd(u(0, 5000, shape), u(0, 300, shape), u(-0.5, 0.5, (S, 6)), dur, sw, lp, ramps, biases)
    raise AssertionError(name)


def test_decode_encode_round_trip(enc):
    rng = np.random.default_rng(0)
    for _ in range(3):
        c = in_space(enc, rng)
        assert_same(enc.decode(jnp.asarray(enc.encode(c))), c)


def test_manual_pd_lifts_into_every_space(enc):
    if enc.name in ("gait", "stand_step"):  # a mirrored gait, a stander that steps: no standing-only member
        with pytest.raises(ConfigError, match="encode"):
            enc.encode(C.manual_pd())
        return
    if np.any(getattr(enc, "target", np.zeros(6)) != 0):  # a space around another pose
        with pytest.raises(ConfigError, match="genome.target"):
            enc.encode(C.manual_pd())
        return
    g = enc.encode(C.manual_pd())
    seeded = np.asarray(enc.around(jax.random.PRNGKey(2), 8, g))
    assert seeded.shape == (8, enc.size)
    np.testing.assert_array_equal(seeded[0], g)
    assert np.all(seeded >= enc.lower.astype(np.float32)) and np.all(seeded <= enc.upper.astype(np.float32))
    c = enc.decode(jnp.asarray(g))
    K = np.asarray(c.K)
    np.testing.assert_array_equal(K, np.broadcast_to(np.asarray(C.manual_pd().K), K.shape))  # in every stage
    np.testing.assert_array_equal(np.asarray(c.target), 0.0)
    np.testing.assert_array_equal(np.asarray(c.bias), 0.0)


def outside(enc) -> list[C.Controller]:
    """Controllers `enc` cannot represent."""
    rng = np.random.default_rng(1)
    coupled = rng.uniform(-10, 10, (6, 12))
    out = [C.stack([C.manual_pd(), C.manual_pd()])]  # a batch, not one controller
    out.append(C.pd(1000.0, 100.0, bias=np.full(6, 5.0)))  # hip and knee bias torques
    if enc.name in ("pd", "staged_pd", "trajectory_pd"):
        out.append(C.linear(coupled))
        if getattr(enc, "legs", "shared") == "shared":
            out.append(C.pd(np.arange(1, 7) * 100.0, 100.0))
    if enc.name == "gait":
        good = enc.decode(enc.init(jax.random.PRNGKey(3), 1)[0])
        out.append(good.replace(K=good.K.at[:, 3, 0].set(7.0)))  # a swing-ankle gain: not a gait law
        out.append(C.staged([C.manual_pd()] * enc.n_stages, [0.5] * enc.n_stages))
    elif enc.name in ("pd", "lqr"):
        out.append(C.staged([C.manual_pd()] * 2, [0.5, 0.5]))
    elif enc.name == "stand_step":
        good = enc.decode(enc.init(jax.random.PRNGKey(3), 1)[0])
        out.append(C.staged([C.manual_pd()] * 5, [0.5] * 5, switch="either"))  # no triggers
        out.append(good.replace(trigger_up=(2, -1, -1, -1, -1)))  # another stage structure
        out.append(good.replace(K=good.K.at[1, 0, 1].set(7.0)))  # a coupled gain: not a PD law
        out.append(good.replace(K=good.K.at[2, 0, 0].add(5.0)))  # a stance with gains of its own
        out.append(good.replace(K=good.K.at[3].set(good.K[1] * 2.0)))  # steps with gains of their own
        out.append(good.replace(trigger=good.trigger.at[2, 6].set(1.0)))  # a stance that triggers
        out.append(good.replace(trigger=good.trigger.at[0, 0].add(1.0)))  # legs that trigger apart
        out.append(good.replace(duration=good.duration.at[2].set(1.0)))  # a stance that ends
        out.append(good.replace(target=good.target.at[0, 1].set(0.2)))  # standing away from the pose
        out.append(good.replace(ramp=good.ramp.at[1].set(0.1)))  # a ramp this space has not
    else:
        S = enc.stages
        wrong = "touchdown" if enc.switch != "touchdown" else "time"
        out.append(C.staged([C.manual_pd()] * S, [0.5] * S, switch=wrong, loop_to=enc.loop_to))
        out.append(C.staged([C.manual_pd()] * (S + 1), [0.5] * (S + 1)))
    return out


def test_encode_outside_space_errors(enc):
    for c in outside(enc):
        with pytest.raises(BipedError, match=r"encode"):
            enc.encode(c)


def test_encode_batch_is_shape_error():
    with pytest.raises(ShapeError, match="one controller"):
        genomes.get("pd").encode(C.stack([C.manual_pd()] * 2))


@pytest.mark.parametrize(
    "name,opts,key",
    [
        ("pd", {"kd_bounds": (5.0, 1.0)}, "genome.kd_bounds"),
        ("pd", {"kp_bounds": "big"}, "genome.kp_bounds"),
        ("pd", {"target": [0.0] * 5}, "genome.target"),
        ("pd", {"target": ["a"] * 6}, "genome.target"),
        ("lqr", {"target": [[0.0] * 3, [0.0] * 4]}, "genome.target"),
        ("staged_pd", {"angle_max": [[1.0], [1.0, 2.0]]}, "genome.angle_max"),
        ("staged_linear", {"angle_max": ["1", "1", "1"]}, "genome.angle_max"),
        ("trajectory_pd", {"angle_max": {"ankle": 1.0}}, "genome.angle_max"),
        ("lqr", {"k_rate_max": -1}, "genome.k_rate_max"),
        ("staged_linear", {"stages": 0}, "genome.stages"),
        ("staged_linear", {"switch": "sometimes"}, "genome.switch"),
        ("staged_linear", {"targets": "yes"}, "genome.targets"),
        ("staged_pd", {"loop_to": 3}, "genome.loop_to"),
        ("staged_pd", {"legs": "left"}, "genome.legs"),
        ("staged_pd", {"duration_bounds": (0.0, 1.0)}, "genome.duration_bounds"),
        ("trajectory_pd", {"ramp": "half"}, "genome.ramp"),
        ("trajectory_pd", {"gains": "each"}, "genome.gains"),
        ("trajectory_pd", {"angle_max": [1.0, -1.0, 1.0]}, "genome.angle_max"),
        ("trajectory_pd", {"bias_max": float("nan")}, "genome.bias_max"),
        ("gait", {"steps": 1}, "genome.steps"),
        ("gait", {"steps": -2}, "genome.steps"),
        ("gait", {"kp_bounds": (1.0, 1.0)}, "genome.kp_bounds"),
        ("stand_step", {"swing": "both"}, "genome.swing"),
        ("stand_step", {"trigger_rate_bounds": (1.0, -1.0)}, "genome.trigger_rate_bounds"),
        ("stand_step", {"duration_bounds": (-0.1, 1.0)}, "genome.duration_bounds"),
        ("stand_step", {"stages": 3}, "genome.options"),
    ],
)
def test_bad_options_name_the_key(name, opts, key):
    with pytest.raises(ConfigError, match=key):
        genomes.get(name, **opts)


EXTREME = st.one_of(
    st.sampled_from([np.nan, np.inf, -np.inf, 0.0, -0.0, 3.4e38, -3.4e38, 1e-38]).map(lambda v: float(np.float32(v))),
    st.floats(width=32, allow_nan=True, allow_infinity=True),
)


@pytest.mark.parametrize("variant", IDS[: len(NAMES)])
@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_extreme_genes_decode_without_raising(variant, data):
    enc = ENCODERS[variant]
    # a numpy strategy: 438 list elements (staged_linear) tripped hypothesis' filter health check
    genes = data.draw(hnp.arrays(np.float32, (2, enc.size), elements=EXTREME))
    ctrls = _jit_decode(enc)(jnp.asarray(genes))
    assert ctrls.K.shape[0] == 2


# ---- pd under non-finite / extreme genes: a short batched episode, never a crash ----

# tests/sim_programs.py's `short` program, metrics of every step (no early exit): the one
# tests/test_episode.py compares with the early-exit one test_fitness.py runs.
PD_CFG = sp.SHORT_PLAIN
PD_BATCH = sp.SHORT_BATCH


@pytest.fixture(scope="module")
def pd_rollout(biped):
    enc = genomes.get("pd")
    pushes = D.push(np.full((PD_BATCH, 1), D.SEED_FORCE), np.full((PD_BATCH, 1), 0.1), np.full((PD_BATCH, 1), 0.001))
    decode = jax.jit(jax.vmap(enc.decode))
    return lambda pop: sp.short(biped, decode(jnp.asarray(pop, jnp.float32)), pushes, cfg=PD_CFG)[0]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(genes=st.lists(EXTREME, min_size=6 * (PD_BATCH - 1), max_size=6 * (PD_BATCH - 1)))
def test_pd_extreme_genes_fall_or_stay_finite(pd_rollout, genes):
    pop = np.concatenate([np.array(genes, np.float32).reshape(-1, 6), [[1000, 1000, 1000, 100, 100, 100]]])
    m = pd_rollout(pop)
    leaves = {k: np.asarray(v, np.float64) for k, v in vars(m).items()}
    alive, diverged = leaves["alive"].astype(bool), leaves["diverged"].astype(bool)
    finite = np.all([np.all(np.isfinite(v.reshape(PD_BATCH, -1)), axis=1) for v in leaves.values()], axis=0)
    assert np.all(~alive | diverged | finite)
    assert alive[-1] and finite[-1]  # the manual PD in the same batch is unaffected
    assert np.all(~alive[np.any(~np.isfinite(pop), axis=1)])  # a non-finite gain never stands
    for name in sorted(fitness.REGISTRY):
        total, _ = fitness.get(name)(m, PD_CFG)
        total = np.asarray(total)
        assert not np.any(np.isnan(total)), name
        assert np.all(total[diverged] == -np.inf), name
