"""Numba-compiled kernels of the recursive algorithms behind :mod:`chasles.fast`.

Private: call them through :mod:`chasles.fast`, which checks shapes and packs
the robot. Each algorithm is written once, as a per-state core function
(``_kinematics``, ``_rnea``, ``_mass_matrix``, ...) that works in a
preallocated workspace; thin drivers run a core on one state (``*_one``) or
on a stack of states (``*_batch``), so single and batched calls share every
line of arithmetic.

Packed robot (``links``, shape ``(n, LINK_WIDTH)``, one row per joint/link):
the fields of :data:`LINK` (``L_*``: the home joint screw, mass, centre of
mass and rotational inertia at ``q = 0`` in base axes, armature and
friction). Per-state workspace (``work``, shape ``(n, WORK_WIDTH)``, the
fields of :data:`WORK`: the current joint screw, link and composite inertias,
the Newton-Euler force; ``square``, shape ``(n, n)``), plus ``vecs``, shape
``(VEC_ROWS, n)``: per-joint scratch vectors (rows, so each is contiguous;
:data:`VECS`). The scratch of the six-joint and of the task step are
declared likewise (:data:`SVD`, :data:`TASK`). Every layout is a
declaration of :mod:`chasles._compiled.layout`: one line a field, its
offset a module-level int that numba compiles in as a constant.

3-vectors and 3x3 matrices are tuples (values on the stack, no heap
allocation); all products are written out by hand. Every driver first checks
that its inputs are finite and returns the 1-based position of the first
offending argument (0 when all are finite), so :mod:`chasles.fast` can raise
a ``ValueError`` that names it; the kinematics and dynamics drivers also
return :data:`OVERFLOW` when finite inputs overflow to a non-finite result.

Conventions as in :mod:`chasles.dynamics`: spatial twists ``(omega, v)`` in
the base frame, wrenches ``(moment about the origin, force)``, gravity enters
as the base acceleration ``(0, -gravity)``.
"""

from __future__ import annotations

import math
import os
from types import FunctionType
from typing import Any

import numpy as np
from numba import boolean, float64, get_num_threads, int64, njit, prange, set_num_threads, types
from numba.extending import overload

from . import jit_cache as _jit_cache
from . import layout as _layout
from .layout import Layout, at


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


# the offsets below are computed by chasles._compiled.layout and compiled in as constants
_jit_cache.drop_if_dependencies_changed(_anchor, (_layout,))

# Driver signatures: C-contiguous, writable float64 arrays only. Given
# explicitly, they compile (or load from the cache) when this module is
# imported and no other types are ever compiled: any other input raises
# TypeError at the call, which chasles.fast catches to convert and check it.
_A1 = float64[::1]
_A2 = float64[:, ::1]
_A3 = float64[:, :, ::1]
_SIG = {
    "fk_one": int64(_A2, _A2, _A1, _A2),
    "fk_batch": int64(_A2, _A2, _A2, _A3, int64),
    "jacobian_one": int64(_A2, _A1, _A2),
    "jacobian_batch": int64(_A2, _A2, _A3, int64),
    "jdot_qd_one": int64(_A2, _A1, _A1, _A1),
    "jdot_qd_batch": int64(_A2, _A2, _A2, _A2, int64),
    "dynamics_one": int64(_A2, _A1, _A1, _A1, _A1, _A1, boolean, boolean, _A1),
    "dynamics_batch": int64(_A2, _A2, _A2, _A2, _A1, _A2, boolean, boolean, _A2, int64),
    "mass_matrix_one": int64(_A2, _A1, _A2),
    "mass_matrix_batch": int64(_A2, _A2, _A3, int64),
    "twist_control_one": int64(_A2, _A1, _A1, _A1, float64, _A1, boolean, float64, _A1, _A1),
    "twist_control_batch": int64(_A2, _A2, _A2, _A2, float64, _A1, boolean, float64, _A2, _A1, int64),
    "twist_control_task_one": int64(
        _A2, _A2, _A1, _A1, _A1, float64, _A1, boolean, float64, _A2, boolean, boolean, _A1, _A1, _A1
    ),
    "rk4_one": int64(_A2, _A1, _A1, _A1, _A1, float64, int64, boolean, _A1, _A1),
    "rk4_batch": int64(_A2, _A2, _A2, _A2, _A1, float64, int64, boolean, _A2, _A2, int64),
}

# ----------------------------------------------------------------- layouts
# Declared in chasles._compiled.layout: each line is one field, in order.
LINK = Layout("link row")
L_SCREW = LINK.field("L_SCREW", 6)  # home joint screw s_i(0), (omega, v), base frame
L_MASS = LINK.field("L_MASS")  # kg
L_COM = LINK.field("L_COM", 3)  # centre of mass at q = 0, base frame, m
L_IC = LINK.field("L_IC", 6)  # rotational inertia about the centre of mass: (xx, yy, zz, xy, xz, yz), kg m^2
L_ARM = LINK.field("L_ARM")  # armature
L_VISC = LINK.field("L_VISC")  # viscous friction
L_COUL = LINK.field("L_COUL")  # Coulomb friction
L_CVEL = LINK.field("L_CVEL")  # Coulomb regularisation velocity (0: sign, else tanh(qd / it))
LINK_WIDTH = LINK.close()
LINK.check(globals())

WORK = Layout("work row")
W_S = WORK.field("W_S", 6)  # current joint screw s_i(q)
W_BODY = WORK.field("W_BODY", 10)  # link i at q: m, h = m c (3), rotational inertia about the base origin (6)
W_COMP = WORK.field("W_COMP", 10)  # composite of links i..n-1 (same layout)
W_F = WORK.field("W_F", 6)  # spatial force of link i (Newton-Euler)
WORK_WIDTH = WORK.close()
WORK.check(globals())

# rows of the per-joint scratch ``vecs`` (shape (VEC_ROWS, n))
VECS = Layout("vecs rows")
V_QDD = VECS.field("V_QDD")  # commanded or zero acceleration
V_K = VECS.field("V_K", 6)  # RK4: stage accelerations 1..4, stage q 5, stage qd 6
VEC_ROWS = VECS.close()
VECS.check(globals())

# rows of the six-joint step's scratch ``svd`` (shape (SVD_ROWS, 6))
SVD = Layout("svd rows")
SV_BT = SVD.field("SV_BT", 6)  # J' (one-sided Jacobi)
SV_A = SVD.field("SV_A", 6)  # the solve's matrix, then J'J
SV_RHS = SVD.field("SV_RHS")
SV_V = SVD.field("SV_V")  # eigenvalue scratch vectors
SV_P = SVD.field("SV_P")
SVD_ROWS = SVD.close()
SVD.check(globals())

# rows of the task step's scratch ``tw`` (shape (39 + n, max(n, 6)); :func:`new_task_scratch`)
TASK = Layout("task scratch rows")
T_FULL = TASK.field("T_FULL")  # twist_rate - twist_gain V - Jdot qd
T_MAP = TASK.field("T_MAP", 6)  # the task map T (k rows)
T_R = TASK.field("T_R", 3)  # tool frame: R of g
T_P = TASK.field("T_P")  # and its p
T_AD = TASK.field("T_AD", 6)  # Ad(g^-1)
T_JT = TASK.field("T_JT", 6)  # J_t = T J (k rows)
T_RHS = TASK.field("T_RHS")
T_COL = TASK.field("T_COL")
T_M = TASK.field("T_M", 6)  # J_t X + damping^2 I (k x k)
T_G = TASK.field("T_G", 6)  # J_t J_t' (k x k)
T_V = TASK.field("T_V")  # eigenvalue scratch vectors
T_W = TASK.field("T_W")
T_X = TASK.field("T_X", n=1)  # X = W^-1 J_t' (n x k)
TASK_ROWS = TASK.close()
TASK.check(globals())

# Below this rotation angle (rad) exp switches to its Taylor series (as
# chasles.se3._SMALL_ANGLE).
_SMALL_ANGLE = 1e-3
# One-sided Jacobi for the smallest singular value: rotate a column pair while
# |b_p . b_q| exceeds this times |b_p| |b_q|; the singular values then carry
# a relative error of order tol^2 = 1e-16. At most this many sweeps.
_JACOBI_TOL = 1e-8
_JACOBI_SWEEPS = 40
# twist control: sigma_min^2 comes from the eigenvalues of J'J while it exceeds
# this fraction of their mean (relative error then ~1e-12 or less); below, from
# one-sided Jacobi on J (relative accuracy kept, about 1 us more).
_SQUARING_LIMIT = 1e-3
# Round-robin order of the 15 column pairs of a 6x6 matrix: 5 rounds of 3
# disjoint pairs.
_ROUND_ROBIN = (0, 1, 2, 3, 4, 5, 0, 2, 1, 4, 3, 5, 0, 3, 1, 5, 2, 4, 0, 4, 1, 3, 2, 5, 0, 5, 1, 2, 3, 4)

_OPTS: dict[str, Any] = {"cache": True, "error_model": "numpy"}

# The per-state cores that every run calls take their one signature here
# (jit_cache.one_signature). Called from other kernels with constant flags
# (``_kinematics(..., True, pose)``) or row offsets, numba would compile one
# version per literal value, each a full compile: three of ``_rnea`` and two of
# ``_kinematics`` in one cold ``chasles demo``. With one signature the callers'
# constants convert to it and the branches become run-time tests, at the same
# cost per step. Inputs are typed read-only (``_In*``): a writable array
# converts to it, and the batch kernels pass read-only ones.
_C1, _C2, _C3 = float64[::1], float64[:, ::1], float64[:, :, ::1]
# The small dense solvers (LU, Cholesky, the smallest eigenvalue and singular value) take any layout: the
# twist laws pass whole matrices, the adaptive law views of its scratch, and one version serves both.
_View1, _View2 = float64[:], float64[:, :]
_In1, _In2 = (types.Array(float64, ndim, "C", readonly=True) for ndim in (1, 2))
_KINEMATICS_SIGNATURE = types.void(_In2, _In1, _C2, boolean, _C2)
_RNEA_SIGNATURE = types.void(_In2, _C2, _In1, _In1, _In1, _In1, boolean, boolean, _C1)
_INERTIA_SIGNATURE = types.UniTuple(float64, 6)(
    _In2, int64, int64, float64, float64, float64, float64, float64, float64
)
_ROWS_SIGNATURE = {
    "fk": types.void(_In2, _In2, _In2, _C3, int64, int64),
    "jacobian": types.void(_In2, _In2, _C3, int64, int64),
}

# Returned by a driver whose finite inputs gave a non-finite result (e.g.
# q = 1e308 rad: theta^2 overflows), so chasles.fast can raise instead of
# returning NaN. (rk4 is not checked: a state that blows up within a step is
# a result, which chasles.simulate reports as "nonfinite".)
OVERFLOW = 100


# The helpers that were split out of a longer kernel are inlined by numba
# (inline="always"): the compiled code is that of the one function they
# were, with no call, reference counting or view passing per step.


# ------------------------------------------------------- 3-vector helpers
@njit(**_OPTS)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(**_OPTS)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(**_OPTS)
def _coulomb_shape(x, v):
    """``sign(x)``, or ``tanh(x / v)`` for a regularisation velocity ``v > 0``."""
    if v > 0.0:
        return math.tanh(x / v)
    return _sign(x)


@_jit_cache.one_signature(boolean(_In1), _OPTS)
def _all_finite_flat(flat):
    for k in range(flat.size):
        if not math.isfinite(flat[k]):
            return False
    return True


@njit(inline="always", **_OPTS)
def _all_finite(a):
    """Whether every entry of the C-contiguous array ``a`` is finite: one compiled loop for every ndim."""
    return _all_finite_flat(a.reshape(-1))


@njit(inline="always", **_OPTS)
def clip_torque(tau, limit):
    """Clip ``tau`` to ``[-limit, limit]`` in place; whether any was clipped."""
    clipped = False
    for i in range(tau.shape[0]):
        lim = limit[i]
        if tau[i] > lim:
            tau[i] = lim
            clipped = True
        elif tau[i] < -lim:
            tau[i] = -lim
            clipped = True
    return clipped


def _at(offset, n):
    """An offset of :mod:`chasles._compiled.layout` for ``n`` joints: an int as it is, ``(a, b)`` as ``a + b n``.

    Compiled code gets the form of its argument's type (:func:`_at_compiled`), so either costs nothing.
    """
    return at(offset, n)


@overload(_at, inline="always")
def _at_compiled(offset, n):
    if isinstance(offset, types.Integer):
        return lambda offset, n: offset
    return lambda offset, n: offset[0] + offset[1] * n


@njit(**_OPTS)
def new_work(n):
    """Workspace of one state: ``(n, WORK_WIDTH)``, ``(n, n)`` and ``(VEC_ROWS, n)``."""
    return np.zeros((n, WORK_WIDTH)), np.zeros((n, n)), np.zeros((VEC_ROWS, n))


# -------------------------------------------------------------- kinematics
@njit(inline="always", **_OPTS)
def _screw_exp(qi, w0, w1, w2, v0, v1, v2):
    """``exp(qi s)`` of a screw ``s = (w, v)``: its rotation row by row and its translation (12 values)."""
    # exp(q_i s_i(0)) = [Re | pe]: R = I + a X + b X^2, p = (I + b X + c X^2) u
    x0, x1, x2 = qi * w0, qi * w1, qi * w2
    u0, u1, u2 = qi * v0, qi * v1, qi * v2
    th2 = x0 * x0 + x1 * x1 + x2 * x2
    th = math.sqrt(th2)
    if th < _SMALL_ANGLE:
        a = 1.0 - th2 / 6.0 + th2 * th2 / 120.0
        b = 0.5 - th2 / 24.0 + th2 * th2 / 720.0
        c = 1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0
    else:
        sn = math.sin(th)
        a = sn / th
        b = (1.0 - math.cos(th)) / (th * th)
        c = (th - sn) / (th * th * th)
    x00, x11, x22 = -(x1 * x1 + x2 * x2), -(x0 * x0 + x2 * x2), -(x0 * x0 + x1 * x1)
    x01, x02, x12 = x0 * x1, x0 * x2, x1 * x2
    e00, e01, e02 = 1.0 + b * x00, -a * x2 + b * x01, a * x1 + b * x02
    e10, e11, e12 = a * x2 + b * x01, 1.0 + b * x11, -a * x0 + b * x12
    e20, e21, e22 = -a * x1 + b * x02, a * x0 + b * x12, 1.0 + b * x22
    k0, k1, k2 = _cross(x0, x1, x2, u0, u1, u2)
    xu = x0 * u0 + x1 * u1 + x2 * u2
    xx = th2
    q0 = u0 + b * k0 + c * (x0 * xu - xx * u0)
    q1 = u1 + b * k1 + c * (x1 * xu - xx * u1)
    q2 = u2 + b * k2 + c * (x2 * xu - xx * u2)
    return e00, e01, e02, e10, e11, e12, e20, e21, e22, q0, q1, q2


@njit(inline="always", **_OPTS)
def _body_into(links, i, r00, r01, r02, r10, r11, r12, r20, r21, r22, p0, p1, p2, work):
    """Link ``i`` moved by ``P_i = [R | p]`` into ``work[i, W_BODY:W_BODY + 10]``."""
    # link i moved by P_i: c = R c0 + p, Ic = R Ic0 R', Io = Ic + m (|c|^2 I - c c')
    m = links[i, L_MASS]
    g0, g1, g2 = links[i, L_COM], links[i, L_COM + 1], links[i, L_COM + 2]
    cc0 = r00 * g0 + r01 * g1 + r02 * g2 + p0
    cc1 = r10 * g0 + r11 * g1 + r12 * g2 + p1
    cc2 = r20 * g0 + r21 * g1 + r22 * g2 + p2
    ixx, iyy, izz = links[i, L_IC], links[i, L_IC + 1], links[i, L_IC + 2]
    ixy, ixz, iyz = links[i, L_IC + 3], links[i, L_IC + 4], links[i, L_IC + 5]
    # T = R Ic0
    t00 = r00 * ixx + r01 * ixy + r02 * ixz
    t01 = r00 * ixy + r01 * iyy + r02 * iyz
    t02 = r00 * ixz + r01 * iyz + r02 * izz
    t10 = r10 * ixx + r11 * ixy + r12 * ixz
    t11 = r10 * ixy + r11 * iyy + r12 * iyz
    t12 = r10 * ixz + r11 * iyz + r12 * izz
    t20 = r20 * ixx + r21 * ixy + r22 * ixz
    t21 = r20 * ixy + r21 * iyy + r22 * iyz
    t22 = r20 * ixz + r21 * iyz + r22 * izz
    cn = cc0 * cc0 + cc1 * cc1 + cc2 * cc2
    b = W_BODY
    work[i, b] = m
    work[i, b + 1] = m * cc0
    work[i, b + 2] = m * cc1
    work[i, b + 3] = m * cc2
    work[i, b + 4] = t00 * r00 + t01 * r01 + t02 * r02 + m * (cn - cc0 * cc0)
    work[i, b + 5] = t10 * r10 + t11 * r11 + t12 * r12 + m * (cn - cc1 * cc1)
    work[i, b + 6] = t20 * r20 + t21 * r21 + t22 * r22 + m * (cn - cc2 * cc2)
    work[i, b + 7] = t00 * r10 + t01 * r11 + t02 * r12 - m * cc0 * cc1
    work[i, b + 8] = t00 * r20 + t01 * r21 + t02 * r22 - m * cc0 * cc2
    work[i, b + 9] = t10 * r20 + t11 * r21 + t12 * r22 - m * cc1 * cc2


@_jit_cache.one_signature(_KINEMATICS_SIGNATURE, _OPTS)
def _kinematics(links, q, work, bodies, pose):
    """Joint screws ``s_i(q)`` (and link inertias if ``bodies``) into ``work``.

    ``pose`` (3, 4) receives ``[R | p]`` of ``e^{q1 s1} ... e^{qn sn}``.
    """
    n = links.shape[0]
    r00, r01, r02 = 1.0, 0.0, 0.0
    r10, r11, r12 = 0.0, 1.0, 0.0
    r20, r21, r22 = 0.0, 0.0, 1.0
    p0, p1, p2 = 0.0, 0.0, 0.0
    for i in range(n):
        w0, w1, w2 = links[i, 0], links[i, 1], links[i, 2]
        v0, v1, v2 = links[i, 3], links[i, 4], links[i, 5]
        # s_i(q) = Ad(P_{i-1}) s_i(0)
        sw0 = r00 * w0 + r01 * w1 + r02 * w2
        sw1 = r10 * w0 + r11 * w1 + r12 * w2
        sw2 = r20 * w0 + r21 * w1 + r22 * w2
        c0, c1, c2 = _cross(p0, p1, p2, sw0, sw1, sw2)
        work[i, 0] = sw0
        work[i, 1] = sw1
        work[i, 2] = sw2
        work[i, 3] = r00 * v0 + r01 * v1 + r02 * v2 + c0
        work[i, 4] = r10 * v0 + r11 * v1 + r12 * v2 + c1
        work[i, 5] = r20 * v0 + r21 * v1 + r22 * v2 + c2
        e00, e01, e02, e10, e11, e12, e20, e21, e22, q0, q1, q2 = _screw_exp(q[i], w0, w1, w2, v0, v1, v2)
        # P_i = P_{i-1} exp(q_i s_i(0))
        p0, p1, p2 = (
            r00 * q0 + r01 * q1 + r02 * q2 + p0,
            r10 * q0 + r11 * q1 + r12 * q2 + p1,
            r20 * q0 + r21 * q1 + r22 * q2 + p2,
        )
        r00, r01, r02 = (
            r00 * e00 + r01 * e10 + r02 * e20,
            r00 * e01 + r01 * e11 + r02 * e21,
            r00 * e02 + r01 * e12 + r02 * e22,
        )
        r10, r11, r12 = (
            r10 * e00 + r11 * e10 + r12 * e20,
            r10 * e01 + r11 * e11 + r12 * e21,
            r10 * e02 + r11 * e12 + r12 * e22,
        )
        r20, r21, r22 = (
            r20 * e00 + r21 * e10 + r22 * e20,
            r20 * e01 + r21 * e11 + r22 * e21,
            r20 * e02 + r21 * e12 + r22 * e22,
        )
        if bodies:
            _body_into(links, i, r00, r01, r02, r10, r11, r12, r20, r21, r22, p0, p1, p2, work)
    pose[0, 0], pose[0, 1], pose[0, 2], pose[0, 3] = r00, r01, r02, p0
    pose[1, 0], pose[1, 1], pose[1, 2], pose[1, 3] = r10, r11, r12, p1
    pose[2, 0], pose[2, 1], pose[2, 2], pose[2, 3] = r20, r21, r22, p2


@_jit_cache.one_signature(_INERTIA_SIGNATURE, _OPTS)
def _inertia_times(work, i, off, w0, w1, w2, v0, v1, v2):
    """Spatial inertia packed in ``work[i, off:off+10]`` (``m, h, Io``) times a twist: ``(Io w + h x v, m v + w x h)``."""
    m, h0, h1, h2 = work[i, off], work[i, off + 1], work[i, off + 2], work[i, off + 3]
    ixx, iyy, izz = work[i, off + 4], work[i, off + 5], work[i, off + 6]
    ixy, ixz, iyz = work[i, off + 7], work[i, off + 8], work[i, off + 9]
    a0, a1, a2 = _cross(h0, h1, h2, v0, v1, v2)
    b0, b1, b2 = _cross(w0, w1, w2, h0, h1, h2)
    return (
        ixx * w0 + ixy * w1 + ixz * w2 + a0,
        ixy * w0 + iyy * w1 + iyz * w2 + a1,
        ixz * w0 + iyz * w1 + izz * w2 + a2,
        m * v0 + b0,
        m * v1 + b1,
        m * v2 + b2,
    )


@njit(**_OPTS)
def _jdot_qd(work, qd, out):
    """``Jdot qd = sum_i qd_i [V_{i-1}, s_i]`` into ``out`` (6,)."""
    n = work.shape[0]
    Vw0 = Vw1 = Vw2 = Vv0 = Vv1 = Vv2 = 0.0
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    for i in range(n):
        sw0, sw1, sw2 = work[i, 0], work[i, 1], work[i, 2]
        sv0, sv1, sv2 = work[i, 3], work[i, 4], work[i, 5]
        d = qd[i]
        b0, b1, b2 = _cross(Vw0, Vw1, Vw2, sw0, sw1, sw2)
        c0, c1, c2 = _cross(Vw0, Vw1, Vw2, sv0, sv1, sv2)
        e0, e1, e2 = _cross(Vv0, Vv1, Vv2, sw0, sw1, sw2)
        a0 += b0 * d
        a1 += b1 * d
        a2 += b2 * d
        a3 += (c0 + e0) * d
        a4 += (c1 + e1) * d
        a5 += (c2 + e2) * d
        Vw0 += sw0 * d
        Vw1 += sw1 * d
        Vw2 += sw2 * d
        Vv0 += sv0 * d
        Vv1 += sv1 * d
        Vv2 += sv2 * d
    out[0], out[1], out[2], out[3], out[4], out[5] = a0, a1, a2, a3, a4, a5


# ---------------------------------------------------------------- dynamics
@_jit_cache.one_signature(_RNEA_SIGNATURE, _OPTS)
def _rnea(links, work, qd, qdd, gravity, wrench, has_wrench, friction, tau):
    """Recursive Newton-Euler in the base frame; needs ``_kinematics(..., bodies=True)``."""
    n = links.shape[0]
    Vw0 = Vw1 = Vw2 = Vv0 = Vv1 = Vv2 = 0.0
    Aw0 = Aw1 = Aw2 = 0.0
    Av0, Av1, Av2 = -gravity[0], -gravity[1], -gravity[2]
    for i in range(n):
        sw0, sw1, sw2 = work[i, 0], work[i, 1], work[i, 2]
        sv0, sv1, sv2 = work[i, 3], work[i, 4], work[i, 5]
        d = qd[i]
        dd = qdd[i]
        # dV_i = dV_{i-1} + s_i qdd_i + [V_{i-1}, s_i] qd_i
        b0, b1, b2 = _cross(Vw0, Vw1, Vw2, sw0, sw1, sw2)
        c0, c1, c2 = _cross(Vw0, Vw1, Vw2, sv0, sv1, sv2)
        e0, e1, e2 = _cross(Vv0, Vv1, Vv2, sw0, sw1, sw2)
        Aw0 = Aw0 + sw0 * dd + b0 * d
        Aw1 = Aw1 + sw1 * dd + b1 * d
        Aw2 = Aw2 + sw2 * dd + b2 * d
        Av0 = Av0 + sv0 * dd + (c0 + e0) * d
        Av1 = Av1 + sv1 * dd + (c1 + e1) * d
        Av2 = Av2 + sv2 * dd + (c2 + e2) * d
        Vw0 += sw0 * d
        Vw1 += sw1 * d
        Vw2 += sw2 * d
        Vv0 += sv0 * d
        Vv1 += sv1 * d
        Vv2 += sv2 * d
        h0, h1, h2, h3, h4, h5 = _inertia_times(work, i, W_BODY, Vw0, Vw1, Vw2, Vv0, Vv1, Vv2)
        f0, f1, f2, f3, f4, f5 = _inertia_times(work, i, W_BODY, Aw0, Aw1, Aw2, Av0, Av1, Av2)
        # F_i = N_i dV_i - ad(V_i)' N_i V_i = N dV + (w x ha + v x hl, w x hl)
        g0, g1, g2 = _cross(Vw0, Vw1, Vw2, h0, h1, h2)
        k0, k1, k2 = _cross(Vv0, Vv1, Vv2, h3, h4, h5)
        m0, m1, m2 = _cross(Vw0, Vw1, Vw2, h3, h4, h5)
        work[i, W_F] = f0 + g0 + k0
        work[i, W_F + 1] = f1 + g1 + k1
        work[i, W_F + 2] = f2 + g2 + k2
        work[i, W_F + 3] = f3 + m0
        work[i, W_F + 4] = f4 + m1
        work[i, W_F + 5] = f5 + m2
    F0 = F1 = F2 = F3 = F4 = F5 = 0.0
    for i in range(n - 1, -1, -1):
        F0 += work[i, W_F]
        F1 += work[i, W_F + 1]
        F2 += work[i, W_F + 2]
        F3 += work[i, W_F + 3]
        F4 += work[i, W_F + 4]
        F5 += work[i, W_F + 5]
        s0, s1, s2, s3, s4, s5 = work[i, 0], work[i, 1], work[i, 2], work[i, 3], work[i, 4], work[i, 5]
        t = s0 * F0 + s1 * F1 + s2 * F2 + s3 * F3 + s4 * F4 + s5 * F5
        if has_wrench:
            t -= s0 * wrench[0] + s1 * wrench[1] + s2 * wrench[2] + s3 * wrench[3] + s4 * wrench[4] + s5 * wrench[5]
        t += links[i, L_ARM] * qdd[i]
        if friction:
            t += links[i, L_VISC] * qd[i] + links[i, L_COUL] * _coulomb_shape(qd[i], links[i, L_CVEL])
        tau[i] = t


@njit(inline="always", **_OPTS)
def _composite_inertias(n, work):
    """``work[i, W_COMP]``: the inertia of links ``i .. n-1`` together (from ``W_BODY``), base frame."""
    for k in range(10):
        work[n - 1, W_COMP + k] = work[n - 1, W_BODY + k]
    for i in range(n - 2, -1, -1):
        for k in range(10):
            work[i, W_COMP + k] = work[i, W_BODY + k] + work[i + 1, W_COMP + k]


@njit(**_OPTS)
def _mass_matrix(links, work, A):
    """Composite rigid bodies: ``A_ij = s_i' Nc_max(i,j) s_j`` plus armature."""
    n = links.shape[0]
    _composite_inertias(n, work)
    for j in range(n):
        f0, f1, f2, f3, f4, f5 = _inertia_times(
            work, j, W_COMP, work[j, 0], work[j, 1], work[j, 2], work[j, 3], work[j, 4], work[j, 5]
        )
        for i in range(j + 1):
            a = (
                work[i, 0] * f0
                + work[i, 1] * f1
                + work[i, 2] * f2
                + work[i, 3] * f3
                + work[i, 4] * f4
                + work[i, 5] * f5
            )
            A[i, j] = a
            A[j, i] = a
        A[j, j] += links[j, L_ARM]


@_jit_cache.one_signature(types.void(_View2), _OPTS)
def _cholesky_factor(A):
    """Lower Cholesky factor of a symmetric positive-definite ``A``, in place (lower triangle)."""
    n = A.shape[0]
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        d = math.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d


@_jit_cache.one_signature(types.void(_View2, _View1), _OPTS)
def _cholesky_apply(L, b):
    """Solve ``L L' x = b`` in place for a factor from :func:`_cholesky_factor`."""
    n = L.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * b[k]
        b[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= L[k, i] * b[k]
        b[i] = s / L[i, i]


@njit(**_OPTS)
def _cholesky_solve(A, b):
    """Solve ``A x = b`` in place (``b`` becomes ``x``) for symmetric positive-definite ``A``; ``A`` is overwritten."""
    _cholesky_factor(A)
    _cholesky_apply(A, b)


@njit(**_OPTS)
def _forward_dynamics(links, q, qd, tau, gravity, wrench, has_wrench, friction, work, square, vecs, pose, out):
    """``qdd = A^-1 (tau - ID(q, qd, 0))`` into ``out``."""
    n = links.shape[0]
    _kinematics(links, q, work, True, pose)
    zero = vecs[V_QDD]
    for i in range(n):
        zero[i] = 0.0
    _rnea(links, work, qd, zero, gravity, wrench, has_wrench, friction, out)
    for i in range(n):
        out[i] = tau[i] - out[i]
    _mass_matrix(links, work, square)
    _cholesky_solve(square, out)


@njit(**_OPTS)
def _rk4(links, q, qd, tau, dt, substeps, gravity, friction, work, square, vecs, pose, q_out, qd_out):
    """Classical RK4 of ``(q, qd)`` under constant ``tau``; ``substeps`` steps of ``dt / substeps``."""
    n = links.shape[0]
    h = dt / substeps
    no_wrench = vecs[V_QDD]  # never read by _rnea when has_wrench is False
    k1 = vecs[V_K]
    k2 = vecs[V_K + 1]
    k3 = vecs[V_K + 2]
    k4 = vecs[V_K + 3]
    qs = vecs[V_K + 4]
    vs = vecs[V_K + 5]
    for i in range(n):
        q_out[i] = q[i]
        qd_out[i] = qd[i]
    for _ in range(substeps):
        _forward_dynamics(links, q_out, qd_out, tau, gravity, no_wrench, False, friction, work, square, vecs, pose, k1)
        for i in range(n):
            qs[i] = q_out[i] + 0.5 * h * qd_out[i]
            vs[i] = qd_out[i] + 0.5 * h * k1[i]
        # stage velocities: v1 = qd, v2 = qd + h/2 k1, v3 = qd + h/2 k2, v4 = qd + h k3
        _forward_dynamics(links, qs, vs, tau, gravity, no_wrench, False, friction, work, square, vecs, pose, k2)
        for i in range(n):
            qs[i] = q_out[i] + 0.5 * h * (qd_out[i] + 0.5 * h * k1[i])
            vs[i] = qd_out[i] + 0.5 * h * k2[i]
        _forward_dynamics(links, qs, vs, tau, gravity, no_wrench, False, friction, work, square, vecs, pose, k3)
        for i in range(n):
            qs[i] = q_out[i] + h * (qd_out[i] + 0.5 * h * k2[i])
            vs[i] = qd_out[i] + h * k3[i]
        _forward_dynamics(links, qs, vs, tau, gravity, no_wrench, False, friction, work, square, vecs, pose, k4)
        for i in range(n):
            v1 = qd_out[i]
            v2 = v1 + 0.5 * h * k1[i]
            v3 = v1 + 0.5 * h * k2[i]
            v4 = v1 + h * k3[i]
            q_out[i] += h / 6.0 * (v1 + 2.0 * v2 + 2.0 * v3 + v4)
            qd_out[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@_jit_cache.one_signature(types.Tuple((float64, int64))(_View2, float64), _OPTS)
def _jacobi_sigma_min6(Bt, tol):
    """Smallest singular value of a 6x6 ``J`` by one-sided (Hestenes) Jacobi; ``Bt = J'`` is overwritten.

    Column pairs of ``J`` (rows of ``Bt``) are rotated until every pair is
    orthogonal to ``tol`` (|cos| of their angle); the singular values are then
    the column norms, with a relative error of order ``tol^2``. The pairs are
    visited in round-robin order, so consecutive rotations are independent.
    Returns ``(sigma_min, sweeps)``.
    """
    tol2 = tol * tol
    sweeps = 0
    for _ in range(_JACOBI_SWEEPS):
        sweeps += 1
        rotated = False
        for r in range(15):
            p = _ROUND_ROBIN[2 * r]
            q = _ROUND_ROBIN[2 * r + 1]
            alpha = 0.0
            beta = 0.0
            gamma = 0.0
            for k in range(6):
                x = Bt[p, k]
                y = Bt[q, k]
                alpha += x * x
                beta += y * y
                gamma += x * y
            if gamma * gamma <= tol2 * alpha * beta:
                continue
            rotated = True
            zeta = (beta - alpha) / (2.0 * gamma)
            t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
            c = 1.0 / math.sqrt(1.0 + t * t)
            s = c * t
            for k in range(6):
                x = Bt[p, k]
                y = Bt[q, k]
                Bt[p, k] = c * x - s * y
                Bt[q, k] = s * x + c * y
        if not rotated:
            break
    smallest = math.inf
    for p in range(6):
        b = Bt[p]
        s2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2] + b[3] * b[3] + b[4] * b[4] + b[5] * b[5]
        if s2 < smallest:
            smallest = s2
    return math.sqrt(smallest), sweeps


@_jit_cache.one_signature(types.UniTuple(float64, 2)(_View2, _View1, _View1), _OPTS)
def _smallest_eigenvalue_spd(G, v, p):
    """Smallest eigenvalue of an m x m symmetric positive semi-definite ``G`` (overwritten).

    ``v`` and ``p`` are (m,) scratch vectors.

    Householder reduction to tridiagonal form, then Laguerre's iteration on
    the characteristic polynomial from ``x = 0``: for a polynomial with real
    roots it converges monotonically (cubically) to the smallest one. The
    matrix is scaled by ``trace(G) / m`` first. Returns
    ``(lambda_min, trace(G) / m)``.
    """
    n = G.shape[0]
    scale = 0.0
    for i in range(n):
        scale += G[i, i]
    scale /= n
    if scale == 0.0:
        return 0.0, 0.0
    for i in range(n):
        for j in range(n):
            G[i, j] /= scale
    for k in range(n - 2):
        norm2 = 0.0
        for i in range(k + 1, n):
            norm2 += G[i, k] * G[i, k]
        if norm2 == 0.0:
            continue
        x0 = G[k + 1, k]
        alpha = -math.sqrt(norm2) if x0 >= 0.0 else math.sqrt(norm2)
        for i in range(k + 1, n):
            v[i] = G[i, k]
        v[k + 1] -= alpha
        vtv = norm2 - x0 * x0 + v[k + 1] * v[k + 1]
        beta = 2.0 / vtv
        vp = 0.0
        for i in range(k + 1, n):
            x = 0.0
            for j in range(k + 1, n):
                x += G[i, j] * v[j]
            p[i] = beta * x
            vp += v[i] * p[i]
        K = 0.5 * beta * vp
        for i in range(k + 1, n):
            p[i] -= K * v[i]
        for i in range(k + 1, n):
            for j in range(k + 1, n):
                G[i, j] -= v[i] * p[j] + p[i] * v[j]
        G[k + 1, k] = alpha
    x = 0.0
    for _ in range(30):
        # p_k(x) = det(T_k - x I) by the three-term recurrence, with two derivatives
        p0, d0, e0 = 1.0, 0.0, 0.0
        p1, d1, e1 = G[0, 0] - x, -1.0, 0.0
        for k in range(1, n):
            a = G[k, k] - x
            b2 = G[k, k - 1] * G[k, k - 1]
            p2 = a * p1 - b2 * p0
            d2 = -p1 + a * d1 - b2 * d0
            e2 = -2.0 * d1 + a * e1 - b2 * e0
            p0, d0, e0 = p1, d1, e1
            p1, d1, e1 = p2, d2, e2
        if p1 <= 0.0:  # at the root to rounding
            break
        g = d1 / p1
        h = g * g - e1 / p1
        root = math.sqrt(max((n - 1) * (n * h - g * g), 0.0))
        step = n / (g - root)  # g < 0 left of the roots, so x moves right
        x -= step
        if abs(step) <= 4e-16 * x:
            break
    return x * scale, scale


@_jit_cache.one_signature(types.void(_View2, _View1), _OPTS)
def _lu_solve(A, b):
    """Solve ``A x = b`` in place by LU with partial pivoting (``A`` overwritten, ``b`` becomes ``x``)."""
    n = A.shape[0]
    for j in range(n):
        piv = j
        big = abs(A[j, j])
        for i in range(j + 1, n):
            if abs(A[i, j]) > big:
                big = abs(A[i, j])
                piv = i
        if piv != j:
            for k in range(n):
                A[j, k], A[piv, k] = A[piv, k], A[j, k]
            b[j], b[piv] = b[piv], b[j]
        d = A[j, j]
        for i in range(j + 1, n):
            f = A[i, j] / d
            A[i, j] = f
            for k in range(j + 1, n):
                A[i, k] -= f * A[j, k]
            b[i] -= f * b[j]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, n):
            s -= A[i, k] * b[k]
        b[i] = s / A[i, i]


@njit(**_OPTS)
def _twist_control(links, q, qd, twist_rate, twist_gain, gravity, friction, damping, work, vecs, pose, svd, tau):
    """Solve ``J qdd = twist_rate - twist_gain J qd - Jdot qd`` (damped if ``damping > 0``), then ``tau = ID(q, qd, qdd)``.

    ``twist_gain`` lets a law that is affine in the tool twist ``V = J qd``
    (``dV*/dt = twist_rate - twist_gain V``: the geodesic, stabilised and
    accelerating laws) be evaluated in one call.

    ``svd`` is a (SVD_ROWS, 6) scratch (rows ``SV_*``). ``J`` is solved by LU with partial
    pivoting; with damping, ``(J J' + damping^2 I) y = rhs`` by Cholesky and
    ``qdd = J' y``. Returns the smallest singular value of ``J``.
    """
    _kinematics(links, q, work, True, pose)
    return _square_step(links, qd, twist_rate, twist_gain, gravity, friction, damping, work, vecs, svd, tau)


@njit(**_OPTS)
def _square_step(links, qd, twist_rate, twist_gain, gravity, friction, damping, work, vecs, svd, tau):
    """:func:`_twist_control` after ``_kinematics(links, q, work, True, pose)``: the solve and Newton-Euler."""
    rhs = svd[SV_RHS]
    _jdot_qd(work, qd, rhs)
    for k in range(6):
        V = 0.0
        if twist_gain != 0.0:
            for i in range(6):
                V += work[i, k] * qd[i]
        rhs[k] = twist_rate[k] - twist_gain * V - rhs[k]
    Bt = svd[SV_BT : SV_BT + 6]
    A = svd[SV_A : SV_A + 6]
    for i in range(6):
        for k in range(6):
            Bt[i, k] = work[i, k]
    qdd = vecs[V_QDD]
    if damping == 0.0:
        for i in range(6):
            for k in range(6):
                A[k, i] = work[i, k]
        _lu_solve(A, rhs)
        for i in range(6):
            qdd[i] = rhs[i]
    else:
        lam2 = damping * damping
        for r in range(6):
            for c in range(r + 1):
                x = 0.0
                for i in range(6):
                    x += work[i, r] * work[i, c]
                A[r, c] = x
                A[c, r] = x
            A[r, r] += lam2
        _cholesky_solve(A, rhs)
        for i in range(6):
            W = work[i]
            qdd[i] = W[0] * rhs[0] + W[1] * rhs[1] + W[2] * rhs[2] + W[3] * rhs[3] + W[4] * rhs[4] + W[5] * rhs[5]
    # sigma_min^2 = lambda_min(J'J): cheap, and accurate to ~eps / (lambda_min / mean eigenvalue);
    # below _SQUARING_LIMIT of the mean, recompute by one-sided Jacobi on J itself.
    G = svd[SV_A : SV_A + 6]
    for r in range(6):
        for c in range(r + 1):
            x = 0.0
            for k in range(6):
                x += Bt[r, k] * Bt[c, k]
            G[r, c] = x
            G[c, r] = x
    lam, mean = _smallest_eigenvalue_spd(G, svd[SV_V], svd[SV_P])
    if lam > _SQUARING_LIMIT * mean:
        sigma_min = math.sqrt(lam)
    else:
        sigma_min, _ = _jacobi_sigma_min6(Bt, _JACOBI_TOL)
    _rnea(links, work, qd, qdd, gravity, rhs, False, friction, tau)
    return sigma_min


@njit(**_OPTS)
def _jacobi_sigma_min_rows(B, tol):
    """Smallest singular value of a k x n ``B`` with ``k <= n`` by one-sided Jacobi on its rows (overwritten).

    Row pairs are rotated until orthogonal to ``tol``; the singular values are
    then the row norms (relative error of order ``tol^2``).
    """
    k, n = B.shape
    tol2 = tol * tol
    for _ in range(_JACOBI_SWEEPS):
        rotated = False
        for p in range(k - 1):
            for q in range(p + 1, k):
                alpha = 0.0
                beta = 0.0
                gamma = 0.0
                for j in range(n):
                    x = B[p, j]
                    y = B[q, j]
                    alpha += x * x
                    beta += y * y
                    gamma += x * y
                if gamma * gamma <= tol2 * alpha * beta:
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for j in range(n):
                    x = B[p, j]
                    y = B[q, j]
                    B[p, j] = c * x - s * y
                    B[q, j] = s * x + c * y
        if not rotated:
            break
    smallest = math.inf
    for p in range(k):
        s2 = 0.0
        for j in range(n):
            s2 += B[p, j] * B[p, j]
        if s2 < smallest:
            smallest = s2
    return math.sqrt(smallest)


@njit(**_OPTS)
def _twist_control_task(
    links, home, q, qd, twist_rate, twist_gain, gravity, friction, damping, rows, tool_frame, weighted, qdd0,
    work, square, vecs, pose, tau,
):  # fmt: skip
    """The twist law's step for any number of joints and any task rows; returns ``sigma_min``.

    With ``T`` the k x 6 task map (``rows`` itself, or ``rows Ad(g^-1)`` in
    the tool frame when ``tool_frame``), ``J_t = T J`` and
    ``r = T (twist_rate - twist_gain V - Jdot qd)``::

        X    = W^-1 J_t'                    (W = A if weighted, else I)
        qdd* = qdd0 + X (J_t X + damping^2 I)^-1 (r - J_t qdd0)
             = J# r + (I - J# J_t) qdd0,    J# = X (J_t X)^-1

    then ``tau = ID(q, qd, qdd*)``. ``sigma_min`` is the smallest singular
    value of ``J_t`` (k <= n).
    """
    _kinematics(links, q, work, True, pose)
    return _task_step(
        links, home, qd, twist_rate, twist_gain, gravity, friction, damping, rows, tool_frame, weighted, qdd0,
        work, square, vecs, pose, new_task_scratch(links.shape[0]), tau,
    )  # fmt: skip


@njit(**_OPTS)
def _task_step(
    links, home, qd, twist_rate, twist_gain, gravity, friction, damping, rows, tool_frame, weighted, qdd0,
    work, square, vecs, pose, tw, tau,
):  # fmt: skip
    """:func:`_twist_control_task` after ``_kinematics(links, q, work, True, pose)``.

    ``tw`` is the scratch of :func:`new_task_scratch` (rows ``T_*``; views into it, no
    allocation per step).
    """
    n = links.shape[0]
    k = rows.shape[0]
    full = tw[T_FULL, 0:6]
    _jdot_qd(work, qd, full)
    for c in range(6):
        V = 0.0
        if twist_gain != 0.0:
            for i in range(n):
                V += work[i, c] * qd[i]
        full[c] = twist_rate[c] - twist_gain * V - full[c]
    T = tw[T_MAP : T_MAP + k, 0:6]
    if tool_frame:
        _tool_task_map(home, pose, rows, tw, T)
    else:
        for r in range(k):
            for c in range(6):
                T[r, c] = rows[r, c]
    Jt = tw[T_JT : T_JT + k, 0:n]
    rhs = tw[T_RHS, 0:k]
    _task_jacobian(work, T, full, tool_frame, Jt, rhs)
    qdd = vecs[V_QDD]
    _task_solve(links, work, square, Jt, rhs, damping, weighted, qdd0, tw, qdd)
    # sigma_min^2 = lambda_min(J_t J_t'), as in the six-joint step; one-sided
    # Jacobi on the rows below _SQUARING_LIMIT of the mean eigenvalue.
    sigma_min = _sigma_min_rows(Jt, tw[T_G : T_G + k, 0:k], tw[T_V, 0:k], tw[T_W, 0:k])
    _rnea(links, work, qd, qdd, gravity, full, False, friction, tau)
    return sigma_min


@njit(inline="always", **_OPTS)
def _tool_task_map(home, pose, rows, tw, T):
    """``T = rows Ad(g^-1)``, ``g = pose home``, into ``T`` (k, 6)."""
    # Ad(g^-1) = [[R', 0], [-R' [p], R']]
    R = tw[T_R : T_R + 3, 0:3]
    p = tw[T_P, 0:3]
    for r in range(3):
        for c in range(3):
            R[r, c] = pose[r, 0] * home[0, c] + pose[r, 1] * home[1, c] + pose[r, 2] * home[2, c]
        p[r] = pose[r, 0] * home[0, 3] + pose[r, 1] * home[1, 3] + pose[r, 2] * home[2, 3] + pose[r, 3]
    Ad = tw[T_AD : T_AD + 6, 0:6]
    Ad[:, :] = 0.0
    for r in range(3):
        for c in range(3):
            Ad[r, c] = R[c, r]
            Ad[r + 3, c + 3] = R[c, r]
    # -R' [p]: row r is -(R' col r) x ... : (-R'[p])[r, c] = -sum_m R[m, r] [p]_{m c}
    for r in range(3):
        a0, a1, a2 = R[0, r], R[1, r], R[2, r]
        # [p] = [[0, -p2, p1], [p2, 0, -p0], [-p1, p0, 0]]
        Ad[r + 3, 0] = -(a1 * p[2] - a2 * p[1])
        Ad[r + 3, 1] = -(-a0 * p[2] + a2 * p[0])
        Ad[r + 3, 2] = -(a0 * p[1] - a1 * p[0])
    for r in range(rows.shape[0]):
        for c in range(6):
            x = 0.0
            for m in range(6):
                x += rows[r, m] * Ad[m, c]
            T[r, c] = x


@njit(inline="always", **_OPTS)
def _task_jacobian(work, T, full, tool_frame, Jt, rhs):
    """``J_t = T J`` and ``rhs = T full``."""
    n = work.shape[0]
    for r in range(T.shape[0]):
        # a row of the identity (the usual task rows) selects; any other row multiplies
        pick = -1
        if not tool_frame:
            for c in range(6):
                if T[r, c] == 1.0 and pick == -1:
                    pick = c
                elif T[r, c] != 0.0:
                    pick = -2
        if pick >= 0:
            for i in range(n):
                Jt[r, i] = work[i, pick]
            rhs[r] = full[pick]
            continue
        for i in range(n):
            x = 0.0
            for c in range(6):
                x += T[r, c] * work[i, c]
            Jt[r, i] = x
        x = 0.0
        for c in range(6):
            x += T[r, c] * full[c]
        rhs[r] = x


@njit(inline="always", **_OPTS)
def _task_solve(links, work, square, Jt, rhs, damping, weighted, qdd0, tw, qdd):
    """``qdd = qdd0 + X (J_t X + damping^2 I)^-1 (rhs - J_t qdd0)``, ``X = W^-1 J_t'``; ``rhs`` is overwritten."""
    k, n = Jt.shape
    # X = W^-1 J_t' (n x k), column by column
    X = tw[T_X : T_X + n, 0:k]
    col = tw[T_COL, 0:n]
    if weighted:
        _mass_matrix(links, work, square)
        _cholesky_factor(square)
    for r in range(k):
        for i in range(n):
            col[i] = Jt[r, i]
        if weighted:
            _cholesky_apply(square, col)
        for i in range(n):
            X[i, r] = col[i]
    M = tw[T_M : T_M + k, 0:k]
    for r in range(k):
        for c in range(r + 1):
            x = 0.0
            for i in range(n):
                x += Jt[r, i] * X[i, c]
            M[r, c] = x
            M[c, r] = x
        M[r, r] += damping * damping
        x = 0.0
        for i in range(n):
            x += Jt[r, i] * qdd0[i]
        rhs[r] -= x
    _cholesky_factor(M)
    _cholesky_apply(M, rhs)
    for i in range(n):
        x = qdd0[i]
        for r in range(k):
            x += X[i, r] * rhs[r]
        qdd[i] = x


@njit(inline="always", **_OPTS)
def _gram_into(B, m, n, G):
    """``G[:m, :m] = B B'`` over the first ``m`` rows and ``n`` columns of ``B`` (the lower triangle mirrored)."""
    for r in range(m):
        for c in range(r + 1):
            x = 0.0
            for i in range(n):
                x += B[r, i] * B[c, i]
            G[r, c] = x
            G[c, r] = x


@njit(inline="always", **_OPTS)
def _sigma_min_rows(B, G, v, p):
    """Smallest singular value of a k x n ``B`` (``k <= n``): ``sqrt(lambda_min(B B'))``, or one-sided Jacobi on
    the rows of ``B`` (overwritten) below ``_SQUARING_LIMIT`` of the mean eigenvalue; ``G`` (k, k), ``v`` and ``p``
    (k,) are scratch."""
    k, n = B.shape
    _gram_into(B, k, n, G)
    lam, mean = _smallest_eigenvalue_spd(G, v, p)
    if lam > _SQUARING_LIMIT * mean:
        return math.sqrt(lam)
    return _jacobi_sigma_min_rows(B, _JACOBI_TOL)


@njit(**_OPTS)
def new_task_scratch(n):
    """Scratch of :func:`_task_step`: ``(TASK_ROWS, max(n, 6))``, the rows ``T_*``."""
    return np.zeros((_at(TASK_ROWS, n), max(n, 6)))


# ---------------------------------------------------------- batches on cores
# Every *_batch driver cuts its stack into one contiguous chunk per thread and
# runs the chunks under prange, each with its own workspace; the per-state
# arithmetic is the serial one, so the results equal the single-state
# drivers' bit for bit. The thread count is numba's, read by the Python
# stand-in below at each call (NUMBA_NUM_THREADS, or numba.set_num_threads in
# the calling thread) and passed in, because numba cannot cache a kernel that
# reads it itself. With one thread, or a stack too small to pay for waking
# the pool, the same loop runs serially and no parallel region is entered.
# The *_one drivers are serial.
_PAR: dict[str, Any] = dict(_OPTS, parallel=True)
# A thread's chunk should hold at least this many states: about 0.5-1 ms of
# work (kinematics take about 0.3 us a state, dynamics and the law 0.5-2 us).
# A parallel launch itself costs a few us, but on a machine whose other core
# is busy a worker can wait for a scheduler time slice (several ms: a
# 200-state law batch measured 10 ms against 0.5 ms serial at load 3.8), so
# a chunk must be long enough that this is not worse than the serial loop.
_MIN_KINEMATICS = 2048
_MIN_DYNAMICS = 512


@njit(**_OPTS)
def _chunks(size, per_chunk, threads):
    """Chunks of a stack of ``size`` states on ``threads`` threads: 1 (serial) unless each gets ``per_chunk``."""
    if threads < 2 or size < 2 * per_chunk:
        return 1
    return min(threads, size // per_chunk)


#: The names of the stacks' drivers (``*_batch``) and of the single-state ones (``*_one``).
BATCH_DRIVERS: list[str] = []
SINGLE_DRIVERS: list[str] = []


def _batch_driver(sig_name, per_chunk, stack=2, per_state=None):
    """Bind a parallel driver's name to a Python stand-in that compiles it on first use.

    A parfor compiles several times slower than a serial loop and a program
    uses few of the drivers, so each compiles (with its explicit signature,
    or loads from the disk cache) on its first call, announced when the
    cache is cold; every call then passes ``numba.get_num_threads()``.

    A stack the driver would run serially anyway (one thread, or fewer than
    ``2 * per_chunk`` states: see :func:`_chunks`) goes to a serial build of
    the same function, which compiles in a fraction of the parfor's time:
    a single simulation's 4000 recorded samples never pay for the parfor.
    ``stack`` is the position of the argument whose first axis is the
    stack; ``per_state(args)``, if given, the work units a state counts for.
    """

    def lazy(py_func):
        compiled: dict[bool, Any] = {}
        # its own name, so that numba caches the serial build apart from the parallel one
        serial_func = FunctionType(py_func.__code__, py_func.__globals__, py_func.__name__ + "_serial")
        serial_func.__qualname__ = py_func.__qualname__ + "_serial"
        serial_func.__module__ = py_func.__module__

        def build(parallel):
            if not parallel:
                return njit(_SIG[sig_name], **_OPTS)(serial_func)
            what = f"the multi-core {py_func.__name__.strip('_').removesuffix('_batch')} kernel for stacks of states"
            with _jit_cache.announcement(py_func, what, _jit_cache.BATCH_SECONDS):
                return njit(_SIG[sig_name], **_PAR)(py_func)

        def kernel(parallel):
            found = compiled.get(parallel)
            if found is None:
                found = compiled[parallel] = build(parallel)
            return found

        def driver(*args):
            threads = get_num_threads()
            units = args[stack].shape[0] * (1 if per_state is None else per_state(args))
            return kernel(threads >= 2 and units >= 2 * per_chunk)(*args, threads)

        driver.__name__ = driver.__qualname__ = py_func.__name__
        driver.__doc__ = py_func.__doc__
        driver.py_func = py_func  # type: ignore[attr-defined]  # as a numba Dispatcher has it
        driver.chasles_build = kernel  # type: ignore[attr-defined]  # read by compiled() and warmup
        driver.chasles_builds = compiled  # type: ignore[attr-defined]  # parallel (bool) -> the dispatcher built
        BATCH_DRIVERS.append(py_func.__name__)
        return driver

    return lazy


def _serial_after_fork():
    # GNU OpenMP (numba's "omp" layer) kills a forked child that enters a
    # parallel region its parent had used: forked children (process pools)
    # run the batches serially, which never enters one.
    from numba.np.ufunc import parallel

    if getattr(parallel, "_is_initialized", True):
        set_num_threads(1)


os.register_at_fork(after_in_child=_serial_after_fork)


# ------------------------------------------------------------------ drivers
# Each driver returns 0, or the 1-based position of the first non-finite
# input; the single-state drivers return -1 on a wrong shape or parameter
# (chasles.fast then checks the input in Python and says what is wrong).
# The drivers below have explicit signatures; each compiles (or loads from the
# disk cache) on its first call, not as this module is imported: a run uses
# some of them (``chasles demo`` six of the nine), and each compile costs
# seconds.


def _single_driver(sig_name):
    """A single-state driver: compiled with ``_SIG[sig_name]`` on its first call (:func:`chasles._compiled.jit_cache.lazy_kernel`)."""
    lazy = _jit_cache.lazy_kernel(
        _SIG[sig_name], _OPTS, globals(), "the numerical kernels", _jit_cache.IMPORT_SECONDS, group="kernels"
    )

    def register(py_func):
        SINGLE_DRIVERS.append(py_func.__name__)
        return lazy(py_func)

    return register


@njit(inline="always", **_OPTS)
def _compose34(a, b, out):
    """The top three rows of ``a b`` into ``out[:3]``: rigid transforms, their bottom row ``0 0 0 1`` implied."""
    for r in range(3):
        for c in range(4):
            x = a[r, 0] * b[0, c] + a[r, 1] * b[1, c] + a[r, 2] * b[2, c]
            if c == 3:
                x += a[r, 3]
            out[r, c] = x


@_jit_cache.one_signature(types.void(_In2, _In2, _C2), _OPTS)
def _compose_home(pose, home, out):
    _compose34(pose, home, out)
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@_single_driver("fk_one")
def fk_one(links, home, q, out):
    if q.shape[0] != links.shape[0]:
        return -1
    if not _all_finite(q):
        return 2
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    _kinematics(links, q, work, False, pose)
    _compose_home(pose, home, out)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@_jit_cache.one_signature(_ROWS_SIGNATURE["fk"], _OPTS)
def _fk_rows(links, home, q, out, lo, hi):
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    for b in range(lo, hi):
        _kinematics(links, q[b], work, False, pose)
        _compose_home(pose, home, out[b])


@_batch_driver("fk_batch", _MIN_KINEMATICS)
def fk_batch(links, home, q, out, threads):
    if not _all_finite(q):
        return 2
    size = q.shape[0]
    chunks = _chunks(size, _MIN_KINEMATICS, threads)
    if chunks == 1:
        _fk_rows(links, home, q, out, 0, size)
    else:
        for c in prange(chunks):
            _fk_rows(links, home, q, out, c * size // chunks, (c + 1) * size // chunks)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@njit(**_OPTS)
def _copy_jacobian(work, out):
    n = work.shape[0]
    for i in range(n):
        for k in range(6):
            out[k, i] = work[i, k]


@_single_driver("jacobian_one")
def jacobian_one(links, q, out):
    if q.shape[0] != links.shape[0]:
        return -1
    if not _all_finite(q):
        return 2
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    _kinematics(links, q, work, False, pose)
    _copy_jacobian(work, out)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@_jit_cache.one_signature(_ROWS_SIGNATURE["jacobian"], _OPTS)
def _jacobian_rows(links, q, out, lo, hi):
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    for b in range(lo, hi):
        _kinematics(links, q[b], work, False, pose)
        _copy_jacobian(work, out[b])


@_batch_driver("jacobian_batch", _MIN_KINEMATICS, stack=1)
def jacobian_batch(links, q, out, threads):
    if not _all_finite(q):
        return 2
    size = q.shape[0]
    chunks = _chunks(size, _MIN_KINEMATICS, threads)
    if chunks == 1:
        _jacobian_rows(links, q, out, 0, size)
    else:
        for c in prange(chunks):
            _jacobian_rows(links, q, out, c * size // chunks, (c + 1) * size // chunks)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@_single_driver("jdot_qd_one")
def jdot_qd_one(links, q, qd, out):
    n = links.shape[0]
    if q.shape[0] != n or qd.shape[0] != n:
        return -1
    if not _all_finite(q):
        return 2
    if not _all_finite(qd):
        return 3
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    _kinematics(links, q, work, False, pose)
    _jdot_qd(work, qd, out)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@njit(**_OPTS)
def _jdot_qd_rows(links, q, qd, out, lo, hi):
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    for b in range(lo, hi):
        _kinematics(links, q[b], work, False, pose)
        _jdot_qd(work, qd[b], out[b])


@_batch_driver("jdot_qd_batch", _MIN_KINEMATICS, stack=1)
def jdot_qd_batch(links, q, qd, out, threads):
    if not _all_finite(q):
        return 2
    if not _all_finite(qd):
        return 3
    size = q.shape[0]
    chunks = _chunks(size, _MIN_KINEMATICS, threads)
    if chunks == 1:
        _jdot_qd_rows(links, q, qd, out, 0, size)
    else:
        for c in prange(chunks):
            _jdot_qd_rows(links, q, qd, out, c * size // chunks, (c + 1) * size // chunks)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@njit(**_OPTS)
def _shapes_ok(n, a, b, c, gravity):
    return a.shape[0] == n and b.shape[0] == n and c.shape[0] == n and gravity.shape[0] == 3


@njit(**_OPTS)
def _check4(a, b, c, d):
    if not _all_finite(a):
        return 2
    if not _all_finite(b):
        return 3
    if not _all_finite(c):
        return 4
    if not _all_finite(d):
        return 5
    return 0


@_single_driver("dynamics_one")
def inverse_dynamics_one(links, q, qd, qdd, gravity, wrench, has_wrench, friction, out):
    if not _shapes_ok(links.shape[0], q, qd, qdd, gravity) or wrench.shape[0] != 6:
        return -1
    bad = _check4(q, qd, qdd, gravity)
    if bad:
        return bad
    if has_wrench and not _all_finite(wrench):
        return 6
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    _kinematics(links, q, work, True, pose)
    _rnea(links, work, qd, qdd, gravity, wrench, has_wrench, friction, out)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@njit(**_OPTS)
def _inverse_dynamics_rows(links, q, qd, qdd, gravity, wrench, has_wrench, friction, out, lo, hi):
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    for b in range(lo, hi):
        _kinematics(links, q[b], work, True, pose)
        _rnea(links, work, qd[b], qdd[b], gravity, wrench[b if has_wrench else 0], has_wrench, friction, out[b])


@_batch_driver("dynamics_batch", _MIN_DYNAMICS, stack=1)
def inverse_dynamics_batch(links, q, qd, qdd, gravity, wrench, has_wrench, friction, out, threads):
    """``wrench`` has shape (B, 6) (broadcast by the caller) or is ignored."""
    bad = _check4(q, qd, qdd, gravity)
    if bad:
        return bad
    if has_wrench and not _all_finite(wrench):
        return 6
    size = q.shape[0]
    chunks = _chunks(size, _MIN_DYNAMICS, threads)
    if chunks == 1:
        _inverse_dynamics_rows(links, q, qd, qdd, gravity, wrench, has_wrench, friction, out, 0, size)
    else:
        for c in prange(chunks):
            _inverse_dynamics_rows(
                links, q, qd, qdd, gravity, wrench, has_wrench, friction, out,
                c * size // chunks, (c + 1) * size // chunks,
            )  # fmt: skip
    if not _all_finite(out):
        return OVERFLOW
    return 0


@_single_driver("mass_matrix_one")
def mass_matrix_one(links, q, out):
    if q.shape[0] != links.shape[0]:
        return -1
    if not _all_finite(q):
        return 2
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    _kinematics(links, q, work, True, pose)
    _mass_matrix(links, work, out)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@njit(**_OPTS)
def _mass_matrix_rows(links, q, out, lo, hi):
    work = np.empty((links.shape[0], WORK_WIDTH))
    pose = np.empty((3, 4))
    for b in range(lo, hi):
        _kinematics(links, q[b], work, True, pose)
        _mass_matrix(links, work, out[b])


@_batch_driver("mass_matrix_batch", _MIN_DYNAMICS, stack=1)
def mass_matrix_batch(links, q, out, threads):
    if not _all_finite(q):
        return 2
    size = q.shape[0]
    chunks = _chunks(size, _MIN_DYNAMICS, threads)
    if chunks == 1:
        _mass_matrix_rows(links, q, out, 0, size)
    else:
        for c in prange(chunks):
            _mass_matrix_rows(links, q, out, c * size // chunks, (c + 1) * size // chunks)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@_single_driver("dynamics_one")
def forward_dynamics_one(links, q, qd, tau, gravity, wrench, has_wrench, friction, out):
    if not _shapes_ok(links.shape[0], q, qd, tau, gravity) or wrench.shape[0] != 6:
        return -1
    bad = _check4(q, qd, tau, gravity)
    if bad:
        return bad
    if has_wrench and not _all_finite(wrench):
        return 6
    work, square, vecs = new_work(links.shape[0])
    pose = np.empty((3, 4))
    _forward_dynamics(links, q, qd, tau, gravity, wrench, has_wrench, friction, work, square, vecs, pose, out)
    if not _all_finite(out):
        return OVERFLOW
    return 0


@njit(**_OPTS)
def _forward_dynamics_rows(links, q, qd, tau, gravity, wrench, has_wrench, friction, out, lo, hi):
    work, square, vecs = new_work(links.shape[0])
    pose = np.empty((3, 4))
    for b in range(lo, hi):
        _forward_dynamics(
            links,
            q[b],
            qd[b],
            tau[b],
            gravity,
            wrench[b if has_wrench else 0],
            has_wrench,
            friction,
            work,
            square,
            vecs,
            pose,
            out[b],
        )


@_batch_driver("dynamics_batch", _MIN_DYNAMICS, stack=1)
def forward_dynamics_batch(links, q, qd, tau, gravity, wrench, has_wrench, friction, out, threads):
    bad = _check4(q, qd, tau, gravity)
    if bad:
        return bad
    if has_wrench and not _all_finite(wrench):
        return 6
    size = q.shape[0]
    chunks = _chunks(size, _MIN_DYNAMICS, threads)
    if chunks == 1:
        _forward_dynamics_rows(links, q, qd, tau, gravity, wrench, has_wrench, friction, out, 0, size)
    else:
        for c in prange(chunks):
            _forward_dynamics_rows(
                links, q, qd, tau, gravity, wrench, has_wrench, friction, out,
                c * size // chunks, (c + 1) * size // chunks,
            )  # fmt: skip
    if not _all_finite(out):
        return OVERFLOW
    return 0


# Below this sigma_min (geometry.SINGULAR_TOL) an undamped solve may be non-finite: documented, not an overflow.
_SINGULAR_TOL = 1e-8


@njit(inline="always", **_OPTS)
def _twist_control_overflowed(tau, sigma, damping):
    """A twist-control result that overflowed: ``sigma_min`` not finite (a Jacobian of NaN at ``q = 1e300``),
    or a non-finite torque where ``J`` is not singular (``sigma_min >= SINGULAR_TOL``, or damped)."""
    if not math.isfinite(sigma):
        return True
    if _all_finite(tau):
        return False
    return damping > 0.0 or sigma >= _SINGULAR_TOL


@_single_driver("twist_control_one")
def twist_control_one(links, q, qd, twist_rate, twist_gain, gravity, friction, damping, tau, sigma):
    if (
        links.shape[0] != 6
        or not _shapes_ok(6, q, qd, twist_rate, gravity)
        or not damping >= 0.0
        or not math.isfinite(twist_gain)
    ):
        return -1
    bad = _check4(q, qd, twist_rate, gravity)
    if bad:
        return bad
    work, _, vecs = new_work(links.shape[0])
    pose = np.empty((3, 4))
    svd = np.empty((SVD_ROWS, 6))
    sigma[0] = _twist_control(
        links, q, qd, twist_rate, twist_gain, gravity, friction, damping, work, vecs, pose, svd, tau
    )
    if _twist_control_overflowed(tau, sigma[0], damping):
        return OVERFLOW
    return 0


@njit(**_OPTS)
def _twist_control_rows(links, q, qd, twist_rate, twist_gain, gravity, friction, damping, tau, sigma, lo, hi):
    work, _, vecs = new_work(links.shape[0])
    pose = np.empty((3, 4))
    svd = np.empty((SVD_ROWS, 6))
    for b in range(lo, hi):
        sigma[b] = _twist_control(
            links, q[b], qd[b], twist_rate[b], twist_gain, gravity, friction, damping, work, vecs, pose, svd, tau[b]
        )


@_batch_driver("twist_control_batch", _MIN_DYNAMICS, stack=1)
def twist_control_batch(links, q, qd, twist_rate, twist_gain, gravity, friction, damping, tau, sigma, threads):
    bad = _check4(q, qd, twist_rate, gravity)
    if bad:
        return bad
    size = q.shape[0]
    chunks = _chunks(size, _MIN_DYNAMICS, threads)
    if chunks == 1:
        _twist_control_rows(links, q, qd, twist_rate, twist_gain, gravity, friction, damping, tau, sigma, 0, size)
    else:
        for c in prange(chunks):
            _twist_control_rows(
                links, q, qd, twist_rate, twist_gain, gravity, friction, damping, tau, sigma,
                c * size // chunks, (c + 1) * size // chunks,
            )  # fmt: skip
    for b in range(size):
        if _twist_control_overflowed(tau[b], sigma[b], damping):
            return OVERFLOW
    return 0


@_single_driver("rk4_one")
def rk4_one(links, q, qd, tau, gravity, dt, substeps, friction, q_out, qd_out):
    if not _shapes_ok(links.shape[0], q, qd, tau, gravity) or not (dt > 0.0 and math.isfinite(dt)) or substeps < 1:
        return -1
    bad = _check4(q, qd, tau, gravity)
    if bad:
        return bad
    work, square, vecs = new_work(links.shape[0])
    pose = np.empty((3, 4))
    _rk4(links, q, qd, tau, dt, substeps, gravity, friction, work, square, vecs, pose, q_out, qd_out)
    if not (_all_finite(q_out) and _all_finite(qd_out)):
        return OVERFLOW
    return 0


@njit(**_OPTS)
def _rk4_rows(links, q, qd, tau, gravity, dt, substeps, friction, q_out, qd_out, lo, hi):
    work, square, vecs = new_work(links.shape[0])
    pose = np.empty((3, 4))
    for b in range(lo, hi):
        _rk4(links, q[b], qd[b], tau[b], dt, substeps, gravity, friction, work, square, vecs, pose, q_out[b], qd_out[b])


@_batch_driver("rk4_batch", _MIN_DYNAMICS, stack=1, per_state=lambda a: 4 * a[6])
def rk4_batch(links, q, qd, tau, gravity, dt, substeps, friction, q_out, qd_out, threads):
    bad = _check4(q, qd, tau, gravity)
    if bad:
        return bad
    size = q.shape[0]
    # one RK4 substep is four forward dynamics
    chunks = _chunks(size * 4 * substeps, _MIN_DYNAMICS, threads)
    if chunks == 1:
        _rk4_rows(links, q, qd, tau, gravity, dt, substeps, friction, q_out, qd_out, 0, size)
    else:
        chunks = min(chunks, size)
        for c in prange(chunks):
            _rk4_rows(
                links, q, qd, tau, gravity, dt, substeps, friction, q_out, qd_out,
                c * size // chunks, (c + 1) * size // chunks,
            )  # fmt: skip
    if not (_all_finite(q_out) and _all_finite(qd_out)):
        return OVERFLOW
    return 0


@_single_driver("twist_control_task_one")
def twist_control_task_one(
    links, home, q, qd, twist_rate, twist_gain, gravity, friction, damping, rows, tool_frame, weighted, qdd0, tau,
    sigma,
):  # fmt: skip
    n = links.shape[0]
    k = rows.shape[0]
    if (
        not _shapes_ok(n, q, qd, qdd0, gravity)
        or twist_rate.shape[0] != 6
        or rows.shape[1] != 6
        or k < 1
        or k > n
        or tau.shape[0] != n
        or not damping >= 0.0
        or not math.isfinite(twist_gain)
    ):
        return -1
    bad = _check4(q, qd, twist_rate, gravity)
    if bad:
        return bad
    if not _all_finite(qdd0):
        return 6
    if not _all_finite(rows):
        return 7
    work, square, vecs = new_work(n)
    pose = np.empty((3, 4))
    sigma[0] = _twist_control_task(
        links, home, q, qd, twist_rate, twist_gain, gravity, friction, damping, rows, tool_frame, weighted, qdd0,
        work, square, vecs, pose, tau,
    )  # fmt: skip
    return 0
