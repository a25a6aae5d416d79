"""Rigid-body dynamics of a serial robot, from its screws.

The model of the paper's section 3, with friction and armature::

    A(q) qdd + B(q)[qd, qd] + C(q) + mu qd + coulomb sign(qd) = tau + J' w

(with ``sign`` regularised to ``tanh(qd / coulomb_velocity)`` where the robot
says so)

``A`` is the mass matrix (with the armature on its diagonal), ``B`` the
Christoffel symbols of the first kind of the kinetic-energy metric, ``C`` the
gravity torque and ``w`` an optional wrench that the environment applies to
the tool (base frame, ``(moment about the origin, force)``).

Everything is computed in the base frame with spatial twists, as in
Featherstone's spatial algebra: link ``i`` has twist ``V_i = V_{i-1} + s_i qd_i``,
its rate ``dV_i/dt = dV_{i-1}/dt + s_i qdd_i + [V_{i-1}, s_i] qd_i``, and its
spatial inertia ``N_i(q) = Ad(P_i)^-T N_i(0) Ad(P_i)^-1`` with ``P_i`` the
product of exponentials up to joint ``i``. Gravity enters as an acceleration
``(0, -gravity)`` of the base.

:func:`inverse_dynamics`, :func:`mass_matrix` and :func:`forward_dynamics`
(like :meth:`SerialRobot.fk <chasles.robot.SerialRobot.fk>` and
:meth:`~chasles.robot.SerialRobot.jacobian`) run the compiled O(n) kernels
of :mod:`chasles.fast` by default; ``method="numpy"`` runs the readable
numpy code of this module, which is the reference the kernels are tested
against. Both accept stacks of states with leading axes and give the same
numbers to round-off. The other functions here are numpy only.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import caps, se3
from .._docstrings import fill
from ..errors import ArgumentError, ArgumentTypeError, NonfiniteResultError
from ..model.robot import METHODS, SerialRobot, check_method
from ..se3 import GRAVITY

__all__ = [
    "GRAVITY",
    "METHODS",
    "coriolis_matrix",
    "coriolis_tensor",
    "forward_dynamics",
    "friction_rate",
    "friction_slope",
    "friction_torque",
    "gravity_torque",
    "inverse_dynamics",
    "kinetic_energy",
    "link_inertias",
    "mass_matrix",
    "mass_matrix_derivatives",
]


def _broadcast(**arrays) -> tuple:
    """The broadcast shape of the named arrays; the error names them and their shapes."""
    try:
        return np.broadcast_shapes(*(a.shape for a in arrays.values()))
    except ValueError:
        shapes = ", ".join(f"{k} {a.shape}" for k, a in arrays.items())
        raise ArgumentError(f"the leading (batch) axes of the inputs do not broadcast: {shapes}") from None


def _check_robot(robot) -> None:
    if not isinstance(robot, SerialRobot):
        raise ArgumentTypeError(f"robot must be a chasles.SerialRobot, got {type(robot).__name__}")


def _require_dynamics(robot: SerialRobot) -> None:
    _check_robot(robot)
    if not robot.has_dynamics:
        raise ArgumentError(f"{robot.name!r} has no link inertias; dynamics need a robot built with inertias=")


def _check_gravity(gravity) -> np.ndarray:
    g = se3.check_vector3(gravity, "gravity")
    if g.shape != (3,):
        raise ArgumentError(f"gravity must have shape (3,), got {g.shape}")
    # Bounded as the other mass-like arrays (caps.ARRAY_MAX_MAGNITUDE): a gravity of 1e308 made the torques inf.
    return se3.check_finite(g, "gravity", bound=caps.ARRAY_MAX_MAGNITUDE)


def _check_wrench(wrench, batch: tuple) -> np.ndarray | None:
    if wrench is None:
        return None
    w = se3.check_screw(wrench, "wrench")
    try:
        np.broadcast_shapes(w.shape[:-1], batch)
    except ValueError:
        raise ArgumentError(f"wrench must have shape (6,) or (..., 6) matching q, got {w.shape}") from None
    return w


def _finite(out: np.ndarray, **inputs) -> np.ndarray:
    """``out``, or a NonfiniteResultError naming the (finite, checked) inputs that made it overflow."""
    if not np.all(np.isfinite(out)):
        described = ", ".join(f"{k} = {np.asarray(v).tolist()}" for k, v in inputs.items())
        raise NonfiniteResultError(f"the result overflows: the inputs are too large ({described})")
    return out


def _matvec(A, x):
    return np.einsum("...ij,...j->...i", A, x)


def _cross(a, b):
    return se3._cross(a, b)


def _ad_T(V, h):
    """``ad(V)' h`` for twists ``V`` and momenta/wrenches ``h``; shape (..., 6)."""
    w, v = V[..., :3], V[..., 3:]
    ha, hl = h[..., :3], h[..., 3:]
    return np.concatenate([-_cross(w, ha) - _cross(v, hl), -_cross(w, hl)], axis=-1)


def link_inertias(robot: SerialRobot, q: ArrayLike) -> np.ndarray:
    """Spatial inertia of each link in the base frame at ``q``.

    Parameters
    ----------
    robot : SerialRobot
        The robot, with link inertias.
    q : array_like, shape (..., n)
        Joint coordinates, rad or m.

    Returns
    -------
    numpy.ndarray, shape (..., n, 6, 6)
        ``Ad(P_i)^-T N_i(0) Ad(P_i)^-1``.
    """
    _require_dynamics(robot)
    A = se3.Ad_inv(robot.link_poses(q))
    return np.swapaxes(A, -1, -2) @ robot.inertias @ A


def _composite(N: np.ndarray) -> np.ndarray:
    # Nc_i = sum_{k >= i} N_k: the inertia of everything that joint i moves.
    return np.flip(np.cumsum(np.flip(N, axis=-3), axis=-3), axis=-3)


def _inverse_dynamics_numpy(
    robot: SerialRobot, q, qd, qdd, gravity=GRAVITY, wrench=None, friction: bool = True
) -> np.ndarray:
    """The numpy reference of :func:`inverse_dynamics`."""
    _check_robot(robot)
    _require_dynamics(robot)
    q = robot.check_configuration(q)
    qd = robot.check_configuration(qd, "qd")
    qdd = robot.check_configuration(qdd, "qdd")
    batch = _broadcast(q=q, qd=qd, qdd=qdd)[:-1]
    q, qd, qdd = (np.broadcast_to(x, batch + (robot.n,)) for x in (q, qd, qdd))
    gravity = _check_gravity(gravity)
    wrench = _check_wrench(wrench, batch)

    S = np.swapaxes(robot.joint_screws(q), -1, -2)  # (..., n, 6)
    N = link_inertias(robot, q)  # (..., n, 6, 6)
    V = np.zeros(batch + (6,))
    dV = np.zeros(batch + (6,))
    dV[..., 3:] = -gravity
    F = np.empty(batch + (robot.n, 6))
    for i in range(robot.n):
        s = S[..., i, :]
        dV = dV + s * qdd[..., i, None] + se3._bracket(V, s) * qd[..., i, None]
        V = V + s * qd[..., i, None]
        h = _matvec(N[..., i, :, :], V)
        F[..., i, :] = _matvec(N[..., i, :, :], dV) - _ad_T(V, h)
    W = np.flip(np.cumsum(np.flip(F, axis=-2), axis=-2), axis=-2)  # transmitted by joint i
    tau = np.sum(S * W, axis=-1)
    if wrench is not None:
        tau = tau - np.sum(S * wrench[..., None, :], axis=-1)
    tau = tau + robot.armature * qdd
    if friction:
        tau = tau + friction_torque(robot, qd)
    return tau


def _mass_matrix_numpy(robot: SerialRobot, q) -> np.ndarray:
    """The numpy reference of :func:`mass_matrix`."""
    _check_robot(robot)
    _require_dynamics(robot)
    J = robot.joint_screws(q)  # (..., 6, n)
    Nc = _composite(link_inertias(robot, q))
    F = np.einsum("...jab,...bj->...ja", Nc, J)  # Nc_j s_j
    full = np.einsum("...ai,...ja->...ij", J, F)  # s_i' Nc_j s_j, right for i <= j
    upper = np.triu(full)
    return upper + np.swapaxes(np.triu(full, 1), -1, -2) + np.diag(robot.armature)


@fill
def mass_matrix_derivatives(robot: SerialRobot, q: ArrayLike) -> np.ndarray:
    """Partial derivatives of the mass matrix, ``dA[k] = dA/dq_k``.

    %(params_robot_q)s

    Returns
    -------
    numpy.ndarray, shape (n, n, n)
        ``dA[k, i, j] = d A_ij / d q_k``.

    Notes
    -----
    From ``A_ij = s_i' Nc_m s_j`` (``m = max(i, j)``) with
    ``d s_i/d q_k = [s_k, s_i]`` for ``k < i`` and
    ``d Nc_m/d q_k = -ad(s_k)' Nc_p - Nc_p ad(s_k)``, ``p = max(m, k)``.
    """
    _require_dynamics(robot)
    q = robot.check_configuration(q)
    if q.ndim != 1:
        raise ArgumentError(f"q must have shape ({robot.n},), got {q.shape}")
    n = robot.n
    s = robot.joint_screws(q).T  # (n, 6)
    Nc = _composite(link_inertias(robot, q))
    idx = np.arange(n)
    m = np.maximum(idx[:, None], idx[None, :])  # (i, j) -> max
    Ncm = Nc[m]  # (n, n, 6, 6)
    dS = se3._bracket(s[:, None, :], s[None, :, :])  # dS[k, i] = [s_k, s_i]
    dS = np.where((idx[:, None] < idx[None, :])[..., None], dS, 0.0)
    adk = se3._ad(s)  # (n, 6, 6)
    p = np.maximum(m[None, :, :], idx[:, None, None])  # (k, i, j)
    Ncp = Nc[p]  # (k, i, j, 6, 6)
    dNcp = -np.swapaxes(adk, -1, -2)[:, None, None] @ Ncp - Ncp @ adk[:, None, None]
    t1 = np.einsum("kia,ijab,jb->kij", dS, Ncm, s)
    t2 = np.einsum("ia,ijab,kjb->kij", s, Ncm, dS)
    t3 = np.einsum("ia,kijab,jb->kij", s, dNcp, s)
    return t1 + t2 + t3


@fill
def coriolis_tensor(robot: SerialRobot, q: ArrayLike) -> np.ndarray:
    """Coriolis and centripetal tensor ``B`` with ``B[qd, qd]`` their torques.

    %(params_robot_q)s

    Returns
    -------
    numpy.ndarray, shape (n, n, n)
        ``B[i, j, k] = (dA_ij/dq_k + dA_ik/dq_j - dA_jk/dq_i) / 2``, the
        Christoffel symbols of the first kind of the kinetic-energy metric;
        symmetric in ``j, k``. ``einsum('ijk,j,k', B, qd, qd)`` is the torque.
    """
    dA = mass_matrix_derivatives(robot, q)  # [k, i, j]
    return 0.5 * (np.transpose(dA, (1, 2, 0)) + np.transpose(dA, (1, 0, 2)) - dA)


def coriolis_matrix(robot: SerialRobot, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
    """Coriolis matrix ``C(q, qd) = B[:, :, k] qd_k``, with ``dA/dt - 2 C`` skew.

    Parameters
    ----------
    robot : SerialRobot
        The robot, with link inertias.
    q, qd : array_like, shape (n,)
        Joint coordinates (rad or m) and rates (rad/s or m/s).

    Returns
    -------
    numpy.ndarray, shape (n, n)
        ``C @ qd == B[qd, qd]``.
    """
    _check_robot(robot)
    qd = robot.check_configuration(qd, "qd")
    if qd.shape != (robot.n,):
        raise ArgumentError(f"qd must have shape ({robot.n},), got {qd.shape}")
    with np.errstate(all="ignore"):  # an overflow is reported below, naming the inputs
        out = coriolis_tensor(robot, q) @ qd
    return _finite(out, q=q, qd=qd)


def gravity_torque(robot: SerialRobot, q: ArrayLike, gravity: ArrayLike = GRAVITY) -> np.ndarray:
    """Gravity torque ``C(q)`` (the paper's ``C``); shape (..., n), N m.

    Parameters
    ----------
    robot : SerialRobot
        A robot with dynamics (``robot.inertias`` set).
    q : array_like, shape (..., n)
        Joint coordinates, rad or m.
    gravity : array_like, shape (3,)
        Gravitational acceleration in the base frame, m/s^2.

    Returns
    -------
    numpy.ndarray, shape (..., n)
        Torque that holds the arm still against gravity, N m (N).
    """
    q = robot.check_configuration(q)
    zero = np.zeros_like(q)
    return inverse_dynamics(robot, q, zero, zero, gravity=gravity, friction=False)


def friction_torque(robot: SerialRobot, qd: ArrayLike) -> np.ndarray:
    """Joint friction ``mu qd + coulomb sign(qd)``; shape (..., n), N m.

    Where ``robot.coulomb_velocity`` is positive, ``sign(qd)`` is replaced by
    ``tanh(qd / coulomb_velocity)``.

    Parameters
    ----------
    robot : SerialRobot
        Supplies ``viscous``, ``coulomb`` and ``coulomb_velocity``.
    qd : array_like, shape (..., n)
        Joint rates, rad/s or m/s.

    Returns
    -------
    numpy.ndarray, shape (..., n)
        Friction torque opposing the motion (it enters ``tau = ... + friction``),
        N m (N).
    """
    _check_robot(robot)
    qd = robot.check_configuration(qd, "qd")
    v = robot.coulomb_velocity
    smooth = v > 0
    shape = np.sign(qd)
    with np.errstate(all="ignore"):  # an overflow (viscous qd beyond 1e308) is reported below, naming qd
        if np.any(smooth):
            shape = np.where(smooth, np.tanh(qd / np.where(smooth, v, 1.0)), shape)
        out = robot.viscous * qd + robot.coulomb * shape
    return _finite(out, qd=qd)


def friction_slope(robot: SerialRobot) -> np.ndarray:
    """Slope of each joint's friction torque at rest, ``d friction / d qd`` at ``qd = 0``; shape (n,), N m s/rad.

    ``viscous + coulomb / coulomb_velocity`` where the Coulomb friction is
    regularised (``coulomb_velocity > 0``), ``viscous`` elsewhere: the ideal
    ``sign`` has no slope to linearise.

    Parameters
    ----------
    robot : SerialRobot
        Supplies ``viscous``, ``coulomb`` and ``coulomb_velocity``.

    Returns
    -------
    numpy.ndarray, shape (n,)
        N m s/rad (N s/m for prismatic joints), >= 0.
    """
    _check_robot(robot)
    return _friction_slope(robot.viscous, robot.coulomb, robot.coulomb_velocity)


def _friction_slope(viscous, coulomb, coulomb_velocity):
    """:func:`friction_slope` of the per-joint arrays (any shape, e.g. packed links)."""
    smooth = coulomb_velocity > 0
    return viscous + np.where(smooth, coulomb / np.where(smooth, coulomb_velocity, 1.0), 0.0)


def friction_rate(robot: SerialRobot, q: ArrayLike) -> np.ndarray:
    """The fastest rate at which the joints' friction damps a motion near rest; shape (...), 1/s.

    Linearised about rest, friction alone gives ``A(q) dqd/dt = -D qd`` with
    ``D = diag(friction_slope(robot))``; its rates are the eigenvalues
    ``lambda`` of ``D x = lambda A(q) x`` and this is the largest. An explicit
    integrator with step ``h`` is unstable on that mode beyond
    ``h lambda`` = its stability limit (classical RK4: 2.785), and a zero-order
    hold whose period is long against ``1 / lambda`` cannot cancel the friction
    the way a continuous law assumes. Light distal links with URDF
    ``damping`` reach 10^4 /s (the xArm 7's last joint: 2 N m s/rad on
    1.4e-4 kg m^2).

    Parameters
    ----------
    robot : SerialRobot
        The robot, with inertias.
    q : array_like, shape (..., n)
        Joint coordinates, rad or m.

    Returns
    -------
    numpy.ndarray, shape (...)
        1/s, >= 0 (0 for a robot without friction; ``inf`` where ``A(q)`` is
        singular, a joint with friction that moves no inertia).
    """
    _require_dynamics(robot)
    return _largest_rate(friction_slope(robot), mass_matrix(robot, q))


def _largest_rate(d, A) -> np.ndarray:
    """Largest ``lambda`` of ``diag(d) x = lambda A x``; d (..., n) >= 0, A (..., n, n) positive definite."""
    if not np.any(d > 0):
        return np.zeros(A.shape[:-2])
    # The eigenvalues of D^1/2 A^-1 D^1/2 (symmetric) are those of A^-1 D.
    root = np.sqrt(d)
    try:
        inverse = np.linalg.inv(A)
    except np.linalg.LinAlgError:  # a joint that moves no inertia: friction stops it at once
        return np.full(A.shape[:-2], np.inf)
    S = root[..., :, None] * inverse * root[..., None, :]
    return np.linalg.eigvalsh(0.5 * (S + np.swapaxes(S, -1, -2)))[..., -1].clip(min=0.0)


def _forward_dynamics_numpy(
    robot: SerialRobot, q, qd, tau, gravity=GRAVITY, wrench=None, friction: bool = True
) -> np.ndarray:
    """The numpy reference of :func:`forward_dynamics`."""
    _check_robot(robot)
    q = robot.check_configuration(q)
    tau = robot.check_configuration(tau, "tau")
    shape = _broadcast(q=q, qd=robot.check_configuration(qd, "qd"), tau=tau)
    q, tau = np.broadcast_to(q, shape), np.broadcast_to(tau, shape)
    bias = _inverse_dynamics_numpy(robot, q, qd, np.zeros_like(q), gravity=gravity, wrench=wrench, friction=friction)
    A = _mass_matrix_numpy(robot, q)
    rhs = np.broadcast_to(tau - bias, A.shape[:-1])
    return np.linalg.solve(A, rhs[..., None])[..., 0]


# ------------------------------------------------ the public API: one per computation
@fill
def inverse_dynamics(
    robot: SerialRobot,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    wrench: ArrayLike | None = None,
    friction: bool = True,
    *,
    method: str = "compiled",
) -> np.ndarray:
    """Joint torques that produce ``qdd`` at ``(q, qd)``: recursive Newton-Euler.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias.
    q, qd, qdd : array_like, shape (..., n)
        Joint positions (rad, m), velocities and accelerations.
    %(gravity_wrench)s
    friction : bool
        Include the robot's viscous and Coulomb friction.
    method : str
        ``"compiled"`` (default): the compiled kernels of :mod:`chasles.fast`;
        ``"numpy"``: the readable numpy reference (see :data:`METHODS`).

    Returns
    -------
    numpy.ndarray, shape (..., n)
        N m (N for prismatic joints).
    """
    if check_method(method) == "compiled":
        from .._compiled import api as fast  # imports numba on first use, not with chasles

        return fast.inverse_dynamics(robot, q, qd, qdd, gravity=gravity, wrench=wrench, friction=friction)
    with np.errstate(all="ignore"):  # an overflow is reported below, naming the inputs
        out = _inverse_dynamics_numpy(robot, q, qd, qdd, gravity=gravity, wrench=wrench, friction=friction)
    return _finite(out, q=q, qd=qd, qdd=qdd, gravity=gravity)


def mass_matrix(robot: SerialRobot, q: ArrayLike, *, method: str = "compiled") -> np.ndarray:
    """Mass matrix ``A(q)`` by composite rigid bodies, armature on the diagonal.

    Parameters
    ----------
    robot : SerialRobot
        The robot, with link inertias.
    q : array_like, shape (..., n)
        Joint coordinates, rad or m.
    method : str
        ``"compiled"`` (default): the compiled kernels of :mod:`chasles.fast`;
        ``"numpy"``: the readable numpy reference (see :data:`METHODS`).

    Returns
    -------
    numpy.ndarray, shape (..., n, n)
        Symmetric positive-definite; ``A_ij = s_i' Nc_max(i,j) s_j``.
    """
    if check_method(method) == "compiled":
        from .._compiled import api as fast  # imports numba on first use, not with chasles

        return fast.mass_matrix(robot, q)
    with np.errstate(all="ignore"):  # an overflow is reported below, naming the inputs
        out = _mass_matrix_numpy(robot, q)
    return _finite(out, q=q)


def forward_dynamics(
    robot: SerialRobot,
    q: ArrayLike,
    qd: ArrayLike,
    tau: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    wrench: ArrayLike | None = None,
    friction: bool = True,
    *,
    method: str = "compiled",
) -> np.ndarray:
    """Joint accelerations under torques ``tau``: ``A^-1 (tau - ID(q, qd, 0))``.

    Parameters
    ----------
    robot : SerialRobot
        The robot, with link inertias.
    q, qd, tau : array_like, shape (..., n)
        Joint coordinates, rates and torques: rad, rad/s, N m (m, m/s, N).
    gravity : array_like, shape (3,)
        Gravitational acceleration in the base frame, m/s^2.
    wrench : array_like, shape (6,) or (..., 6), optional
        As in :func:`inverse_dynamics`.
    friction : bool
        Include the robot's friction.
    method : str
        ``"compiled"`` (default): the compiled kernels of :mod:`chasles.fast`;
        ``"numpy"``: the readable numpy reference (see :data:`METHODS`).

    Returns
    -------
    numpy.ndarray, shape (..., n)
        rad/s^2 (m/s^2).
    """
    if check_method(method) == "compiled":
        from .._compiled import api as fast  # imports numba on first use, not with chasles

        return fast.forward_dynamics(robot, q, qd, tau, gravity=gravity, wrench=wrench, friction=friction)
    with np.errstate(all="ignore"):  # an overflow is reported below, naming the inputs
        out = _forward_dynamics_numpy(robot, q, qd, tau, gravity=gravity, wrench=wrench, friction=friction)
    return _finite(out, q=q, qd=qd, tau=tau, gravity=gravity)


def kinetic_energy(robot: SerialRobot, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
    """Kinetic energy ``qd' A qd / 2``, J; shape (...).

    Parameters
    ----------
    robot : SerialRobot
        A robot with dynamics (``robot.inertias`` set).
    q, qd : array_like, shape (..., n)
        Joint coordinates (rad or m) and rates (rad/s or m/s).

    Returns
    -------
    numpy.ndarray, shape (...)
        Kinetic energy of the links and rotor armature, J.
    """
    _check_robot(robot)
    q, qd = robot._check_pair(q, qd)
    A = mass_matrix(robot, q)
    with np.errstate(all="ignore"):  # an overflow is reported below, naming the inputs
        out = 0.5 * np.einsum("...i,...ij,...j->...", qd, A, qd)
    return _finite(out, q=q, qd=qd)


# ------------------------------------------------------------------ regressor
def _momentum_regressor(V: np.ndarray) -> np.ndarray:
    """``K(V)`` with ``N V = K(V) theta``; (..., 6) -> (..., 6, 10)."""
    w, v = V[..., :3], V[..., 3:]
    K = np.zeros(V.shape[:-1] + (6, 10))
    K[..., 3:, 0] = v
    K[..., :3, 1:4] = -se3._skew(v)  # h x v
    K[..., 3:, 1:4] = se3._skew(w)  # w x h
    wx, wy, wz = w[..., 0], w[..., 1], w[..., 2]
    K[..., 0, 4] = wx  # Ixx
    K[..., 0, 5], K[..., 1, 5] = wy, wx  # Ixy
    K[..., 1, 6] = wy  # Iyy
    K[..., 0, 7], K[..., 2, 7] = wz, wx  # Ixz
    K[..., 1, 8], K[..., 2, 8] = wz, wy  # Iyz
    K[..., 2, 9] = wz  # Izz
    return K


def _body_force_regressor(x, y, a) -> np.ndarray:
    """Regressor of ``N a - (ad(x)' N y + ad(y)' N x) / 2`` in the body's frame; (6,)*3 -> (6, 10)."""
    Kx, Ky = _momentum_regressor(x), _momentum_regressor(y)
    return _momentum_regressor(a) - 0.5 * (se3._ad(x).T @ Ky + se3._ad(y).T @ Kx)


def _regressor_blocks(robot: SerialRobot, q, qd, qr, qdr, gravity) -> tuple[np.ndarray, np.ndarray]:
    """``(Y, Yp)`` of ``A qdr + C(q, qd) qr + gravity`` for the links and a tool-fixed payload.

    One Newton-Euler pass with the bias terms polarised: with ``x = qd`` and
    ``y = qr`` the velocity products ``[V_{i-1}, s_i] qd_i`` and
    ``ad(V)' N V`` of the recursion are replaced by their symmetric bilinear
    forms in ``(x, y)``, which is ``B[qd, qr] = C(q, qd) qr`` for the
    Christoffel ``C`` (``B`` symmetric). The forces are written in each
    link's frame (the base frame at ``q = 0`` carried by the link), where its
    inertia is constant, and projected on the joint screws expressed there.
    """
    n = robot.n
    P = robot.link_poses(q)  # (n, 4, 4)
    S = robot.joint_screws(q).T  # (n, 6), s_i(q)
    Vx = np.zeros(6)
    Vy = np.zeros(6)
    dV = np.zeros(6)
    dV[3:] = -gravity
    Y = np.zeros((n, 10 * n))
    for i in range(n):
        s = S[i]
        dV = dV + s * qdr[i] + 0.5 * (se3._bracket(Vx, s) * qr[i] + se3._bracket(Vy, s) * qd[i])
        Vx = Vx + s * qd[i]
        Vy = Vy + s * qr[i]
        Ai = se3._Ad(se3.inverse(P[i]))  # base -> link i
        F = _body_force_regressor(Ai @ Vx, Ai @ Vy, Ai @ dV)
        Y[: i + 1, 10 * i : 10 * i + 10] = (S[: i + 1] @ Ai.T) @ F
    At = se3._Ad(se3.inverse(P[-1] @ robot.home_pose))  # base -> tool
    Yp = (S @ At.T) @ _body_force_regressor(At @ Vx, At @ Vy, At @ dV)
    return Y, Yp


def _friction_columns(robot: SerialRobot, qd, coulomb_velocity) -> np.ndarray:
    v = (
        robot.coulomb_velocity
        if coulomb_velocity is None
        else np.broadcast_to(np.asarray(coulomb_velocity, float), (robot.n,))
    )
    smooth = v > 0
    shape = np.where(smooth, np.tanh(qd / np.where(smooth, v, 1.0)), np.sign(qd))
    return np.concatenate([np.diag(qd), np.diag(shape)], axis=1)


def _regressor_call(robot, q, qd, qr, qdr, gravity, friction, armature, coulomb_velocity, payload, method, names):
    _require_dynamics(robot)
    arrays = [robot.check_configuration(x, name) for x, name in zip((q, qd, qr, qdr), names, strict=True)]
    gravity = _check_gravity(gravity)
    method = check_method(method)
    if coulomb_velocity is not None:
        cv = se3.as_real_array(coulomb_velocity, "coulomb_velocity")
        if cv.shape not in ((), (robot.n,)) or not np.all(np.isfinite(cv)) or np.any(cv < 0):
            raise ArgumentError(
                f"coulomb_velocity must be >= 0 (rad/s), a number or one per joint, got {coulomb_velocity!r}"
            )
    batch = np.broadcast_shapes(*(a.shape for a in arrays))[:-1]
    arrays = [np.broadcast_to(a, batch + (robot.n,)).reshape(-1, robot.n) for a in arrays]
    with np.errstate(all="ignore"):  # an overflow is reported below, naming the inputs
        out = _regressor_columns(robot, arrays, gravity, friction, armature, coulomb_velocity, payload, method)
    return _finite(out.reshape(batch + out.shape[1:]), **dict(zip(names, (q, qd, qr, qdr), strict=True)))


def _regressor_columns(robot, arrays, gravity, friction, armature, coulomb_velocity, payload, method):
    """The regressor of the flattened states ``arrays`` (q, qd, qr, qdr, each (k, n)): (k, n, columns)."""
    if method == "compiled":
        from .._compiled import regressor_kernels as rk

        Y, Yp = rk.regressor_stack(robot, *arrays, gravity)  # type: ignore[call-arg]  # arrays: q, qd, qr, qdr
    else:
        blocks = [_regressor_blocks(robot, *state, gravity) for state in zip(*arrays, strict=True)]  # type: ignore[call-arg]  # as above
        Y = np.stack([b[0] for b in blocks])
        Yp = np.stack([b[1] for b in blocks])
    if payload:
        return Yp
    parts = [Y]
    if armature:
        parts.append(np.einsum("kj,ij->kij", arrays[3], np.eye(robot.n)))
    if friction:
        parts.append(np.stack([_friction_columns(robot, x, coulomb_velocity) for x in arrays[1]]))
    return np.concatenate(parts, axis=-1)


_ID_NAMES = ("q", "qd", "qd", "qdd")


def regressor(
    robot: SerialRobot,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    friction: bool = False,
    armature: bool = False,
    coulomb_velocity: float | ArrayLike | None = None,
    method: str = "compiled",
) -> np.ndarray:
    """Joint-torque regressor ``Y`` with ``inverse_dynamics = Y @ robot.inertial_parameters()``.

    The rigid-body dynamics are linear in the inertial parameters: for every
    robot, ``inverse_dynamics(robot, q, qd, qdd, friction=False) ==
    Y @ robot.inertial_parameters() + robot.armature * qdd``, and with
    ``armature=True, friction=True`` the identity includes every term of
    :func:`inverse_dynamics`.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias (their values are not used, only the kinematics).
    q, qd, qdd : array_like, shape (..., n)
        Joint positions (rad, m), velocities and accelerations.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    friction : bool
        Append ``2 n`` friction columns: ``qd_i`` (viscous ``mu_i``) and the
        Coulomb shape (``coulomb_i``), see ``coulomb_velocity``.
    armature : bool
        Append ``n`` armature columns, ``qdd_i``.
    coulomb_velocity : float or array_like, shape (n,), optional
        Regularisation of the Coulomb columns, rad/s: ``tanh(qd / v)``, ``v = 0``
        for ``sign(qd)``; default the robot's ``coulomb_velocity``, as in
        :func:`friction_torque`.
    method : {"compiled", "numpy"}
        The compiled kernel (the default) or the readable numpy pass it is
        tested against (same numbers to round-off); see :data:`METHODS`.

    Returns
    -------
    numpy.ndarray, shape (..., n, 10 n [+ n] [+ 2 n])
        Columns ``10 i .. 10 i + 9`` belong to link ``i``'s parameters
        ``(m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``
        (:data:`PARAMETER_NAMES`), expressed in the link's frame: the base
        frame at ``q = 0`` carried along by the link (the frame in which
        ``robot.inertias[i]`` is given), inertia about that frame's origin.
        Then the armature columns, then viscous, then Coulomb, when asked for.
        Units: N m per unit of parameter.

    Notes
    -----
    Equals Pinocchio's ``computeJointTorqueRegressor`` after each link's 10
    columns are moved to its joint frame by the linear map of
    ``Ad(T)^-T N Ad(T)^-1`` (tests/test_regressor.py).
    """
    return _regressor_call(
        robot, q, qd, qd, qdd, gravity, friction, armature, coulomb_velocity, False, method, _ID_NAMES
    )


def payload_regressor(
    robot: SerialRobot,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    method: str = "compiled",
) -> np.ndarray:
    """The 10 columns of a rigid body fixed to the tool, its parameters in the TOOL frame.

    ``inverse_dynamics(with_payload(robot, m, c, Ic), ...) ==
    inverse_dynamics(robot, ...) + payload_regressor(robot, ...) @ theta_p``
    with ``theta_p = parameters_from_inertia(SpatialInertia.from_mass_com_inertia(m, c, Ic).matrix)``.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias.
    q, qd, qdd : array_like, shape (..., n)
        Joint positions, velocities and accelerations.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    method : {"compiled", "numpy"}
        As in :func:`regressor`.

    Returns
    -------
    numpy.ndarray, shape (..., n, 10)
        Columns for ``(m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` of the payload:
        ``c`` and the inertia (about the tool-frame origin) in the tool frame.
    """
    return _regressor_call(robot, q, qd, qd, qdd, gravity, False, False, None, True, method, _ID_NAMES)


def slotine_li_regressor(
    robot: SerialRobot,
    q: ArrayLike,
    qd: ArrayLike,
    qr: ArrayLike,
    qdr: ArrayLike,
    gravity: ArrayLike = GRAVITY,
    friction: bool = False,
    armature: bool = False,
    coulomb_velocity: Any = None,
    payload: bool = False,
    method: str = "compiled",
) -> np.ndarray:
    """Regressor of ``A(q) qdr + C(q, qd) qr + gravity`` for reference rates ``qr``, ``qdr``.

    ``C`` is :func:`coriolis_matrix`'s (Christoffel symbols: ``dA/dt - 2 C``
    is skew, which the Slotine-Li Lyapunov argument needs); with ``qr = qd``
    and ``qdr = qdd`` this is :func:`regressor`.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias.
    q, qd : array_like, shape (..., n)
        Joint positions and (measured) velocities.
    qr, qdr : array_like, shape (..., n)
        Reference velocities and accelerations.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    friction, armature, coulomb_velocity
        As in :func:`regressor`; friction columns at the measured ``qd``,
        armature columns ``qdr_i``.
    payload : bool
        Return the 10 tool-frame payload columns (as :func:`payload_regressor`)
        instead.
    method : {"compiled", "numpy"}
        As in :func:`regressor`.

    Returns
    -------
    numpy.ndarray, shape (..., n, 10 n [+ n] [+ 2 n]) or (..., n, 10)
        Column layout as in :func:`regressor` (or :func:`payload_regressor`).
    """
    return _regressor_call(
        robot, q, qd, qr, qdr, gravity, friction, armature, coulomb_velocity, payload, method, ("q", "qd", "qr", "qdr")
    )


__all__ += [  # the regressor, appended here to keep edits at the end of the module
    "payload_regressor",
    "regressor",
    "slotine_li_regressor",
]


def _friction_shape_slope(robot: SerialRobot, v):
    """``(friction(v), d friction / d v)`` per joint; the ideal ``sign`` counts no slope (shape (..., n) each)."""
    eps = robot.coulomb_velocity
    smooth = eps > 0
    width = np.where(smooth, eps, 1.0)
    x = np.where(smooth, v / width, 0.0)
    shape = np.where(smooth, np.tanh(x), np.sign(v))
    slope = robot.viscous + np.where(smooth, robot.coulomb / width / np.cosh(np.clip(x, -350, 350)) ** 2, 0.0)
    return robot.viscous * v + robot.coulomb * shape, slope


def held_friction_torque(
    robot: SerialRobot,
    q: ArrayLike,
    qd: ArrayLike,
    qdd: ArrayLike,
    period: float,
    *,
    joint_inertia: ArrayLike | None = None,
) -> np.ndarray:
    """The friction a torque held for ``period`` must carry for the joints to reach ``qd + period qdd``; N m.

    A sampled law holds its torque over the control period ``h``. With each
    joint's friction ``f`` linearised at the commanded end-of-period rate
    ``v = qd + h qdd`` (slope ``c``: viscous plus, where regularised,
    ``coulomb / coulomb_velocity / cosh^2``) and the joint alone on its
    inertia ``m = A_ii(q)``, ``m dv/dt = m qdd + u - f(v)`` reaches ``v`` at
    the end of the period exactly when

    ``u = f(v) - m qdd (1 - psi(c h / m))``, ``psi(x) = x / (e^x - 1)``

    (docs/theory/held_friction.md). For ``c h / m -> 0`` this is
    ``f(qd + h qdd / 2)`` to second order, the mean friction along the
    commanded ramp; for a stiff joint (``c h / m >> 1``) ``f(v) - m qdd``:
    the joint settles within the period at the rate where the held torque
    balances its friction. The ideal Coulomb term is ``coulomb sign(v)``, so
    a joint at rest (stuck) is pushed off in the direction it is commanded to
    move, not by the sign of a sampled rate that dry friction keeps at zero.
    ``period = 0`` gives :func:`friction_torque` ``(qd)``. A law whose
    inertia is not the model's (the adaptive law: the estimate's) passes its
    own ``m`` as ``joint_inertia``; ``m = 0`` gives ``f(v)``.

    Parameters
    ----------
    robot : SerialRobot
        The model (friction and inertias).
    q : array_like, shape (n,)
        Joint coordinates, rad or m.
    qd : array_like, shape (n,)
        Joint rates at the sample, rad/s or m/s.
    qdd : array_like, shape (n,)
        The law's commanded joint acceleration, rad/s^2 or m/s^2.
    period : float
        How long the torque is held, s (>= 0).
    joint_inertia : array_like, shape (n,), optional
        Each joint's inertia ``m``, kg m^2 (kg), finite and >= 0; default the
        diagonal of :func:`mass_matrix` ``(q)``.

    Returns
    -------
    numpy.ndarray, shape (n,)
        Friction torque to add to ``ID(q, qd, qdd)`` without friction, N m (N).
    """
    _check_robot(robot)
    qd = robot.check_configuration(qd, "qd", bound=caps.JOINT_MAX_RATE)
    qdd = robot.check_configuration(qdd, "qdd", bound=caps.ARRAY_MAX_MAGNITUDE)
    if not 0 <= period <= caps.SCENARIO_MAX_DURATION:  # a period of 1e308 s overflowed to inf
        raise ArgumentError(
            f"period must be a finite number >= 0 s, at most {caps.SCENARIO_MAX_DURATION:g}, got {period!r}"
        )
    v = qd + period * qdd
    f, c = _friction_shape_slope(robot, v)
    if joint_inertia is not None:
        joint_inertia = robot.check_configuration(joint_inertia, "joint_inertia")
        if not np.all(joint_inertia >= 0):
            raise ArgumentError(f"joint_inertia must be >= 0 kg m^2 (kg), got {joint_inertia.tolist()}")
    if period == 0:
        return f
    m = np.diag(mass_matrix(robot, q)) if joint_inertia is None else joint_inertia
    x = c * period / np.where(m > 0, m, 1.0)  # m = 0: no correction (the term below is m qdd (1 - psi))
    psi = np.where(x > 1e-6, x / np.expm1(np.clip(x, 1e-6, 700.0)), 1.0 - x / 2)
    return f - m * qdd * (1.0 - psi)


__all__ += ["held_friction_torque"]
