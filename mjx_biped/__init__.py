"""mjx-biped: GPU/JAX genetic-algorithm search for controllers of the seed's planar biped."""

from mjx_biped.gl import import_mujoco

__version__ = "0.1.0"

# first, before any module imports mujoco: a MUJOCO_GL that cannot work must not crash every
# command, and mujoco-mjx's "Failed to import warp" must not reach stdout
import_mujoco()
