"""The MJX end-to-end tests' one experiment (data/e2e_stand.toml), its run made once per process, and
how its programs are shared by the modules and child processes of a test session.

Nearly all of the suite's time is XLA compiling MJX programs (20-80 s each on a 2-core CPU).
tests/conftest.py shares XLA's persistent compile cache across the session, but it finds a program
again only if the program is the same: the same experiment (model, episode, scenario count, population,
encoder, fitness and its weights, log interval), the same compile cache folder (in the key), and the
same trace: JAX names a trace's private functions after what was traced before it. So every biped
end-to-end test runs `stand()` (or `stand(TIME_5)`), traced in a fresh thread (`fresh_thread`,
`run_stand`; the run traces its champion re-simulation there too, before its chunk), under the session's
lock of that program (`compiling`): the first test of a session compiles it, every later one, in any
module or process, loads it in seconds.
"""

from __future__ import annotations

import atexit
import contextlib
import fcntl
import functools
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from test_run_loop import Recorder

from mjx_biped.log import LOG_NAME, ChampionLogger
from mjx_biped.problem import experiment
from mjx_biped.run.loop import run_evolution

STAND = Path(__file__).parent / "data" / "e2e_stand.toml"
# tests/test_sweep_biped.py's second member: another time weight (static in the champion re-simulation, so
# another program of it), the one tests/test_log.py's logs are written with: the two share that program
# (`compiling("time_5")`; `compiling("stand")`: data/e2e_stand.toml's programs)
TIME_5 = "fitness.weights.time=5.0"

# A child process's first lines: XLA's persistent cache in the test session's folder with conftest's
# threshold (the cache key holds the folder: only the same folder finds the session's programs).
SESSION_CACHE = """
import os
import mjx_biped  # the pin first, as conftest
import jax
if os.environ.get("MJX_BIPED_TEST_SESSION_CACHE"):
    jax.config.update("jax_compilation_cache_dir", os.environ["MJX_BIPED_TEST_SESSION_CACHE"])
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
"""


def stand(*overrides: str) -> Any:
    """data/e2e_stand.toml with `--set`-style overrides (those that change a program share nothing)."""
    return experiment.load(STAND, list(overrides))


def logger(out: Path, exp: Any, cls: type = ChampionLogger) -> ChampionLogger:
    """The champion log `mjx-biped evolve` writes into a run folder."""
    return cls(out / LOG_NAME, record_dt=exp.log.record_every * exp.biped.timestep)


@contextlib.contextmanager
def compiling(program: str) -> Iterator[None]:
    """Hold the session's lock of a shared program while it compiles (or loads): a module on the other
    xdist worker that needs it waits, then loads it, instead of compiling it beside it (the workers start
    the largest modules at once). Not reentrant: `flock` locks per open file, so `compiling(p)` inside
    `compiling(p)` (in this process, or a `fresh_thread` of it) waits for itself for ever; take it
    flat, around one run or re-simulation, never inside a function that takes it."""
    folder = os.environ.get("MJX_BIPED_TEST_SESSION_CACHE")
    if not folder:
        yield
        return
    locks = Path(folder) / "e2e-locks"
    locks.mkdir(parents=True, exist_ok=True)  # a preset session folder may not exist yet
    with open(locks / program, "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)  # released when the file closes, or the process ends
        yield


def fresh_thread(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """`fn(*args, **kwargs)` in a thread of its own. What ran before a trace (in its thread, and in JAX's
    trace caches, which conftest clears after each module) changes the names in it, so the cache key: a
    program traced in a fresh thread is the same program in every module and process."""
    with ThreadPoolExecutor(max_workers=1) as pool:
        return pool.submit(fn, *args, **kwargs).result()


def warm_resimulation(exp: Any) -> None:
    """Compile (or load) the experiment's champion re-simulation now: a run's re-simulator then finds it
    compiled (the same function, arguments of the same shapes, the same device)."""
    problem = exp.problem()
    problem.resimulator(exp.log.record_every)(problem.decode(np.asarray(problem.lower, np.float32)))


def run_stand(exp: Any, out: Path, **kwargs: Any) -> Any:
    """`run_evolution(exp, out, **kwargs)` in a fresh thread (`fresh_thread`): its generation chunk is the
    same program as every other module's, and so is its champion re-simulation (traced first, in the same thread)."""
    return fresh_thread(run_evolution, exp, out, **kwargs)


@functools.cache
def stand_run() -> tuple[Any, Recorder]:
    """`stand()` run once per process (its 4 generations, checkpoints, champion log), with a recording
    sink: (RunResult, Recorder). Modules that only read it share it."""
    root = Path(tempfile.mkdtemp(prefix="mjx-biped-e2e-"))
    atexit.register(shutil.rmtree, root, ignore_errors=True)
    exp, sink, out = stand(), Recorder(), root / "stand"
    with compiling("stand"):
        return run_stand(exp, out, sinks=[sink, logger(out, exp)]), sink
