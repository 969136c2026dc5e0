"""mjx-biped: GPU/JAX genetic-algorithm search for controllers of the seed's planar biped.

Importing the package imports neither JAX nor MuJoCo (`mjx-biped --help` is quick); it arranges
what must come before them: XLA:CPU's code generation pinned, and for when mujoco is first
imported, by any module, the MUJOCO_GL check and MJX's unrolled 7 x 7 Cholesky (`gl.guard_imports`).
"""

from mjx_biped import cpu_codegen, gl

__version__ = "0.1.0"

# before JAX starts its CPU backend: the same bits on every x86-64 CPU with AVX2 (cpu_codegen)
cpu_codegen.pin()


def _unrolled_cholesky() -> None:
    """MJX's 7 x 7 Cholesky unrolled in every trace (no LAPACK): installed on import of small_linalg."""
    from mjx_biped.sim import small_linalg  # noqa: F401


# before any module imports mujoco: a MUJOCO_GL that cannot work must not crash every command,
# and mujoco-mjx's "Failed to import warp" must not reach stdout
gl.guard_imports(after_mjx=_unrolled_cholesky)
