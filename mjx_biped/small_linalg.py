"""Cholesky factor and solve of MJX's tiny (nv x nv = 7 x 7) matrices written out element by element.

On a GPU, `jax.scipy.linalg.cho_factor` / `cho_solve` become cuSOLVER `potrf` and cuBLAS
triangular-solve calls: library launches on 7 x 7 matrices that cannot fuse with the
elementwise work around them and split the step's kernels (and CUDA graphs) in pieces.
Unrolled, the same arithmetic is a few hundred scalar ops per episode that XLA fuses.

`unrolled()` is a context manager for *tracing* (the episode step wraps `mjx.step` in it):
inside it, in this thread only, the two `jax.scipy.linalg` functions MJX calls pick the
unrolled form on `PLATFORMS` (CUDA, ROCm) at lowering time (`lax.platform_dependent`) and
the library form on every other platform, so CPU programs are unchanged bit for bit.
Outside it, or in other threads, nothing changes. `ENABLED = False` (or `PLATFORMS`, e.g.
("cpu",) in tests) changes what the next trace does; clear JAX's caches to re-trace.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl

__all__ = ["ENABLED", "PLATFORMS", "cho_solve_upper", "cholesky_upper", "unrolled"]

_LIBRARY = (jsl.cho_factor, jsl.cho_solve)
_local = threading.local()
ENABLED = True
PLATFORMS: tuple[str, ...] = ("cuda", "rocm")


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


def _platforms() -> tuple[str, ...]:
    return PLATFORMS if ENABLED and getattr(_local, "on", False) else ()


def _cho_factor(a, lower=False, overwrite_a=False, check_finite=True):
    factor = _LIBRARY[0]
    platforms = _platforms()
    if not platforms or a.ndim != 2 or lower:
        return factor(a, lower=lower, overwrite_a=overwrite_a, check_finite=check_finite)
    library = lambda m: factor(m, lower=False)[0]  # noqa: E731
    picks = {p: cholesky_upper for p in platforms}
    return jax.lax.platform_dependent(a, default=library, **picks), False


def _cho_solve(c_and_lower, b, overwrite_b=False, check_finite=True):
    solve = _LIBRARY[1]
    c, lower = c_and_lower
    platforms = _platforms()
    if not platforms or c.ndim != 2 or lower or b.ndim > 2:
        return solve(c_and_lower, b, overwrite_b=overwrite_b, check_finite=check_finite)
    library = lambda u, v: solve((u, False), v)  # noqa: E731
    picks = {p: cho_solve_upper for p in platforms}
    return jax.lax.platform_dependent(c, b, default=library, **picks)


# installed once: they defer to the library unless a trace in this thread asked otherwise
jsl.cho_factor, jsl.cho_solve = _cho_factor, _cho_solve


@contextlib.contextmanager
def unrolled() -> Iterator[None]:
    """While tracing inside, MJX's Cholesky calls lower unrolled on `PLATFORMS` (the library elsewhere)."""
    before = getattr(_local, "on", False)
    _local.on = True
    try:
        yield
    finally:
        _local.on = before
