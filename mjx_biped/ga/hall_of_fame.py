"""The hall of fame: the k distinct best genomes ever evaluated, best first.

Merged each generation from the current members and the population's best 4k (static
shapes); equal genomes count once (the first, i.e. the earlier, is kept), so elites that
survive for many generations do not fill the hall with copies.
"""

from __future__ import annotations

import jax.numpy as jnp

from mjx_biped.ga.ranking import rankable, ranking
from mjx_biped.ga.state import HallOfFame


def update(hof: HallOfFame, genomes: jnp.ndarray, fitness: jnp.ndarray) -> HallOfFame:
    """The hall of fame after a generation of (N, G) genomes with fitness (N,)."""
    k = hof.fitness.shape[0]
    top = ranking(fitness)[: min(genomes.shape[0], 4 * k)]
    cand_g = jnp.concatenate([hof.genomes, genomes[top]])
    cand_f = jnp.concatenate([hof.fitness, rankable(fitness[top])])
    order = jnp.argsort(-cand_f, stable=True)  # members before newcomers of equal fitness
    cand_g, cand_f = cand_g[order], cand_f[order]
    same = jnp.all(cand_g[:, None, :] == cand_g[None, :, :], axis=-1)
    earlier = jnp.tril(jnp.ones_like(same), k=-1)
    dup = jnp.any(same & earlier, axis=1) | (cand_f == -jnp.inf)  # -inf: never a member
    keep = jnp.argsort(dup, stable=True)[:k]  # distinct ones first, in fitness order
    return HallOfFame(
        genomes=cand_g[keep],
        fitness=jnp.where(dup[keep], -jnp.inf, cand_f[keep]),
    )
