"""mjx-biped: GPU/JAX genetic-algorithm search for controllers of the seed's planar biped."""

__version__ = "0.1.0"
