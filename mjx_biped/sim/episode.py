"""Batched episodes: one controller per episode rolled for T seconds with `lax.scan`.

`rollout(biped, controllers, pushes, cfg)` runs a leading population axis of episodes and is
the one jitted entry point; `simulate` is the loop under it (and under the GA's N x E grid):
time loops outside, the step vmapped inside. A fallen or diverged (NaN) episode keeps a frozen,
finite state and stops accumulating metrics: "fallen at that step", never an exception.
Without a trajectory, time runs in chunks of `exit_chunk` steps while any episode of the
batch is alive, so a population that has all fallen stops early (same metrics).
Every loop of a program runs one body, `_step`, whose first tick is the start (the initial state's
`mjx.forward`): a program compiles MJX's step once (a separate start and a rest loop after the
chunks had compiled it three times; docs/perf-notes.md).
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import jax
import jax.numpy as jnp
from mujoco import mjx

from mjx_biped.errors import ConfigError
from mjx_biped.sim import controllers as ctl
from mjx_biped.sim import feet, small_linalg, step_hold  # noqa: F401  (small_linalg: installed on import)
from mjx_biped.sim.coords import apply_torques, foot_contacts, foot_forces, ground_force, seed_state
from mjx_biped.sim.disturbance import Push
from mjx_biped.sim.episode_types import EpisodeConfig, Metrics, Trajectory, initial_metrics, link_floor_heights
from mjx_biped.sim.model import GRAVITY, TOTAL_MASS, Biped
from mjx_biped.struct import pytree

__all__ = ["GRAVITY", "EpisodeConfig", "Metrics", "Trajectory", "broadcast", "initial_data", "rollout",
           "simulate"]  # fmt: skip


@pytree
class _Carry:
    data: mjx.Data
    cstate: ctl.ControllerState
    m: Metrics
    contact: jnp.ndarray  # (2,) feet on the ground in `data` (its latest contact forces)
    prev_contact: jnp.ndarray  # (2,) the same one step earlier
    flight: jnp.ndarray  # int32 steps with both feet off the ground
    feet: feet.FootState
    prev_com: jnp.ndarray  # (2,)
    slip_anchor: jnp.ndarray  # (2,) each foot's rolling-free x (`_rolled_x`) where it last touched down
    torque: jnp.ndarray
    n_alive: jnp.ndarray  # int32 steps alive: time_alive = n_alive * dt, exact (no float32 drift)
    pending: step_hold.Pending | None = None  # walking steps (cfg.steps = "walking"): landings not yet held


def initial_data(biped: Biped, qpos: jnp.ndarray | None = None, qvel: jnp.ndarray | None = None) -> mjx.Data:
    """MJX data at a pose (default standing), with positions computed."""
    return mjx.forward(biped.mx, _state_data(biped, qpos, qvel))


def _state_data(biped: Biped, qpos: jnp.ndarray | None, qvel: jnp.ndarray | None) -> mjx.Data:
    d = mjx.make_data(biped.mx)
    if qpos is not None:
        d = d.replace(qpos=jnp.asarray(qpos, d.qpos.dtype))
    if qvel is not None:
        d = d.replace(qvel=jnp.asarray(qvel, d.qvel.dtype))
    return d


def _com(data: mjx.Data) -> jnp.ndarray:
    return data.subtree_com[1, jnp.array([0, 2])]


def _rolled_x(biped: Biped, feet_x: jnp.ndarray, x: jnp.ndarray) -> jnp.ndarray:
    """Each foot's ankle x minus r * calf angle: constant while the foot sphere rolls without sliding.

    The sphere turns with its calf (angle x[0], x[3] about +y), and rolling at rate w moves its
    centre by r w (v = w x r at the contact point is zero)."""
    return feet_x - biped.config.foot_radius * x[jnp.array([0, 3])]


def _fallen(biped: Biped, cfg: EpisodeConfig, d: mjx.Data, flight: jnp.ndarray) -> jnp.ndarray:
    """Hip too low or too high, torso pitched over, a knee/hip/head down, or flying too long."""
    hip_z = d.site_xpos[biped.hip_site, 2]
    lows = d.site_xpos[jnp.array((*biped.knee_sites, biped.hip_site, biped.head_site)), 2]
    fell = (hip_z < cfg.min_hip_height) | (jnp.abs(d.qpos[2]) > cfg.max_pitch) | jnp.any(lows < cfg.min_body_height)
    if cfg.link_fall:
        knees, ankles = (d.site_xpos[jnp.array(s), 2] for s in (biped.knee_sites, biped.ankle_sites))
        links = jnp.concatenate([knees, 0.5 * (knees + ankles), lows[2:]])
        fell |= jnp.any(links < jnp.asarray(link_floor_heights()))
    if cfg.max_hip_height < float("inf"):
        fell |= hip_z > cfg.max_hip_height
    if cfg.max_flight_time < float("inf"):
        fell |= flight > cfg.max_flight_steps(biped.config.timestep)
    return fell


def _step(
    biped: Biped, ctrl: ctl.Controller, pushes: Push, cfg: EpisodeConfig, c: _Carry, first: jnp.ndarray
) -> _Carry:
    """One tick: the start when `first` (the carry is `_unstarted`: its state's forward, no control and no
    step), else one control step. Both share one `mjx.forward` call site, so a program compiles it once
    (the start's own forward was a third of an episode program's compile: docs/perf-notes.md)."""
    dt = biped.config.timestep
    d, m = c.data, c.m
    t = d.time
    x = seed_state(d)
    contacts = c.contact
    feet_x = d.site_xpos[jnp.array(biped.ankle_sites), 0]
    walking = cfg.steps == "walking"
    touchdown, stepped, feet_state = feet.events(
        c.feet,
        c.prev_contact,
        contacts,
        feet_x,
        feet.min_air_steps(cfg.min_air_time, dt),
        cfg.min_step_length,
        stance=walking,
    )
    u, cstate = ctl.act(ctrl, c.cstate, x, t, touchdown)
    d_in, acting = apply_torques(biped, d, u, contacts, pushes.at(t, dt), foot_forces(biped, d))
    # mjx.step is forward then euler; its 7 x 7 Cholesky unrolled (small_linalg): no library calls
    d_fwd = mjx.forward(biped.mx, _where(first, c.data, d_in))
    d_new = mjx.euler(biped.mx, d_fwd)
    acting = jnp.where(jnp.isfinite(acting), acting, 0.0)  # NaN gains: the step diverges below

    finite = jnp.all(jnp.isfinite(d_new.qpos)) & jnp.all(jnp.isfinite(d_new.qvel))
    # a diverged step keeps the last finite state, so nothing downstream sees NaN
    d_new = jax.tree_util.tree_map(lambda a, b: jnp.where(finite, a, b), d_new, d_in.replace(time=d_new.time))
    live = m.alive  # this step counts if the episode was alive when it began
    contacts_new = foot_contacts(biped, d_new)
    flight = jnp.where(jnp.any(contacts_new), 0, c.flight + 1)
    fell = live & (~finite | _fallen(biped, cfg, d_new, flight))

    com = _com(d_new)
    vel = (com - c.prev_com) / dt
    vx = vel[0]
    # the floor's force on the feet in this step's constraint solution (not M a_com - push:
    # a finite-difference acceleration lags an impulsive push by a step and books it as ground force)
    grf_h, grf_v = ground_force(biped, d_new)
    mass = TOTAL_MASS
    any_step = jnp.any(stepped)
    heights = d.site_xpos[jnp.array(biped.ankle_sites), 2] - biped.config.foot_radius
    # slip: how far the sphere's rolling-free x moved since touchdown; rolling alone moves the
    # ankle by r * (calf rotation) with no sliding at the contact
    rolled = _rolled_x(biped, feet_x, x)
    slip_anchor = jnp.where(touchdown, rolled, c.slip_anchor)
    slip = jnp.max(jnp.where(contacts, jnp.abs(rolled - slip_anchor), 0.0))
    angles_err = jnp.max(jnp.abs(x[:6]))
    unsettled = (angles_err > cfg.settle_angle) | (jnp.max(jnp.abs(x[6:])) > cfg.settle_rate)
    shortfall = jnp.minimum(heights - cfg.swing_clearance, 0.0)
    # where, not multiplication by 0: a fallen episode's huge values must not make inf * 0 = NaN
    add = lambda a, b: a + jnp.where(live, b, jnp.zeros_like(b))  # noqa: E731
    step_length = jnp.sum(jnp.where(stepped, feet_x - feet_x[::-1], 0.0))
    pending = c.pending
    if walking:  # the steps held this step: landed step_hold ago, still alive
        pending, held = step_hold.update(pending, c.n_alive, live, any_step, t, step_length, cfg.hold_steps(dt))
        new_steps, new_length = held.count, held.length
        first_step = jnp.where(live & (held.count > 0) & (m.steps == 0), held.first, m.first_step_time)
        last_step = jnp.where(live & (held.count > 0), held.last, m.last_step_time)
    else:
        new_steps, new_length = jnp.sum(stepped).astype(jnp.int32), step_length
        first_step = jnp.where(live & any_step & (m.steps == 0), t, m.first_step_time)
        last_step = jnp.where(live & any_step, t, m.last_step_time)
    integ = lambda a, b: a + jnp.where(live, dt * b, jnp.zeros_like(b))  # noqa: E731

    m = Metrics(
        alive=m.alive & ~fell,
        fall_time=jnp.where(fell, t + dt, m.fall_time),
        diverged=m.diverged | (live & ~finite),
        time_alive=(c.n_alive + live) * jnp.float32(dt),
        torque_sq=integ(m.torque_sq, acting**2),
        torque_peak=jnp.where(live, jnp.maximum(m.torque_peak, jnp.abs(acting)), m.torque_peak),
        pose_err_sq=integ(m.pose_err_sq, jnp.sum(x[:6] ** 2)),
        vel_sq=integ(m.vel_sq, jnp.sum(x[6:] ** 2)),
        pitch_rate_sq=integ(m.pitch_rate_sq, d.qvel[2] ** 2),
        speed_err_sq=integ(m.speed_err_sq, (cfg.target_speed - vx) ** 2),
        swing_clear_sq=integ(m.swing_clear_sq, jnp.sum(jnp.where(contacts, 0.0, shortfall**2))),
        grf_h_sq=integ(m.grf_h_sq, grf_h**2),
        grf_v_err_sq=integ(m.grf_v_err_sq, (grf_v - mass * GRAVITY) ** 2),
        contact_time=integ(m.contact_time, contacts),
        touchdowns=add(m.touchdowns, touchdown.astype(jnp.int32)),
        steps=add(m.steps, new_steps),
        com0=m.com0,
        com=jnp.where(live, com, m.com),
        com_max_dev=jnp.where(live, jnp.maximum(m.com_max_dev, jnp.abs(com[0] - m.com0[0])), m.com_max_dev),
        com_path=m.com_path + jnp.where(live, jnp.abs(com[0] - c.prev_com[0]), 0.0),
        foot_slip=jnp.where(live, jnp.maximum(m.foot_slip, slip), m.foot_slip),
        last_unsettled=jnp.where(live & unsettled, t + dt, m.last_unsettled),
        final_state=jnp.where(live, seed_state(d_new), m.final_state),
        work=integ(m.work, jnp.sum(jnp.abs(acting * x[6:]))),
        first_step_time=first_step,
        last_step_time=last_step,
        step_length_sum=add(m.step_length_sum, new_length),
        flight_time=integ(m.flight_time, ~jnp.any(contacts)),
    )
    n_alive = c.n_alive + live
    stepped_c = _Carry(d_new, cstate, m, contacts_new, contacts, flight, feet_state, com, slip_anchor, acting,
                       n_alive, pending)  # fmt: skip
    return _where(first, _carry_at(biped, cfg, d_fwd, c.m.alive), stepped_c)


def _where(pred: jnp.ndarray, a, b):
    return jax.tree_util.tree_map(lambda x, y: jnp.where(pred, x, y), a, b)


def _finish(c: _Carry) -> Metrics:
    """The metrics at the episode's end: walking steps still waiting are held if it is alive."""
    m = c.m
    if c.pending is None:
        return m
    held = step_hold.flush(c.pending, m.alive)
    some = held.count > 0
    return m.replace(
        steps=m.steps + held.count,
        step_length_sum=m.step_length_sum + held.length,
        first_step_time=jnp.where(some & (m.steps == 0), held.first, m.first_step_time),
        last_step_time=jnp.where(some, held.last, m.last_step_time),
    )


def _frame(biped: Biped, c: _Carry) -> Trajectory:
    d = c.data
    return Trajectory(
        time=d.time,
        qpos=d.qpos,
        qvel=d.qvel,
        state=seed_state(d),
        torque=c.torque,
        contacts=c.contact,
        forces=foot_forces(biped, d),
        com=_com(d),
        alive=c.m.alive,
        stage=c.cstate.stage,
    )


def _unstarted(biped: Biped, cfg: EpisodeConfig, qpos0: jnp.ndarray | None, qvel0: jnp.ndarray | None) -> _Carry:
    """One episode's carry before its start tick: its initial state, nothing computed from it yet."""
    # a non-finite initial state is an episode fallen at t = 0, simulated from standing
    ok = jnp.bool_(True)
    if qpos0 is not None:
        ok &= jnp.all(jnp.isfinite(qpos0))
        qpos0 = jnp.where(ok, qpos0, 0.0)
    if qvel0 is not None:
        ok &= jnp.all(jnp.isfinite(qvel0))
        qvel0 = jnp.where(ok, qvel0, 0.0)
    if qpos0 is None and cfg.start == "settled":  # a constant of the program: the model's, float64 rounded
        qpos0 = jnp.asarray(biped.settled_qpos, jnp.float32)
    return _carry_at(biped, cfg, _state_data(biped, qpos0, qvel0), ok)


def _start(biped: Biped, cfg: EpisodeConfig, qpos0: jnp.ndarray | None, qvel0: jnp.ndarray | None) -> _Carry:
    """The carry the start tick makes (outside a rollout: tests/test_sim_programs.py, test_settle.py)."""
    c = _unstarted(biped, cfg, qpos0, qvel0)
    return _carry_at(biped, cfg, mjx.forward(biped.mx, c.data), c.m.alive)


def _carry_at(biped: Biped, cfg: EpisodeConfig, d: mjx.Data, ok: jnp.ndarray) -> _Carry:
    """The carry at t = 0 from data `d` (after `mjx.forward`: positions and contact forces at the start)."""
    x = seed_state(d)
    com = _com(d)
    contacts = foot_contacts(biped, d)
    feet_x = d.site_xpos[jnp.array(biped.ankle_sites), 0]
    return _Carry(
        d,
        ctl.init_state(x, d.time),
        initial_metrics(ok, cfg.duration, com, x),
        contacts,
        contacts,
        jnp.int32(0),
        feet.initial(feet_x),
        com,
        _rolled_x(biped, feet_x, x),
        jnp.zeros(6),
        jnp.int32(0),
        step_hold.initial() if cfg.steps == "walking" else None,
    )


Mapper = Callable[[Callable], Callable]  # per-episode f(ctrl, push, carry) -> the same over the batch


def simulate(
    biped: Biped,
    ctrls: ctl.Controller,
    pushes: Push,
    cfg: EpisodeConfig,
    mapped: Mapper,
    qpos0: jnp.ndarray | None = None,
    qvel0: jnp.ndarray | None = None,
) -> tuple[Metrics, Trajectory | None]:
    """A batch of episodes for cfg.duration seconds; `mapped(f)` maps a per-episode
    `f(ctrl, push, carry)` over the batch (vmaps, or the identity for one episode).

    The time loops are outside the mapped step (a loop under vmap is traced once per batching
    pass, and nested loops multiply those passes): the batch steps together, and stops early
    once every episode of it has fallen."""
    if qpos0 is None and qvel0 is None:  # every episode starts standing: one start, broadcast
        shape = jnp.shape(mapped(lambda ctrl, p, c: jnp.zeros(()))(ctrls, pushes, None))
        c = _unstarted(biped, cfg, None, None)
        c = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, shape + jnp.shape(a)), c)
    else:
        c = mapped(lambda ctrl, p, qv: _unstarted(biped, cfg, *qv))(ctrls, pushes, (qpos0, qvel0))
    finish = lambda c: mapped(lambda ctrl, p, c: _finish(c))(ctrls, pushes, c)  # noqa: E731
    n = cfg.n_steps(biped.config.timestep)
    ticks = n + 1  # tick 0 is the start (`_step`), ticks 1..n the steps

    def run(jc: tuple[jnp.ndarray, _Carry], k: int, limit: jnp.ndarray | int | None) -> tuple[jnp.ndarray, _Carry]:
        """k ticks from tick j; with a `limit`, those past it leave the carry as it is. One scan body in
        every loop of the program: a second loop of steps (a rest after the chunks) compiled it again."""

        def tick(jc: tuple[jnp.ndarray, _Carry], _: None) -> tuple[tuple[jnp.ndarray, _Carry], None]:
            j, c = jc
            first = j == 0
            new = mapped(lambda ctrl, p, c: _step(biped, ctrl, p, cfg, c, first))(ctrls, pushes, c)
            if limit is None:
                return (j + 1, new), None
            on = j <= limit
            return (j + on.astype(jnp.int32), _where(on, new, c)), None

        return jax.lax.scan(tick, jc, None, length=k, unroll=min(cfg.unroll, k))[0]

    start = (jnp.int32(0), c)
    if cfg.record_every == 0 and 0 < cfg.exit_chunk < n:
        # chunks while any episode of the batch is alive (the first always: it holds the start)
        k = cfg.exit_chunk
        chunks = -(-ticks // k)
        limit = n if ticks % k else None
        more = lambda ic: (ic[0] < chunks) & ((ic[0] == 0) | jnp.any(ic[1][1].m.alive))  # noqa: E731
        c = jax.lax.while_loop(more, lambda ic: (ic[0] + 1, run(ic[1], k, limit)), (jnp.int32(0), start))[1][1]
        return finish(c), None
    if cfg.record_every == 0:
        return finish(run(start, ticks, None)[1]), None
    # a frame after the start (the first outer tick runs only it) and after every k steps; a rest of
    # n % k steps runs as one more outer tick whose frame is dropped
    k = cfg.record_every
    frame = mapped(lambda ctrl, p, c: _frame(biped, c))
    outer = n // k + 1 + (n % k > 0)
    jc, frames = jax.lax.scan(lambda jc, o: (lambda jc2: (jc2, frame(ctrls, pushes, jc2[1])))(
        run(jc, k, jnp.minimum(o * k, n))), start, jnp.arange(outer, dtype=jnp.int32))  # fmt: skip
    if n % k:
        frames = jax.tree_util.tree_map(lambda a: a[:-1], frames)
    axis = jnp.ndim(frames.time) - 1  # frames stack after the batch axes
    traj = jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, 0, axis), frames)
    return finish(jc[1]), traj


@functools.partial(jax.jit, static_argnames=("cfg",))
def rollout(
    biped: Biped,
    ctrls: ctl.Controller,
    pushes: Push,
    cfg: EpisodeConfig,
    qpos0: jnp.ndarray | None = None,
    qvel0: jnp.ndarray | None = None,
) -> tuple[Metrics, Trajectory | None]:
    """`episode` vmapped over the leading axis of `ctrls` and `pushes` (same size B)."""
    return simulate(biped, ctrls, pushes, cfg, lambda f: jax.vmap(f), qpos0, qvel0)


def broadcast(ctrls: ctl.Controller, pushes: Push) -> tuple[ctl.Controller, Push]:
    """Give controllers and pushes the same leading batch size (either may be unbatched)."""
    cb = ctrls.K.ndim == 4
    pb = pushes.force.ndim == 2
    b = max(ctrls.K.shape[0] if cb else 1, pushes.force.shape[0] if pb else 1)
    if cb and pb and ctrls.K.shape[0] != pushes.force.shape[0]:
        raise ConfigError(f"batch sizes differ: {ctrls.K.shape[0]} controllers, {pushes.force.shape[0]} pushes")
    tile = lambda a: jnp.broadcast_to(a, (b,) + a.shape)  # noqa: E731
    if not cb:
        ctrls = jax.tree_util.tree_map(tile, ctrls)
    if not pb:
        pushes = jax.tree_util.tree_map(tile, pushes)
    return ctrls, pushes
