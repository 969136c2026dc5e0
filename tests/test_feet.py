"""Foot events: debounced touchdowns; steps alternate, travel in the air and make progress,
so shuffling, tapping, bouncing, sliding and chatter are no steps (scripted event sequences)."""

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.sim import feet

AIR, STEP = 20, 0.05
_events = jax.jit(feet.events, static_argnums=(4, 5))


def _run(contact_seq, x_seq):
    """Feed per-step contacts (T, 2) and foot x (T, 2); return touchdowns and steps per foot."""
    fs = feet.initial(jnp.asarray(x_seq[0], jnp.float32))
    prev = jnp.asarray(contact_seq[0])
    td, st = np.zeros(2, int), np.zeros(2, int)
    for c, x in zip(contact_seq[1:], x_seq[1:], strict=True):
        t, s, fs = _events(fs, prev, jnp.asarray(c), jnp.asarray(x, jnp.float32), AIR, STEP)
        td += np.asarray(t)
        st += np.asarray(s)
        prev = jnp.asarray(c)
    return td, st


def _phases(start, *phases):
    """Contacts and foot x from `start` [xl, xr] through phases (n, [on_l, on_r], [xl, xr] at the end),
    x moving linearly over each phase."""
    c, x = [[True, True]], [list(start)]
    for n, on, end in phases:
        x0 = np.asarray(x[-1], float)
        for i in range(n):
            c.append(list(on))
            x.append((x0 + (np.asarray(end) - x0) * (i + 1) / n).tolist())
    return c, x


DOWN, LEFT_UP, RIGHT_UP, BOTH_UP = [True, True], [False, True], [True, False], [False, False]


def _swing(foot, n_air, x_from, x_to, other_x, n_after=30):
    """Both feet down, then `foot` in the air for n_air steps moving x_from -> x_to, then down."""
    c, x = [], []
    for _ in range(5):
        c.append([True, True])
        x.append([x_from, other_x] if foot == 0 else [other_x, x_from])
    for i in range(n_air):
        xi = x_from + (x_to - x_from) * (i + 1) / n_air
        c.append([False, True] if foot == 0 else [True, False])
        x.append([xi, other_x] if foot == 0 else [other_x, xi])
    for _ in range(n_after):
        c.append([True, True])
        x.append([x_to, other_x] if foot == 0 else [other_x, x_to])
    return c, x


def test_a_real_step_counts_once():
    td, st = _run(*_swing(0, 300, 0.0, 0.3, 0.0))
    assert td.tolist() == [1, 0] and st.tolist() == [1, 0]


def test_tapping_in_place_is_no_step():
    c1, x1 = _swing(0, 300, 0.0, 0.3, 0.0)
    c2, x2 = _swing(0, 300, 0.3, 0.3, 0.0)  # lift the leading foot and put it back where it was
    c3, x3 = _swing(0, 300, 0.3, 0.3, 0.0)
    td, st = _run(c1 + c2 + c3, x1 + x2 + x3)
    assert td.tolist() == [3, 0] and st.tolist() == [1, 0]


def test_chatter_after_a_landing_is_not_a_touchdown():
    c, x = _swing(1, 300, 0.0, 0.4, 0.0)
    # the landed foot bounces: off for 3 steps, on, off for 2, on
    c += [[True, False]] * 3 + [[True, True]] * 4 + [[True, False]] * 2 + [[True, True]] * 10
    x += [x[-1]] * 19
    td, st = _run(c, x)
    assert td.tolist() == [0, 1] and st.tolist() == [0, 1]


def test_alternating_steps_count_and_a_step_back_does_not():
    a = _swing(0, 300, 0.0, 0.3, 0.0)  # left forward: a step
    b = _swing(1, 300, 0.0, 0.6, 0.3)  # right past it: a step
    c = _swing(0, 300, 0.3, 0.0, 0.6)  # left back behind: no step
    td, st = _run(a[0] + b[0] + c[0], a[1] + b[1] + [[v[0], v[1]] for v in c[1]])
    assert td.tolist() == [2, 1] and st.tolist() == [1, 1]


def test_shuffling_one_foot_forward_is_one_step():
    """The left foot hops forward 6 cm five times while the right one never moves: one step."""
    phases = [p for k in range(1, 6) for p in ((40, LEFT_UP, [0.06 * k, 0.0]), (40, DOWN, [0.06 * k, 0.0]))]
    td, st = _run(*_phases([0.0, 0.0], *phases))
    assert td.tolist() == [5, 0] and st.tolist() == [1, 0]


def test_tapping_in_place_from_the_start_is_no_step():
    phases = [p for _ in range(4) for p in ((40, RIGHT_UP, [0.0, 0.0]), (40, DOWN, [0.0, 0.0]))]
    td, st = _run(*_phases([0.0, 0.0], *phases))
    assert td.tolist() == [0, 4] and st.tolist() == [0, 0]


def test_bouncing_both_feet_is_no_step():
    """Hops with both feet together, in place and forward, and with the feet staggered."""
    in_place = [p for _ in range(3) for p in ((40, BOTH_UP, [0.0, 0.0]), (40, DOWN, [0.0, 0.0]))]
    forward = [p for k in range(1, 4) for p in ((40, BOTH_UP, [0.2 * k] * 2), (40, DOWN, [0.2 * k] * 2))]
    td, st = _run(*_phases([0.0, 0.0], *in_place, *forward))
    assert td.tolist() == [6, 6] and st.tolist() == [0, 0]
    # feet staggered 0.3 apart, both hopping forward together: the front foot's first landing
    # may count, after that the same foot never again (bounding is not walking)
    staggered = [p for k in range(1, 4) for p in ((40, BOTH_UP, [0.3 + 0.2 * k, 0.2 * k]),
                                                   (40, DOWN, [0.3 + 0.2 * k, 0.2 * k]))]  # fmt: skip
    td, st = _run(*_phases([0.3, 0.0], *staggered))
    assert td.tolist() == [3, 3] and st.tolist() == [1, 0]


def test_sliding_a_planted_foot_forward_is_no_step():
    """The left foot slides 30 cm forward on the ground, then lifts and sets down 1 cm on."""
    td, st = _run(*_phases([0.0, 0.0], (300, DOWN, [0.3, 0.0]), (30, LEFT_UP, [0.31, 0.0]), (30, DOWN, [0.31, 0.0])))
    assert td.tolist() == [1, 0] and st.tolist() == [0, 0]


def test_a_split_is_at_most_one_step():
    """Feet slid apart on the ground: none; the front foot lifted and put down further ahead
    (the back one sliding back): one; the same again: still one."""
    td, st = _run(*_phases([0.0, 0.0], (200, DOWN, [0.3, -0.3])))
    assert st.tolist() == [0, 0]
    lunge = ((40, LEFT_UP, [0.5, -0.4]), (40, DOWN, [0.5, -0.4]), (40, LEFT_UP, [0.7, -0.5]), (40, DOWN, [0.7, -0.5]))
    td, st = _run(*_phases([0.0, 0.0], (200, DOWN, [0.3, -0.3]), *lunge))
    assert td.tolist() == [2, 0] and st.tolist() == [1, 0]


def _gait(n_steps, stride=0.3, flight=0):
    """Alternating steps, each foot landing `stride` ahead of the other; `flight` steps of
    both feet in the air before each landing (a run)."""
    phases, x = [], [0.0, 0.0]
    for k in range(n_steps):
        foot = k % 2
        x = list(x)
        x[foot] = x[1 - foot] + stride
        up = LEFT_UP if foot == 0 else RIGHT_UP
        mid = [(a + b) / 2 for a, b in zip(phases[-1][2] if phases else [0.0, 0.0], x, strict=True)]
        phases += [(100, up, mid)] + ([(flight, BOTH_UP, x)] if flight else [(20, up, x)]) + [(80, DOWN, x)]
    return _phases([0.0, 0.0], *phases)


def test_a_real_alternating_gait_counts_every_step():
    td, st = _run(*_gait(6))
    assert td.tolist() == [3, 3] and st.tolist() == [3, 3]
    td, st = _run(*_gait(4, stride=0.5, flight=30))  # running: the other foot is in the air at each landing
    assert st.tolist() == [2, 2]


def test_numpy_events_match_jax_events():
    """native.py runs the same `feet.events` on (B, 2) numpy arrays: same counts as jax."""
    shuffle = [p for k in range(1, 4) for p in ((40, LEFT_UP, [0.06 * k, 0.0]), (40, DOWN, [0.06 * k, 0.0]))]
    seqs = [_gait(6), _phases([0.0, 0.0], *shuffle)]
    n = min(len(c) for c, _ in seqs)
    c = np.array([s[0][:n] for s in seqs])
    x = np.array([s[1][:n] for s in seqs])
    fs, prev = feet.initial(x[:, 0]), c[:, 0]
    st = np.zeros((2, 2), int)
    for i in range(1, n):
        _, s, fs = feet.events(fs, prev, c[:, i], x[:, i], AIR, STEP)
        assert isinstance(s, np.ndarray)
        st += s
        prev = c[:, i]
    want = [_run(ci[:n], xi[:n])[1] for ci, xi in seqs]
    assert st.tolist() == [w.tolist() for w in want] and st.sum() > 1
