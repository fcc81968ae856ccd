"""Small dense linear algebra with a fixed order of operations.

The master's loop solver inverts Jacobians of a few tear values. LAPACK and
BLAS (``numpy.linalg.inv``, ``@``) choose their kernels by CPU (fused
multiply-adds, blocking), so their last bits differ from any plain C loop.
These routines fix every operation and its order, and
``orchestrator/cosim/native/gs_kernel.c`` repeats them, so that the native kernel and
the Python path give bit-identical loop solutions.
"""

from __future__ import annotations

import numpy as np


def invert_small(matrix: np.ndarray) -> np.ndarray | None:
    """The inverse of a small square matrix by Gauss-Jordan elimination.

    Partial pivoting (the first row of largest magnitude); each pivot row is
    divided by its pivot, then subtracted from every other row.

    Parameters
    ----------
    matrix : ndarray
        ``(n, n)``; not modified.

    Returns
    -------
    ndarray or None
        The inverse, or None when a pivot is exactly zero (singular matrix).
    """
    n = matrix.shape[0]
    if matrix.shape != (n, n):
        raise ValueError(f"a square matrix is needed, got shape {matrix.shape}")
    m = [[float(v) for v in row] for row in matrix]
    inv = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    for col in range(n):
        p, best = col, abs(m[col][col])
        for row in range(col + 1, n):
            if abs(m[row][col]) > best:
                p, best = row, abs(m[row][col])
        if m[p][col] == 0.0:
            return None
        if p != col:
            m[p], m[col] = m[col], m[p]
            inv[p], inv[col] = inv[col], inv[p]
        pivot = m[col][col]
        m_col, inv_col = m[col], inv[col]
        for j in range(n):
            m_col[j] /= pivot
            inv_col[j] /= pivot
        for row in range(n):
            if row == col:
                continue
            factor = m[row][col]
            m_row, inv_row = m[row], inv[row]
            for j in range(n):
                m_row[j] -= factor * m_col[j]
                inv_row[j] -= factor * inv_col[j]
    return np.array(inv)


def newton_step(z: np.ndarray, inverse: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """``z - inverse @ residual``, each product summed in index order from 0.0."""
    n = z.size
    out = np.empty(n)
    inv = inverse.tolist()
    r = residual.tolist()
    for i in range(n):
        total = 0.0
        row = inv[i]
        for j in range(n):
            total += row[j] * r[j]
        out[i] = z[i] - total
    return out


__all__ = ["invert_small", "newton_step"]
