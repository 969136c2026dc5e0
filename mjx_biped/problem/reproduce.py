"""Does a champion's GA score reproduce when the champion is simulated alone?

The GA scores a genome inside its population program (N genomes x E scenarios, vmapped);
the logs, `champion.json` and `mjx-biped replay` run the champion alone (one controller x E
scenarios, `evaluate.champion_episodes`). The two are different XLA programs and round
differently; for most genomes the difference is float32 noise (measured 1.5e-7 on a
standing score of -0.0038), but a chaotic genome (a flight, a stumble) amplifies it into a
different episode (a walker measured 23.43 in a batch of 64, 6.95 alone). The reported
result is the re-simulation; a champion whose GA score it does not reproduce is flagged
and never enters the hall of fame.

Tolerance: |resim - ga| <= max(REL_TOL |ga|, ABS_TOL). ABS_TOL covers scores near 0 (the
standing fitnesses are offset so a perfect stand scores 0): it is ~100x the float32
resolution of an O(10) score (1.2e-6) and ~700x the measured batch-vs-alone noise of a
non-chaotic stander, yet 10x smaller than the smallest change of behaviour a fitness
registers, a fall one 1 ms step earlier (10 x 1e-3 / T >= 1e-3 for episodes up to 10 s
under the default `time` weight).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from mjx_biped.ga.hall_of_fame import update as update_hall_of_fame
from mjx_biped.ga.state import HallOfFame

REL_TOL = 0.01
ABS_TOL = 1e-4


def tolerance(ga_fitness: float) -> float:
    """How far a re-simulated fitness may lie from the GA's score and still reproduce it."""
    return max(REL_TOL * abs(ga_fitness), ABS_TOL) if math.isfinite(ga_fitness) else 0.0


def reproduces(ga_fitness: float, resim_fitness: float) -> bool:
    """True when the re-simulated fitness is within `tolerance` of the GA's score; equal
    non-finite values (both -inf: a diverged or invalid genome) reproduce, unequal ones do not."""
    ga, resim = float(ga_fitness), float(resim_fitness)
    if ga == resim:
        return True
    if not (math.isfinite(ga) and math.isfinite(resim)):
        return False
    return abs(resim - ga) <= tolerance(ga)


@jax.jit
def _admit(hof: HallOfFame, genome: jnp.ndarray, fitness: jnp.ndarray) -> HallOfFame:
    return update_hall_of_fame(hof, genome[None, :], fitness[None])


def admit(hof: HallOfFame, genome: np.ndarray, ga_fitness: float, resim_fitness: float) -> HallOfFame:
    """The hall of fame after a champion whose GA score was `ga_fitness` re-simulated alone to
    `resim_fitness`: members are ranked by their re-simulated fitness, and a champion that does
    not reproduce is never a member (it enters with -inf, which the hall of fame drops)."""
    keep = reproduces(ga_fitness, resim_fitness)
    f = np.float32(resim_fitness if keep else -np.inf)
    return _admit(hof, jnp.asarray(genome, jnp.float32), jnp.asarray(f))


@dataclasses.dataclass(frozen=True)
class Reproduction:
    """A chunk's champions re-simulated alone: per generation (k,) host arrays."""

    fitness: np.ndarray  # float64: the re-simulated fitness
    reproduces: np.ndarray  # bool: within `tolerance` of the GA's score
    terms: dict[str, np.ndarray]  # float64: every re-simulated term
    best_ever: np.ndarray  # float64: the hall of fame's best after the generation (-inf while empty)


def check_chunk(
    ga_fitness: np.ndarray, champions: np.ndarray, resims: Sequence[Any], hof: HallOfFame, comparable: bool = True
) -> tuple[Reproduction, HallOfFame]:
    """Check k generations' champions (k, G) against their re-simulations (`.fitness`, `.terms`)
    in order, admitting each to the hall of fame (`admit`); returns the checks and the hall of fame.

    `comparable = False`: the GA scored on draws of its own generation (fresh perturbed starts) and the
    re-simulation on the run's fixed evaluation starts, so the two measure different things: each
    champion counts as reproducing and enters the hall of fame by its re-simulated fitness (one
    yardstick for every generation)."""
    fit, ok, best = [], [], []
    for ga, genome, r in zip(np.asarray(ga_fitness), np.asarray(champions), resims, strict=True):
        fit.append(r.fitness)
        ga = float(ga) if comparable else r.fitness
        ok.append(reproduces(ga, r.fitness))
        hof = admit(hof, genome, ga, r.fitness)
        best.append(float(hof.fitness[0]))
    names = list(resims[0].terms) if resims else []
    terms = {k: np.array([r.terms[k] for r in resims], np.float64) for k in names}
    rep = Reproduction(np.array(fit, np.float64), np.array(ok, bool), terms, np.array(best, np.float64))
    return rep, hof
