"""Numba-compiled wrench step of the contact laws: the impedance and hybrid laws' commanded wrench (private).

:class:`chasles.control.ScrewImpedanceController` and
:class:`chasles.control.HybridScrewController` (``method="compiled"``, the
default) call :func:`contact_wrench_one` on every ``torque`` with the path's
pose and twist; their Python ``_command`` stays the reference (the formulas
are in their docstrings and in :mod:`chasles.control.tank`). The packed
``params`` and ``state`` arrays are laid out by the slot names below (pure
Python, read by the control layer without importing numba).

The kernel compiles on its first call (one explicit signature), not when this
module is imported.
"""

from __future__ import annotations

import math

import numpy as np
from numba import boolean, float64, int64, njit

from . import contact_layout as _contact_layout
from . import jit_cache as _jit_cache
from . import layout as _layout
from . import se3_kernels as _se3_kernels
from .contact_layout import (
    DAMPING,
    FORCE,
    HAS_INERTIA,
    HAS_TANK,
    HYBRID,
    INERTIA,
    INTEGRAL_BOUND,
    KF,
    KI,
    OUT_OF_CONTACT,
    SELECT,
    STIFFNESS,
    T_HAS,
    T_PREV,
    TANK_CAPACITY,
    TANK_E,
    TANK_HAS_T,
    TANK_SCALE,
    TANK_T,
    TANK_TAU,
    Z,
)
from .kernels import _OPTS
from .se3_kernels import _log_into


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(_anchor, (_se3_kernels, _contact_layout, _layout))

#: Cold compile time of the kernel on the 2-core development machine, s (benchmarks/RESULTS.md).
CONTACT_SECONDS = 7

_A1 = float64[::1]
_A2 = float64[:, ::1]


@njit(**_OPTS)
def _screw_frame(gd, Ai, inverse):  # pragma: no cover - compiled
    """``Ai = Ad(g_d^-1) = [[R', 0], [-R' [p], R']]`` and ``inverse = g_d^-1`` into the given arrays."""
    for i in range(3):
        for j in range(3):
            Ai[i, j] = Ai[3 + i, 3 + j] = inverse[i, j] = gd[j, i]
    p0, p1, p2 = gd[0, 3], gd[1, 3], gd[2, 3]
    for i in range(3):
        inverse[i, 3] = -(inverse[i, 0] * p0 + inverse[i, 1] * p1 + inverse[i, 2] * p2)
        # -R' [p]: row i of R' times the columns of [p] = [[0, -p2, p1], [p2, 0, -p0], [-p1, p0, 0]]
        Ai[3 + i, 0] = -(inverse[i, 1] * p2 - inverse[i, 2] * p1)
        Ai[3 + i, 1] = -(-inverse[i, 0] * p2 + inverse[i, 2] * p0)
        Ai[3 + i, 2] = -(inverse[i, 0] * p1 - inverse[i, 1] * p0)


@njit(**_OPTS)
def _applied(gd, measured, applied):  # pragma: no cover - compiled
    """``F_app = -Ad(g_d)' w`` into ``applied``, with ``Ad(g_d)' = [[R', -R' [p]], [0, R']]``."""
    p0, p1, p2 = gd[0, 3], gd[1, 3], gd[2, 3]
    m0 = measured[0] - (p1 * measured[5] - p2 * measured[4])
    m1 = measured[1] - (p2 * measured[3] - p0 * measured[5])
    m2 = measured[2] - (p0 * measured[4] - p1 * measured[3])
    for i in range(3):
        applied[i] = -(gd[0, i] * m0 + gd[1, i] * m1 + gd[2, i] * m2)
        applied[3 + i] = -(gd[0, i] * measured[3] + gd[1, i] * measured[4] + gd[2, i] * measured[5])


@njit(**_OPTS)
def _tank_step(params, state, t, dissipated, delivered):  # pragma: no cover - compiled
    """:meth:`chasles.control.EnergyTank.step` on the tank's slots of ``state``: the scale of the non-passive part."""
    dt = 0.0
    if state[TANK_HAS_T] != 0.0 and t > state[TANK_T]:
        dt = t - state[TANK_T]
    if state[TANK_HAS_T] == 0.0 or t > state[TANK_T]:
        state[TANK_T], state[TANK_HAS_T] = t, 1.0
    p_in = max(dissipated, 0.0)
    scale = 1.0
    if delivered > 0.0:
        allowed = p_in + state[TANK_E] / max(params[TANK_TAU], dt)
        scale = min(1.0, allowed / delivered)
    state[TANK_E] = min(max(state[TANK_E] + dt * (p_in - scale * delivered), 0.0), params[TANK_CAPACITY])
    state[TANK_SCALE] = scale
    return scale


@njit(**_OPTS)
def _integrate(params, state, dt, scale, applied, error):  # pragma: no cover - compiled
    """The hybrid law's conditional integration: ``z += dt e`` in ``S`` when in contact and the tank does not
    scale, each ``|z_j|`` clamped to ``integral_limit / ki``."""
    touching = False
    for i in range(6):
        if params[SELECT + i] != 0.0 and abs(applied[i]) >= OUT_OF_CONTACT:
            touching = True
    if not (dt > 0.0 and scale == 1.0 and touching):
        return
    bound = params[INTEGRAL_BOUND]
    for i in range(6):
        if params[SELECT + i] != 0.0:
            z = state[Z + i] + dt * error[i]
            state[Z + i] = min(max(z, -bound), bound) if params[KI] > 0.0 else z


_SIGNATURE = int64(_A2, _A1, _A2, _A1, _A1, boolean, _A2, float64, _A1, _A1, _A1, _A1)


@_jit_cache.lazy_kernel(_SIGNATURE, _OPTS, globals(), "the contact laws' wrench step", CONTACT_SECONDS, group="contact")
def contact_wrench_one(
    gd, Vd, g, V, measured, has_measured, inv_lambda, t, params, state, out, diag
):  # pragma: no cover - compiled
    """The commanded wrench ``out`` (6,) of an impedance or hybrid law at time ``t``, its tank and integral stepped.

    ``gd``, ``Vd``: the path's pose and twist; ``g``, ``V``: the tool's; ``measured`` the external wrench
    (used when ``has_measured``); ``inv_lambda`` ``J A^-1 J'`` (read only with an inertia). ``diag`` (24,)
    receives ``x``, ``u``, ``F_app`` (screw frame, all six rows) and the force error (the rows of ``S``,
    0 elsewhere). Returns 0, 1 for a non-finite wrench, or -1 on a wrong shape.
    """
    if gd.shape[0] != 4 or g.shape[0] != 4 or Vd.shape[0] != 6 or V.shape[0] != 6 or measured.shape[0] != 6:
        return -1
    if out.shape[0] != 6 or diag.shape[0] != 24 or inv_lambda.shape[0] != 6:
        return -1
    Ai = np.zeros((6, 6))
    inverse = np.eye(4)
    _screw_frame(gd, Ai, inverse)
    x = np.empty(6)
    _log_into(g @ inverse, x)  # x = log(g g_d^-1), u = V - V_d
    u = V - Vd
    ub = Ai @ u
    K = params[STIFFNESS : STIFFNESS + 36].reshape(6, 6)
    D = params[DAMPING : DAMPING + 36].reshape(6, 6)
    w_pd = Ai.T @ (-(K @ (Ai @ x)) - D @ ub)
    w_np = np.zeros(6)
    applied = np.zeros(6)
    error = np.zeros(6)
    hybrid = params[HYBRID] != 0.0
    dt = 0.0
    if hybrid:
        if has_measured:
            _applied(gd, measured, applied)
        if state[T_HAS] != 0.0 and t > state[T_PREV]:
            dt = t - state[T_PREV]
        if state[T_HAS] == 0.0 or t > state[T_PREV]:
            state[T_PREV], state[T_HAS] = t, 1.0
        F_np = np.zeros(6)
        for i in range(6):
            if params[SELECT + i] != 0.0:
                error[i] = params[FORCE + i] - applied[i]
                F_np[i] = params[FORCE + i] + params[KF] * error[i] + params[KI] * state[Z + i]
        w_np = Ai.T @ F_np
    elif params[HAS_INERTIA] != 0.0:
        M_s = Ai.T @ params[INERTIA : INERTIA + 36].reshape(6, 6) @ Ai
        w_ext = measured.copy() if has_measured else np.zeros(6)
        w_np = np.linalg.solve(inv_lambda, np.linalg.solve(M_s, w_pd + w_ext)) - w_ext - w_pd
    scale = 1.0
    if params[HAS_TANK] != 0.0:
        scale = _tank_step(params, state, t, ub @ (D @ ub), w_np @ V)
    if hybrid:
        _integrate(params, state, dt, scale, applied, error)
    for i in range(6):
        out[i] = w_pd[i] + scale * w_np[i]
        diag[i], diag[6 + i], diag[12 + i], diag[18 + i] = x[i], u[i], applied[i], error[i]
    if not math.isfinite(out[0] + out[1] + out[2] + out[3] + out[4] + out[5]):
        return 1
    return 0
