"""A small dense quadratic program: ``min 1/2 x' H x + f' x`` subject to ``E x = e`` and ``C x <= d``.

The solver of the limits inside a control step (:class:`chasles.control.Limits`): a handful of
variables (the joint accelerations) and a few dozen inequality rows. The equalities (the task rows)
are eliminated first, ``x = x_p + Z y`` with ``Z`` a basis of the null space of ``E`` (an SVD), so they
hold to round-off whatever the rest does; the inequalities are then solved in ``y`` by Goldfarb and
Idnani's dual active-set method (1983): from the unconstrained minimiser, add the most violated row
while one is, each by a step that keeps the active rows independent and their multipliers >= 0.
Infeasibility shows as a row that cannot be met with the active ones. Compiled:
:func:`chasles._compiled.limit_kernels.qp_solve`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["QPResult", "solve_qp"]


class QPResult(NamedTuple):
    """What :func:`solve_qp` found.

    Attributes
    ----------
    x : numpy.ndarray, shape (n,)
        The minimiser (or, when ``feasible`` is false, the last iterate).
    feasible : bool
        Whether every row holds within the tolerance.
    active : numpy.ndarray of int
        Indices of the inequality rows held as equalities at ``x``.
    violation : float
        Largest ``C x - d`` (and ``|E x - e|``) left, in the rows' units (0 when feasible).
    """

    x: np.ndarray
    feasible: bool
    active: np.ndarray
    violation: float


def solve_qp(
    H: np.ndarray, f: np.ndarray, E: np.ndarray, e: np.ndarray, C: np.ndarray, d: np.ndarray, tol: float = 1e-9
) -> QPResult:
    """Solve ``min 1/2 x' H x + f' x`` subject to ``E x = e`` and ``C x <= d`` (compiled).

    Parameters
    ----------
    H : numpy.ndarray, shape (n, n)
        Symmetric positive definite.
    f : numpy.ndarray, shape (n,)
        Linear term.
    E : numpy.ndarray, shape (k, n)
        Equality rows (``k`` may be 0).
    e : numpy.ndarray, shape (k,)
        Their right-hand side.
    C : numpy.ndarray, shape (m, n)
        Inequality rows (``m`` may be 0).
    d : numpy.ndarray, shape (m,)
        Their bounds.
    tol : float
        Relative tolerance of a row's violation (scaled by ``1 + |d_i|``).

    Returns
    -------
    QPResult
        The minimiser, whether it is feasible, the active rows and the violation left.
    """
    from .._compiled import jit_cache, limit_kernels
    from .._compiled.small_qp import BREAKDOWN

    kernel = jit_cache.compiled(limit_kernels, "qp_solve")
    n = H.shape[0]
    x = np.zeros(n)
    active = np.zeros(C.shape[0], dtype=np.int64)
    f64 = np.ascontiguousarray
    E2 = f64(np.asarray(E, dtype=float).reshape(-1, n))
    C2 = f64(np.asarray(C, dtype=float).reshape(-1, n))
    try:
        code = kernel(
            f64(H, dtype=float), f64(f, dtype=float), E2, f64(e, dtype=float), C2, f64(d, dtype=float), tol, x, active
        )
    except np.linalg.LinAlgError:  # the SVD of E did not converge: no answer here
        code = BREAKDOWN
    if code == BREAKDOWN:  # a working set that lost its independence to round-off: no answer here
        return QPResult(np.full(n, np.nan), False, np.zeros(0, dtype=np.int64), np.inf)
    # the kernel's answer checked in the original rows (an ill-conditioned H can fool its active set)
    feasible = bool(code) and bool(np.all(np.isfinite(x)))
    if feasible and C2.shape[0]:
        feasible = bool(np.all(C2 @ x <= d + 1e3 * tol * (1.0 + np.abs(d))))
    if feasible and E2.shape[0]:
        feasible = bool(np.all(np.abs(E2 @ x - e) <= 1e3 * tol * (1.0 + np.abs(e))))
    violation = (
        0.0 if feasible else float(max(np.max(C2 @ x - d, initial=0.0), np.max(np.abs(E2 @ x - e), initial=0.0)))
    )
    return QPResult(x, feasible, np.flatnonzero(active).astype(np.int64), violation)
