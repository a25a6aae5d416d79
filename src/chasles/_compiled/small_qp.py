"""The dense quadratic program of a control step with limits, in plain loops (private).

The same method as :func:`chasles._compiled.limit_kernels.qp_solve` (the equalities eliminated by a null
space, then Goldfarb & Idnani's dual active set on what is left), for the few variables and rows of one
control step: every product, the inverse of the reduced Hessian (by its Cholesky factor) and the solve of
each working set's normal matrix (LU with partial pivoting, :mod:`chasles._compiled.kernels`' own) are
loops over the numbers, no LAPACK or BLAS call and no array view, so that a step costs microseconds and
the kernel that calls it compiles faster. :func:`null_space` and :func:`qp_small` are the bodies called by
:func:`chasles._compiled.limit_kernels.limited_step`; :func:`qp_small` returns :data:`BREAKDOWN` where
LAPACK would have raised (a singular working set), so that the caller can take the Python path.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from . import jit_cache as _jit_cache
from . import kernels as _kernels
from .kernels import _cholesky_apply, _cholesky_factor, _lu_solve


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._compiled.jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(_anchor, (_kernels,))

_OPTS: dict[str, Any] = {"cache": True, "error_model": "numpy"}

#: Largest number of working-set changes of :func:`dual_active_set` (far above what a control step needs).
QP_ITERATIONS = 100
#: Returned by :func:`qp_small` for a reduced Hessian that is not positive definite or a singular working set.
BREAKDOWN = -2


@njit(inline="always", **_OPTS)
def _row_dot(M, i, x):  # pragma: no cover - compiled
    """``M[i] @ x`` as a loop."""
    acc = 0.0
    for c in range(x.shape[0]):
        acc += M[i, c] * x[c]
    return acc


@njit(**_OPTS)
def spd_inverse(H, out):  # pragma: no cover - compiled
    """``out`` (p, p) = ``H^-1`` by the Cholesky factor ``H = L L'``; False if ``H`` is not positive definite."""
    p = H.shape[0]
    L = H.copy()
    _cholesky_factor(L)
    for j in range(p):
        if not L[j, j] > 0.0:  # NaN from the root of a negative pivot, or zero
            return False
    col = np.empty(p)
    for j in range(p):
        for i in range(p):
            col[i] = 1.0 if i == j else 0.0
        _cholesky_apply(L, col)
        for i in range(p):
            out[i, j] = col[i]
    return True


@njit(**_OPTS)
def _product_into(A, B, cols, out):  # pragma: no cover - compiled
    """``out[:, :cols]`` = ``A @ B[:, :cols]`` as loops."""
    inner = A.shape[1]
    for a in range(A.shape[0]):
        for j in range(cols):
            s = 0.0
            for c in range(inner):
                s += A[a, c] * B[c, j]
            out[a, j] = s


@njit(**_OPTS)
def _gram_into(A, B, cols, out):  # pragma: no cover - compiled
    """``out`` (cols, cols) = ``A[:, :cols]' @ B[:, :cols]`` as loops."""
    for i in range(cols):
        for j in range(cols):
            s = 0.0
            for a in range(A.shape[0]):
                s += A[a, i] * B[a, j]
            out[i, j] = s


@njit(**_OPTS)
def _add_row(Hinv, x, nvec, b, N, bs, idx, u, q, row, z, HN, r, Mw, rw):  # pragma: no cover - compiled
    """Goldfarb & Idnani's step: bring ``nvec' x >= b`` into the active set (dropping rows as needed).

    ``N`` (p, cap) holds the active normals in its first ``q`` columns, ``u`` their multipliers; ``z``,
    ``HN``, ``r``, ``Mw`` (cap, cap), ``rw`` (cap) work arrays. Returns the new count, ``-1`` when the row cannot be met with those that
    must stay (infeasible), or :data:`BREAKDOWN`.
    """
    p = x.shape[0]
    up = 0.0
    for _ in range(4 * p + 8):
        for a in range(p):
            z[a] = _row_dot(Hinv, a, nvec)
        if q:
            _product_into(Hinv, N, q, HN)
            M, rhs = Mw[:q, :q], rw[:q]
            _gram_into(N, HN, q, M)  # N' H^-1 N
            for i in range(q):
                s = 0.0
                for a in range(p):
                    s += HN[a, i] * nvec[a]
                rhs[i] = s
            _lu_solve(M, rhs)  # rhs becomes the solution
            for j in range(q):
                if not math.isfinite(rhs[j]):
                    return BREAKDOWN  # a working set singular to round-off (np.linalg.solve would raise)
                r[j] = rhs[j]
            for a in range(p):
                s = 0.0
                for j in range(q):
                    s += HN[a, j] * r[j]
                z[a] -= s
        s = -b
        zn, nHn = 0.0, 0.0
        for a in range(p):
            s += nvec[a] * x[a]
            zn += z[a] * nvec[a]
            nHn += nvec[a] * _row_dot(Hinv, a, nvec)
        t1, k = math.inf, -1
        for j in range(q):
            if r[j] > 0.0 and u[j] / r[j] < t1:
                t1, k = u[j] / r[j], j
        # z = 0 (to round-off, relative to the row's own H^-1 norm): the row depends on the active ones
        t2 = -s / zn if zn > 1e-10 * nHn else math.inf
        t = min(t1, t2)
        if t == math.inf:
            return -1
        if t2 < math.inf:
            for a in range(p):
                x[a] += t * z[a]
        for j in range(q):
            u[j] -= t * r[j]
        up += t
        if t2 <= t1:
            for a in range(p):
                N[a, q] = nvec[a]
            bs[q], idx[q], u[q] = b, row, up
            return q + 1
        for j in range(k, q - 1):  # drop row k (a partial step: its multiplier reached zero)
            for a in range(p):
                N[a, j] = N[a, j + 1]
            bs[j], idx[j], u[j] = bs[j + 1], idx[j + 1], u[j + 1]
        q -= 1
    return -1


@njit(**_OPTS)
def dual_active_set(H, f, C, d, tol, x, active):  # pragma: no cover - compiled
    """Goldfarb & Idnani on ``min 1/2 x' H x + f' x``, ``C x <= d``: 1 feasible, 0 not, or :data:`BREAKDOWN`."""
    p, m = H.shape[0], C.shape[0]
    cap = p + 1
    # one allocation for the matrices (H^-1, the active normals N, H^-1 N, the working set's normal matrix)
    # and one for the vectors: a handful of numbers each, where an allocation costs as much as their work
    mats = np.zeros((3 * p + cap, cap))
    Hinv, N, HN, Mw = mats[:p, :p], mats[p : 2 * p], mats[2 * p : 3 * p], mats[3 * p :]
    vecs = np.zeros((6, cap))
    bs, u, r, rw, z, nvec = vecs[0], vecs[1], vecs[2], vecs[3], vecs[4, :p], vecs[5, :p]
    active[:] = 0
    if not spd_inverse(H, Hinv):
        return BREAKDOWN
    for a in range(p):
        x[a] = -_row_dot(Hinv, a, f)
    idx = np.zeros(cap, np.int64)
    held = np.zeros(m, np.bool_)
    q, ok, converged = 0, 1, False
    for _ in range(QP_ITERATIONS):
        best, excess = -1, 0.0
        for i in range(m):
            if held[i]:
                continue
            v = _row_dot(C, i, x) - d[i] - tol * (1.0 + abs(d[i]))
            if v > excess:
                best, excess = i, v
        if best < 0:
            converged = True
            break
        for a in range(p):
            nvec[a] = -C[best, a]
        q = _add_row(Hinv, x, nvec, -d[best], N, bs, idx, u, q, best, z, HN, r, Mw, rw)
        if q == BREAKDOWN:
            return BREAKDOWN
        if q < 0:
            ok, q = 0, 0
            break
        held[:] = False
        for j in range(q):
            held[idx[j]] = True
    for j in range(q):
        active[idx[j]] = 1
    return ok if converged else 0


@njit(**_OPTS)
def qp_small(H, f, xp, Z, C, d, tol, x, active):  # pragma: no cover - compiled
    """``min 1/2 x' H x + f' x`` over ``x = xp + Z y`` (the equalities' solutions) s.t. ``C x <= d``.

    ``xp`` (n,) a solution of the equalities, ``Z`` (n, p) a basis of their null space (from
    :func:`null_space`). Writes ``x`` (n,) and 1 into ``active`` (m,)
    for the rows held; returns 1 (feasible), 0 (infeasible) or :data:`BREAKDOWN`.
    """
    n, p, m = H.shape[0], Z.shape[1], C.shape[0]
    for j in range(n):
        x[j] = xp[j]
    if p == 0:
        active[:] = 0
        for i in range(m):
            if _row_dot(C, i, xp) > d[i] + tol * (1.0 + abs(d[i])):
                return 0
        return 1
    # H Z, then the reduced problem: Z' H Z, Z' (H xp + f), C Z, d - C xp (one allocation for the matrices,
    # one for the vectors)
    mats = np.empty((n + p + m, p))
    HZ, Hy, Cy = mats[:n], mats[n : n + p], mats[n + p :]
    vecs = np.zeros(2 * p + n + m)
    fy, y, g, dy = vecs[:p], vecs[p : 2 * p], vecs[2 * p : 2 * p + n], vecs[2 * p + n :]
    _product_into(H, Z, p, HZ)
    for a in range(n):
        g[a] = _row_dot(H, a, xp) + f[a]
    _gram_into(Z, HZ, p, Hy)
    for i in range(p):
        s = 0.0
        for a in range(n):
            s += Z[a, i] * g[a]
        fy[i] = s
    _product_into(C, Z, p, Cy)
    for i in range(m):
        dy[i] = d[i] - _row_dot(C, i, xp)
    ok = dual_active_set(Hy, fy, Cy, dy, tol, y, active)
    for a in range(n):
        x[a] += _row_dot(Z, a, y)
    return ok


@njit(**_OPTS)
def _orthogonalise(Q, row, count):  # pragma: no cover - compiled
    """``Q[row]`` minus its components along the orthonormal rows ``Q[:count]``, in place (index loops)."""
    n = Q.shape[1]
    for j in range(count):
        a = 0.0
        for c in range(n):
            a += Q[j, c] * Q[row, c]
        for c in range(n):
            Q[row, c] -= a * Q[j, c]


@njit(**_OPTS)
def _unit_row(Q, row):  # pragma: no cover - compiled
    """The norm of ``Q[row]``."""
    s = 0.0
    for c in range(Q.shape[1]):
        s += Q[row, c] * Q[row, c]
    return math.sqrt(s)


@njit(**_OPTS)
def null_space(E, e):  # pragma: no cover - compiled
    """``(x_p, Z)``: the least-norm ``E x_p = e`` and an orthonormal basis ``Z`` (n, n - r) of E's null space.

    In index loops (no array views, a fraction of LAPACK's SVD's cost for the few rows of a task): Gram-Schmidt
    with row pivoting, each vector orthogonalised twice; rows whose remainder is below ``1e-12`` of the
    largest row's norm count as dependent; the basis completed by the unit vectors that keep the most.
    """
    k, n = E.shape
    rows = np.zeros((n + k, n))  # Q (rows: the orthonormal basis, the row space's first), then R (E's remainders)
    Q, R = rows[:n], rows[n:]
    for i in range(k):
        for c in range(n):
            R[i, c] = E[i, c]
    used = np.zeros(k, np.bool_)
    order = np.zeros(k, np.int64)
    r, top = 0, 0.0
    for _ in range(k):
        best, size = -1, -1.0
        for i in range(k):
            if not used[i]:
                s = _unit_row(R, i)
                if s > size:
                    best, size = i, s
        if r == 0:
            top = size
        if best < 0 or not size > 1e-12 * top:
            break
        for c in range(n):
            Q[r, c] = R[best, c] / size
        _orthogonalise(Q, r, r)  # the second pass of classical Gram-Schmidt
        s = _unit_row(Q, r)
        for c in range(n):
            Q[r, c] /= s
        used[best] = True
        order[r] = best
        for i in range(k):
            if not used[i]:
                a = 0.0
                for c in range(n):
                    a += R[i, c] * Q[r, c]
                for c in range(n):
                    R[i, c] -= a * Q[r, c]
        r += 1
    vec = np.zeros(n + r)  # E[order[a]] = sum_b L[a, b] Q[b], L lower triangular: L coef = e[order]
    xp, coef = vec[:n], vec[n:]
    for a in range(r):
        acc = e[order[a]]
        diag = 0.0
        for b in range(a + 1):
            lab = 0.0
            for c in range(n):
                lab += Q[b, c] * E[order[a], c]
            if b < a:
                acc -= lab * coef[b]
            else:
                diag = lab
        coef[a] = acc / diag
        for c in range(n):
            xp[c] += coef[a] * Q[a, c]
    m = r
    for col in range(n):  # complete the basis with the unit vectors that keep the most
        if m == n:
            break
        for c in range(n):
            Q[m, c] = 0.0
        Q[m, col] = 1.0
        _orthogonalise(Q, m, m)
        _orthogonalise(Q, m, m)
        s = _unit_row(Q, m)
        if s > 0.5 / math.sqrt(n):
            for c in range(n):
                Q[m, c] /= s
            m += 1
    return xp, Q[r:m].T  # the basis as columns: a view, no copy
