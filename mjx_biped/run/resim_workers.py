"""Champions of a sweep group re-simulated in worker processes, each with its own XLA CPU client.

A group's members each need their generation champions re-simulated alone on the CPU
(`log.resim`). Threads of one process did not add throughput on a 16-core GPU host (16
threads re-simulated slower than one, measured on an H100 machine), so a group with several
members hands each member's chunk of champions to a worker process. A worker builds the
member's `Resimulator` from the spec and MJCF as the log stores them, so it runs the same
program on the same backend and returns the same bits (and the same program id) as the run's
own process would.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from concurrent.futures import Future, ProcessPoolExecutor

from mjx_biped.problem.champion import Resim

_RESIMULATORS: dict = {}  # in a worker: (spec JSON, MJCF, record_every) -> its Resimulator


def _resim_many(spec_json: str, mjcf: str, record_every: int, controllers: list[dict]) -> list[Resim]:
    from mjx_biped.log import layout
    from mjx_biped.problem.resimulate import Resimulator
    from mjx_biped.problem.spec_io import loads, spec_from_dict

    key = (spec_json, mjcf, record_every)
    if key not in _RESIMULATORS:
        _RESIMULATORS[key] = Resimulator(spec_from_dict(loads(spec_json, layout.SPEC)), mjcf, record_every)
    return [_RESIMULATORS[key](c) for c in controllers]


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
    """`workers` processes (spawned, CPU only) that re-simulate controllers given as log JSON."""

    def __init__(self, workers: int):
        ctx = multiprocessing.get_context("spawn")  # a fresh interpreter: no forked JAX state
        with _environ(JAX_PLATFORMS="cpu"):  # the workers must not take the accelerator's memory
            self._pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
            # start them all now, inside the CPU-only environment
            for f in [self._pool.submit(os.getpid) for _ in range(workers)]:
                f.result()

    def submit(self, spec_json: str, mjcf: str, record_every: int, controllers: list[dict]) -> Future:
        """A future of the controllers' `Resim`s, in order."""
        return self._pool.submit(_resim_many, spec_json, mjcf, record_every, controllers)

    def close(self) -> None:
        self._pool.shutdown(cancel_futures=True)
