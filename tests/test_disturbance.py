"""Pushes: exact impulses at any timestep, batching, validation."""

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mjx_biped.sim import disturbance


@settings(max_examples=40, deadline=None)
@given(
    dt=st.sampled_from([0.0005, 0.001, 0.002, 0.0007]),
    start=st.floats(0.0, 0.5),
    length=st.floats(1e-4, 0.05),
    force=st.floats(-5e4, 5e4),
)
def test_push_impulse_is_exact_at_any_timestep(dt, start, length, force):
    p = disturbance.push(force, start, length)
    t = np.arange(0, 0.6, dt)
    total = sum(float(p.at(jnp.float32(ti), dt)) * dt for ti in t)
    assert total == pytest.approx(force * length, rel=1e-3, abs=1e-3)


def test_impulse_sweep_shapes():
    p = disturbance.impulse_sweep([0, 20, 40], start=1.0)
    assert p.force.shape == (3, 1)
    np.testing.assert_allclose(np.asarray(p.impulse), [0, 20, 40], rtol=1e-6)
    assert float(p.force[1, 0]) == pytest.approx(disturbance.SEED_FORCE)
