"""Shared fixtures: one biped model per session (MJX compiles are the expensive part)."""

import os

import jax
import pytest

import mjx_biped  # noqa: F401  before any JAX backend starts: it pins XLA:CPU's code generation (cpu_codegen)
from mjx_biped.run import loop as run_loop
from mjx_biped.sim import model

# No persistent compilation or program cache in tests (`mjx_biped.run.compile_cache`): every CLI call in
# this process (and every child it starts) compiles afresh, so compile counts and timings are the
# program's own and nothing is written to the user's cache folder. tests/test_program_cache.py and
# tests/test_bench_figures.py turn it on for what they check.
os.environ["MJX_BIPED_COMPILE_CACHE"] = "off"
jax.config.update("jax_compilation_cache_dir", None)  # jax read the environment on import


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
