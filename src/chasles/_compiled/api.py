"""The fast path: compiled recursive algorithms for control loops and large batches.

The same quantities as :mod:`chasles.robot` and :mod:`chasles.dynamics` (which
stay the readable reference), computed by numba-compiled kernels
(:mod:`chasles._kernels`): O(n) forward kinematics and recursive Newton-Euler,
composite rigid bodies for the mass matrix, a hand-written Cholesky solve, and
the geodesic law's step ``J qdd* = dV/dt* - Jdot qd`` solved through a 6x6
one-sided Jacobi SVD that also yields the smallest singular value of ``J``.
Every function takes one state (``q`` of shape ``(n,)``) or a stack
(``(..., n)``, broadcast against the other arguments) and runs the same
compiled code either way; a stack runs in one compiled loop.

numba is imported on the first call of a function of this module, not by
``import chasles``. Kernels are compiled once and cached on disk
(``cache=True``), so a new process pays only the cache load on its first call.

The robot is packed into flat arrays once and cached on the robot object (a
:class:`~chasles.robot.SerialRobot` is immutable, so the cache never goes
stale and dies with the robot). Inputs are checked here
(types, shapes; finiteness inside the compiled driver, before any arithmetic,
because ``np.isfinite(x).all()`` alone costs about 1 us per array); a bad value
raises a :class:`~chasles.errors.ArgumentError` (a ``ValueError``) that names
the argument.

Examples
--------
>>> import numpy as np
>>> from chasles import SerialRobot, SpatialInertia, fast, se3
>>> link = SpatialInertia.from_mass_com_inertia(1.0, [0.5, 0, 0], np.eye(3) * 0.01)
>>> robot = SerialRobot.from_screws(
...     [se3.screw([0, 0, 1], [0, 0, 0])], home_pose=np.eye(4), inertias=[link.matrix]
... )
>>> fast.inverse_dynamics(robot, [0.0], [0.0], [1.0]).round(12).tolist()  # (0.01 + 1 * 0.5^2) * 1
[0.26]
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from ..errors import ArgumentError, ArgumentTypeError, NonfiniteResultError
from ..se3 import GRAVITY

__all__ = [
    "exp",
    "log",
    "fk",
    "forward_dynamics",
    "geodesic_rates",
    "inverse_dynamics",
    "jacobian",
    "jacobian_rate_qd",
    "mass_matrix",
    "rk4_step",
    "twist_control_task_torque",
    "twist_control_torque",
]

_F64 = np.dtype(np.float64)
# chasles._kernels, imported (with numba) on first use; Any: its numba dispatchers carry no static types
_kernels: Any = None
_GRAVITY = np.array(GRAVITY)  # writable copy: numba types read-only arrays separately
_NO_WRENCH = np.zeros(6)
_NO_WRENCH_STACK = np.zeros((1, 6))
#: A chasles.SerialRobot: the model layer is above this one, so the type is not imported here.
_Robot = Any


def _k():
    global _kernels
    if _kernels is None:
        from . import kernels

        _kernels = kernels
    return _kernels


def _k_law(square: bool = False):
    """chasles._law_kernels (the compiled control step of a twist law), imported on first use, with the step
    a law uses compiled (``law_step_square_one`` for six joints and the full task when ``square``)."""
    from . import jit_cache as _jit_cache
    from . import law_kernels as _law_kernels

    _jit_cache.compiled(_law_kernels, _law_kernels.step_kernel_name(square))  # before a caller keeps a reference
    return _law_kernels


# ------------------------------------------------------------------ packing
class _Packed(NamedTuple):
    links: np.ndarray  # (n, LINK_WIDTH), see chasles._kernels
    home: np.ndarray  # (4, 4)
    n: int
    has_dynamics: bool
    name: str


# The packed arrays are cached on the robot itself, under this attribute (a
# SerialRobot is immutable, so they never go stale; they die with the robot).
_CACHE = "_fast_packed"
# What packing reads of a robot.
_ROBOT_FIELDS = (
    "screws",
    "home_pose",
    "inertias",
    "armature",
    "viscous",
    "coulomb",
    "coulomb_velocity",
    "has_dynamics",
)


def _cached(robot) -> _Packed | None:
    """The robot's packed arrays if already packed (cheap: one attribute read)."""
    p = getattr(robot, _CACHE, None)
    return p if type(p) is _Packed else None


def _packed(robot) -> _Packed:
    p = _cached(robot)
    return p if p is not None else _pack(robot)


def _pack(robot) -> _Packed:
    # A SerialRobot by its fields: this layer sits below the model and never imports it.
    if not all(hasattr(robot, key) for key in _ROBOT_FIELDS):
        raise ArgumentTypeError(f"robot must be a chasles.SerialRobot, got {type(robot).__name__}")
    k = _k()
    n = robot.n
    links = np.zeros((n, k.LINK_WIDTH))
    links[:, :6] = robot.screws
    if robot.inertias is not None:
        N = robot.inertias
        m = N[:, 3, 3]
        mC = 0.5 * (N[:, :3, 3:] - np.swapaxes(N[:, :3, 3:], -1, -2))  # m skew(c)
        c = np.stack([mC[:, 2, 1], mC[:, 0, 2], mC[:, 1, 0]], axis=-1) / m[:, None]
        cc = np.einsum("ni,nj->nij", c, c)
        Io = 0.5 * (N[:, :3, :3] + np.swapaxes(N[:, :3, :3], -1, -2))
        # Io = Ic - m C C = Ic + m (|c|^2 I - c c'), so Ic = Io - m (|c|^2 I - c c')
        Ic = Io - m[:, None, None] * (np.einsum("ni,ni->n", c, c)[:, None, None] * np.eye(3) - cc)
        links[:, k.L_MASS] = m
        links[:, k.L_COM : k.L_COM + 3] = c
        links[:, k.L_IC : k.L_IC + 6] = Ic[:, [0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]
    links[:, k.L_ARM] = robot.armature
    links[:, k.L_VISC] = robot.viscous
    links[:, k.L_COUL] = robot.coulomb
    links[:, k.L_CVEL] = robot.coulomb_velocity
    packed = _Packed(links, np.array(robot.home_pose), n, robot.has_dynamics, robot.name)
    object.__setattr__(robot, _CACHE, packed)  # the dataclass is frozen; the cache is not a field
    return packed


def _require_dynamics(p: _Packed) -> None:
    if not p.has_dynamics:
        raise ArgumentError(f"{p.name!r} has no link inertias; dynamics need a robot built with inertias=")


# --------------------------------------------------------------- validation
def _array(x, name: str) -> np.ndarray:
    """``x`` as a writable C-contiguous float64 array (itself when it already is one)."""
    if type(x) is np.ndarray and x.dtype is _F64:
        flags = x.flags
        if flags.c_contiguous and flags.writeable:
            return x
    # se3.as_real_array refuses complex (np.array(x, float) would silently
    # drop the imaginary part), boolean and non-numeric input, naming it.
    return np.array(se3.as_real_array(x, name), dtype=np.float64, order="C")


def _flag(value, name: str = "friction") -> bool:
    # bool("no") is True: only a real boolean is a flag.
    if not isinstance(value, bool | np.bool_):
        raise ArgumentTypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _gravity(gravity) -> np.ndarray:
    if gravity is GRAVITY:
        return _GRAVITY
    g = _array(gravity, "gravity")
    if g.shape != (3,):
        raise ArgumentError(f"gravity must have shape (3,), m/s^2 in the base frame, got shape {g.shape}")
    return g


def _stack(items):
    """Broadcast ``(array, name, width)`` items over their leading axes.

    Returns the batch shape and each array as a C-contiguous ``(B, width)``.
    """
    shapes = []
    for a, name, width in items:
        if a.ndim == 0 or a.shape[-1] != width:
            raise ArgumentError(f"{name} must have shape (..., {width}), got shape {a.shape}")
        shapes.append(a.shape[:-1])
    try:
        batch = np.broadcast_shapes(*shapes)
    except ValueError:
        described = ", ".join(f"{name} {a.shape}" for a, name, _ in items)
        raise ArgumentError(f"the leading (batch) axes of the inputs do not broadcast: {described}") from None
    size = math.prod(batch)
    out = []
    for a, _, width in items:
        if a.shape[:-1] == batch:
            out.append(a.reshape(size, width))
        else:
            out.append(np.array(np.broadcast_to(a, batch + (width,)), order="C").reshape(size, width))
    return batch, out


def _raise_nonfinite(code: int, names, values) -> None:
    if code < 0:  # the checks above should have caught it
        raise ArgumentError(f"invalid input to a chasles.fast kernel: {', '.join(names)}")
    if code == _kernels.OVERFLOW:
        described = ", ".join(f"{n} = {np.asarray(v).tolist()}" for n, v in zip(names, values, strict=False))
        raise NonfiniteResultError(f"the result overflows: the inputs are too large ({described})")
    name = names[code - 2]
    value = values[code - 2]
    raise ArgumentError(f"{name} must be finite, got {np.asarray(value).tolist()}")


def _check_n(p: _Packed, a: np.ndarray, name: str) -> None:
    if a.ndim == 0 or a.shape[-1] != p.n:
        raise ArgumentError(f"{name} must have shape (..., {p.n}) for this {p.n}-joint robot, got shape {a.shape}")


# --------------------------------------------------------------- kinematics
def _fk_checked(robot, q) -> np.ndarray:
    """Tool pose ``e^{q1 s1} ... e^{qn sn} M``.

    Parameters
    ----------
    robot : SerialRobot
        The robot (joint screws and home pose).
    q : array_like, shape (..., n)
        Joint coordinates, rad (m for prismatic joints).

    Returns
    -------
    numpy.ndarray, shape (..., 4, 4)
        As :meth:`SerialRobot.fk`.
    """
    p = _packed(robot)
    q = _array(q, "q")
    k = _kernels
    if q.shape == (p.n,):
        out = np.empty((4, 4))
        code = k.fk_one(p.links, p.home, q, out)
    else:
        _check_n(p, q, "q")
        batch, (Q,) = _stack([(q, "q", p.n)])
        out = np.empty((Q.shape[0], 4, 4))
        code = k.fk_batch(p.links, p.home, Q, out)
        out = out.reshape(batch + (4, 4))
    if code:
        _raise_nonfinite(code, ("q",), (q,))
    return out


def _jacobian_checked(robot, q) -> np.ndarray:
    """Spatial Jacobian: the current joint screws ``s_i(q)`` as columns.

    Parameters
    ----------
    robot : SerialRobot
        The robot (joint screws).
    q : array_like, shape (..., n)
        Joint coordinates, rad (m for prismatic joints).

    Returns
    -------
    numpy.ndarray, shape (..., 6, n)
        As :meth:`SerialRobot.jacobian`; ``(omega, v)`` rows, base frame.
    """
    p = _packed(robot)
    q = _array(q, "q")
    k = _kernels
    if q.shape == (p.n,):
        out = np.empty((6, p.n))
        code = k.jacobian_one(p.links, q, out)
    else:
        _check_n(p, q, "q")
        batch, (Q,) = _stack([(q, "q", p.n)])
        out = np.empty((Q.shape[0], 6, p.n))
        code = k.jacobian_batch(p.links, Q, out)
        out = out.reshape(batch + (6, p.n))
    if code:
        _raise_nonfinite(code, ("q",), (q,))
    return out


def _jacobian_rate_qd_checked(robot, q, qd) -> np.ndarray:
    """``Jdot(q, qd) qd = sum_i qd_i [V_{i-1}, s_i]``, the velocity-product part of ``dV/dt``.

    Parameters
    ----------
    robot : SerialRobot
        The robot (joint screws).
    q, qd : array_like, shape (..., n)
        rad, rad/s (m, m/s).

    Returns
    -------
    numpy.ndarray, shape (..., 6)
        ``robot.jacobian_rate(q, qd) @ qd``; spatial, base frame, 1/s^2 and m/s^2.
    """
    p = _packed(robot)
    q = _array(q, "q")
    qd = _array(qd, "qd")
    k = _kernels
    n = p.n
    if q.shape == (n,) and qd.shape == (n,):
        out = np.empty(6)
        code = k.jdot_qd_one(p.links, q, qd, out)
    else:
        _check_n(p, q, "q")
        _check_n(p, qd, "qd")
        batch, (Q, QD) = _stack([(q, "q", n), (qd, "qd", n)])
        out = np.empty((Q.shape[0], 6))
        code = k.jdot_qd_batch(p.links, Q, QD, out)
        out = out.reshape(batch + (6,))
    if code:
        _raise_nonfinite(code, ("q", "qd"), (q, qd))
    return out


# ----------------------------------------------------------------- dynamics
def _wrench_single(wrench):
    if wrench is None:
        return _NO_WRENCH, False
    w = _array(wrench, "wrench")
    if w.shape != (6,):
        return w, None  # not single
    return w, True


def _dynamics_call(robot, q, qd, x, x_name, gravity, wrench, friction, one, many):
    p = _packed(robot)
    _require_dynamics(p)
    n = p.n
    q = _array(q, "q")
    qd = _array(qd, "qd")
    x = _array(x, x_name)
    g = _gravity(gravity)
    w, has_wrench = _wrench_single(wrench)
    names = ("q", "qd", x_name, "gravity", "wrench")
    if has_wrench is not None and q.shape == (n,) and qd.shape == (n,) and x.shape == (n,):
        out = np.empty(n)
        code = one(p.links, q, qd, x, g, w, has_wrench, _flag(friction), out)
    else:
        _check_n(p, q, "q")
        _check_n(p, qd, "qd")
        _check_n(p, x, x_name)
        items = [(q, "q", n), (qd, "qd", n), (x, x_name, n)]
        if wrench is not None:
            items.append((w, "wrench", 6))
        batch, arrays = _stack(items)
        W = arrays[3] if wrench is not None else _NO_WRENCH_STACK
        out = np.empty((arrays[0].shape[0], n))
        code = many(p.links, *arrays[:3], g, W, wrench is not None, _flag(friction), out)
        out = out.reshape(batch + (n,))
    if code:
        _raise_nonfinite(code, names, (q, qd, x, g, w))
    return out


def _inverse_dynamics_checked(robot, q, qd, qdd, gravity=GRAVITY, wrench=None, friction: bool = True) -> np.ndarray:
    """Joint torques that produce ``qdd`` at ``(q, qd)``: recursive Newton-Euler.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias.
    q, qd, qdd : array_like, shape (..., n)
        Joint positions (rad, m), velocities and accelerations; broadcast.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    wrench : array_like, shape (6,) or (..., 6), optional
        Wrench the environment applies to the tool, ``(moment about the base
        origin, force)``, N m and N, base frame.
    friction : bool
        Include viscous ``mu qd`` and Coulomb ``coulomb sign(qd)`` friction.

    Returns
    -------
    numpy.ndarray, shape (..., n)
        N m (N); equals :func:`chasles.dynamics.inverse_dynamics`.
    """
    _k()
    return _dynamics_call(
        robot,
        q,
        qd,
        qdd,
        "qdd",
        gravity,
        wrench,
        friction,
        _kernels.inverse_dynamics_one,
        _kernels.inverse_dynamics_batch,
    )


def _forward_dynamics_checked(robot, q, qd, tau, gravity=GRAVITY, wrench=None, friction: bool = True) -> np.ndarray:
    """Joint accelerations under torques ``tau``: ``A^-1 (tau - ID(q, qd, 0))``.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias.
    q, qd, tau : array_like, shape (..., n)
        rad, rad/s, N m (m, m/s, N); broadcast.
    gravity : array_like, shape (3,)
        Gravitational acceleration in the base frame, m/s^2.
    wrench : array_like, shape (6,) or (..., 6), optional
        As in :func:`inverse_dynamics`.
    friction : bool
        Include the robot's friction (viscous and Coulomb).

    Returns
    -------
    numpy.ndarray, shape (..., n)
        rad/s^2 (m/s^2); equals :func:`chasles.dynamics.forward_dynamics`.
    """
    _k()
    return _dynamics_call(
        robot,
        q,
        qd,
        tau,
        "tau",
        gravity,
        wrench,
        friction,
        _kernels.forward_dynamics_one,
        _kernels.forward_dynamics_batch,
    )


def _mass_matrix_checked(robot, q) -> np.ndarray:
    """Mass matrix ``A(q)`` by composite rigid bodies, armature on the diagonal.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias.
    q : array_like, shape (..., n)
        Joint coordinates, rad (m for prismatic joints).

    Returns
    -------
    numpy.ndarray, shape (..., n, n)
        kg m^2 (kg); equals :func:`chasles.dynamics.mass_matrix`.
    """
    p = _packed(robot)
    _require_dynamics(p)
    q = _array(q, "q")
    k = _kernels
    n = p.n
    if q.shape == (n,):
        out = np.empty((n, n))
        code = k.mass_matrix_one(p.links, q, out)
    else:
        _check_n(p, q, "q")
        batch, (Q,) = _stack([(q, "q", n)])
        out = np.empty((Q.shape[0], n, n))
        code = k.mass_matrix_batch(p.links, Q, out)
        out = out.reshape(batch + (n, n))
    if code:
        _raise_nonfinite(code, ("q",), (q,))
    return out


def _gains(damping, twist_gain, convert):
    """``(damping, twist_gain)`` converted by ``convert(value, name)``, each checked after its conversion."""
    damping = convert(damping, "damping")
    if not damping >= 0.0 or damping == math.inf:
        raise ArgumentError(f"damping must be finite and non-negative, got {damping!r}")
    twist_gain = convert(twist_gain, "twist_gain")
    if not math.isfinite(twist_gain):
        raise ArgumentError(f"twist_gain must be finite, got {twist_gain!r}")
    return damping, twist_gain


def _as_float(value, name: str) -> float:
    return float(value)


def _twist_control_not_six(p, robot, q, qd, twist_rate, gravity, friction, damping, twist_gain):
    """:func:`twist_control_torque` of a robot of ``n != 6`` joints: one state, through the task law (n > 6)."""
    q, qd, rate = _array(q, "q"), _array(qd, "qd"), _array(twist_rate, "twist_rate")
    if q.shape != (p.n,) or qd.shape != (p.n,) or rate.shape != (6,):
        raise ArgumentError(
            f"twist_control_torque of the {p.n}-joint {p.name!r} takes one state: q, qd of shape ({p.n},) "
            f"and twist_rate of shape (6,), got {q.shape}, {qd.shape}, {rate.shape}"
        )
    if p.n < 6:
        raise ArgumentError(
            f"{p.name!r} has {p.n} joints, fewer than the 6 rows of a full twist rate; "
            "use twist_control_task_torque with at most that many task rows"
        )
    return twist_control_task_torque(
        robot, q, qd, rate, np.eye(6), gravity=gravity, friction=friction, damping=damping, twist_gain=twist_gain
    )


def _twist_control_torque_checked(
    robot,
    q,
    qd,
    twist_rate,
    gravity=GRAVITY,
    friction: bool = True,
    damping: float = 0.0,
    twist_gain: float = 0.0,
):
    """Torque that gives the tool the spatial twist rate ``dV/dt = twist_rate``.

    The geodesic laws' fast step: solve ``J(q) qdd* = twist_rate - Jdot qd``
    (or, with ``damping > 0``, the damped least squares
    ``qdd* = J'(J J' + damping^2 I)^-1 (twist_rate - Jdot qd)``), then
    ``tau = ID(q, qd, qdd*)`` with armature, gravity and, if ``friction``,
    the robot's friction. ``J`` is factored by a 6x6 one-sided Jacobi SVD,
    which also gives its smallest singular value.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias; 6 joints (more: see Returns).
    q, qd : array_like, shape (..., 6)
        Joint coordinates and rates: rad, rad/s (m, m/s).
    twist_rate : array_like, shape (..., 6)
        Commanded ``dV/dt``, spatial, base frame, ``(omega, v)`` order,
        1/s^2 and m/s^2.
    gravity : array_like, shape (3,)
        Gravitational acceleration in the base frame, m/s^2.
    friction : bool
        Add the robot's friction at ``qd`` to the torque.
    damping : float
        Damping ``lambda >= 0`` of the least squares (units of ``J``'s
        singular values); 0 solves exactly.
    twist_gain : float
        ``k``, 1/s: the commanded rate is ``twist_rate - k V`` with the tool
        twist ``V = J(q) qd`` computed inside, so the laws that are affine in
        ``V`` (geodesic, stabilised, accelerating) take one call.

    Returns
    -------
    tau : numpy.ndarray, shape (..., 6)
        N m (N). Not finite where ``J`` is exactly singular and ``damping == 0``.
        For a robot of ``n > 6`` joints (one state only): shape ``(n,)``, the
        dynamically consistent solution of :func:`twist_control_task_torque`
        with the full task and no null-space acceleration.
    sigma_min : numpy.ndarray, shape (...)
        Smallest singular value of ``J(q)`` (a float array of shape () for
        one state); compare it with a threshold such as
        :data:`chasles.geometry.SINGULAR_TOL` to detect singularity.

    Raises
    ------
    chasles.errors.ArgumentError
        If the robot has fewer than 6 joints, on bad shapes, non-finite input
        or a negative damping.
    """
    p = _packed(robot)
    _require_dynamics(p)
    if p.n != 6:
        return _twist_control_not_six(p, robot, q, qd, twist_rate, gravity, friction, damping, twist_gain)
    q = _array(q, "q")
    qd = _array(qd, "qd")
    rate = _array(twist_rate, "twist_rate")
    g = _gravity(gravity)
    damping, twist_gain = _gains(damping, twist_gain, se3.as_real)
    tau, sigma, code = _twist_control_call(p, q, qd, rate, g, _flag(friction), damping, twist_gain)
    if code:
        _raise_nonfinite(code, ("q", "qd", "twist_rate", "gravity"), (q, qd, rate, g))
    return tau, sigma


def _twist_control_call(p, q, qd, rate, g, friction, damping, twist_gain):
    """The six-joint twist law's driver on one state or a broadcast stack: ``(tau, sigma_min, code)``."""
    k = _kernels
    if q.shape == (6,) and qd.shape == (6,) and rate.shape == (6,):
        tau = np.empty(6)
        sigma = np.empty(1)
        code = k.twist_control_one(p.links, q, qd, rate, twist_gain, g, friction, damping, tau, sigma)
        return tau, sigma[0], code
    batch, (Q, QD, RATE) = _stack([(q, "q", 6), (qd, "qd", 6), (rate, "twist_rate", 6)])
    tau = np.empty((Q.shape[0], 6))
    sigma = np.empty(Q.shape[0])
    code = k.twist_control_batch(p.links, Q, QD, RATE, twist_gain, g, friction, damping, tau, sigma)
    return tau.reshape(batch + (6,)), sigma.reshape(batch), code


def _rk4_step_checked(robot, q, qd, tau, dt, substeps: int = 1, gravity=GRAVITY, friction: bool = True):
    """Advance ``(q, qd)`` by ``dt`` under constant ``tau``: classical RK4 of the forward dynamics.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias.
    q, qd, tau : array_like, shape (..., n)
        rad, rad/s, N m (m, m/s, N); broadcast.
    dt : float
        Step, s, positive.
    substeps : int
        Number of equal RK4 steps of ``dt / substeps`` taken (>= 1).
    gravity : array_like, shape (3,)
        Gravitational acceleration in the base frame, m/s^2.
    friction : bool
        Include the robot's friction (viscous and Coulomb).

    Returns
    -------
    q_new, qd_new : numpy.ndarray, shape (..., n)
    """
    p = _packed(robot)
    _require_dynamics(p)
    n = p.n
    q = _array(q, "q")
    qd = _array(qd, "qd")
    tau = _array(tau, "tau")
    g = _gravity(gravity)
    dt = se3.as_real(dt, "dt")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ArgumentError(f"dt must be a positive finite time step in s, got {dt!r}")
    if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or substeps < 1:
        raise ArgumentError(f"substeps must be an integer >= 1, got {substeps!r}")
    substeps = int(substeps)
    k = _kernels
    if q.shape == (n,) and qd.shape == (n,) and tau.shape == (n,):
        q_new = np.empty(n)
        qd_new = np.empty(n)
        code = k.rk4_one(p.links, q, qd, tau, g, dt, substeps, _flag(friction), q_new, qd_new)
    else:
        _check_n(p, q, "q")
        _check_n(p, qd, "qd")
        _check_n(p, tau, "tau")
        batch, (Q, QD, T) = _stack([(q, "q", n), (qd, "qd", n), (tau, "tau", n)])
        q_new = np.empty_like(Q)
        qd_new = np.empty_like(QD)
        code = k.rk4_batch(p.links, Q, QD, T, g, dt, substeps, _flag(friction), q_new, qd_new)
        q_new = q_new.reshape(batch + (n,))
        qd_new = qd_new.reshape(batch + (n,))
    if code:
        _raise_nonfinite(code, ("q", "qd", "tau", "gravity"), (q, qd, tau, g))
    return q_new, qd_new


# ------------------------------------------------------------ the fast path
# A call with a packed robot and plain float64 arrays goes straight to the
# compiled single-state driver, which checks shapes and finiteness itself
# (returning a non-zero code) and accepts no other argument types (numba
# raises TypeError). On either, the checked path above converts, validates
# and raises a ValueError that says what is wrong, or runs the batch driver.
# This keeps a 6-joint call within about 1 us of the kernel's own time. Only a
# 1-D ndarray is tried on the single-state driver: numba's refusal of other
# types costs 0.1-0.5 ms, so a stack or a list goes straight to the checks.


def fk(robot: _Robot, q: ArrayLike) -> np.ndarray:
    p = _cached(robot)
    if p is not None and type(q) is np.ndarray and q.ndim == 1:
        out = np.empty((4, 4))
        try:
            if _kernels.fk_one(p.links, p.home, q, out) == 0:
                return out
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return _fk_checked(robot, q)


def jacobian(robot: _Robot, q: ArrayLike) -> np.ndarray:
    p = _cached(robot)
    if p is not None and type(q) is np.ndarray and q.ndim == 1:
        links = p.links
        out = np.empty((6, links.shape[0]))
        try:
            if _kernels.jacobian_one(links, q, out) == 0:
                return out
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return _jacobian_checked(robot, q)


def geodesic_rates(robot: _Robot, q: np.ndarray, screw: np.ndarray) -> np.ndarray | None:
    """``q'`` of the geodesic ODE ``J(q) q' = screw`` at one configuration (least-norm beyond 6 joints).

    Parameters
    ----------
    robot : SerialRobot
        Six or more joints.
    q : numpy.ndarray, shape (n,)
        Joint coordinates, rad (m), float64.
    screw : numpy.ndarray, shape (6,)
        The screw ``S``, float64.

    Returns
    -------
    numpy.ndarray, shape (n,) or None
        The rates; None where the system is singular.
    """
    from . import geodesic_kernels

    p = _packed(robot)
    out = np.empty(p.n)
    if geodesic_kernels.geodesic_rates(p.links, q, screw, out) != 0 or not np.all(np.isfinite(out)):
        return None
    return out


def jacobian_rate_qd(robot: _Robot, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
    p = _cached(robot)
    if p is not None and type(q) is np.ndarray and q.ndim == 1:
        out = np.empty(6)
        try:
            if _kernels.jdot_qd_one(p.links, q, qd, out) == 0:
                return out
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return _jacobian_rate_qd_checked(robot, q, qd)


def inverse_dynamics(
    robot: _Robot,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    wrench: ArrayLike | None = None,
    friction: bool = True,
) -> np.ndarray:
    p = _cached(robot)
    if (
        p is not None
        and wrench is None
        and p.has_dynamics
        and type(friction) is bool
        and type(q) is np.ndarray
        and q.ndim == 1
    ):
        links = p.links
        out = np.empty(links.shape[0])
        try:
            g = _GRAVITY if gravity is GRAVITY else gravity
            if _kernels.inverse_dynamics_one(links, q, qd, qdd, g, _NO_WRENCH, False, friction, out) == 0:
                return out
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return _inverse_dynamics_checked(robot, q, qd, qdd, gravity, wrench, friction)


def forward_dynamics(
    robot: _Robot,
    q: ArrayLike,
    qd: ArrayLike,
    tau: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    wrench: ArrayLike | None = None,
    friction: bool = True,
) -> np.ndarray:
    p = _cached(robot)
    if (
        p is not None
        and wrench is None
        and p.has_dynamics
        and type(friction) is bool
        and type(q) is np.ndarray
        and q.ndim == 1
    ):
        links = p.links
        out = np.empty(links.shape[0])
        try:
            g = _GRAVITY if gravity is GRAVITY else gravity
            if _kernels.forward_dynamics_one(links, q, qd, tau, g, _NO_WRENCH, False, friction, out) == 0:
                return out
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return _forward_dynamics_checked(robot, q, qd, tau, gravity, wrench, friction)


def mass_matrix(robot: _Robot, q: ArrayLike) -> np.ndarray:
    p = _cached(robot)
    if p is not None and p.has_dynamics and type(q) is np.ndarray and q.ndim == 1:
        links = p.links
        n = links.shape[0]
        out = np.empty((n, n))
        try:
            if _kernels.mass_matrix_one(links, q, out) == 0:
                return out
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return _mass_matrix_checked(robot, q)


def twist_control_torque(
    robot: _Robot,
    q: ArrayLike,
    qd: ArrayLike,
    twist_rate: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    friction: bool = True,
    damping: float = 0.0,
    twist_gain: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    p = _cached(robot)
    if (
        p is not None
        and p.has_dynamics
        and type(friction) is bool
        and type(q) is np.ndarray
        and q.ndim == 1
        and isinstance(damping, float)
        and damping != math.inf
    ):
        tau = np.empty(6)
        sigma = np.empty(1)
        try:
            g = _GRAVITY if gravity is GRAVITY else gravity
            links = p.links
            if _kernels.twist_control_one(links, q, qd, twist_rate, twist_gain, g, friction, damping, tau, sigma) == 0:
                return tau, sigma[0]
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return _twist_control_torque_checked(robot, q, qd, twist_rate, gravity, friction, damping, twist_gain)


def twist_control_task_torque(
    robot: _Robot,
    q: ArrayLike,
    qd: ArrayLike,
    twist_rate: ArrayLike,
    rows: ArrayLike,
    *,
    tool_frame: bool = False,
    weighted: bool = True,
    qdd0: ArrayLike | None = None,
    gravity: ArrayLike = GRAVITY,
    friction: bool = True,
    damping: float = 0.0,
    twist_gain: float = 0.0,
) -> tuple[np.ndarray, float]:
    """Torque that holds chosen rows of the tool's twist rate, for any number of joints.

    With ``T`` the task map (``rows``, k x 6, applied to the spatial twist, or
    ``rows Ad(g^-1)``: rows of the tool-frame twist at the tool point, when
    ``tool_frame``), ``J_t = T J`` (k x n, ``k <= n``) and
    ``r = T (twist_rate - twist_gain V - Jdot qd)``, the commanded joint
    acceleration is::

        qdd* = J# r + (I - J# J_t) qdd0,   J# = W^-1 J_t' (J_t W^-1 J_t' + damping^2 I)^-1

    with ``W = A(q)`` (the mass matrix: dynamically consistent) when
    ``weighted``, else ``W = I`` (the pseudo-inverse), and
    ``tau = ID(q, qd, qdd*)``. Undamped, ``J_t J# = I`` and ``J_t (I - J# J_t) = 0``,
    so ``T dV/dt = T (twist_rate - twist_gain V)`` exactly whatever ``qdd0``.
    One compiled kernel (mass matrix by composite rigid bodies, Cholesky,
    one-sided Jacobi for the singular value, recursive Newton-Euler) serves
    every ``n`` and ``k``.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias, ``n >= k`` joints.
    q, qd : array_like, shape (n,)
        Joint coordinates and rates: rad, rad/s (m, m/s).
    twist_rate : array_like, shape (6,)
        Commanded spatial ``dV/dt``, ``(omega, v)``, 1/s^2 and m/s^2.
    rows : array_like, shape (k, 6)
        Task rows (e.g. rows of the identity), ``1 <= k <= n``.
    tool_frame : bool
        Apply ``rows`` to the tool-frame twist ``Ad(g^-1) V`` instead of ``V``.
    weighted : bool
        Inertia-weighted (``True``) or plain pseudo-inverse.
    qdd0 : array_like, shape (n,), optional
        Null-space joint acceleration, rad/s^2; default zero.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    friction : bool
        Add the robot's friction at ``qd``.
    damping : float
        Damped least squares ``lambda >= 0`` (0: exact).
    twist_gain : float
        ``k``, 1/s: the commanded rate is ``twist_rate - k V``.

    Returns
    -------
    tau : numpy.ndarray, shape (n,)
        N m (N).
    sigma_min : float
        Smallest singular value of ``J_t``.

    Raises
    ------
    chasles.errors.ArgumentError
        On bad shapes, ``k > n``, non-finite input or a negative damping.
    """
    p = _cached(robot)
    if p is not None and p.has_dynamics:
        out = _twist_control_task_fast(
            p, q, qd, twist_rate, rows, tool_frame, weighted, qdd0, gravity, friction, damping, twist_gain
        )
        if out is not None:
            return out
    return _twist_control_task_torque_checked(
        robot, q, qd, twist_rate, rows, tool_frame, weighted, qdd0, gravity, friction, damping, twist_gain
    )


def _twist_control_task_fast(p, q, qd, twist_rate, rows, tool_frame, weighted, qdd0, gravity, friction, damping,
                             twist_gain):  # fmt: skip
    """Straight to the kernel, which checks shapes and finiteness (see "the fast path" above); ``None`` if it
    refuses the input."""
    n = p.n
    tau = np.empty(n)
    sigma = np.empty(1)
    try:
        g = _GRAVITY if gravity is GRAVITY else gravity
        x0 = np.zeros(n) if qdd0 is None else qdd0
        code = _kernels.twist_control_task_one(
            p.links, p.home, q, qd, twist_rate, twist_gain, g, friction, damping, rows,
            tool_frame, weighted, x0, tau, sigma,
        )  # fmt: skip
        if code == 0:
            return tau, float(sigma[0])
    except TypeError:
        pass
    return None


def _twist_control_task_torque_checked(
    robot, q, qd, twist_rate, rows, tool_frame, weighted, qdd0, gravity, friction, damping, twist_gain
):
    """twist_control_task_torque with full input conversion and checks."""
    p = _packed(robot)
    _require_dynamics(p)
    n = p.n
    q, qd, rate = _array(q, "q"), _array(qd, "qd"), _array(twist_rate, "twist_rate")
    R = _array(rows, "rows")
    x0 = np.zeros(n) if qdd0 is None else _array(qdd0, "qdd0")
    g = _gravity(gravity)
    for a, name, shape in ((q, "q", (n,)), (qd, "qd", (n,)), (x0, "qdd0", (n,)), (rate, "twist_rate", (6,))):
        if a.shape != shape:
            raise ArgumentError(f"{name} must have shape {shape} for this {n}-joint robot, got shape {a.shape}")
    if R.ndim != 2 or R.shape[1] != 6 or not 1 <= R.shape[0] <= n or not np.all(np.isfinite(R)):
        raise ArgumentError(f"rows must be a finite (k, 6) array with 1 <= k <= {n}, got shape {R.shape}")
    damping, twist_gain = _gains(damping, twist_gain, _as_float)
    tau = np.empty(n)
    sigma = np.empty(1)
    code = _kernels.twist_control_task_one(
        p.links, p.home, q, qd, rate, twist_gain, g, bool(friction), damping, R, bool(tool_frame), bool(weighted), x0,
        tau, sigma,
    )  # fmt: skip
    if code:
        _raise_nonfinite(code, ("q", "qd", "twist_rate", "gravity", "qdd0", "rows"), (q, qd, rate, g, x0, R))
    return tau, float(sigma[0])


def rk4_step(
    robot: _Robot,
    q: ArrayLike,
    qd: ArrayLike,
    tau: ArrayLike,
    dt: float,
    substeps: int = 1,
    gravity: ArrayLike = GRAVITY,
    friction: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    p = _cached(robot)
    if (
        p is not None
        and p.has_dynamics
        and type(friction) is bool
        and type(substeps) is int
        and type(q) is np.ndarray
        and q.ndim == 1
    ):
        n = p.n
        q_new = np.empty(n)
        qd_new = np.empty(n)
        try:
            g = _GRAVITY if gravity is GRAVITY else gravity
            if _kernels.rk4_one(p.links, q, qd, tau, g, dt, substeps, friction, q_new, qd_new) == 0:
                return q_new, qd_new
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return _rk4_step_checked(robot, q, qd, tau, dt, substeps, gravity, friction)


for _public, _checked in (
    (fk, _fk_checked),
    (jacobian, _jacobian_checked),
    (jacobian_rate_qd, _jacobian_rate_qd_checked),
    (inverse_dynamics, _inverse_dynamics_checked),
    (forward_dynamics, _forward_dynamics_checked),
    (mass_matrix, _mass_matrix_checked),
    (twist_control_torque, _twist_control_torque_checked),
    (rk4_step, _rk4_step_checked),
):
    _public.__doc__, _checked.__doc__ = _checked.__doc__, f"{_public.__name__} with full input conversion and checks."
del _public, _checked


# ------------------------------------------------------------- SE(3) maps
def exp(s: ArrayLike) -> np.ndarray:
    """``chasles.se3.exp`` of one screw, compiled: shape (6,) -> (4, 4).

    Other shapes, and non-finite values, go to :func:`chasles.se3.exp`
    (which batches, or raises a ``ValueError`` naming the value).

    Parameters
    ----------
    s : array_like, shape (6,)
        Screw ``(omega, v)`` times its parameter, e.g. a spatial twist (rad/s,
        m/s) times a duration (s).

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        The pose ``exp(s)``, translation in m.
    """
    from . import se3_kernels as _se3_kernels

    # Only an exact float64 (6,) array goes to the kernel (which checks the
    # shape again); anything else, complex and int included, is converted
    # and checked by se3.exp.
    if type(s) is np.ndarray and s.shape == (6,):
        out = np.empty((4, 4))
        try:
            if _se3_kernels.exp_one(s, out) == 0:
                return out
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return se3.exp(s)


def log(g: ArrayLike) -> np.ndarray:
    """``chasles.se3.log`` of one pose, compiled: shape (4, 4) -> (6,).

    The kernel checks the shape and that ``g`` is a rigid motion (as
    :func:`chasles.se3.check_pose`); other shapes, non-finite values and
    matrices that are not poses go to :func:`chasles.se3.log`, which raises a
    ``ValueError`` that says what is wrong.

    Parameters
    ----------
    g : array_like, shape (4, 4)
        Pose ``[[R, p], [0, 1]]``, translation in m.

    Returns
    -------
    numpy.ndarray, shape (6,)
        The screw ``(omega, v)`` with ``exp(log(g)) == g``, rotation angle
        ``|omega|`` in [0, pi] rad.
    """
    from . import se3_kernels as _se3_kernels

    if type(g) is np.ndarray and g.shape == (4, 4):
        out = np.empty(6)
        try:
            if _se3_kernels.log_one(g, out) == 0:
                return out
        except (TypeError, ValueError):  # numba's dispatch refuses these types: convert and check
            pass
    return se3.log(g)
