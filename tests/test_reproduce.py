"""Does a champion's GA score reproduce alone: the tolerance, and the hall of fame that admits only reproducers."""

from __future__ import annotations

from types import SimpleNamespace

import jax.numpy as jnp
import numpy as np
import pytest

from mjx_biped.ga.state import HallOfFame
from mjx_biped.problem.reproduce import ABS_TOL, REL_TOL, admit, check_chunk, reproduces, tolerance


def empty(k: int = 3, g: int = 2) -> HallOfFame:
    return HallOfFame(jnp.zeros((k, g)), jnp.full((k,), -jnp.inf))


def resim(f: float) -> SimpleNamespace:
    return SimpleNamespace(fitness=f, terms={"t": 2 * f})


def test_reproduces_within_one_percent_or_the_floor():
    assert reproduces(10.0, 10.09) and not reproduces(10.0, 10.11)  # 1 % of the GA's score
    assert reproduces(-10.0, -9.91) and not reproduces(-10.0, -9.89)
    assert not reproduces(23.43, 6.95) and not reproduces(23.43, 13.54)  # the chaotic walker
    # near 0 the absolute floor decides: float32 noise passes, a one-step change of fall time does not
    assert reproduces(-0.0038037540, -0.0038039007) and reproduces(0.0, 0.9 * ABS_TOL)
    assert not reproduces(0.0, 1.1 * ABS_TOL) and not reproduces(-0.005, -0.005 - 10 * 1e-3 / 3.0)
    assert tolerance(-0.005) == ABS_TOL and tolerance(50.0) == pytest.approx(0.5)
    assert tolerance(ABS_TOL / REL_TOL * 2) == pytest.approx(2 * ABS_TOL)  # the relative part takes over
    inf = float("inf")
    assert reproduces(-inf, -inf)  # diverged both ways: the same result
    assert not reproduces(-inf, -5.0) and not reproduces(5.0, -inf) and not reproduces(5.0, float("nan"))
    assert not reproduces(float("nan"), float("nan"))  # NaN is never equal, not even to itself
    assert tolerance(-inf) == 0.0 and tolerance(float("nan")) == 0.0


def test_reproduces_accepts_numpy_scalars():
    assert reproduces(np.float32(10.0), np.float64(10.05))
    assert not reproduces(np.float32(10.0), np.float32(10.2))


def test_hall_of_fame_admits_only_reproducing_champions_ranked_by_resimulation():
    hof = empty()
    a, b, c = np.array([1.0, 1.0]), np.array([2.0, 2.0]), np.array([3.0, 3.0])
    hof = admit(hof, a, 5.0, 5.01)
    np.testing.assert_array_equal(np.asarray(hof.fitness), np.float32([5.01, -np.inf, -np.inf]))
    hof = admit(hof, b, 9.0, 4.0)  # the GA's best, but alone it scores 4: never a member
    np.testing.assert_array_equal(np.asarray(hof.fitness), np.float32([5.01, -np.inf, -np.inf]))
    hof = admit(hof, c, 4.99, 5.02)  # a lower GA score, a higher re-simulated one: ranked first
    np.testing.assert_array_equal(np.asarray(hof.genomes[:2]), [c, a])
    np.testing.assert_array_equal(np.asarray(hof.fitness[:2]), np.float32([5.02, 5.01]))
    hof = admit(hof, a, 5.0, 5.01)  # the same champion again (an elite): no copy
    np.testing.assert_array_equal(np.asarray(hof.fitness), np.float32([5.02, 5.01, -np.inf]))
    hof = admit(hof, b, -np.inf, -np.inf)  # diverged both ways: reproduces, but -inf is never a member
    np.testing.assert_array_equal(np.asarray(hof.fitness), np.float32([5.02, 5.01, -np.inf]))


def test_check_chunk_checks_each_generation_in_order():
    a, b, c = np.array([1.0, 1.0]), np.array([2.0, 2.0]), np.array([3.0, 3.0])
    rep, hof = check_chunk(
        np.float32([9.0, 5.0, 6.0]), np.stack([b, a, c]), [resim(4.0), resim(5.01), resim(6.0)], empty()
    )
    np.testing.assert_array_equal(rep.reproduces, [False, True, True])
    np.testing.assert_array_equal(rep.fitness, [4.0, 5.01, 6.0])
    np.testing.assert_array_equal(rep.best_ever, [-np.inf, np.float32(5.01), 6.0])
    np.testing.assert_array_equal(rep.terms["t"], [8.0, 10.02, 12.0])
    np.testing.assert_array_equal(np.asarray(hof.genomes[:2]), [c, a])
    np.testing.assert_array_equal(np.asarray(hof.fitness), np.float32([6.0, 5.01, -np.inf]))
    # a hall of fame carried in from an earlier chunk: its best stays best until beaten
    rep, hof = check_chunk(np.float32([5.5, 7.0]), np.stack([b, b]), [resim(5.5), resim(7.0)], hof)
    np.testing.assert_array_equal(rep.best_ever, [6.0, 7.0])
    np.testing.assert_array_equal(np.asarray(hof.fitness), np.float32([7.0, 6.0, 5.01]))  # b once, at its best


def test_check_chunk_of_no_generations():
    rep, hof = check_chunk(np.zeros(0, np.float32), np.zeros((0, 2), np.float32), [], empty())
    assert rep.fitness.shape == (0,) and rep.reproduces.shape == (0,) and rep.terms == {}
    np.testing.assert_array_equal(np.asarray(hof.fitness), -np.inf)
    with pytest.raises(ValueError):  # one re-simulation per generation
        check_chunk(np.float32([1.0, 2.0]), np.zeros((2, 2)), [resim(1.0)], empty())
