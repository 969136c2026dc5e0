"""Sharded runs against one-device runs, in a process of 4 forced CPU devices (run by tests/test_sweep_run.py).

    XLA_FLAGS=--xla_force_host_platform_device_count=4 JAX_PLATFORMS=cpu \\
        python tests/sharded_sweep_check.py SWEEP.toml OUT

Runs the sweep's members split over 4 devices and over 1, and its first member alone with its
population split over 4 devices (against that member of the one-device sweep), and prints one
JSON object: the devices JAX sees, the placement of every compiled chunk's inputs (as compiled and
as passed), and for each pair the history columns, champions, final run state leaves and
champion.json keys that are not bit-identical, with the largest absolute and relative difference
of each differing column. The sweep runner's freeing of compiled programs after each group is
turned off (this process compiles only four).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import jax
import numpy as np

from mjx_biped.problem.history import TIMING
from mjx_biped.run import loop as run_loop
from mjx_biped.run import sharding
from mjx_biped.run.generation import Generations
from mjx_biped.run.member import MemberRun
from mjx_biped.sweep import spec
from mjx_biped.sweep.runner import SweepOptions, run_sweep

PLACEMENTS: list[dict] = []
_compile = Generations.compile


def _spy(self, state, params, context, k, batched=False):
    """Generations.compile, recording where the pool is: as passed and as the compiled program takes it,
    and whether the program splits its children over the devices."""
    fn = _compile(self, state, params, context, k, batched)
    compiled_state = fn.input_shardings[0][0]  # (args, kwargs) -> args[0]: the run state's shardings
    pool = state.ga.pool.genomes
    PLACEMENTS.append({
        "batched": batched,
        "members": int(pool.shape[0]) if batched else None,
        "arg_devices": len(pool.sharding.device_set),
        "arg_split": not pool.sharding.is_fully_replicated,
        "compiled_devices": len(compiled_state.ga.pool.genomes.device_set),
        "children_split": self.constrain is not None,
        "shards": sorted({s.data.shape for s in pool.addressable_shards}),
    })  # fmt: skip
    return fn


Generations.compile = _spy
run_loop.clear_programs = jax.clear_caches = lambda: None  # keep the re-simulation compiled across runs


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    both = np.isfinite(a) & np.isfinite(b)
    scale = np.maximum(np.abs(a[both]), np.abs(b[both]))
    d = np.abs(a[both] - b[both]) / np.where(scale > 0, scale, 1.0)
    return float(d.max()) if d.size else 0.0


def compare(a, b) -> dict:
    """What differs between two RunResults: the history's columns (largest differences, and whether they
    are within rtol = atol = 1e-6), champions, run state leaves, champion.json keys."""
    cols = {}
    for k in a.history.columns:
        if k in TIMING:
            continue
        x, y = a.history.columns[k], b.history.columns[k]
        if not np.array_equal(x, y, equal_nan=True):
            diff = np.abs(np.asarray(x, np.float64) - np.asarray(y, np.float64))
            close = bool(np.allclose(x, y, rtol=1e-6, atol=1e-6, equal_nan=True))
            cols[k] = {"max_abs": float(np.nanmax(diff)), "max_rel": _rel(x, y), "allclose": close}
    state = [
        jax.tree_util.keystr(path)
        for (path, x), y in zip(
            jax.tree_util.tree_flatten_with_path(a.state)[0], jax.tree_util.tree_leaves(b.state), strict=True
        )
        if not np.array_equal(np.asarray(x), np.asarray(y), equal_nan=True)
    ]
    return {
        "columns": cols,
        "champions": bool(np.array_equal(a.history.champions, b.history.champions)),
        "state_differs": state,
        "champion_json": sorted(
            k for k in a.champion.keys() | b.champion.keys() if a.champion.get(k) != b.champion.get(k)
        ),
        "generations": [len(a.history), len(b.history)],
    }


def main(sweep_path: str, out: str) -> dict:
    out_dir = Path(out)
    report: dict = {"devices": len(jax.devices()), "platform": jax.devices()[0].platform}
    sweep4 = spec.load(sweep_path, out=out_dir / "devices4")
    sweep1 = spec.load(sweep_path, out=out_dir / "devices1")
    r4 = run_sweep(sweep4, SweepOptions(mcap=False, devices=4))
    n4 = len(PLACEMENTS)
    r1 = run_sweep(sweep1, SweepOptions(mcap=False, devices=1))
    report["sweep_groups"] = [r4.groups, r1.groups]
    report["sweep_placements"] = [PLACEMENTS[:n4], PLACEMENTS[n4:]]
    report["sweep"] = {name: compare(r4.results[name], r1.results[name]) for name in r4.results}

    exp = sweep1.members[0].experiment
    settings, problem = exp.settings(), exp.problem()
    one = run_loop.generations_for(settings, problem)
    # the same program with its children split over the devices (a program of its own)
    mesh = sharding.mesh(4)
    split = Generations(one.ga, problem, constrain=sharding.children(mesh))
    report["children"] = split.structure.children
    # the unsharded reference is the same member of the one-device sweep (a group's member equals its
    # run alone bit for bit: tests/test_sweep_run.py), which saves compiling a fifth program
    run = MemberRun(settings, problem, out_dir / "population4", split, problem.context)
    n0 = len(PLACEMENTS)
    res = run_loop.run_group([run], batched=False, shard=sharding.replicated(mesh), generations=split)[0]
    report["population_placements"] = PLACEMENTS[n0:]
    report["population"] = compare(res, r1.results[sweep1.members[0].name])
    return report


if __name__ == "__main__":
    assert os.environ.get("JAX_PLATFORMS") == "cpu", "run with JAX_PLATFORMS=cpu"
    print("RESULT " + json.dumps(main(sys.argv[1], sys.argv[2])), flush=True)
