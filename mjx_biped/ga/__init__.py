"""A genetic algorithm in pure JAX, generic over flat genomes and fitness arrays.

Static `Structure`, traced `Params`, the state pytree, selection, variation, hall of fame,
and the engine's init / ask / tell. Knows nothing of what it optimises.
"""

from mjx_biped.ga.engine import Engine, EvaluateFn, from_score
from mjx_biped.ga.options import GAOptions
from mjx_biped.ga.params import Params, Structure, make_params
from mjx_biped.ga.state import Elites, GAState, HallOfFame, new_state
from mjx_biped.ga.stats import GenerationStats

__all__ = [
    "Elites",
    "Engine",
    "EvaluateFn",
    "GAOptions",
    "GAState",
    "GenerationStats",
    "HallOfFame",
    "Params",
    "Structure",
    "from_score",
    "make_params",
    "new_state",
]
