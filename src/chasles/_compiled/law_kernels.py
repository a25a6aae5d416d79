"""Numba-compiled control step of a twist law: kinematics, the law's ``dV*/dt``, the solve and Newton-Euler.

Private: :class:`chasles.control.base.TwistLaw` packs a law into a flat
``law`` array once (the layout below) and calls :func:`law_step_one` on every
``torque``; :func:`chasles.simulate_batch` (:mod:`chasles.batch`) calls the core :func:`law_step` in
its compiled closed loop. The steps after ``dV*/dt`` are the cores of
:mod:`chasles._kernels` (``_square_step`` for six joints and the full task,
``_task_step`` otherwise), so the numbers are those of
:func:`chasles.fast.twist_control_torque` and
:func:`chasles.fast.twist_control_task_torque`.

The commanded rate, by ``law[KIND]``:

- ``AFFINE``: ``dV* = r0 + t r1 - gain V`` (geodesic, stabilised and
  accelerating laws; a law whose rate Python evaluates writes ``r0`` each
  call with ``r1 = gain = 0``);
- ``SCREW_PATH``: screw tracking of ``g_d(t) = exp(sigma(t) s) g_d(0)``, the
  timing ``sigma`` by code (:data:`TIMING_CODES`), then
  ``dV* = dV_d + kv (V_d - V) + kp e + ki z``, ``e = log(g_d g^-1)`` (written
  back to ``law[ERROR]``); with ``law[KI] > 0`` the integral law's ``z`` is
  first advanced by ``(t - t_prev) e_prev`` (explicit Euler, as
  :class:`~chasles.control.IntegralScrewTrackingController`), clamped to
  ``law[Z_BOUND]`` and frozen after a step whose torque exceeded the limits;
- ``REFERENCE``: the same law with ``g_d``, ``V_d``, ``dV_d`` written into
  ``law`` by Python before the call (paths without a compiled form).

``V = J(q) qd`` and ``g`` are the model's, computed here. Below
``law[THRESHOLD]`` the step either returns :data:`SINGULAR` (``sigma_min`` in
``diag[D_LAST]``, nothing counted) or re-solves by damped least squares with
damping ``law[DAMPING] sqrt(1 - (sigma / threshold)^2)``. ``diag`` counts the
steps: ``(steps, sigma_min, lowest sigma_min, damped steps, last sigma)``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import float64, int64, njit

from . import jit_cache as _jit_cache
from . import kernels as _kernels
from . import se3_kernels as _se3_kernels
from .kernels import _OPTS, _all_finite, _kinematics, _square_step, _task_step, new_work
from .se3_kernels import _exp_into, _log_into


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(_anchor, (_kernels, _se3_kernels))

# ------------------------------------------------------------- law layout
KIND = 0
GRAVITY = 1  # 1:4, m/s^2
FRICTION = 4  # 1.0: cancel the model's friction
THRESHOLD = 5
DAMPING = 6
DAMPED_MODE = 7  # 1.0: damped least squares below the threshold; 0.0: return SINGULAR
SQUARE = 8  # 1.0: six joints and the full task (the six-joint step)
TOOL_FRAME = 9  # reduced task: rows of the tool-frame twist
WEIGHTED = 10  # inertia-weighted generalised inverse
N_ROWS = 11
ROWS = 12  # 12:18, indices of the controlled rows
NULL = 18  # NULL_NONE, NULL_POSTURE or NULL_GIVEN
POSTURE_KP = 19
POSTURE_KD = 20
REST_SET = 21  # 1.0 once q_rest holds the posture (else taken from the first q)
R0 = 24  # AFFINE: 24:30
R1 = 30  # AFFINE: 30:36
GAIN = 36  # AFFINE
KP = 24  # SCREW_PATH and REFERENCE
KV = 25
TIMING = 26  # SCREW_PATH: code of TIMING_CODES
DURATION = 27
ACCELERATION = 28
SCREW = 29  # 29:35
START = 35  # 35:47, g_d(0) rows 0..2 of the 4x4, row-major
GD = 47  # 47:59, g_d(t) (written by the step for SCREW_PATH)
VD = 59  # 59:65
DVD = 65  # 65:71
ERROR = 71  # 71:77, log(g_d g^-1) of the last step (written by the step)
INTEGRAL = 77  # 77:83, z of the integral law (its rate gains ki z)
KI = 83  # integral gain, 1/s^3; 0: no integral action
Z_BOUND = 84  # 84:90, integral_limit / ki: the anti-windup clamp of z
T_PREV = 90  # time of the previous step (integral law)
HAS_PREV = 91  # 1.0 once a step was taken since the last reset
FROZEN = 92  # 1.0: the previous torque exceeded the torque limits (conditional integration)
WINDUP = 93  # steps on which the integral was frozen or clamped
LIMIT_TORQUE = 94  # 1.0: freeze the integral when |tau_i| > the limits at JOINTS+2n..
JOINTS = 96  # q_rest at JOINTS:JOINTS+n, given qdd0 at JOINTS+n:JOINTS+2n, torque limits at JOINTS+2n:JOINTS+3n

AFFINE, SCREW_PATH, REFERENCE = 0, 1, 2
NULL_NONE, NULL_POSTURE, NULL_GIVEN = 0, 1, 2
#: Codes of :attr:`chasles.paths.ScrewPath.timing`.
TIMING_CODES = {"constant": 0, "accelerating": 1, "quintic": 2, "cubic": 3, "trapezoid": 4}

D_STEPS, D_SIGMA, D_LOWEST, D_DAMPED, D_LAST = 0, 1, 2, 3, 4
DIAG_WIDTH = 5
#: Returned (and nothing counted) below the threshold when the law raises there.
SINGULAR = 300
#: Returned by the integral law for a ``t`` before the previous step's.
NOT_MONOTONIC = 301
# Cold compile of law_step_one on the 2-core development machine, s (benchmarks/RESULTS.md).
LAW_SECONDS = 8


def law_width(n: int) -> int:
    """Length of the ``law`` array of an ``n``-joint model."""
    return JOINTS + 3 * n


@njit(**_OPTS)
def _progress(code, T, a, t):
    """``(sigma, dsigma/dt, d2sigma/dt2)`` of :meth:`chasles.paths.ScrewPath.progress`."""
    if code == 0:
        return t, 1.0, 0.0
    if code == 1:
        return 0.5 * a * t * t, a * t, a
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= T:
        return 1.0, 0.0, 0.0
    x = t / T
    if code == 2:
        return (
            10 * x**3 - 15 * x**4 + 6 * x**5,
            (30 * x**2 - 60 * x**3 + 30 * x**4) / T,
            (60 * x - 180 * x**2 + 120 * x**3) / T**2,
        )
    if code == 3:
        return 3 * x**2 - 2 * x**3, (6 * x - 6 * x**2) / T, (6 - 12 * x) / T**2
    vmax = 4.0 / (3.0 * T)
    acc = vmax / (0.25 * T)
    if x < 0.25:
        return 0.5 * acc * t * t, acc * t, acc
    if x <= 0.75:
        ta = 0.25 * T
        return 0.5 * acc * ta * ta + vmax * (t - ta), vmax, 0.0
    r = T - t
    return 1.0 - 0.5 * acc * r * r, acc * r, -acc


@njit(**_OPTS)
def _desired_pose(law, t, scratch):
    """``g_d(t)``, ``V_d``, ``dV_d`` of a SCREW_PATH law into ``law[GD]``, ``law[VD]``, ``law[DVD]``."""
    sig, ds, dds = _progress(int(law[TIMING]), law[DURATION], law[ACCELERATION], t)
    s = scratch[0]
    for c in range(6):
        sc = law[SCREW + c]
        s[c] = sig * sc
        law[VD + c] = ds * sc
        law[DVD + c] = dds * sc
    E = scratch[1:4, 0:4]
    _exp_into(s, E)
    # g_d = exp(sigma s) g_d(0)
    for r in range(3):
        for c in range(4):
            x = E[r, 0] * law[START + c] + E[r, 1] * law[START + 4 + c] + E[r, 2] * law[START + 8 + c]
            if c == 3:
                x += E[r, 3]
            law[GD + 4 * r + c] = x


@njit(**_OPTS)
def _tracking_rate(law, links, home, pose, V, scratch, rate):
    """``dV_d + kv (V_d - V) + kp e + ki z``, ``e = log(g_d g^-1)``, ``g = pose home``; ``e`` into ``law[ERROR]``."""
    # g = pose home (3 x 4)
    g = scratch[4:7, 0:4]
    for r in range(3):
        for c in range(4):
            x = pose[r, 0] * home[0, c] + pose[r, 1] * home[1, c] + pose[r, 2] * home[2, c]
            if c == 3:
                x += pose[r, 3]
            g[r, c] = x
    # E = g_d g^-1: R_E = R_d R', p_E = p_d - R_E p
    E = scratch[1:4, 0:4]
    for r in range(3):
        for c in range(3):
            E[r, c] = law[GD + 4 * r] * g[c, 0] + law[GD + 4 * r + 1] * g[c, 1] + law[GD + 4 * r + 2] * g[c, 2]
    for r in range(3):
        E[r, 3] = law[GD + 4 * r + 3] - (E[r, 0] * g[0, 3] + E[r, 1] * g[1, 3] + E[r, 2] * g[2, 3])
    e = scratch[0]
    _log_into(E, e)
    kp, kv, ki = law[KP], law[KV], law[KI]
    for c in range(6):
        law[ERROR + c] = e[c]
        rate[c] = law[DVD + c] + kv * (law[VD + c] - V[c]) + kp * e[c] + ki * law[INTEGRAL + c]


@njit(**_OPTS)
def _advance_integral(law, t):
    """``z += (t - t_prev) e_prev``, clamped (anti-windup), unless frozen; False if ``t < t_prev``."""
    if law[HAS_PREV] == 0.0:
        return True
    dt = t - law[T_PREV]
    if dt < 0.0:
        return False
    if law[FROZEN] != 0.0:
        return True
    clamped = False
    for c in range(6):
        z = law[INTEGRAL + c] + dt * law[ERROR + c]
        bound = law[Z_BOUND + c]
        if z > bound:
            z = bound
            clamped = True
        elif z < -bound:
            z = -bound
            clamped = True
        law[INTEGRAL + c] = z
    if clamped:
        law[WINDUP] += 1.0
    return True


@njit(**_OPTS)
def law_step(links, home, law, t, q, qd, work, square, vecs, pose, svd, scratch, tau, diag):
    """One control step of the law packed in ``law``: ``tau`` (n,); returns 0 or :data:`SINGULAR`.

    ``work``, ``square``, ``vecs`` from :func:`chasles._kernels.new_work`,
    ``pose`` (3, 4), ``svd`` (15, 6) and ``scratch`` (from
    :func:`new_law_scratch`) are overwritten; ``law`` too where it keeps
    state (``g_d`` of a SCREW_PATH law, a rest posture taken from the first
    ``q``). Inputs are not checked here.
    """
    n = links.shape[0]
    _kinematics(links, q, work, True, pose)
    V = scratch[7]
    for c in range(6):
        x = 0.0
        for i in range(n):
            x += work[i, c] * qd[i]
        V[c] = x
    rate = scratch[8]
    kind = int(law[KIND])
    if kind == AFFINE:
        gain = law[GAIN]
        for c in range(6):
            rate[c] = law[R0 + c] + t * law[R1 + c] - gain * V[c]
    else:
        if law[KI] > 0.0 and not _advance_integral(law, t):
            return NOT_MONOTONIC
        if kind == SCREW_PATH:
            _desired_pose(law, t, scratch)
        _tracking_rate(law, links, home, pose, V, scratch, rate)
    gravity = law[GRAVITY : GRAVITY + 3]
    friction = law[FRICTION] != 0.0
    square_case = law[SQUARE] != 0.0
    qdd0 = scratch[9, :n]
    rows = scratch[10 : 10 + int(law[N_ROWS]), 0:6]
    if not square_case:
        null = int(law[NULL])
        if null == NULL_POSTURE:
            if law[REST_SET] == 0.0:
                for i in range(n):
                    law[JOINTS + i] = q[i]
                law[REST_SET] = 1.0
            kp, kd = law[POSTURE_KP], law[POSTURE_KD]
            for i in range(n):
                qdd0[i] = kp * (law[JOINTS + i] - q[i]) - kd * qd[i]
        elif null == NULL_GIVEN:
            for i in range(n):
                qdd0[i] = law[JOINTS + n + i]
        else:
            for i in range(n):
                qdd0[i] = 0.0
        for r in range(rows.shape[0]):
            for c in range(6):
                rows[r, c] = 0.0
            rows[r, int(law[ROWS + r])] = 1.0
    tool_frame = law[TOOL_FRAME] != 0.0
    weighted = law[WEIGHTED] != 0.0
    if square_case:
        sigma = _square_step(links, qd, rate, 0.0, gravity, friction, 0.0, work, vecs, svd, tau)
    else:
        sigma = _task_step(
            links, home, qd, rate, 0.0, gravity, friction, 0.0, rows, tool_frame, weighted, qdd0,
            work, square, vecs, pose, scratch[16:], tau,
        )  # fmt: skip
    threshold = law[THRESHOLD]
    damped = sigma < threshold
    if damped:
        if law[DAMPED_MODE] == 0.0:
            diag[D_LAST] = sigma
            return SINGULAR
        lam = law[DAMPING] * math.sqrt(1.0 - (sigma / threshold) ** 2)
        if square_case:
            _square_step(links, qd, rate, 0.0, gravity, friction, lam, work, vecs, svd, tau)
        else:
            _task_step(
                links, home, qd, rate, 0.0, gravity, friction, lam, rows, tool_frame, weighted, qdd0,
                work, square, vecs, pose, scratch[16:], tau,
            )  # fmt: skip
    if law[KI] > 0.0:
        law[T_PREV] = t
        law[HAS_PREV] = 1.0
        frozen = False
        if law[LIMIT_TORQUE] != 0.0:
            for i in range(n):
                if abs(tau[i]) > law[JOINTS + 2 * n + i]:
                    frozen = True
        law[FROZEN] = 1.0 if frozen else 0.0
        if frozen:
            law[WINDUP] += 1.0
    diag[D_STEPS] += 1.0
    diag[D_SIGMA] = sigma
    diag[D_LAST] = sigma
    if sigma < diag[D_LOWEST]:
        diag[D_LOWEST] = sigma
    if damped:
        diag[D_DAMPED] += 1.0
    return 0


@njit(**_OPTS)
def new_law_scratch(n):
    """Scratch of :func:`law_step`: ``(55 + n, max(n, 6))``.

    Rows 10..15 hold the task rows, rows 16.. the scratch of
    :func:`chasles._kernels.new_task_scratch`.
    """
    return np.zeros((55 + n, max(n, 6)))


_A1 = float64[::1]
_A2 = float64[:, ::1]

# law_step_one compiles (or loads from the disk cache) as this module is imported: say so when the cache is cold.
_jit_cache.announce_if_cold(_progress.py_func, "the control step of the twist laws", LAW_SECONDS, whole_module=True)


@njit(int64(_A2, _A2, _A1, float64, _A1, _A1, _A1, _A1), **_OPTS)
def law_step_one(links, home, law, t, q, qd, tau, diag):  # pragma: no cover - compiled
    """:func:`law_step` on one state with fresh scratch; 0, :data:`SINGULAR`, the 1-based
    position of a non-finite ``q`` (1) or ``qd`` (2), or -1 on a wrong shape or a non-finite ``t``."""
    n = links.shape[0]
    if (
        q.shape[0] != n
        or qd.shape[0] != n
        or tau.shape[0] != n
        or law.shape[0] < JOINTS + 3 * n
        or diag.shape[0] < DIAG_WIDTH
        or home.shape[0] != 4
        or home.shape[1] != 4
        or not math.isfinite(t)
    ):
        return -1
    if not _all_finite(q):
        return 1
    if not _all_finite(qd):
        return 2
    work, square, vecs = new_work(n)
    pose = np.empty((3, 4))
    svd = np.empty((15, 6))
    scratch = new_law_scratch(n)
    return law_step(links, home, law, t, q, qd, work, square, vecs, pose, svd, scratch, tau, diag)
