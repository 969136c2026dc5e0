"""No crossover: every child is a copy of its parent a (then mutated)."""

from __future__ import annotations

from mjx_biped.ga.operators import crossover


@crossover("none")
def none(key, a, b, sa, sb, params):
    return a, sa
