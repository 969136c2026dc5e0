"""The run loop: an experiment's GA run (or a group of runs as one program), chunk by chunk, with
history, checkpoints, sinks and files.

Generations run `log.interval` at a time as one compiled `lax.scan`; after each chunk the
host re-simulates every generation's champion alone (`problem/resimulate.py`, on the CPU: the program
logs and `mjx-biped replay` run), checks that it reproduces the GA's score
(`mjx_biped.problem.reproduce`) and admits it to the hall of fame only if it does, records the history,
reports progress, hands every champion with its re-simulation to the sinks and, every
`log.checkpoint_every` generations and at the end, writes a checkpoint and the run's
files. The device runs the next chunk while the host re-simulates (the generations never read
the hall of fame). Sinks get `start` once, `generation` per generation and `close` always
(also on an error or Ctrl-C, after which a checkpoint of the last finished chunk is written; a Ctrl-C
waits while a group's members take in a chunk, so they stop at one generation and resume as one group).

A group (`run_group`) is several experiments of one program (`program_key`): their GA
states, GA params and problem contexts are stacked along a member axis and one vmapped,
jitted chunk advances them all; each member keeps its own run directory, history and sinks.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp

from mjx_biped.ga import GA
from mjx_biped.problem.champion import GenerationSink
from mjx_biped.problem.protocol import Problem, RunSettings
from mjx_biped.run import program_cache
from mjx_biped.run.generation import Generations, program_key
from mjx_biped.run.member import MemberRun, RunResult
from mjx_biped.run.progress import Progress
from mjx_biped.run.resim_workers import ResimPool

_PROGRAMS: dict[tuple, Generations] = {}


def generations_for(settings: RunSettings, problem: Problem) -> Generations:
    """The run's generations program; runs of one program share it (and its compiled chunks)."""
    key = program_key(settings, problem)[:2]
    if key not in _PROGRAMS:
        structure = settings.ga.structure(settings.population, problem.size)
        ga = GA(structure, problem.lower, problem.upper, problem.sigma(), host_hall_of_fame=True)
        _PROGRAMS[key] = Generations(ga, problem)
    return _PROGRAMS[key]


def clear_programs() -> None:
    """Forget every program and its compiled chunks (a long-lived process frees their memory)."""
    _PROGRAMS.clear()


def stack(trees: Sequence[Any]) -> Any:
    return jax.tree_util.tree_map(lambda *a: jnp.stack(a), *trees)


def member_slice(tree: Any, i: int) -> Any:
    return jax.tree_util.tree_map(lambda a: a[i], tree)


def run_group(
    runs: Sequence[MemberRun], batched: bool = True, shard: Any = None, generations: Generations | None = None
) -> list[RunResult]:
    """Advance every member run (equal `program_key`, equal generation done) to its last generation.
    `batched`: as one vmapped program over the stacked members (else exactly one run, unbatched);
    `shard(tree) -> tree` places the stacked arguments on devices (`mjx_biped.run.sharding`);
    `generations`: another program of theirs than `generations_for`'s (one that splits its children
    over devices: `sharding.children`)."""
    if not runs:
        return []
    if not batched and len(runs) != 1:
        raise ValueError("an unbatched group is one run")
    if len({r.program for r in runs}) != 1 or len({r.done for r in runs}) != 1:
        raise ValueError("a group's members must share one program and their generation")
    gens = generations or generations_for(runs[0].settings, runs[0].problem)
    s0, p0 = runs[0].settings, runs[0].problem
    for r in runs:
        r.begin()
    if batched:
        args = tuple(stack(x) for x in zip(*[(r.state, r.params, r.context) for r in runs], strict=True))
        args = shard(args) if shard else args
    else:
        args = (runs[0].state, runs[0].params, runs[0].context)
        args = shard(args) if shard else args
    chunk_fns: dict[int, Any] = {}

    def compiled(n: int):
        if n not in chunk_fns:
            who = f"{len(runs)} runs x " if batched else ""
            shape = f"{who}{s0.population} genomes x {p0.steps_per_genome} steps each"
            runs[0].note_all(runs, f"compiling {n} generation(s) per call: {shape}")
            t0 = time.perf_counter()
            folder = program_cache.folder()
            if folder and program_cache.usable(shard, batched) and generations is None:
                chunk_fns[n], _ = program_cache.compiled_chunk(gens, *args, n, folder, runs[0].program)
            else:
                chunk_fns[n] = gens.compile(*args, k=n, batched=batched)
            for r in runs:
                r.timing["compile_s"] += time.perf_counter() - t0
        return chunk_fns[n]

    started: list[MemberRun] = []
    workers = min(len(runs), os.cpu_count() or 1)
    pool = ThreadPoolExecutor(max_workers=workers)
    left = runs[0].done < s0.generations
    procs = ResimPool(workers) if left and use_processes(len(runs)) else None
    try:
        done, total = runs[0].done, s0.generations
        if done < total:
            # the host's re-simulation program compiles while the device's does (in each worker, or
            # here once per distinct objective: members that share it find it compiled)
            distinct = list(runs) if procs else list({r.resim.program: r for r in runs}.values())
            # traced here, before the chunk (`Resimulator.prepare`: the same program text every run)
            warming = [r.warm_up(procs) for r in distinct]
            warm = pool.submit(lambda: [w() for w in warming])
            compiled(min(s0.log.interval, total - done))
            warm.result()
        for r in runs:
            r.start_sinks()
            started.append(r)
        pending = None  # (chunk size, dispatch time, the chunk's outputs not yet read)
        while done < total:
            if pending is None:
                n = min(s0.log.interval, total - done)
                pending = (n, time.perf_counter(), compiled(n)(*args))
            n, t0, (new_state, stats) = pending
            stats = jax.device_get(stats)
            dt = time.perf_counter() - t0
            # the generations never read the hall of fame (the host's): the device starts the next
            # chunk now and runs it while the host re-simulates this chunk's champions
            args = (new_state, *args[1:])
            args = shard(args) if shard else args  # as compiled (a no-op where the chunk kept the placement)
            n_next = min(s0.log.interval, total - done - n)
            pending = (n_next, time.perf_counter(), compiled(n_next)(*args)) if n_next > 0 else None
            per = [member_slice(stats, i) for i in range(len(runs))] if batched else [stats]
            # the members' champions re-simulated at once: in worker processes (`use_processes`), else threads
            waits = list(pool.map(lambda rs: rs[0].resimulate(rs[1], procs), zip(runs, per, strict=True)))
            with _ctrl_c_held():  # every member absorbs the chunk, or none: an interrupt keeps them at one generation
                for i, r in enumerate(runs):
                    r.absorb(n, member_slice(new_state, i) if batched else new_state, per[i], dt, waits[i]())
            done += n
    except KeyboardInterrupt:
        for r in runs:
            r.interrupted()
        raise
    finally:
        pool.shutdown()
        if procs:
            procs.close()
        errors = [e for r in started if (e := r.close()) is not None]
        if errors:
            raise errors[0]
    return [r.finish() for r in runs]


@contextlib.contextmanager
def _ctrl_c_held() -> Iterator[None]:
    """Ctrl-C (SIGINT) held until the block ends, then raised as KeyboardInterrupt. Only where Python's
    default handler is installed, in the main thread (signals reach no other); else a plain block."""
    main = threading.current_thread() is threading.main_thread()
    if not main or signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield
        return
    caught: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if caught:
        raise KeyboardInterrupt


def use_processes(members: int) -> bool:
    """Whether a group re-simulates its champions in worker processes: several members on a host of
    4+ cores (`MJX_BIPED_RESIM_PROCESSES` = 1 or 0 overrides)."""
    forced = os.environ.get("MJX_BIPED_RESIM_PROCESSES")
    if forced in ("0", "1"):
        return forced == "1"
    return members > 1 and (os.cpu_count() or 1) >= 4


def run_evolution(
    exp: Any,
    out_dir: str | Path,
    sinks: Sequence[GenerationSink] = (),
    resume: bool = False,
    overwrite: bool = False,
    progress: Progress | None = None,
    metadata: dict | None = None,
    allow_code_change: bool = False,
    allow_setting_change: bool = False,
) -> RunResult:
    """Run (or resume) an experiment's GA (anything with `settings()` and `problem()`: the biped's, a
    toy's), writing its run directory under `out_dir`. `resume` on a directory without a checkpoint (a
    run stopped before its first generation) starts afresh."""
    settings, problem = exp.settings(), exp.problem()
    run = MemberRun(settings, problem, out_dir, lambda: generations_for(settings, problem), problem.context, sinks,
                    resume, overwrite, progress, metadata, allow_code_change, allow_setting_change)  # fmt: skip
    return run_group([run], batched=False)[0]
