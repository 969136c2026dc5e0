"""tests/sim_programs.py's two ways of putting a test's episodes into a shared program change nothing,
checked without a rollout: a zero qpos0 starts every episode from the carry the start left out gives
(bit for bit, as `simulate` builds it), and a controller padded to `SHORT_STAGES` (`pad_stages`) acts
as the unpadded one, torques and stage state, bit for bit, through and past its stage switches."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import sim_programs as sp
from mujoco import mjx

from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import disturbance
from mjx_biped.sim.episode import _start, rollout


def test_a_zero_start_pose_is_the_start_left_out(biped):
    cfg = sp.SHORT  # the episode's settings that `_start` reads (duration, start) are every `short` one's

    @jax.jit  # one program (one compile), the model an argument (no constants to fold)
    def starts(b, q):  # as `simulate` makes them: unbatched, broadcast; or mapped over the batch's qpos0
        return _start(b, cfg, None, None), jax.vmap(lambda q: _start(b, cfg, q, None))(q)

    none, zeros = starts(biped, jnp.zeros((2, 7), jnp.float32))
    a, b = jax.tree_util.tree_flatten(none), jax.tree_util.tree_flatten(zeros)
    assert a[1] == b[1]
    for x, y in zip(a[0], b[0], strict=True):
        for row in np.asarray(y):
            np.testing.assert_array_equal(row, np.asarray(x))


def _acts(c: ctl.Controller, xs, ts, touchdowns):
    """(torques, stages, t0, q_start) of `c` over a run of states and times (`ctl.act` in a scan)."""

    def step(state, inp):
        x, t, td = inp
        u, state = ctl.act(c, state, x, t, td)
        return state, (u, state.stage, state.t0, state.q_start)

    return jax.jit(lambda: jax.lax.scan(step, ctl.init_state(xs[0], ts[0]), (xs, ts, touchdowns))[1])()


CONTROLLERS = {
    "manual_pd": ctl.manual_pd(),
    "biased_pd": ctl.pd([900.0, 700.0, 300.0], [90.0, 50.0, 20.0], target=np.linspace(-0.2, 0.2, 12), bias=[5.0] * 6),
    "two_stages_ramped": ctl.staged(
        [ctl.pd(1000.0, 100.0, target=np.r_[0.1, -0.4, 0.3, 0.1, -0.4, 0.3, np.zeros(6)]), ctl.pd(1500.0, 80.0)],
        [0.3, np.inf],
        ramps=[0.2, 0.15],
    ),
    "two_stages": ctl.staged([ctl.pd(800.0, 60.0), ctl.manual_pd()], [0.25, np.inf]),
}


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_a_padded_controller_acts_as_the_unpadded_one(name):
    c = CONTROLLERS[name]
    padded = sp.pad_stages(c, sp.SHORT_STAGES)
    assert padded.n_stages == sp.SHORT_STAGES
    rng = np.random.default_rng(0)
    n = 850  # SHORT's steps, 1 ms apart
    xs = jnp.asarray(rng.normal(0.0, 0.3, (n, 12)), jnp.float32)
    ts = jnp.arange(n, dtype=jnp.float32) * jnp.float32(0.001)
    touchdowns = jnp.asarray(rng.random((n, 2)) < 0.05)  # touchdowns switch no time-switched stage
    mine, theirs = _acts(c, xs, ts, touchdowns), _acts(padded, xs, ts, touchdowns)
    for a, b in zip(mine, theirs, strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    stages = np.asarray(mine[1])
    assert stages.max() == c.n_stages - 1  # every stage of it was reached, the added ones never


def test_pad_stages_refuses_what_it_would_change():
    two = [ctl.pd(1000.0, 100.0), ctl.manual_pd()]
    for bad in (ctl.staged(two, [0.2, 0.2], switch="touchdown"), ctl.staged(two, [0.2, 0.2], loop_to=0)):
        with pytest.raises(ValueError, match="cannot pad"):
            sp.pad_stages(bad, sp.SHORT_STAGES)
    with pytest.raises(ValueError, match="cannot pad"):
        sp.pad_stages(ctl.staged([*two, ctl.manual_pd(), ctl.manual_pd()], [0.1, 0.1, 0.1, np.inf]), sp.SHORT_STAGES)


def test_an_episode_program_holds_one_step_whatever_its_loops(biped):
    """Every loop of an episode program runs the one step body (its first tick the start): the program
    has the while loops of a bare scan of `mjx.step` (the scan and MJX's own) plus the chunk or frame
    loop, whether or not the steps divide into chunks or frames. A second copy of the step (a start of
    its own, a rest loop after the chunks) compiled MJX again: 9 loops where this finds 4."""
    ctrls, pushes = sp._batch([ctl.manual_pd()] * 2, disturbance.impulse_sweep([0.0, 20.0], start=0.3), 2, 1)

    def loops(f, *args) -> int:
        return jax.jit(f).lower(*args).as_text().count("stablehlo.while")

    data = jax.vmap(lambda _: mjx.make_data(biped.mx))(jnp.arange(2))
    bare = loops(lambda b, d: jax.lax.scan(lambda d, _: (jax.vmap(lambda d: mjx.step(b.mx, d))(d), None), d, None,
                                           length=5)[0], biped, data)  # fmt: skip
    cases = {"chunks and a rest": (sp.SHORT, 1), "every step plainly": (sp.SHORT_PLAIN, 0),
             "frames and a rest": (dataclasses.replace(sp.SHORT, record_every=40), 1)}  # fmt: skip
    n = sp.SHORT.n_steps(biped.config.timestep)
    assert n % sp.SHORT.exit_chunk and n % 40  # the chunks and the frames both leave a rest
    for name, (cfg, outer) in cases.items():
        got = loops(lambda b, c, p, cfg=cfg: rollout(b, c, p, cfg), biped, ctrls, pushes)
        assert got == bare + outer, (name, got, bare)
