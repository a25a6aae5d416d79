"""Numba-compiled control step of a twist law that also returns its joint acceleration (private).

The limits of a law (:class:`chasles.control.Limits`) choose a joint acceleration close to the law's own
``qdd*``; :func:`law_step_qdd` is :func:`chasles._compiled.law_kernels.law_step_one` that writes
``qdd*`` too, so that the unconstrained torque and acceleration come from one compiled call (the
numbers of the unconstrained law, unchanged).
"""

from __future__ import annotations

import math

import numpy as np
from numba import float64, int64, njit

from . import jit_cache as _jit_cache
from . import kernels as _kernels
from . import law_kernels as _law_kernels
from . import law_layout as _law_layout
from . import layout as _layout
from . import obstacle_kernels as _obstacle_kernels
from . import obstacle_layout as _obstacle_layout
from . import program_kernels as _program_kernels
from . import program_layout as _program_layout
from . import se3_kernels as _se3_kernels
from . import timing as _timing
from .kernels import (
    _OPTS,
    SVD_ROWS,
    V_QDD,
    WORK_WIDTH,
    _all_finite,
    _at,
    _compose_home,
    _kinematics,
    _mass_matrix,
    new_work,
)
from .law_layout import LAW_WIDTH, OVERFLOW


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(
    _anchor,
    (
        _law_kernels,
        _kernels,
        _se3_kernels,
        _law_layout,
        _layout,
        _timing,
        _program_kernels,
        _program_layout,
        _obstacle_kernels,
        _obstacle_layout,
    ),
)

_A1 = float64[::1]
_A2 = float64[:, ::1]
_law_step = _law_kernels.law_step
_check_call = _law_kernels._check_call
_new_law_scratch = _law_kernels.new_law_scratch


@_jit_cache.lazy_kernel(
    int64(_A2, _A2, _A1, float64, _A1, _A1, _A1, _A1, _A1),
    _OPTS,
    globals(),
    "the control step of the twist laws with limits",
    _law_kernels.LAW_SECONDS,
)
def law_step_qdd(links, home, law, t, q, qd, tau, diag, qdd):  # pragma: no cover - compiled
    """:func:`chasles._compiled.law_kernels.law_step_one` that also writes the law's joint acceleration ``qdd`` (n,)."""
    n = links.shape[0]
    short = law.shape[0] < _at(LAW_WIDTH, n) or qdd.shape[0] != n or home.shape[0] != 4 or home.shape[1] != 4
    bad = -1 if short else _check_call(n, t, q, qd, tau, diag)
    if bad == 0:
        work, square, vecs = new_work(n)
        scratch = _new_law_scratch(n)
        bad = _law_step(
            links,
            home,
            law,
            t,
            q,
            qd,
            work,
            square,
            vecs,
            np.empty((3, 4)),
            np.empty((SVD_ROWS, 6)),
            scratch,
            tau,
            diag,
        )
        qdd[:] = vecs[V_QDD, :n]
        if bad == 0 and not (_all_finite(tau) and _all_finite(qdd)):
            bad = OVERFLOW
    return bad


@_jit_cache.lazy_kernel(
    int64(_A2, _A1, _A1, _A1, _A1, float64, float64),
    _OPTS,
    globals(),
    "the check of the limits",
    2,
)
def limits_hold(bounds, q, qd, qdd, tau, rate, h):  # pragma: no cover - compiled
    """1 if the law's own step ``(qdd, tau)`` keeps every joint row of ``bounds``, else 0.

    ``bounds`` (6, n): the rows lower, upper (limits minus margin), velocity, acceleration, tau_min,
    tau_max (``inf`` for none); the rows are those of :func:`chasles.control.limits.inequality_rows`
    (the position limits as the velocity damper of rate ``rate`` over the period ``h``).
    """
    n = q.shape[0]
    k = h * (1.0 + 0.5 * rate * h)
    for i in range(n):
        a, v = qdd[i], qd[i]
        tol = 1e-9
        if not (
            tau[i] <= bounds[5, i] + tol * (1.0 + abs(bounds[5, i]))
            and tau[i] >= bounds[4, i] - tol * (1.0 + abs(bounds[4, i]))
        ):
            return 0
        if abs(a) > bounds[3, i] * (1.0 + tol) + tol:
            return 0
        vmax = bounds[2, i]
        if vmax < math.inf and (v + h * a > vmax + tol * (1.0 + vmax) or v + h * a < -vmax - tol * (1.0 + vmax)):
            return 0
        up, lo = bounds[1, i], bounds[0, i]
        if up < math.inf:
            top = (rate * (up - q[i]) - (1.0 + rate * h) * v) / k
            if a > top + tol * (1.0 + abs(top)):
                return 0
        if lo > -math.inf:
            bottom = (-rate * (q[i] - lo) - (1.0 + rate * h) * v) / k
            if a < bottom - tol * (1.0 + abs(bottom)):
                return 0
    return 1


#: Largest number of working-set changes of :func:`qp_solve` (far above what a control step needs).
QP_ITERATIONS = 100


@njit(inline="always", **_OPTS)
def _dot(a, b):  # pragma: no cover - compiled
    """``a @ b`` of two vectors as a loop (a BLAS call costs more than a handful of products)."""
    acc = 0.0
    for c in range(a.shape[0]):
        acc += a[c] * b[c]
    return acc


@njit(inline="always", **_OPTS)
def _row_dot(M, i, x):  # pragma: no cover - compiled
    """``M[i] @ x`` as a loop (no BLAS call for a handful of numbers)."""
    acc = 0.0
    for c in range(x.shape[0]):
        acc += M[i, c] * x[c]
    return acc


@njit(**_OPTS)
def _add_row(Hinv, x, nvec, b, is_eq, N, bs, eq, idx, u, q, row):
    """Goldfarb & Idnani's step: bring the row ``nvec' x >= b`` into the active set (dropping rows as needed).

    ``N`` (n, cap) holds the active normals in its first ``q`` columns, ``u`` their multipliers; returns
    the new count, or -1 when the row cannot be met with those that must stay (infeasible).
    """
    n = x.shape[0]
    up = 0.0
    for _ in range(4 * n + 8):
        z = Hinv @ nvec
        r = np.zeros(q)
        if q:
            Nq = np.ascontiguousarray(N[:, :q])
            HN = Hinv @ Nq
            r = np.linalg.solve(np.ascontiguousarray(Nq.T) @ HN, np.ascontiguousarray(HN.T) @ nvec)
            z = z - HN @ r
        s = nvec @ x - b
        t1, k = math.inf, -1
        for j in range(q):
            if not eq[j] and r[j] > 0.0 and u[j] / r[j] < t1:
                t1, k = u[j] / r[j], j
        zn = z @ nvec
        # z = 0 (to round-off, relative to the row's own H^-1 norm): the row depends on the active ones
        t2 = -s / zn if zn > 1e-10 * (nvec @ (Hinv @ nvec)) else math.inf
        t = min(t1, t2)
        if t == math.inf:
            return -1
        if t2 < math.inf:
            for c in range(n):
                x[c] += t * z[c]
        for j in range(q):
            u[j] -= t * r[j]
        up += t
        if t2 <= t1:
            N[:, q] = nvec
            bs[q], eq[q], idx[q], u[q] = b, is_eq, row, up
            return q + 1
        # drop row k (a partial step: its multiplier reached zero)
        for j in range(k, q - 1):
            N[:, j] = N[:, j + 1]
            bs[j], eq[j], idx[j], u[j] = bs[j + 1], eq[j + 1], idx[j + 1], u[j + 1]
        q -= 1
    return -1


@njit(**_OPTS)
def _dual_active_set(H, f, C, d, tol, x, active):
    """Goldfarb & Idnani on ``min 1/2 x' H x + f' x``, ``C x <= d`` (no equalities): 1 feasible, 0 not."""
    n, m = H.shape[0], C.shape[0]
    Hinv = np.linalg.inv(H)
    xs = -(Hinv @ f)
    cap = n + 1
    N = np.zeros((n, cap))
    bs, u = np.zeros(cap), np.zeros(cap)
    eq, idx = np.zeros(cap, np.bool_), np.zeros(cap, np.int64)
    q, ok, converged = 0, 1, False
    for _ in range(QP_ITERATIONS):
        best, excess = -1, 0.0
        for i in range(m):
            held = False
            for j in range(q):
                if idx[j] == i:
                    held = True
            if held:
                continue
            v = _row_dot(C, i, xs) - d[i] - tol * (1.0 + abs(d[i]))
            if v > excess:
                best, excess = i, v
        if best < 0:
            converged = True
            break
        q = _add_row(Hinv, xs, -C[best], -d[best], False, N, bs, eq, idx, u, q, best)
        if q < 0:
            ok, q = 0, 0
            break
    x[:] = xs
    active[:] = 0
    for j in range(q):
        active[idx[j]] = 1
    return ok if converged else 0


@_jit_cache.lazy_kernel(
    int64(_A2, _A1, _A2, _A1, _A2, _A1, float64, _A1, int64[::1]),
    _OPTS,
    globals(),
    "the quadratic program of the limits",
    3,
)
def qp_solve(H, f, E, e, C, d, tol, x, active):  # pragma: no cover - compiled
    """``min 1/2 x' H x + f' x`` s.t. ``E x = e``, ``C x <= d`` (:func:`chasles.algorithms.qp.solve_qp`).

    The equalities are eliminated first: ``x = x_p + Z y`` with ``E x_p = e`` and ``Z`` a basis of
    the null space of ``E`` (from the SVD of ``E``), so they hold to round-off whatever ``y`` is; then
    Goldfarb & Idnani's dual active-set method (1983) on ``y``: from the unconstrained minimiser, add
    the most violated row while one is, each by a step that keeps the active rows independent and their
    multipliers >= 0. Writes the minimiser into ``x`` (n,) and 1 into ``active`` (m,) for the rows
    held; returns 1 (feasible) or 0 (infeasible).
    """
    return _qp_into(H, f, E, e, C, d, tol, x, active)


@njit(**_OPTS)
def _null_space_gs(E, e):  # pragma: no cover - compiled
    """``(x_p, Z)``: the least-norm ``E x_p = e`` and an orthonormal basis ``Z`` (n, n - r) of E's null space.

    Gram-Schmidt with row pivoting (each vector orthogonalised twice), a fraction of the LAPACK SVD's
    cost for the few rows of a task; rows whose remainder is below ``1e-12`` of the largest row's norm
    count as dependent (the SVD's rank test, to round-off).
    """
    k, n = E.shape
    Q = np.zeros((n, n))  # rows: the orthonormal basis, the row space's first
    R = E.copy()
    used = np.zeros(k, np.bool_)
    L = np.zeros((k, k))
    order = np.zeros(k, np.int64)
    r, top = 0, 0.0
    for _ in range(k):
        best, size = -1, -1.0
        for i in range(k):
            if not used[i]:
                s = math.sqrt(_row_dot(R, i, R[i]))
                if s > size:
                    best, size = i, s
        if r == 0:
            top = size
        if best < 0 or not size > 1e-12 * top:
            break
        for c in range(n):
            Q[r, c] = R[best, c] / size
        _orthogonalise(Q, r, r)  # the second pass of classical Gram-Schmidt
        s = math.sqrt(_row_dot(Q, r, Q[r]))
        for c in range(n):
            Q[r, c] /= s
        used[best] = True
        order[r] = best
        for i in range(k):
            if not used[i]:
                a = _row_dot(R, i, Q[r])
                for c in range(n):
                    R[i, c] -= a * Q[r, c]
        r += 1
    for a in range(r):  # E[order[a]] = sum_b L[a, b] Q[b], L lower triangular: L c = e[order]
        for b in range(a + 1):
            L[a, b] = _row_dot(Q, b, E[order[a]])
    coef = np.zeros(r)
    xp = np.zeros(n)
    for a in range(r):
        acc = e[order[a]]
        for b in range(a):
            acc -= L[a, b] * coef[b]
        coef[a] = acc / L[a, a]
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
        s = math.sqrt(_row_dot(Q, m, Q[m]))
        if s > 0.5 / math.sqrt(n):
            for c in range(n):
                Q[m, c] /= s
            m += 1
    return xp, np.ascontiguousarray(Q[r:m].T)


@njit(**_OPTS)
def _orthogonalise(Q, row, count):  # pragma: no cover - compiled
    """``Q[row]`` minus its components along the orthonormal rows ``Q[:count]``, in place."""
    n = Q.shape[1]
    for j in range(count):
        a = _row_dot(Q, j, Q[row])
        for c in range(n):
            Q[row, c] -= a * Q[j, c]


@njit(**_OPTS)
def _qp_into(H, f, E, e, C, d, tol, x, active, svd=True):  # pragma: no cover - compiled
    """The body of :func:`qp_solve` (callable from other kernels); ``svd=False``: the null space by :func:`_null_space_gs`."""
    n, k, m = H.shape[0], E.shape[0], C.shape[0]
    xp = np.zeros(n)
    Z = np.eye(n)
    if k and not svd:
        xp, Z = _null_space_gs(E, e)
    elif k:
        U, S, Vt = np.linalg.svd(E)  # E (k, n) = U S Vt[:k]
        r = 0
        for i in range(S.shape[0]):
            if S[i] > 1e-12 * S[0]:
                r += 1
        for i in range(r):
            c = (U[:, i] @ e) / S[i]
            for j in range(n):
                xp[j] += c * Vt[i, j]
        Z = np.ascontiguousarray(np.ascontiguousarray(Vt[r:]).T)
    if k:
        for i in range(k):
            if abs(E[i] @ xp - e[i]) > 1e-9 * (1.0 + abs(e[i])):
                x[:] = xp
                active[:] = 0
                return 0  # the equalities contradict one another
    p = Z.shape[1]
    if p == 0:
        x[:] = xp
        active[:] = 0
        for i in range(m):
            if C[i] @ xp > d[i] + tol * (1.0 + abs(d[i])):
                return 0
        return 1
    Zt = np.ascontiguousarray(Z.T)
    Hy = np.ascontiguousarray(Zt @ H @ Z)
    fy = Zt @ (H @ xp + f)
    Cy = np.ascontiguousarray(C @ Z)
    dy = d - C @ xp
    y = np.zeros(p)
    ok = _dual_active_set(Hy, fy, Cy, dy, tol, y, active)
    x[:] = xp + Z @ y
    return ok


@_jit_cache.lazy_kernel(
    int64(_A2, _A1, _A1, _A2, _A1, _A1, float64, float64, _A2, _A1, int64[::1]),
    _OPTS,
    globals(),
    "the rows of the limits",
    2,
)
def limit_rows(bounds, q, qd, A, tau, qdd, rate, h, C, d, code):  # pragma: no cover - compiled
    """The finite rows ``C qdd <= d`` of the joint limits in ``bounds`` (see :func:`limits_hold`); their count.

    ``C`` (8 n, n) and ``d`` (8 n,) are filled from the top; ``code[r] = 8 joint + block`` names row
    ``r`` by its block: 0/1 position upper/lower (the velocity damper), 2/3 velocity upper/lower,
    4/5 acceleration upper/lower, 6/7 torque upper/lower (``tau = tau* + A (qdd - qdd*)``).
    """
    return _limit_rows_into(bounds, q, qd, A, tau, qdd, rate, h, C, d, code)


@njit(**_OPTS)
def _limit_rows_into(bounds, q, qd, A, tau, qdd, rate, h, C, d, code):  # pragma: no cover - compiled
    """The body of :func:`limit_rows` (callable from other kernels)."""
    n = q.shape[0]
    k = h * (1.0 + 0.5 * rate * h)
    m = 0
    for i in range(n):
        Aqdd = 0.0
        for c in range(n):
            Aqdd += A[i, c] * qdd[c]
        up, lo, v, acc = bounds[1, i], bounds[0, i], bounds[2, i], bounds[3, i]
        rhs = np.empty(8)
        rhs[0] = (rate * (up - q[i]) - (1.0 + rate * h) * qd[i]) / k if up < math.inf else math.inf
        rhs[1] = (rate * (q[i] - lo) + (1.0 + rate * h) * qd[i]) / k if lo > -math.inf else math.inf
        rhs[2] = (v - qd[i]) / h
        rhs[3] = (v + qd[i]) / h
        rhs[4] = acc
        rhs[5] = acc
        rhs[6] = bounds[5, i] - tau[i] + Aqdd
        rhs[7] = tau[i] - Aqdd - bounds[4, i]
        for b in range(8):
            if not rhs[b] < math.inf:
                continue
            sign = 1.0 if b % 2 == 0 else -1.0
            for c in range(n):
                C[m, c] = 0.0
            if b < 6:
                C[m, i] = sign
            else:
                for c in range(n):
                    C[m, c] = sign * A[i, c]
            d[m] = rhs[b]
            code[m] = 8 * i + b
            m += 1
    return m


#: The weight of a relaxed task row (:data:`chasles.control.limits.SOFT_WEIGHT`, kept equal by a test).
SOFT_WEIGHT = 1e4
#: The QP's relative tolerance (that of :func:`chasles.algorithms.qp.solve_qp`).
QP_TOL = 1e-9


@njit(**_OPTS)
def _tool_rows_into(links, home, pose, work, T):  # pragma: no cover - compiled
    """``T`` (6, n) = ``Ad(g^-1) J``, the tool-frame rows (:func:`chasles.control.limits._tool_rows`), from :func:`_kinematics`' ``pose`` and ``work``."""
    n = links.shape[0]
    g = np.empty((4, 4))
    _compose_home(pose, home, g)
    p0, p1, p2 = g[0, 3], g[1, 3], g[2, 3]
    for c in range(n):
        w0, w1, w2, v0, v1, v2 = work[c, 0], work[c, 1], work[c, 2], work[c, 3], work[c, 4], work[c, 5]
        u0, u1, u2 = v0 + (w1 * p2 - w2 * p1), v1 + (w2 * p0 - w0 * p2), v2 + (w0 * p1 - w1 * p0)
        for r in range(3):
            T[r, c] = g[0, r] * w0 + g[1, r] * w1 + g[2, r] * w2
            T[3 + r, c] = g[0, r] * u0 + g[1, r] * u1 + g[2, r] * u2


@njit(**_OPTS)
def _level_holds(A, T, qdd, scale, kept, soft, weight, C, d, x, active):  # pragma: no cover - compiled
    """One relaxation level's QP (the task rows ``kept`` as equalities, ``soft`` weighted): 1 if feasible."""
    n = A.shape[0]
    H = A.copy()
    for j in range(soft.shape[0]):
        r = soft[j]
        if r < 0:
            continue
        c = SOFT_WEIGHT * weight[j] * scale / max(T[r] @ T[r], 1e-12)
        for a in range(n):
            for b in range(n):
                H[a, b] += c * T[r, a] * T[r, b]
    k = 0
    for j in range(kept.shape[0]):
        k += 1 if kept[j] >= 0 else 0
    E, k = np.empty((k, n)), 0
    for j in range(kept.shape[0]):
        if kept[j] >= 0:
            E[k] = T[kept[j]]
            k += 1
    e = E @ qdd
    ok = _qp_into(H, -(H @ qdd), E, e, C, d, QP_TOL, x, active, False)
    # the answer checked in the original rows, as solve_qp does
    if not (ok and _all_finite(x)):
        return 0
    slack = 1e3 * QP_TOL
    for i in range(C.shape[0]):
        if not _row_dot(C, i, x) <= d[i] + slack * (1.0 + abs(d[i])):
            return 0
    for i in range(k):
        if not abs(_row_dot(E, i, x) - e[i]) <= slack * (1.0 + abs(e[i])):
            return 0
    return 1


@_jit_cache.lazy_kernel(
    int64(_A2, _A2, _A2, _A2, _A1, _A1, _A1, _A1, _A1, float64, float64, int64[:, ::1], int64[:, ::1], _A2,
          _A2, _A1, int64[::1], _A1, int64[::1], _A1, _A1, int64[::1]),
    _OPTS,
    globals(),
    "the active step of the limits",
    25,  # measured 29 s cold (nothing cached) at load 4
)  # fmt: skip
def active_step(
    links, home, bounds, Co, do, q, qd, tau, qdd, rate, h, kept, soft, weight, C, d, code, x, active, out, miss, info
):  # pragma: no cover - compiled
    """The step of :func:`chasles.control.limits.constrained_step` once the law's own step breaks a row, in one call.

    The mass matrix, the joint rows (:func:`limit_rows`) then the obstacles' rows ``Co``, ``do`` into
    ``C``, ``d``, ``code`` (capacity ``8 n + len(do)``), the tool-frame rows, and the relaxation levels
    (row ``l`` of ``kept``: the task rows held as equalities, ``-1`` padded; of ``soft``/``weight``: the
    soft rows and their weights) tried in order, each a QP (:func:`qp_solve`). Writes the acceleration
    ``x``, the indices of the active rows into ``active`` (the first ``info[1]``), the clipped torque
    ``out``, the task residual ``miss = T (x - qdd)`` (6,) and the row count ``info[0]``. Returns the
    first feasible level, or ``-1`` when none is (the caller then takes its conflict path).
    """
    n = links.shape[0]
    work = np.empty((n, WORK_WIDTH))
    pose = np.empty((3, 4))
    A = np.empty((n, n))
    _kinematics(links, q, work, True, pose)
    _mass_matrix(links, work, A)
    m = _limit_rows_into(bounds, q, qd, A, tau, qdd, rate, h, C, d, code)
    for r in range(do.shape[0]):
        C[m] = Co[r]
        d[m] = do[r]
        code[m] = -1 - r
        m += 1
    info[0] = m
    T = np.empty((6, n))
    _tool_rows_into(links, home, pose, work, T)  # the screws work[:, :6] and the pose of the mass matrix's pass
    scale = 0.0
    for i in range(n):
        scale += A[i, i]
    scale /= n
    Cm, dm = np.ascontiguousarray(C[:m]), d[:m].copy()
    act = np.zeros(m, np.int64)
    for level in range(kept.shape[0]):
        if _level_holds(A, T, qdd, scale, kept[level], soft[level], weight[level], Cm, dm, x, act):
            held = 0
            for i in range(m):
                if act[i]:
                    active[held] = i
                    held += 1
            info[1] = held
            dx = x - qdd
            for i in range(n):
                acc = 0.0
                for c in range(n):
                    acc += A[i, c] * dx[c]
                out[i] = min(max(tau[i] + acc, bounds[4, i]), bounds[5, i])
            for r in range(6):
                miss[r] = T[r] @ dx
            return level
    return -1


@_jit_cache.lazy_kernel(
    int64(_A2, _A2, _A1, _A1, _A1, float64, float64, _A2, _A1, _A2, _A1, _A2, _A1),
    _OPTS,
    globals(),
    "the check of the obstacles",
    4,
)
def obstacles_hold(links, table, q, qd, qdd, rate, h, scratch, dist, J, bias, C, d):  # pragma: no cover - compiled
    """The obstacles' rows ``C qdd <= d`` (:func:`chasles.control.limits.obstacle_rows`) into ``C``, ``d``; 1 if ``qdd`` keeps them.

    ``table`` from :func:`chasles.algorithms.obstacles.pack_obstacles` (k rows); ``scratch`` (n,
    ``SCRATCH_WIDTH``), ``dist``, ``J`` (k, n), ``bias`` its work arrays. A clearance that is not
    finite makes ``d`` NaN (the step then falls back to the law's acceleration, never a NaN).
    """
    n, rows = q.shape[0], table.shape[0]
    k = h * (1.0 + 0.5 * rate * h)
    for r in range(rows):
        dist[r] = 0.0
        bias[r] = 0.0
        for c in range(n):
            J[r, c] = 0.0
    if _obstacle_kernels.clearance_rows_one(links, table, q, qd, scratch, dist, J, bias):
        for r in range(rows):
            dist[r] = math.nan
    holds = 1
    for r in range(rows):
        rate_r, push = 0.0, 0.0
        for c in range(n):
            rate_r += J[r, c] * qd[c]
            C[r, c] = -J[r, c]
            push -= J[r, c] * qdd[c]
        d[r] = bias[r] + (rate * dist[r] + (1.0 + rate * h) * rate_r) / k
        if not push <= d[r] + 1e-9 * (1.0 + abs(d[r])):
            holds = 0
    return holds
