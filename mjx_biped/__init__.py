"""mjx-biped: GPU/JAX genetic-algorithm search for controllers of the seed's planar biped."""

from mjx_biped import cpu_codegen
from mjx_biped.gl import import_mujoco

__version__ = "0.1.0"

# before JAX starts its CPU backend: the same bits on every x86-64 CPU with AVX2 (cpu_codegen)
cpu_codegen.pin()

from mjx_biped.sim import small_linalg  # noqa: E402, F401  MJX's 7 x 7 Cholesky unrolled in every trace (no LAPACK)

# first, before any module imports mujoco: a MUJOCO_GL that cannot work must not crash every
# command, and mujoco-mjx's "Failed to import warp" must not reach stdout
import_mujoco()
