"""Small dense linear algebra for the compiled kernel (no allocation, no BLAS calls)."""

from __future__ import annotations

import numpy as np

from .jit import kernel


@kernel
def cholesky_into(a, n, out):
    """Lower Cholesky factor of the leading ``n × n`` block of SPD ``a``; False if not SPD."""
    for j in range(n):
        acc = a[j, j]
        for k in range(j):
            acc -= out[j, k] * out[j, k]
        if not acc > 0.0:
            return False
        diag = np.sqrt(acc)
        out[j, j] = diag
        for i in range(j + 1, n):
            acc = a[i, j]
            for k in range(j):
                acc -= out[i, k] * out[j, k]
            out[i, j] = acc / diag
        for i in range(j):
            out[i, j] = 0.0
    return True


@kernel
def cholesky_solve_into(factor, n, rhs, out):
    """``out = A⁻¹ rhs`` from the lower Cholesky factor of ``A`` (``out`` may alias ``rhs``)."""
    for i in range(n):
        acc = rhs[i]
        for k in range(i):
            acc -= factor[i, k] * out[k]
        out[i] = acc / factor[i, i]
    for i in range(n - 1, -1, -1):
        acc = out[i]
        for k in range(i + 1, n):
            acc -= factor[k, i] * out[k]
        out[i] = acc / factor[i, i]


@kernel
def lu_into(a, n, out, pivots):
    """LU factorisation with partial pivoting of ``a[:n, :n]`` into ``out`` (False if singular)."""
    for i in range(n):
        for j in range(n):
            out[i, j] = a[i, j]
    for k in range(n):
        p = k
        best = abs(out[k, k])
        for i in range(k + 1, n):
            if abs(out[i, k]) > best:
                best, p = abs(out[i, k]), i
        pivots[k] = p
        if best == 0.0 or not np.isfinite(best):
            return False
        if p != k:
            for j in range(n):
                out[k, j], out[p, j] = out[p, j], out[k, j]
        for i in range(k + 1, n):
            out[i, k] /= out[k, k]
            f = out[i, k]
            for j in range(k + 1, n):
                out[i, j] -= f * out[k, j]
    return True


@kernel
def lu_solve_into(lu, pivots, n, rhs, out):
    """``out = A⁻¹ rhs`` from :func:`lu_into` (``out`` may alias ``rhs``)."""
    for i in range(n):
        out[i] = rhs[i]
    for k in range(n):
        p = pivots[k]
        if p != k:
            out[k], out[p] = out[p], out[k]
    for i in range(n):
        acc = out[i]
        for k in range(i):
            acc -= lu[i, k] * out[k]
        out[i] = acc
    for i in range(n - 1, -1, -1):
        acc = out[i]
        for k in range(i + 1, n):
            acc -= lu[i, k] * out[k]
        out[i] = acc / lu[i, i]


@kernel
def matvec_into(a, x, out):
    """``out = a @ x``."""
    for i in range(a.shape[0]):
        acc = 0.0
        for j in range(a.shape[1]):
            acc += a[i, j] * x[j]
        out[i] = acc


@kernel
def quadratic(a, x):
    """``xᵀ a x``."""
    acc = 0.0
    for i in range(x.size):
        row = 0.0
        for j in range(x.size):
            row += a[i, j] * x[j]
        acc += x[i] * row
    return acc


@kernel
def dot(x, y):
    """``x · y``."""
    acc = 0.0
    for i in range(x.size):
        acc += x[i] * y[i]
    return acc
