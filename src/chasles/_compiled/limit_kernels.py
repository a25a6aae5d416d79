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
from . import program_kernels as _program_kernels
from . import program_layout as _program_layout
from . import se3_kernels as _se3_kernels
from . import timing as _timing
from .kernels import _OPTS, SVD_ROWS, V_QDD, _all_finite, _at, new_work
from .law_layout import LAW_WIDTH, OVERFLOW


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(
    _anchor,
    (_law_kernels, _kernels, _se3_kernels, _law_layout, _layout, _timing, _program_kernels, _program_layout),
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


@njit(**_OPTS)
def _solve_dense(K, rhs, out):
    """``out = K^-1 rhs`` by Gaussian elimination with partial pivoting; False for a (near-)singular ``K``."""
    m = K.shape[0]
    scale = 0.0
    for r in range(m):
        for c in range(m):
            scale = max(scale, abs(K[r, c]))
    for c in range(m):
        p = c
        for r in range(c + 1, m):
            if abs(K[r, c]) > abs(K[p, c]):
                p = r
        if not abs(K[p, c]) > 1e-13 * scale:
            return False
        if p != c:
            for j in range(m):
                K[c, j], K[p, j] = K[p, j], K[c, j]
            rhs[c], rhs[p] = rhs[p], rhs[c]
        for r in range(c + 1, m):
            g = K[r, c] / K[c, c]
            if g != 0.0:
                for j in range(c, m):
                    K[r, j] -= g * K[c, j]
                rhs[r] -= g * rhs[c]
    for r in range(m - 1, -1, -1):
        s = rhs[r]
        for j in range(r + 1, m):
            s -= K[r, j] * out[j]
        out[r] = s / K[r, r]
    return True


@_jit_cache.lazy_kernel(
    int64(_A2, _A1, _A2, _A1, _A2, _A1, float64, _A1, int64[::1]),
    _OPTS,
    globals(),
    "the quadratic program of the limits",
    3,
)
def qp_solve(H, f, E, e, C, d, tol, x, active):  # pragma: no cover - compiled
    """``min 1/2 x' H x + f' x`` s.t. ``E x = e``, ``C x <= d`` (:func:`chasles.algorithms.qp.solve_qp`).

    Writes the minimiser into ``x`` (n,) and 1 into ``active`` (m,) for the rows held as equalities;
    returns 1 (feasible), 0 (no feasible point found: the working set could not hold) .
    """
    n, k, m = H.shape[0], E.shape[0], C.shape[0]
    work = np.empty(m + 1, np.int64)
    nw = 0
    sol = np.empty(n + k + m + 1)
    for _ in range(QP_ITERATIONS):
        size = n + k + nw
        K = np.zeros((size, size))
        rhs = np.zeros(size)
        for r in range(n):
            rhs[r] = -f[r]
            for c in range(n):
                K[r, c] = H[r, c]
        for j in range(k + nw):
            row = E[j] if j < k else C[work[j - k]]
            rhs[n + j] = e[j] if j < k else d[work[j - k]]
            for c in range(n):
                K[n + j, c] = row[c]
                K[c, n + j] = row[c]
        if not _solve_dense(K, rhs, sol[:size]):
            break
        for r in range(n):
            x[r] = sol[r]
        worst, low, top = -1, 0.0, 0.0
        for j in range(nw):
            mu = sol[n + k + j]
            top = max(top, abs(mu))
            if mu < low:
                worst, low = j, mu
        if worst >= 0 and low < -1e-10 * (1.0 + top):
            for j in range(worst, nw - 1):
                work[j] = work[j + 1]
            nw -= 1
            continue
        best, excess = -1, 0.0
        for i in range(m):
            held = False
            for j in range(nw):
                if work[j] == i:
                    held = True
            if held:
                continue
            s = -d[i] - tol * (1.0 + abs(d[i]))
            for c in range(n):
                s += C[i, c] * x[c]
            if s > excess:
                best, excess = i, s
        if best < 0:
            for i in range(m):
                active[i] = 0
            for j in range(nw):
                active[work[j]] = 1
            return 1
        work[nw] = best
        nw += 1
    for i in range(m):
        active[i] = 0
    for j in range(nw):
        active[work[j]] = 1
    return 0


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
