"""Numerical inverse kinematics and joint trajectories of a path.

The geodesic laws need none of this: it serves the baselines of the paper's
section 4 (computed torque, joint-space inverse dynamics), which need the
joint trajectory ``q_d(t)`` of a tool path.

Any number of joints. The pose is matched in the rows of a task
(:mod:`chasles.control.task`: all six for ``n >= 6``, e.g. the tool point
and approach axis for 5 joints). Joints left over (``n`` above the number
of rows) are fixed by a posture: among the solutions, the one nearest to
``q_rest`` (least ``|q - q_rest|``). The rates ``qd_d``, ``qdd_d`` are the
exact time derivatives of that solution, and their computation refuses a
configuration whose task Jacobian has its smallest singular value below
:data:`chasles.geometry.SINGULAR_THRESHOLD` (the threshold of the twist
laws), raising :class:`~chasles.SingularConfigurationError` rather than
returning the huge rates of an ill-conditioned ``J^-1``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from .. import caps, se3
from ..errors import ArgumentError, ArgumentTypeError, ChaslesError, SingularConfigurationError
from ..model.robot import SerialRobot
from .geometry import SINGULAR_THRESHOLD

__all__ = ["InverseKinematicsError", "inverse_kinematics", "joint_state"]


class _Path(Protocol):
    """What :func:`joint_state` reads of a path (a ``chasles.paths.ScrewPath``; motion is a layer above)."""

    def pose(self, t: float) -> np.ndarray: ...

    def twist(self, t: float) -> np.ndarray: ...

    def twist_rate(self, t: float) -> np.ndarray: ...


class InverseKinematicsError(ChaslesError):
    """Inverse kinematics did not converge.

    Parameters
    ----------
    message : str
        What failed, with the numbers.
    residual : float
        Norm of the last pose error ``log(g_d g^-1)`` (rad and m mixed).
    q : sequence of float, shape (n,)
        The last iterate, rad or m.

    Attributes
    ----------
    residual : float
        Norm of the last pose error ``log(g_d g^-1)``.
    q : tuple of float
        The last iterate.
    """

    def __init__(self, message: str, residual: float, q: Iterable[float]) -> None:
        super().__init__(message)
        self.residual = float(residual)
        self.q = tuple(float(x) for x in q)


def _rows(robot, task):
    from .task import task_rows

    return task_rows(task, robot.n)


def _task_map(g, rows):
    """:func:`chasles.algorithms.task.task_map`, but ``None`` for the full task (no product with the identity)."""
    from .task import task_map

    return None if len(rows) == 6 else task_map(rows, g)


def _task_residual(target, g, rows):
    """The error to drive to zero: ``log(target g^-1)`` (full task), else tool-frame rows.

    Reduced tasks: the linear rows are ``R' (p_target - p)``; the angular rows
    are the tool-frame components of ``log(R_target R')`` if all three are
    controlled, of the rotation taking the free tool axis ``a`` onto the
    target's if two are, and of ``log(R' R_target)`` for one.
    """
    if len(rows) == 6:
        from .._compiled import api as fast

        return fast.log(target @ se3.inverse(g))
    R, Rt = g[:3, :3], target[:3, :3]
    lin = R.T @ (target[:3, 3] - g[:3, 3])
    ang_rows = [i for i in rows if i < 3]
    if len(ang_rows) == 3:
        ang = R.T @ se3._log_rotation(Rt @ R.T)
    elif len(ang_rows) == 2:
        k = next(i for i in range(3) if i not in ang_rows)
        a, at = R[:, k], Rt[:, k]
        c = np.cross(a, at)
        s = float(np.linalg.norm(c))
        angle = np.arctan2(s, float(a @ at))
        ang = R.T @ (c * (angle / s)) if s > 0 else np.zeros(3)
    else:
        ang = se3._log_rotation(R.T @ Rt)
    full = np.concatenate([ang, lin])
    return full[list(rows)]


def _task_jacobian(robot, q, rows):
    from .._compiled import api as fast

    J = fast.jacobian(robot, q)
    T = _task_map(fast.fk(robot, q), rows)
    return (J, None) if T is None else (T @ J, T)


def _posture_step(J, q, rest):
    """``N (rest - q)``: the step towards ``rest`` that leaves the task rows of ``J`` unchanged (``N = I - J^+ J``)."""
    N = np.eye(len(q)) - np.linalg.pinv(J) @ J
    return N @ (rest - q)


def _at_rest_posture(robot, q, rows, rest, tol) -> bool:
    """Whether the posture step left at ``q`` (see :func:`_posture_step`) is below ``max(tol, 1e-9)``."""
    J, _ = _task_jacobian(robot, q, rows)
    return bool(np.linalg.norm(_posture_step(J, q, rest)) < max(tol, 1e-9))


def _check_iteration(tol, damping, max_iter) -> tuple[float, float, int]:
    """``(tol, damping^2, max_iter)`` of :func:`inverse_kinematics` as numbers, or an ArgumentTypeError."""
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer):
        raise ArgumentTypeError(f"max_iter must be a whole number of Newton steps, got {max_iter!r}")
    if not 0 <= max_iter <= caps.IK_MAX_ITERATIONS:  # 10**18 steps that never converge would run for ever
        raise ArgumentError(
            f"max_iter must be a number of Newton steps from 0 to {caps.IK_MAX_ITERATIONS} "
            f"(chasles.caps.IK_MAX_ITERATIONS), got {max_iter!r}"
        )
    damping = se3.as_float(damping, "damping")
    return se3.as_float(tol, "tol"), damping * damping, int(max_iter)


def _norm(e) -> float:
    """``|e|``, ``inf`` where it overflows (a target far beyond reach), without a RuntimeWarning."""
    with np.errstate(over="ignore"):
        return float(np.linalg.norm(e))


def _newton_step(J, e, lam2, q, step):
    """``q + J' (J J' + lam2 I)^-1 e + step``, or None when that leaves the joint bound or the system is singular.

    The bound is :data:`chasles.caps.JOINT_MAX_COORDINATE`: a target 1e200 m away made the iterate 1e200 and
    ``fk`` overflow there; beyond the bound the target is out of reach (the caller says so).
    """
    with np.errstate(all="ignore"):  # a diverging iterate is reported by the caller
        try:
            q_next = q + J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(len(e)), e) + step
        except np.linalg.LinAlgError:
            return None
    return q_next if np.all(np.abs(q_next) <= caps.JOINT_MAX_COORDINATE) else None


def inverse_kinematics(
    robot: SerialRobot,
    target: ArrayLike,
    q0: ArrayLike,
    tol: float = 1e-12,
    max_iter: int = 50,
    damping: float = 1e-6,
    *,
    task: str | Sequence[Any] | None = None,
    q_rest: ArrayLike | None = None,
) -> np.ndarray:
    """Joint coordinates that put the tool at ``target``: damped Newton on the task error.

    Iterates ``q += J_t' (J_t J_t' + damping^2 I)^-1 e + N (q_rest - q)``, with
    ``e`` the task error (``log(target fk(q)^-1)`` for the full task, the
    tool-frame rows of the error otherwise), ``J_t`` its Jacobian rows and
    ``N = I - J_t^+ J_t`` the projector on the joint motions that leave the
    controlled rows unchanged (only with ``q_rest`` and more joints than
    rows). It converges quadratically near a solution away from
    singularities; with ``q_rest`` it converges to the solution nearest to
    ``q_rest``. Joint limits are not enforced.

    Parameters
    ----------
    robot : SerialRobot
        The robot (joint screws and home pose), any number of joints.
    target : array_like, shape (4, 4)
        Desired tool pose.
    q0 : array_like, shape (n,)
        Initial guess (warm start: the previous solution along a path).
    tol : float
        Stop when ``|e| < tol`` (mixed rad and m) and, with ``q_rest``, the
        posture step is below ``tol`` too.
    max_iter : int
        Largest number of Newton steps before giving up.
    damping : float
        Levenberg-Marquardt damping, same units as ``J``.
    task : str or sequence, optional
        The rows matched (:func:`chasles.control.task.task_rows`; default
        ``"full"`` for ``n >= 6``).
    q_rest : array_like, shape (n,), optional
        Posture that fixes the joints left over.

    Returns
    -------
    numpy.ndarray, shape (n,)

    Raises
    ------
    InverseKinematicsError
        If ``|e|`` is still above ``tol`` after ``max_iter`` iterations; the
        error carries the residual and the last iterate.
    """
    from .._compiled import api as fast

    g = se3.check_pose(target, "target")
    q = robot.check_configuration(q0, "q0", bound=caps.JOINT_MAX_COORDINATE).astype(float).copy()
    rows = _rows(robot, task)
    rest = None if q_rest is None or len(rows) == robot.n else robot.check_configuration(q_rest, "q_rest")
    tol, lam2, max_iter = _check_iteration(tol, damping, max_iter)
    for _ in range(max_iter):
        e = _task_residual(g, fast.fk(robot, q), rows)
        err = _norm(e)
        J, _ = _task_jacobian(robot, q, rows)
        step = np.zeros(robot.n) if rest is None else _posture_step(J, q, rest)
        if err < tol and float(np.linalg.norm(step)) < tol:
            return q
        if (q_next := _newton_step(J, e, lam2, q, step)) is None:  # diverged (far beyond reach) or singular
            break
        q = q_next
    err = _norm(_task_residual(g, fast.fk(robot, q), rows))
    if err < tol and (rest is None or _at_rest_posture(robot, q, rows, rest, tol)):
        return q
    raise InverseKinematicsError(
        f"inverse kinematics of {robot.name!r} did not converge in {max_iter} iterations: "
        f"pose error {err:.3g} > tol {tol:.3g} at q = {np.round(q, 6).tolist()} "
        "(unreachable pose, or a poor initial guess)",
        err,
        q,
    )


def _check_conditioning(robot, Jt, q):
    sigma = float(np.linalg.svd(Jt, compute_uv=False)[-1])
    if sigma < SINGULAR_THRESHOLD:
        raise SingularConfigurationError(
            f"inverse kinematics rates of {robot.name!r}: the task Jacobian is near-singular at "
            f"q = {np.round(q, 6).tolist()}: smallest singular value {sigma:.3g} < threshold {SINGULAR_THRESHOLD:.3g}",
            sigma_min=sigma,
            q=q,
        )


def joint_state(
    robot: SerialRobot,
    path: _Path,
    t: float,
    q_guess: ArrayLike,
    tol: float = 1e-12,
    *,
    task: str | Sequence[Any] | None = None,
    q_rest: ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint position, velocity and acceleration that realise a path at time ``t``.

    ``q_d`` by :func:`inverse_kinematics` from ``q_guess`` (with ``task`` and
    ``q_rest``); then, exactly, from ``J_t qd_d = T V_d`` and
    ``J_t qdd_d = T (dV_d/dt - [V, V_d] - Jdot qd_d)`` (``T`` the task rows,
    ``J_t = T J``, ``V = J qd_d``; ``T = I`` and the bracket zero for the
    full task: the rate of ``Ad(g^-1) V_d`` is ``Ad(g^-1) (dV_d/dt - [V, V_d])``). With joints left over and a ``q_rest``, the missing
    equations are the time derivatives of the posture condition
    ``c(q) = N(q) (q - q_rest) = 0`` that the inverse kinematics satisfies:
    ``C qd_d = 0`` and ``C qdd_d = -D^2 c[qd_d, qd_d]`` (``C = dc/dq`` and the
    second derivative by central differences), so the three are the
    derivatives of one trajectory; without ``q_rest`` the minimum-norm rates.

    Parameters
    ----------
    robot : SerialRobot
        Any number of joints.
    path : chasles.paths.ScrewPath
        The desired motion: ``pose(t)``, ``twist(t)``, ``twist_rate(t)``.
    t : float
        s.
    q_guess : array_like, shape (n,)
        Seed of the inverse kinematics, rad or m (e.g. the previous ``q_d``).
    tol : float
        Inverse-kinematics tolerance.
    task : str or sequence, optional
        The rows matched (default ``"full"`` for ``n >= 6``).
    q_rest : array_like, shape (n,), optional
        Posture that fixes the joints left over.

    Returns
    -------
    q_d, qd_d, qdd_d : numpy.ndarray, shape (n,) each

    Raises
    ------
    SingularConfigurationError
        If the smallest singular value of ``J_t(q_d)`` is below
        :data:`chasles.geometry.SINGULAR_THRESHOLD`.
    InverseKinematicsError
        As :func:`inverse_kinematics`.
    """
    from .._compiled import api as fast

    q_guess = robot.check_configuration(q_guess, "q_guess", bound=caps.JOINT_MAX_COORDINATE)
    q = inverse_kinematics(robot, path.pose(t), q_guess, tol=tol, task=task, q_rest=q_rest)
    rows = _rows(robot, task)
    Jt, T = _task_jacobian(robot, q, rows)
    _check_conditioning(robot, Jt, q)
    Vd, dVd = path.twist(t), path.twist_rate(t)
    V = Vd if T is None else T @ Vd
    n, k = robot.n, len(rows)

    def rate_rhs(qd):
        # d/dt (T V_d) = T (dV_d/dt - [V, V_d]) (d/dt Ad(g^-1) = -Ad(g^-1) ad(V)); zero bracket for the full task
        jdqd = fast.jacobian_rate_qd(robot, q, qd)
        if T is None:
            return dVd - jdqd
        return T @ (dVd - se3.bracket(fast.jacobian(robot, q) @ qd, Vd) - jdqd)

    if k == n:
        qd = np.linalg.solve(Jt, V)
        return q, qd, np.linalg.solve(Jt, rate_rhs(qd))
    if q_rest is None:
        pinv = np.linalg.pinv(Jt)
        qd = pinv @ V
        return q, qd, pinv @ rate_rhs(qd)
    qd, qdd = _posture_rates(robot, q, rows, Jt, V, rate_rhs, robot.check_configuration(q_rest, "q_rest"))
    return q, qd, qdd


def _posture_rates(robot, q, rows, Jt, V, rate_rhs, rest):
    """``qd_d`` and ``qdd_d`` of :func:`joint_state` with joints left over, held by the posture condition.

    ``J_t qd = V`` with ``C qd = 0`` and ``J_t qdd = rate_rhs(qd)`` with ``C qdd = -D^2 c[qd, qd]``, where
    ``c(q) = N(q) (q - rest)``, ``C = dc/dq`` (central differences, step 1e-6) and the second derivative
    by central differences along ``qd`` (step 1e-4); both systems by least squares.
    """
    n = robot.n

    def posture(x):
        J, _ = _task_jacobian(robot, x, rows)
        return (np.eye(n) - np.linalg.pinv(J) @ J) @ (x - rest)

    h = 1e-6
    C = np.column_stack([(posture(q + h * e) - posture(q - h * e)) / (2 * h) for e in np.eye(n)])
    M = np.vstack([Jt, C])
    qd = np.linalg.lstsq(M, np.concatenate([V, np.zeros(n)]), rcond=None)[0]
    H = 1e-4
    d2c = (posture(q + H * qd) - 2 * posture(q) + posture(q - H * qd)) / (H * H)
    rhs = np.concatenate([rate_rhs(qd), -d2c])
    qdd = np.linalg.lstsq(M, rhs, rcond=None)[0]
    return qd, qdd
