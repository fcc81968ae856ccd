"""The algebraic loops of a communication point, solved by Newton's method.

:func:`solve_loop` solves one loop on its tear values (the values of the loop's
internal connections) with a finite-difference Jacobian kept between points
(:class:`LoopState`) and refreshed when convergence slows.

The Jacobian is inverted by small dense linear algebra with a fixed order of
operations. LAPACK and BLAS (``numpy.linalg.inv``, ``@``) choose their kernels by
CPU (fused multiply-adds, blocking), so their last bits differ from any plain C
loop. :func:`invert_small` and :func:`newton_step` fix every operation and its
order, and ``orchestrator/cosim/native/gs_kernel.c`` repeats them and the whole
solve, so that the native kernel and the Python path give bit-identical loop
solutions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from orchestrator.errors import LoopError

#: per loop unit: (set_inputs, its inputs' source positions, its input buffer,
#: get_outputs, its view of the signal vector)
LoopMember = tuple[
    Callable[[np.ndarray], None], np.ndarray, np.ndarray, Callable[[np.ndarray], None], np.ndarray
]


@dataclass
class LoopState:
    """One algebraic loop during a run: its units and what the solver keeps between points.

    Attributes
    ----------
    units : list of str
        The loop's units, in schedule order.
    source_index : ndarray
        Positions in the signal vector of the tear values.
    members : list of LoopMember
        The units' calls and buffers, in ``units`` order.
    jacobian, inverse : ndarray or None
        The last finite-difference Jacobian and its inverse (None: none yet, or singular).
    iterations : list of int
        Residual evaluations of every solved point.
    """

    units: list[str]
    source_index: np.ndarray
    members: list[LoopMember]
    jacobian: np.ndarray | None = None
    inverse: np.ndarray | None = None
    iterations: list[int] = field(default_factory=list)


def loop_residual(loop: LoopState, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Put ``z`` in place of the loop's tear values in ``y``, evaluate the members (every
    member's inputs first, then every output) and return ``y[tear] - z``."""
    y[loop.source_index] = z
    members = loop.members
    for set_inputs, index, buf, _, _ in members:
        y.take(index, out=buf)
        set_inputs(buf)
    for _, _, _, get_outputs, view in members:
        get_outputs(view)
    return y[loop.source_index] - z


def solve_loop(
    loop: LoopState, y: np.ndarray, time: float, tolerance: float, max_iterations: int
) -> None:
    """Solve the loop at ``time`` [s]: Newton on the tear values in ``y``.

    Converged when every residual scaled by ``1 / (1 + |z|)`` of the entry values is at
    most ``tolerance``; the Jacobian is refreshed when the scaled residual falls by less
    than a factor 4 in an iteration. Appends the evaluations to ``loop.iterations``.

    Raises
    ------
    LoopError
        Not converged within ``max_iterations`` evaluations, or a singular Jacobian.
    """
    z = y[loop.source_index]  # a copy (fancy indexing)
    # the sources' values at entry are the previous point's: a good predictor
    r = loop_residual(loop, y, z)
    # the scale is fixed at entry, so a diverging iterate cannot pass the test
    inv_scale = 1.0 / (1.0 + abs(z))
    iterations = 1
    previous = np.inf
    norm = (abs(r) * inv_scale).max()
    while norm > tolerance:
        if iterations >= max_iterations:
            loop.iterations.append(iterations)
            raise LoopError(loop.units, time, iterations, float(abs(r).max()))
        if loop.inverse is None or norm > 0.25 * previous:
            jacobian = _loop_jacobian(loop, y, z, r)
            iterations += len(z)
            loop.jacobian = jacobian
            # fixed-order elimination, not LAPACK: the native kernel repeats it bit for bit
            loop.inverse = invert_small(jacobian)
            if loop.inverse is None:
                raise LoopError(loop.units, time, iterations, float(abs(r).max()))
        previous = norm
        z = newton_step(z, loop.inverse, r)
        r = loop_residual(loop, y, z)
        norm = (abs(r) * inv_scale).max()
        iterations += 1
    loop.iterations.append(iterations)


def _loop_jacobian(loop: LoopState, y: np.ndarray, z: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Forward differences of the residual at ``z``; the units are left at ``z``."""
    n = len(z)
    jac = np.empty((n, n))
    for j in range(n):
        dz = 1e-6 * max(1.0, abs(z[j]))
        zp = z.copy()
        zp[j] += dz
        jac[:, j] = (loop_residual(loop, y, zp) - r) / dz
    loop_residual(loop, y, z)  # leave the units at z
    return jac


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


__all__ = [
    "LoopMember",
    "LoopState",
    "invert_small",
    "loop_residual",
    "newton_step",
    "solve_loop",
]
