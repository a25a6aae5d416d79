"""Numba-compiled control step of a twist law that also returns its joint acceleration (private).

The limits of a law (:class:`chasles.control.Limits`) choose a joint acceleration close to the law's own
``qdd*``; :func:`law_step_qdd` is :func:`chasles._compiled.law_kernels.law_step_one` that writes
``qdd*`` too, so that the unconstrained torque and acceleration come from one compiled call (the
numbers of the unconstrained law, unchanged).
"""

from __future__ import annotations

import math

import numpy as np
from numba import float64, int64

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
