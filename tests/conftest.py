"""Shared fixtures: one biped model per session (MJX compiles are the expensive part)."""

import atexit
import os
import shutil
import tempfile

import suite_codegen

# XLA:CPU's classic emitters for the suite's programs (tests/suite_codegen.py says why, and which checks
# run under the shipped ones), before JAX starts and before mjx_biped records the setting
suite_codegen.choose(os.environ)

import jax  # noqa: E402
import pytest  # noqa: E402

import mjx_biped  # noqa: E402, F401  before any JAX backend starts: it pins XLA:CPU's code generation (cpu_codegen)
from mjx_biped.run import loop as run_loop  # noqa: E402
from mjx_biped.sim import model  # noqa: E402

# Compiled programs shared within the test session: XLA's persistent compilation cache in a fresh folder
# of this session's (never the user's), for every program however short its compile: a module after
# another finds the MJX ones compiled, and the ~3900 small ones (JAX's op-by-op programs, the GA's and
# the encoders'), which each module compiled again after `jax.clear_caches`, are read back (measured: the
# suite's compile seconds of programs under 1 s 125 -> 84 s, docs/perf-notes.md). A program read back
# still counts as a compile where tests count them (JAX's compile event spans the read), and
# `_cache_size` counts what jit holds. The traced-program cache (`run.program_cache`) stays off: the run
# loop's tests exercise its compile path. tests/test_program_cache.py and test_bench_figures.py set
# their own folders for what they check. Every CLI call in this process (and every child it starts)
# uses the same folder.
# pytest-xdist's workers (`-n`, pyproject's addopts) inherit the folder from the process that started
# them, which alone removes it at exit.
_SESSION_CACHE = os.environ.get("MJX_BIPED_TEST_SESSION_CACHE", "")
if not _SESSION_CACHE:
    _SESSION_CACHE = os.environ["MJX_BIPED_TEST_SESSION_CACHE"] = tempfile.mkdtemp(prefix="mjx-biped-test-jax-cache-")
    atexit.register(shutil.rmtree, _SESSION_CACHE, ignore_errors=True)
os.environ["MJX_BIPED_COMPILE_CACHE"] = _SESSION_CACHE
os.environ["MJX_BIPED_PROGRAM_CACHE"] = "off"
jax.config.update("jax_compilation_cache_dir", _SESSION_CACHE)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)


@pytest.fixture(scope="session")
def biped():
    return model.load(model.BipedConfig())


@pytest.fixture(scope="session")
def native_model():
    return model.native_model(model.BipedConfig())


@pytest.fixture(autouse=True, scope="module")
def _free_compiled_programs():
    """Drop every compiled program after each test module.

    On the CPU each compiled rollout holds ~2750 memory mappings (measured: 1126 -> 3279 ->
    6037 ... after each of 4 compiles, back to 1152 after `jax.clear_caches`), and Linux allows
    65530 per process (vm.max_map_count): some 23 live executables and XLA's compiler aborts
    ("Fatal Python error: Aborted" in backend_compile), which is how the full suite died late
    in tests/test_walking_metrics.py."""
    yield
    run_loop.clear_programs()
    jax.clear_caches()


def pytest_collection_modifyitems(session, config, items):
    """The longest modules first (tests/module_seconds.py says why); every worker orders alike."""
    import module_seconds

    items[:] = [items[i] for i in module_seconds.order([it.nodeid for it in items], module_seconds.load())]
