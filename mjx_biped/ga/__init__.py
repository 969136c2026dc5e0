"""A genetic algorithm in pure JAX, generic over flat genomes and fitness arrays.

`GA.init / ask / tell` (the evosax shape), one `GAOptions` dataclass from which the static
`Structure` and traced `Params` follow, the state pytree, selections and crossovers registered
by name (`ga.operators`, a file each), mutation, hall of fame. Knows nothing of what it optimises.
"""

from mjx_biped.ga.algorithm import GA
from mjx_biped.ga.options import GAOptions, Params, Structure, make_params
from mjx_biped.ga.state import GAState, HallOfFame, Scored, new_state
from mjx_biped.ga.stats import GenerationStats

__all__ = ["GA", "GAOptions", "GAState", "GenerationStats", "HallOfFame", "Params", "Scored", "Structure",
           "make_params", "new_state"]  # fmt: skip
