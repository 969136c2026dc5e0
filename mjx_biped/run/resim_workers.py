"""Champions of a sweep group re-simulated in worker processes, each with its own XLA CPU client.

A group's members each need their generation champions re-simulated alone on the CPU
(`Problem.resimulator`). Threads of one process did not add throughput on a 16-core GPU host (16
threads re-simulated slower than one, measured on an H100 machine), so a group with several
members hands each member's chunk of champions to a worker process. A worker builds the
member's re-simulator from its recipe (the biped's: the spec and MJCF as the log stores them), so it runs the same
program on the same backend and returns the same bits (and the same program id) as the run's
own process would.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

from mjx_biped.problem.protocol import Resim

_RESIMULATORS: dict = {}  # in a worker: (builder, recipe) -> its re-simulator


def _resim_many(build: Callable, recipe: Any, decoded: list) -> list[Resim]:
    key = (build, recipe)
    if key not in _RESIMULATORS:
        _RESIMULATORS[key] = build(recipe)
    return [_RESIMULATORS[key](c) for c in decoded]


@contextlib.contextmanager
def _environ(**values: str):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class ResimPool:
    """`workers` processes (spawned, CPU only) that re-simulate decoded genomes."""

    def __init__(self, workers: int):
        ctx = multiprocessing.get_context("spawn")  # a fresh interpreter: no forked JAX state
        with _environ(JAX_PLATFORMS="cpu"):  # the workers must not take the accelerator's memory
            self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
            # start them all now, inside the CPU-only environment
            for f in [self._pool.submit(os.getpid) for _ in range(workers)]:
                f.result()

    def submit(self, build: Callable, recipe: Any, decoded: list) -> Future:
        """A future of the `Resim`s of decoded genomes (in order), by the re-simulator `build(recipe)` makes
        in a worker (`Problem.from_recipe` and `resimulator(...).recipe`: picklable)."""
        return self._pool.submit(_resim_many, build, recipe, decoded)

    def close(self) -> None:
        self._pool.shutdown(cancel_futures=True)
