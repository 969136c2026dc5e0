"""A genetic algorithm in pure JAX: state pytree, selection, variation, hall of fame, engine."""

from mjx_biped.ga.engine import Engine, EvaluateFn, GenerationStats, from_score
from mjx_biped.ga.options import GAOptions
from mjx_biped.ga.state import GAState, HallOfFame, new_state

__all__ = ["Engine", "EvaluateFn", "GAOptions", "GAState", "GenerationStats", "HallOfFame", "from_score", "new_state"]
