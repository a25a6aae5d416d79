"""Numba-compiled control step of a twist law: kinematics, the law's ``dV*/dt``, the solve and Newton-Euler.

Private: :class:`chasles.control.base.TwistLaw` packs a law into a flat
``law`` array once (declared in :mod:`chasles._compiled.law_layout`) and calls :func:`law_step_one` on every
``torque``; :func:`chasles.simulate_batch` (:mod:`chasles.batch`) calls the core :func:`law_step` in
its compiled closed loop. The steps after ``dV*/dt`` are the cores of
:mod:`chasles._kernels` (``_square_step`` for six joints and the full task,
``_task_step`` otherwise), so the numbers are those of
:func:`chasles.fast.twist_control_torque` and
:func:`chasles.fast.twist_control_task_torque`.

The commanded rate, by ``law[KIND]``:

- ``AFFINE``: ``dV* = r0 + t r1 - gain V + [b0 + t b1, V]`` (geodesic,
  stabilised and accelerating laws; the bracket only for a reduced task; a
  law whose rate Python evaluates writes ``r0`` each call with
  ``r1 = gain = b0 = b1 = 0``);
- ``SCREW_PATH``: screw tracking of ``g_d(t) = exp(sigma(t) s) g_d(0)``, the
  timing ``sigma`` by code (:data:`TIMING_CODES`), then
  ``dV* = dV_d + kv (V_d - V) + kp e + ki z``, ``e = log(g_d g^-1)`` (written
  back to ``law[ERROR]``); with ``law[KI] > 0`` the integral law's ``z`` is
  first advanced by ``(t - t_prev) e_prev`` (explicit Euler, as
  :class:`~chasles.control.IntegralScrewTrackingController`), clamped to
  ``law[Z_BOUND]`` and frozen after a step whose torque exceeded the limits;
- ``PROGRAM``: the same law along a program (:class:`~chasles.paths.SequencePath`) packed after the
  law's own slots, evaluated by :func:`chasles._compiled.program_kernels.desired_program`;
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
from numba import float64, int64, njit, types

from .. import caps as _caps
from . import jit_cache as _jit_cache
from . import kernels as _kernels
from . import law_layout as _law_layout
from . import layout as _layout
from . import program_kernels as _program_kernels
from . import program_layout as _program_layout
from . import se3_kernels as _se3_kernels
from . import timing as _timing
from .kernels import (
    _OPTS,
    L_ARM,
    L_COUL,
    L_CVEL,
    L_VISC,
    SVD_ROWS,
    V_QDD,
    W_COMP,
    _all_finite,
    _at,
    _compose34,
    _composite_inertias,
    _inertia_times,
    _kinematics,
    _sign,
    _square_step,
    _task_step,
    new_work,
)

# The law's slots are declared in chasles._compiled.law_layout (pure Python); every name there is also an
# attribute of this module, as chasles.control packs through them.
from .law_layout import *  # noqa: F403
from .law_layout import (
    ACCELERATION,
    AFFINE,
    B0,
    B1,
    D_DAMPED,
    D_LAST,
    D_LOWEST,
    D_SIGMA,
    D_STEPS,
    DAMPED_MODE,
    DAMPING,
    DIAG_WIDTH,
    DURATION,
    DVD,
    ERROR,
    FRICTION,
    FROZEN,
    GAIN,
    GD,
    GRAVITY,
    HAS_PREV,
    HOLD_PERIOD,
    HOLD_SET,
    HOLD_T,
    INTEGRAL,
    JOINTS,
    KI,
    KIND,
    KP,
    KV,
    LAW_WIDTH,
    LIMIT_TORQUE,
    N_ROWS,
    NOT_MONOTONIC,
    NULL,
    NULL_GIVEN,
    NULL_POSTURE,
    OVERFLOW,
    POSTURE_KD,
    POSTURE_KP,
    PROGRAM,
    QDD0,
    R0,
    R1,
    REST_SET,
    ROWS,
    SCREW,
    SCREW_PATH,
    SINGULAR,
    SQUARE,
    START,
    T_PREV,
    THRESHOLD,
    TIMING,
    TOOL_FRAME,
    TORQUE_LIMITS,
    VD,
    WEIGHTED,
    WINDUP,
    Z_BOUND,
)
from .layout import Layout
from .se3_kernels import _exp_into, _log_into


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(
    _anchor, (_kernels, _se3_kernels, _law_layout, _layout, _timing, _program_kernels, _program_layout)
)

# ------------------------------------------------------------- law layout

# rows of the step's scratch (:func:`new_law_scratch`, shape (SCRATCH_ROWS, max(n, 6)))
SCRATCH = Layout("law scratch rows")
LS_S = SCRATCH.field("LS_S")  # sigma s (the path's exponent), then e = log(g_d g^-1)
LS_E = SCRATCH.field("LS_E", 3)  # exp(sigma s), then g_d g^-1 (3 x 4)
LS_G = SCRATCH.field("LS_G", 3)  # g = pose home (3 x 4)
LS_V = SCRATCH.field("LS_V")  # V = J qd
LS_RATE = SCRATCH.field("LS_RATE")  # dV*/dt
LS_QDD0 = SCRATCH.field("LS_QDD0")  # the null-space acceleration
LS_ROWS = SCRATCH.field("LS_ROWS", 6)  # the task rows
LS_PROG = SCRATCH.field("LS_PROG", _program_kernels.SCRATCH_ROWS)  # a program's evaluation
LS_TASK = SCRATCH.field("LS_TASK", _kernels.TASK_ROWS[0], n=_kernels.TASK_ROWS[1])  # chasles._kernels' task scratch
SCRATCH_ROWS = SCRATCH.close()
SCRATCH.check(globals())

# Cold compile of law_step_one with the cores it calls, on the 2-core development machine, s (benchmarks/RESULTS.md:
# 16 CPU s at load 10, about 0.7 of that quiet).
LAW_SECONDS = 11


_progress = njit(**_OPTS)(_timing.progress)


@_jit_cache.one_signature(types.void(float64[::1], float64, float64[:, :]), _OPTS)
def _desired_pose(law, t, scratch):
    """``g_d(t)``, ``V_d``, ``dV_d`` of a SCREW_PATH law into ``law[GD]``, ``law[VD]``, ``law[DVD]``."""
    sig, ds, dds = _progress(int(law[TIMING]), law[DURATION], law[ACCELERATION], t)
    s = scratch[LS_S]
    for c in range(6):
        sc = law[SCREW + c]
        s[c] = sig * sc
        law[VD + c] = ds * sc
        law[DVD + c] = dds * sc
    E = scratch[LS_E : LS_E + 3, 0:4]
    _exp_into(s, E)
    # g_d = exp(sigma s) g_d(0)
    for r in range(3):
        for c in range(4):
            x = E[r, 0] * law[START + c] + E[r, 1] * law[START + 4 + c] + E[r, 2] * law[START + 8 + c]
            if c == 3:
                x += E[r, 3]
            law[GD + 4 * r + c] = x


@njit(inline="always", **_OPTS)
def _pose_error(law, g, E):
    """``E = g_d g^-1`` (3 x 4; ``R_E = R_d R'``, ``p_E = p_d - R_E p``), ``g_d`` the law's ``GD`` slots."""
    for r in range(3):
        for c in range(3):
            E[r, c] = law[GD + 4 * r] * g[c, 0] + law[GD + 4 * r + 1] * g[c, 1] + law[GD + 4 * r + 2] * g[c, 2]
    for r in range(3):
        E[r, 3] = law[GD + 4 * r + 3] - (E[r, 0] * g[0, 3] + E[r, 1] * g[1, 3] + E[r, 2] * g[2, 3])


@njit(**_OPTS)
def _tracking_rate(law, links, home, pose, V, scratch, rate):
    """``dV_d + kv (V_d - V) + kp e + ki z``, ``e = log(g_d g^-1)``, ``g = pose home``; ``e`` into ``law[ERROR]``."""
    # g = pose home (3 x 4)
    g = scratch[LS_G : LS_G + 3, 0:4]
    _compose34(pose, home, g)
    # E = g_d g^-1: R_E = R_d R', p_E = p_d - R_E p
    E = scratch[LS_E : LS_E + 3, 0:4]
    _pose_error(law, g, E)
    e = scratch[LS_S]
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


@njit(inline="always", **_OPTS)  # one call site: no level of its own to compile
def law_step(links, home, law, t, q, qd, work, square, vecs, pose, svd, scratch, tau, diag):
    """One control step of the law packed in ``law``: ``tau`` (n,); returns 0 or :data:`SINGULAR`.

    ``work``, ``square``, ``vecs`` from :func:`chasles._kernels.new_work`,
    ``pose`` (3, 4), ``svd`` (SVD_ROWS, 6) and ``scratch`` (from
    :func:`new_law_scratch`) are overwritten; ``law`` too where it keeps
    state (``g_d`` of a SCREW_PATH law, a rest posture taken from the first
    ``q``). Inputs are not checked here.
    """
    return _law_step(links, home, law, t, q, qd, work, square, vecs, pose, svd, scratch, tau, diag, False)


@njit(inline="always", **_OPTS)
def _solve_step(square_only, square_case, links, home, qd, rate, gravity, friction, lam, rows, tool_frame, weighted,
                qdd0, work, square, vecs, pose, svd, task, tau):  # fmt: skip
    """The solve and Newton-Euler after ``dV*/dt``: ``_square_step`` for six joints and the full task, else
    ``_task_step``; ``sigma_min``. With the constant ``square_only`` the branch to ``_task_step`` is pruned
    before typing (numba's dead-branch pruning after inlining), so the step does not compile it."""
    if square_only:
        return _square_step(links, qd, rate, 0.0, gravity, friction, lam, work, vecs, svd, tau)
    if square_case:
        return _square_step(links, qd, rate, 0.0, gravity, friction, lam, work, vecs, svd, tau)
    return _task_step(
        links, home, qd, rate, 0.0, gravity, friction, lam, rows, tool_frame, weighted, qdd0,
        work, square, vecs, pose, task, tau,
    )  # fmt: skip


@njit(inline="always", **_OPTS)
def _law_step(links, home, law, t, q, qd, work, square, vecs, pose, svd, scratch, tau, diag, square_only):
    """:func:`law_step`; with the constant ``square_only`` True, for six joints and the full task only."""
    n = links.shape[0]
    _kinematics(links, q, work, True, pose)
    rate = scratch[LS_RATE]
    if not _commanded_rate(law, t, links, home, qd, work, pose, scratch, rate, square_only):
        return NOT_MONOTONIC
    gravity = law[GRAVITY : GRAVITY + 3]
    held = law[FRICTION] != 0.0  # the friction is added after the step, for the period the torque is held
    friction = False
    square_case = law[SQUARE] != 0.0
    qdd0 = scratch[LS_QDD0, :n]
    rows = scratch[LS_ROWS : LS_ROWS + int(law[N_ROWS]), 0:6]
    if not square_only:
        if not square_case:
            _null_and_rows(law, q, qd, qdd0, rows)
    tool_frame = law[TOOL_FRAME] != 0.0
    weighted = law[WEIGHTED] != 0.0
    task = scratch[LS_TASK:]
    sigma = _solve_step(
        square_only, square_case, links, home, qd, rate, gravity, friction, 0.0, rows, tool_frame, weighted,
        qdd0, work, square, vecs, pose, svd, task, tau,
    )  # fmt: skip
    threshold = law[THRESHOLD]
    damped = sigma < threshold
    if damped:
        if law[DAMPED_MODE] == 0.0:
            diag[D_LAST] = sigma
            return SINGULAR
        lam = law[DAMPING] * math.sqrt(1.0 - (sigma / threshold) ** 2)
        _solve_step(
            square_only, square_case, links, home, qd, rate, gravity, friction, lam, rows, tool_frame, weighted,
            qdd0, work, square, vecs, pose, svd, task, tau,
        )  # fmt: skip
    if held:
        _held_friction(links, law, t, qd, vecs[V_QDD], work, tau)
    if law[KI] > 0.0:
        _integral_after_step(law, t, tau)
    _count_step(diag, sigma)
    if damped:
        diag[D_DAMPED] += 1.0
    return 0


@njit(inline="always", **_OPTS)
def _commanded_rate(law, t, links, home, qd, work, pose, scratch, rate, square_only):
    """The law's ``dV*/dt`` into ``rate`` (after the kinematics); False if ``t`` is before the previous step's.
    With the constant ``square_only`` True the program branch is pruned (the square step refuses a program)."""
    n = links.shape[0]
    V = scratch[LS_V]
    for c in range(6):
        x = 0.0
        for i in range(n):
            x += work[i, c] * qd[i]
        V[c] = x
    kind = int(law[KIND])
    if kind == AFFINE:
        gain = law[GAIN]
        for c in range(6):
            rate[c] = law[R0 + c] + t * law[R1 + c] - gain * V[c]
        # [b, V] = (wb x w, wb x v + vb x w); b = 0 unless the task is reduced
        b = scratch[LS_S]  # free in an affine step
        for c in range(6):
            b[c] = law[B0 + c] + t * law[B1 + c]
        rate[0] += b[1] * V[2] - b[2] * V[1]
        rate[1] += b[2] * V[0] - b[0] * V[2]
        rate[2] += b[0] * V[1] - b[1] * V[0]
        rate[3] += b[1] * V[5] - b[2] * V[4] + b[4] * V[2] - b[5] * V[1]
        rate[4] += b[2] * V[3] - b[0] * V[5] + b[5] * V[0] - b[3] * V[2]
        rate[5] += b[0] * V[4] - b[1] * V[3] + b[3] * V[1] - b[4] * V[0]
        return True
    if law[KI] > 0.0 and not _advance_integral(law, t):
        return False
    if kind == SCREW_PATH:
        _desired_pose(law, t, scratch)
    elif kind == PROGRAM:
        if square_only:
            pass  # refused by law_step_square_one: pruned, so that it does not compile the programs' kernels
        else:
            P = scratch[LS_PROG : LS_PROG + _program_kernels.SCRATCH_ROWS]
            _program_kernels.desired_program(law, _at(LAW_WIDTH, n), t, P, GD, VD, DVD)
    _tracking_rate(law, links, home, pose, V, scratch, rate)
    return True


@njit(inline="always", **_OPTS)
def _null_and_rows(law, q, qd, qdd0, rows):
    """The null-space acceleration ``qdd0`` and the task ``rows`` (rows of the identity) of a reduced task."""
    n = q.shape[0]
    null = int(law[NULL])
    given = _at(QDD0, n)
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
            qdd0[i] = law[given + i]
    else:
        for i in range(n):
            qdd0[i] = 0.0
    for r in range(rows.shape[0]):
        for c in range(6):
            rows[r, c] = 0.0
        rows[r, int(law[ROWS + r])] = 1.0


#: Relative match of two consecutive call intervals that marks a sampled loop (the held compensation's ``h``).
HOLD_MATCH = 1e-3


@njit(**_OPTS)
def _held_friction(links, law, t, qd, qdd, work, tau):
    """Add ``f(v) - m qdd (1 - psi(c h / m))`` per joint to ``tau``, ``v = qd + h qdd``, ``m = A_ii``.

    The compiled form of :func:`chasles.dynamics.held_friction_torque`; ``h``
    is the time since the previous step once it equals the interval before
    (to :data:`HOLD_MATCH`: a sampled loop), else 0 (the first two steps, or
    a law called inside an integrator's stages).
    ``work`` holds the bodies of the step's kinematics; its composite
    columns are overwritten.
    """
    n = links.shape[0]
    dt = t - law[HOLD_T] if law[HOLD_SET] != 0.0 else 0.0
    last = law[HOLD_PERIOD]
    h = dt if (dt > 0.0 and last > 0.0 and abs(dt - last) <= HOLD_MATCH * last) else 0.0
    law[HOLD_PERIOD] = dt if dt > 0.0 else 0.0
    law[HOLD_T] = t
    law[HOLD_SET] = 1.0
    _composite_inertias(n, work)
    for j in range(n):
        v = qd[j] + h * qdd[j]
        eps = links[j, L_CVEL]
        coul = links[j, L_COUL]
        c = links[j, L_VISC]
        if eps > 0.0:
            x = v / eps
            f = links[j, L_VISC] * v + coul * math.tanh(x)
            if abs(x) < 350.0:
                c += coul / eps / math.cosh(x) ** 2
        else:
            f = links[j, L_VISC] * v + coul * _sign(v)
        if h > 0.0 and c > 0.0:
            f0, f1, f2, f3, f4, f5 = _inertia_times(
                work, j, W_COMP, work[j, 0], work[j, 1], work[j, 2], work[j, 3], work[j, 4], work[j, 5]
            )
            m = work[j, 0] * f0 + work[j, 1] * f1 + work[j, 2] * f2 + work[j, 3] * f3 + work[j, 4] * f4
            m += work[j, 5] * f5 + links[j, L_ARM]
            x = c * h / m
            psi = 1.0 - 0.5 * x if x <= 1e-6 else (x / math.expm1(x) if x < 700.0 else 0.0)
            f -= m * qdd[j] * (1.0 - psi)
        tau[j] += f


@njit(inline="always", **_OPTS)
def _integral_after_step(law, t, tau):
    """The integral law's state after a step: its time, and frozen if a torque exceeded its limit."""
    n = tau.shape[0]
    limits = _at(TORQUE_LIMITS, n)
    law[T_PREV] = t
    law[HAS_PREV] = 1.0
    frozen = False
    if law[LIMIT_TORQUE] != 0.0:
        for i in range(n):
            if abs(tau[i]) > law[limits + i]:
                frozen = True
    law[FROZEN] = 1.0 if frozen else 0.0
    if frozen:
        law[WINDUP] += 1.0


@njit(inline="always", **_OPTS)
def _count_step(diag, sigma):
    """Count a step taken at ``sigma`` (the smallest singular value) into ``diag``."""
    diag[D_STEPS] += 1.0
    diag[D_SIGMA] = sigma
    diag[D_LAST] = sigma
    if sigma < diag[D_LOWEST]:
        diag[D_LOWEST] = sigma


@njit(**_OPTS)
def new_law_scratch(n):
    """Scratch of :func:`law_step`: ``(SCRATCH_ROWS, max(n, 6))``, the rows ``LS_*``.

    Rows ``LS_TASK..`` are the scratch of :func:`chasles._kernels.new_task_scratch`.
    """
    return np.zeros((_at(SCRATCH_ROWS, n), max(n, 6)))


_A1 = float64[::1]
_A2 = float64[:, ::1]

# law_step_one and law_step_square_one compile (or load from the disk cache) on their first call or
# chasles._compiled.api._k_law(), not
# as this module is imported (chasles._compiled.adaptive_kernels imports it for its cores), said when the cache is cold.


# The bounds of a law's inputs (chasles.caps), frozen into the compiled steps: a finite q or qd of 1e200
# overflowed inside the step and the torque came back NaN. Comparing |x| <= bound also refuses NaN.
_MAX_Q = _caps.JOINT_MAX_COORDINATE
_MAX_QD = _caps.JOINT_MAX_RATE
_MAX_T = _caps.CONTROL_MAX_TIME


@njit(inline="always", **_OPTS)
def _all_within(a, bound):
    for k in range(a.shape[0]):
        if not abs(a[k]) <= bound:
            return False
    return True


@njit(inline="always", **_OPTS)
def _check_call(n, t, q, qd, tau, diag):
    """A compiled step's checks of its call: -1 on a wrong shape or a ``t`` not finite and within
    ``CONTROL_MAX_TIME``, the 1-based position of a ``q`` (1) or ``qd`` (2) not finite and within
    ``JOINT_MAX_COORDINATE`` / ``JOINT_MAX_RATE``, else 0."""
    if q.shape[0] != n or qd.shape[0] != n or tau.shape[0] != n or diag.shape[0] < DIAG_WIDTH:
        return -1
    if not abs(t) <= _MAX_T:
        return -1
    if not _all_within(q, _MAX_Q):
        return 1
    if not _all_within(qd, _MAX_QD):
        return 2
    return 0


# The compiled steps called from Python (each compiled on its first call, announced once per process).
_law_kernel = _jit_cache.lazy_kernel(
    int64(_A2, _A2, _A1, float64, _A1, _A1, _A1, _A1), _OPTS, globals(), "the control step of the twist laws",
    LAW_SECONDS, group="law",
)  # fmt: skip


@njit(inline="always", **_OPTS)
def _refused(links, home, law, t, q, qd, tau, diag, square_only):
    """The checks of :func:`law_step_one` (``square_only`` False) or :func:`law_step_square_one` (True) before
    any work: -1 on a wrong shape (or, for the square step, a law it does not take), else
    :func:`_check_call`'s code."""
    n = links.shape[0]
    if law.shape[0] < _at(LAW_WIDTH, n) or home.shape[0] != 4 or home.shape[1] != 4:
        return -1
    if square_only:
        if law[SQUARE] == 0.0 or int(law[KIND]) == PROGRAM:
            return -1
    return _check_call(n, t, q, qd, tau, diag)


@njit(inline="always", **_OPTS)
def _fresh_scratch(n):
    """``work, square, vecs, pose, svd, scratch`` for one step of ``n`` joints."""
    work, square, vecs = new_work(n)
    return work, square, vecs, np.empty((3, 4)), np.empty((SVD_ROWS, 6)), new_law_scratch(n)


@njit(inline="always", **_OPTS)
def _overflowed(code, tau):
    """A step's ``code``, or :data:`OVERFLOW` where it returned 0 with a non-finite torque."""
    return OVERFLOW if code == 0 and not _all_finite(tau) else code


# Each step calls _law_step itself rather than through a shared inlined wrapper: numba copies an inlined
# function's whole IR, its own inlined callees' included, at each level: 0.7 of the six-joint step's 5 CPU s.
@_law_kernel
def law_step_one(links, home, law, t, q, qd, tau, diag):  # pragma: no cover - compiled
    """:func:`law_step` on one state with fresh scratch; 0, :data:`SINGULAR`, :data:`OVERFLOW` (a
    non-finite torque), the 1-based position of a ``q`` (1) or ``qd`` (2) out of bounds (:func:`_check_call`),
    or -1 on a wrong shape or a ``t`` out of bounds."""
    bad = _refused(links, home, law, t, q, qd, tau, diag, False)
    if bad:
        return bad
    w = _fresh_scratch(links.shape[0])  # work, square, vecs, pose, svd, scratch
    return _overflowed(_law_step(links, home, law, t, q, qd, w[0], w[1], w[2], w[3], w[4], w[5], tau, diag, False), tau)


@_law_kernel
def law_step_square_one(links, home, law, t, q, qd, tau, diag):  # pragma: no cover - compiled
    """:func:`law_step_one` for a law of six joints and the full task (``law[SQUARE]`` set) along anything but
    a program (-1 otherwise): it does not compile the reduced task's solve nor the programs' kernels, so its
    cold compile is shorter."""
    bad = _refused(links, home, law, t, q, qd, tau, diag, True)
    if bad:
        return bad
    w = _fresh_scratch(links.shape[0])  # work, square, vecs, pose, svd, scratch
    return _overflowed(_law_step(links, home, law, t, q, qd, w[0], w[1], w[2], w[3], w[4], w[5], tau, diag, True), tau)


def step_kernel_name(square: bool) -> str:
    """The name of the compiled step for a law: :func:`law_step_square_one` if ``square`` else
    :func:`law_step_one`.

    Parameters
    ----------
    square : bool
        Whether the law has six joints and the full task (``law[SQUARE]``) and follows no program
        (``law[KIND]`` is not ``PROGRAM``).

    Returns
    -------
    str
        The kernel's name in this module.
    """
    return "law_step_square_one" if square else "law_step_one"
