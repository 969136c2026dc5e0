"""Cholesky factor and solve of MJX's tiny (nv x nv = 7 x 7) matrices written out element by element.

Through the library, `jax.scipy.linalg.cho_factor` / `cho_solve` become LAPACK `spotrf` / `strsm`
calls on a CPU, whose OpenBLAS kernels are picked at run time from the CPU found (measured: an
Intel with AVX-512 and an AVX2 one part in the last bits, and so every episode after them), and
cuSOLVER / cuBLAS calls on a GPU, library launches on 7 x 7 matrices that cannot fuse with the
elementwise work around them. Unrolled, the same arithmetic is a few hundred scalar XLA ops that
fuse, and whose bits XLA's code generation alone decides (`cpu_codegen`).

Installed at import in place of the two `jax.scipy.linalg` functions MJX calls: every trace of
a 2-D, upper, matrix of at most `MAX_N` rows takes the unrolled form on every platform (the
library for anything else). `ENABLED = False` changes what the next trace does (clear JAX's
caches to re-trace): the library form, for comparisons.
"""

from __future__ import annotations

import jax.numpy as jnp
import jax.scipy.linalg as jsl

__all__ = ["ENABLED", "MAX_N", "cho_solve_upper", "cholesky_upper"]

_LIBRARY = (jsl.cho_factor, jsl.cho_solve)
ENABLED = True
MAX_N = 16  # unrolled ops grow as n^3: MJX's biped has nv = 7


def cholesky_upper(a: jnp.ndarray) -> jnp.ndarray:
    """U (upper, zeros below) with a = U^T U, for a symmetric positive definite (n, n); NaN if it is not."""
    n = a.shape[-1]
    u: list[list[jnp.ndarray | None]] = [[None] * n for _ in range(n)]
    for j in range(n):
        d = jnp.sqrt(a[j, j] - sum((u[k][j] ** 2 for k in range(j)), jnp.zeros((), a.dtype)))
        u[j][j] = d
        for i in range(j + 1, n):
            u[j][i] = (a[j, i] - sum((u[k][j] * u[k][i] for k in range(j)), jnp.zeros((), a.dtype))) / d
    zero = jnp.zeros((), a.dtype)
    return jnp.stack([jnp.stack([u[r][c] if c >= r else zero for c in range(n)]) for r in range(n)])


def cho_solve_upper(u: jnp.ndarray, b: jnp.ndarray) -> jnp.ndarray:
    """x with U^T U x = b for an upper factor U (n, n) and b (n,) or (n, k)."""
    n = u.shape[-1]
    y: list[jnp.ndarray] = []
    for i in range(n):  # U^T y = b: forward substitution
        s = b[i] - sum((u[k, i] * y[k] for k in range(i)), jnp.zeros_like(b[i]))
        y.append(s / u[i, i])
    x: list[jnp.ndarray] = [jnp.zeros_like(b[0])] * n
    for i in reversed(range(n)):  # U x = y: back substitution
        s = y[i] - sum((u[i, k] * x[k] for k in range(i + 1, n)), jnp.zeros_like(b[i]))
        x[i] = s / u[i, i]
    return jnp.stack(x)


def _small(m: jnp.ndarray) -> bool:
    return ENABLED and m.ndim == 2 and m.shape[-1] <= MAX_N


def _cho_factor(a, lower=False, overwrite_a=False, check_finite=True):
    if lower or not _small(a):
        return _LIBRARY[0](a, lower=lower, overwrite_a=overwrite_a, check_finite=check_finite)
    return cholesky_upper(a), False


def _cho_solve(c_and_lower, b, overwrite_b=False, check_finite=True):
    c, lower = c_and_lower
    if lower or not _small(c) or b.ndim > 2:
        return _LIBRARY[1](c_and_lower, b, overwrite_b=overwrite_b, check_finite=check_finite)
    return cho_solve_upper(c, b)


# installed once, for every trace in the process
jsl.cho_factor, jsl.cho_solve = _cho_factor, _cho_solve
