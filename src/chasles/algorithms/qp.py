"""A small dense quadratic program: ``min 1/2 x' H x + f' x`` subject to ``E x = e`` and ``C x <= d``.

The solver of the limits inside a control step (:class:`chasles.control.Limits`): a handful of
variables (the joint accelerations) and a few dozen inequality rows. It is an active-set method of
the dual kind (Goldfarb & Idnani's idea, without their step length): start from the minimiser of the
equality-constrained problem; while a row is violated, add the most violated row to the working set
and solve the equality-constrained problem again (one KKT solve); drop a row whose multiplier came out
negative. Each KKT solve is exact (a dense least-squares solve), so rows held as equalities (the task)
hold to round-off. Infeasibility shows as a working set whose equalities cannot all hold.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["QPResult", "solve_qp"]

#: Largest number of working-set changes before the solver gives up (far above what a control step needs).
MAX_ITERATIONS = 100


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


def _kkt(H, f, A, b):
    """The minimiser of ``1/2 x' H x + f' x`` with ``A x = b``, and the multipliers of ``A``'s rows."""
    n, m = H.shape[0], A.shape[0]
    K = np.zeros((n + m, n + m))
    K[:n, :n] = H
    K[:n, n:] = A.T
    K[n:, :n] = A
    rhs = np.concatenate([-f, b])
    try:
        sol = np.linalg.solve(K, rhs)
    except np.linalg.LinAlgError:  # dependent rows: the least-squares solution (inconsistent rows show in A x - b)
        sol = np.linalg.lstsq(K, rhs, rcond=1e-13)[0]
    return sol[:n], sol[n:]


def solve_qp(
    H: np.ndarray, f: np.ndarray, E: np.ndarray, e: np.ndarray, C: np.ndarray, d: np.ndarray, tol: float = 1e-9
) -> QPResult:
    """Solve ``min 1/2 x' H x + f' x`` subject to ``E x = e`` and ``C x <= d``.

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
    k = E.shape[0]
    work: list[int] = []
    scale_c = tol * (1.0 + np.abs(d))
    scale_e = tol * (1.0 + np.abs(e)) * 1e3
    x = np.zeros(H.shape[0])
    for _ in range(MAX_ITERATIONS):
        A = np.vstack([E, C[work]]) if work else E
        b = np.concatenate([e, d[work]]) if work else e
        x, mu = _kkt(H, f, A, b)
        if np.any(np.abs(A @ x - b) > np.concatenate([scale_e, scale_c[work] * 1e3])):
            break  # the equalities and the working set cannot hold together: infeasible
        if work:
            mult = mu[k:]
            worst = int(np.argmin(mult))
            if mult[worst] < -1e-10 * (1.0 + np.max(np.abs(mult))):
                work.pop(worst)
                continue
        excess = C @ x - d - scale_c if C.shape[0] else np.zeros(0)
        if work:
            excess[work] = -np.inf
        if not excess.size or np.max(excess) <= 0.0:
            return QPResult(x, True, np.array(sorted(work), dtype=np.int64), 0.0)
        work.append(int(np.argmax(excess)))
    violation = float(max(np.max(C @ x - d, initial=0.0), np.max(np.abs(E @ x - e), initial=0.0)))
    return QPResult(x, False, np.array(sorted(work), dtype=np.int64), violation)
