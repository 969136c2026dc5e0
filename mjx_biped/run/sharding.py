"""Placing a run's arrays on several devices with `jax.sharding`: sweep members or a population.

A one-axis mesh over the local devices (or the global ones under `jax.distributed`). Sweep
members split along the member axis: each device advances whole members, no communication
inside a generation. A single run's population splits along the genome axis: each generation's
children are constrained to the split (`children`), so the episodes of each device's genomes run
there; ranking and breeding gather the fitness (small). jit carries the input shardings into the
compiled program. Either way the results are bit-identical
to one device's (tests/sharded_sweep_check.py): a genome's episodes are its own whatever the
batch (no library kernel in them: `small_linalg`, `cpu_codegen`), and the pool's statistics are
summed in one fixed order (`ga.stats.tree_sum`).
"""

from __future__ import annotations

from typing import Any

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from mjx_biped.errors import ConfigError


def mesh(devices: int | None = None, axis: str = "batch") -> Mesh:
    """A 1-D mesh over the first `devices` devices (all when None)."""
    all_devices = jax.devices()
    n = len(all_devices) if devices is None else devices
    if not 1 <= n <= len(all_devices):
        raise ConfigError(f"--devices: must be in 1..{len(all_devices)} (the devices JAX sees), got {n}")
    return Mesh(np.asarray(all_devices[:n]), (axis,))


def split_leading(tree: Any, m: Mesh, size: int | None) -> Any:
    """Every leaf whose leading axis has length `size` split along it over the mesh; the others
    (all of them when `size` is None) replicated. `size` must be a multiple of the mesh size."""
    if size is not None and size % m.size:
        raise ConfigError(f"{size} rows cannot be split evenly over {m.size} devices")
    split, whole = NamedSharding(m, PartitionSpec(m.axis_names[0])), NamedSharding(m, PartitionSpec())

    def place(a):
        a = jax.numpy.asarray(a)
        return jax.device_put(a, split if size is not None and a.ndim and a.shape[0] == size else whole)

    return jax.tree_util.tree_map(place, tree)


def members(m: Mesh, count: int):
    """`shard(args) -> args` for `run_loop.run_group`: stacked (state, params, context) split by member."""
    return lambda args: split_leading(args, m, count)


def replicated(m: Mesh):
    """`shard(args) -> args` for one run whose program splits its children itself (`children`):
    every argument on every device of the mesh."""
    return lambda args: split_leading(args, m, None)


def children(m: Mesh, axis: str = "batch"):
    """`constrain(children) -> children` for `run.generation.Generations`: each generation's batch of
    genomes to evaluate split along the genome axis over the mesh, so each device evaluates its part."""
    where = NamedSharding(m, PartitionSpec(axis))
    return lambda x: jax.lax.with_sharding_constraint(x, where)
