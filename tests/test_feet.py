"""Foot events: debounced touchdowns; steps need progress, so tapping and chatter are none."""

import jax.numpy as jnp
import numpy as np

from mjx_biped import feet

AIR, STEP = 20, 0.05


def _run(contact_seq, x_seq):
    """Feed per-step contacts (T, 2) and foot x (T, 2); return touchdowns and steps per foot."""
    fs = feet.initial(jnp.asarray(x_seq[0], jnp.float32))
    prev = jnp.asarray(contact_seq[0])
    td, st = np.zeros(2, int), np.zeros(2, int)
    for c, x in zip(contact_seq[1:], x_seq[1:], strict=True):
        t, s, fs = feet.events(fs, prev, jnp.asarray(c), jnp.asarray(x, jnp.float32), AIR, STEP)
        td += np.asarray(t)
        st += np.asarray(s)
        prev = jnp.asarray(c)
    return td, st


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
