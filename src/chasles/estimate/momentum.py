"""The generalised-momentum observer of the external joint torque, and the wrench at the tool.

With the momentum ``p = A(q) qd`` the dynamics ``A qdd + C(q, qd) qd + g(q) + f(qd) = tau + tau_ext``
give, since ``dA/dt = C + C^T``,

    dp/dt = tau + C(q, qd)^T qd - g(q) - f(qd) + tau_ext

which needs no acceleration. The residual ``r = K (p - p(0) - int (tau + C^T qd - g - f + r) dt)``
then obeys ``dr/dt = K (tau_ext - r)``: each joint's ``r`` is ``tau_ext`` through a first-order lag of
bandwidth ``K`` (1/s), so a step of ``tau_ext`` is seen as ``(1 - exp(-K t)) tau_ext``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from ..algorithms import dynamics
from ..errors import ArgumentError, ArgumentTypeError, SingularConfigurationError
from ..model.robot import SerialRobot
from ..se3 import GRAVITY

__all__ = ["SINGULAR_THRESHOLD", "MomentumObserver", "ObservedLaw", "coriolis_transpose_rate", "observed"]

#: Below this smallest singular value of ``J(q)`` (mixed units of 1 and m) the wrench is solved by
#: damped least squares with this damping, and :attr:`MomentumObserver.singular` is set.
SINGULAR_THRESHOLD = 1e-3


def _check_gain(gain, n: int) -> np.ndarray:
    try:
        k = np.broadcast_to(np.asarray(gain, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise ArgumentError(f"gain must be a positive number or {n} positive numbers (1/s), got {gain!r}") from None
    if not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise ArgumentError(f"gain must be positive and finite (1/s), got {np.asarray(gain).tolist()!r}")
    return k


def _check_period(period) -> float | None:
    if period is None:
        return None
    if isinstance(period, bool) or not isinstance(period, int | float | np.integer | np.floating):
        raise ArgumentError(f"period must be None or a positive number of seconds, got {period!r}")
    if not (math.isfinite(period) and period > 0):
        raise ArgumentError(f"period must be None or a positive number of seconds, got {period!r}")
    return float(period)


def coriolis_transpose_rate(robot: SerialRobot, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """``C(q, qd)^T qd`` in O(n), without the Coriolis tensor; shape (n,), N m.

    It is ``dT/dq`` (``T`` the kinetic energy): from ``T = 1/2 sum_i V_i' N_i V_i`` with
    ``dV_i/dq_j = [s_j, V_i - V_j]`` and ``dN_i/dq_j = -ad(s_j)' N_i - N_i ad(s_j)`` (``j <= i``),

        (C^T qd)_j = -h_j . [s_j, V_j],    h_j = sum_{i >= j} N_i V_i

    with ``s_j`` the joint screws (the columns of the spatial Jacobian), ``V_j`` the link twists and ``N_i``
    the links' spatial inertias in the base frame. The armature is constant and adds nothing.

    Parameters
    ----------
    robot : SerialRobot
        With inertias.
    q, qd : numpy.ndarray, shape (n,)
        Joint coordinates (rad or m) and rates (rad/s or m/s), checked.

    Returns
    -------
    numpy.ndarray, shape (n,)
        Equal to ``dynamics.coriolis_matrix(robot, q, qd).T @ qd`` to round-off.
    """
    screws = robot.jacobian(q).T  # (n, 6): the joint screws in the base frame
    twists = np.cumsum(screws * qd[:, None], axis=0)
    momenta = np.einsum("iab,ib->ia", dynamics.link_inertias(robot, q), twists)
    outboard = np.cumsum(momenta[::-1], axis=0)[::-1]
    return -np.einsum("ia,ia->i", outboard, se3._bracket(screws, twists))


class MomentumObserver:
    """Generalised-momentum observer: the external joint torque and tool wrench from ``q, qd, tau``.

    The residual ``r`` (n,) obeys ``dr/dt = K (tau_ext - r)``, with ``tau_ext`` the joint torque the
    environment applies (``J(q)^T w`` for a wrench ``w`` at the tool): a first-order lag of bandwidth
    ``gain`` per joint, time constant ``1 / gain``. No acceleration is measured or differentiated.

    Parameters
    ----------
    robot : SerialRobot
        The model of the arm, with inertias (its mass matrix, Coriolis matrix, gravity and friction are
        what the observer subtracts).
    gain : float or array_like, shape (n,)
        Bandwidth ``K`` of the residual, 1/s, positive (one for all joints or one per joint). At a
        control period ``h``, ``K h`` up to a few tenths keeps the lag well resolved; the discrete
        update is stable for any ``K h`` (it uses ``exp(-K h)``).
    period : float, optional
        The control period, s. When given, every :meth:`update` advances by it (the ``t`` passed in is
        only checked to increase); when ``None`` (default) the step is the difference of the ``t`` of
        successive updates.
    friction : bool
        Subtract the model's joint friction ``f(qd)`` (default). ``False`` leaves friction in the
        estimate (for an arm whose torque ``tau`` is measured after its friction).
    gravity : array_like, shape (3,)
        Gravitational acceleration in the base frame, m/s^2.

    Notes
    -----
    Discretisation, between updates at ``t_{k-1}`` and ``t_k = t_{k-1} + h``, with ``tau`` the torque
    held over the interval (a zero-order hold, as a sampled law applies it):

    - ``int tau dt = tau h``, exact for a piecewise-constant ``tau``;
    - ``int (C^T qd - g - f) dt`` by the trapezoid rule on the two samples (exact when the arm is still);
    - ``y = p_k - p_{k-1} - (those integrals)`` is then the integral of ``tau_ext`` over the interval,
      and ``r_k = exp(-K h) r_{k-1} + (1 - exp(-K h)) y / h``: the exact solution of
      ``dr/dt = K (tau_ext - r)`` for ``tau_ext`` constant over the interval. A constant external
      torque from ``t = 0`` on a still arm is seen as ``(1 - exp(-K t)) tau_ext`` to round-off.

    The first :meth:`update` (or :meth:`reset`) only records the state, with ``r = 0``; so does an update
    at a time earlier than the last one (a run that starts again, e.g. a law reset without its observer).
    """

    def __init__(
        self,
        robot: SerialRobot,
        gain: float | ArrayLike,
        period: float | None = None,
        friction: bool = True,
        *,
        gravity: ArrayLike = GRAVITY,
    ) -> None:
        if not isinstance(robot, SerialRobot):
            raise ArgumentTypeError(f"robot must be a chasles.SerialRobot, got {type(robot).__name__}")
        if not robot.has_dynamics:
            raise ArgumentError(f"{robot.name!r} has no link inertias; the momentum observer needs its dynamics")
        if not isinstance(friction, bool | np.bool_):
            raise ArgumentTypeError(f"friction must be True or False, got {friction!r}")
        self.robot = robot
        self.gain = _check_gain(gain, robot.n)
        self.period = _check_period(period)
        self.friction = bool(friction)
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ArgumentError(f"gravity must be 3 finite numbers (m/s^2), got {np.asarray(gravity).tolist()!r}")
        self.gravity = g
        self.singular = False
        self.smallest_singular_value = math.nan
        self.reset()

    def __repr__(self) -> str:
        return f"MomentumObserver({self.robot.name!r}, gain={self.gain.tolist()}, period={self.period})"

    def reset(self, t: float | None = None, q: ArrayLike | None = None, qd: ArrayLike | None = None) -> None:
        """Forget the past: ``r = 0``; with ``t, q, qd`` given, start from that state.

        Parameters
        ----------
        t : float, optional
            Time of the state, s.
        q, qd : array_like, shape (n,), optional
            Joint coordinates (rad or m) and rates (rad/s or m/s). Without them the next
            :meth:`update` starts the observer.
        """
        self._r = np.zeros(self.robot.n)
        self._t = None
        self._q = None
        if t is not None and q is not None and qd is not None:
            q, qd = self._check_state(q, qd)
            self._start(self._check_time(t), q, qd)

    def _check_time(self, t) -> float:
        if isinstance(t, bool) or not isinstance(t, int | float | np.integer | np.floating) or not math.isfinite(t):
            raise ArgumentError(f"t must be a finite number of seconds, got {t!r}")
        return float(t)

    def _check_state(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        n = self.robot.n
        q = self.robot.check_configuration(q)
        qd = self.robot.check_configuration(qd, "qd")
        if q.shape != (n,) or qd.shape != (n,):
            raise ArgumentError(f"q and qd must have shape ({n},), got {q.shape} and {qd.shape}")
        return q, qd

    def _terms(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(p, s)``: the momentum ``A qd`` and the state's part of ``dp/dt``, ``C^T qd - g - f``."""
        p = dynamics.mass_matrix(self.robot, q) @ qd
        s = coriolis_transpose_rate(self.robot, q, qd) - dynamics.gravity_torque(self.robot, q, self.gravity)
        if self.friction:
            s = s - dynamics.friction_torque(self.robot, qd)
        return p, s

    def _start(self, t: float, q: np.ndarray, qd: np.ndarray) -> None:
        self._t, self._q = t, q
        self._p, self._s = self._terms(q, qd)

    def update(self, t: float, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """Advance to the state ``(q, qd)`` at time ``t``, reached under the torque ``tau``.

        Parameters
        ----------
        t : float
            Time of the state, s; later than the previous update's (an earlier one starts the observer
            again, the same one is refused).
        q : array_like, shape (n,)
            Joint coordinates at ``t``, rad or m.
        qd : array_like, shape (n,)
            Joint rates at ``t``, rad/s or m/s.
        tau : array_like, shape (n,)
            The joint torque applied (held) since the previous update, N m (N); ignored by the first
            update, which only starts the observer.

        Returns
        -------
        numpy.ndarray, shape (n,)
            The residual ``r``, the estimated external joint torque, N m (N).

        Raises
        ------
        chasles.errors.ArgumentError
            For a state or torque of the wrong shape or not finite, or the previous update's ``t`` again.
        """
        t = self._check_time(t)
        q, qd = self._check_state(q, qd)
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self.robot.n,) or not np.all(np.isfinite(tau)):
            raise ArgumentError(f"tau must be {self.robot.n} finite torques (N m), got {tau.tolist()!r}")
        if self._t is not None and t < self._t:  # a clock that restarts: a new run (a law reset without us)
            self.reset()
        if self._t is None:
            self._start(t, q, qd)
            return self.joint_torque()
        if t == self._t:
            raise ArgumentError(f"t must increase from one update to the next: {t!r} s again")
        h = self.period if self.period is not None else t - self._t
        p, s = self._terms(q, qd)
        y = p - self._p - tau * h - 0.5 * h * (s + self._s)  # the integral of tau_ext over the interval
        decay = np.exp(-self.gain * h)
        self._r = decay * self._r + (1.0 - decay) * (y / h)
        self._t, self._q, self._p, self._s = t, q, p, s
        return self.joint_torque()

    def joint_torque(self) -> np.ndarray:
        """The residual ``r``: the estimated external joint torque; shape (n,), N m (N)."""
        return self._r.copy()

    def wrench(self, strict: bool = False) -> np.ndarray:
        """The wrench at the tool that explains the residual, ``J(q)^T w = r``; shape (6,).

        ``(moment about the base origin, force)`` in the base frame, N m and N, with ``J`` the spatial
        Jacobian at the last update's ``q``. For ``n = 6`` it is ``J^-T r``; for ``n > 6`` the least-squares
        wrench (the part of ``r`` no tool wrench makes, e.g. a push on a middle link, is left out); for
        ``n < 6`` the smallest wrench that explains ``r``. Where the ``min(n, 6)``-th singular value of ``J``
        is below ``SINGULAR_THRESHOLD`` (1e-3) the solve is damped by it and :attr:`singular` is set
        (:attr:`smallest_singular_value` holds the value): a wrench along a singular direction is not seen.

        Parameters
        ----------
        strict : bool
            Raise at a singular ``J`` instead of damping.

        Returns
        -------
        numpy.ndarray, shape (6,)
            The estimated external wrench (zero before the observer has a state).

        Raises
        ------
        chasles.errors.SingularConfigurationError
            With ``strict=True`` at a singular ``J``.
        """
        if self._q is None:
            return np.zeros(6)
        J = self.robot.jacobian(self._q)  # (6, n)
        U, sv, Vt = np.linalg.svd(J, full_matrices=False)  # J = U diag(sv) Vt
        sigma = float(sv[-1])  # the min(n, 6)-th: J's rank falls below min(n, 6) at a singularity
        self.smallest_singular_value = sigma
        self.singular = sigma < SINGULAR_THRESHOLD
        if self.singular and strict:
            raise SingularConfigurationError(
                f"the tool Jacobian is singular (smallest singular value {sigma:.3g} < {SINGULAR_THRESHOLD}): "
                "the external wrench is not observable from the joint torques",
                sigma,
                self._q,
            )
        damping = SINGULAR_THRESHOLD if self.singular else 0.0
        inverse = sv / (sv**2 + damping**2)
        return U @ (inverse * (Vt @ self._r))  # J^T w = r  ->  w = U diag(1/sv) Vt r


class ObservedLaw:
    """A law fed the wrench of a :class:`MomentumObserver` before each torque; see :func:`observed`.

    Parameters
    ----------
    law : object
        A controller with ``torque(t, q, qd)`` and ``observe_wrench(w)``.
    observer : MomentumObserver
        Updated with the state and the torque last returned, at each :meth:`torque` call.
    """

    def __init__(self, law: Any, observer: MomentumObserver) -> None:
        if not callable(getattr(law, "torque", None)) or not callable(getattr(law, "observe_wrench", None)):
            raise ArgumentTypeError(f"law must have torque(t, q, qd) and observe_wrench(w), got {type(law).__name__}")
        if not isinstance(observer, MomentumObserver):
            raise ArgumentTypeError(f"observer must be a MomentumObserver, got {type(observer).__name__}")
        self.law, self.observer = law, observer
        self.model = getattr(law, "model", observer.robot)
        self._tau = None

    def __getattr__(self, name: str) -> Any:
        """The law's other attributes (``path``, ``gravity``, ``task_rows`` ...), but not ``observe_wrench``."""
        if name == "observe_wrench" or name.startswith("__") or name in ("law", "observer"):
            raise AttributeError(name)
        return getattr(self.law, name)

    def reset(self) -> None:
        """Reset the law (if it can be) and the observer, before a new run."""
        if callable(getattr(self.law, "reset", None)):
            self.law.reset()
        self.observer.reset()
        self._tau = None

    def torque(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Update the observer, give the law its wrench, and return the law's torque.

        Parameters
        ----------
        t : float
            Time, s.
        q : array_like, shape (n,)
            Measured joint coordinates, rad or m.
        qd : array_like, shape (n,)
            Measured joint rates, rad/s or m/s.

        Returns
        -------
        numpy.ndarray, shape (n,)
            The law's joint torques, N m (N), held until the next call.
        """
        tau = self._tau if self._tau is not None else np.zeros(self.observer.robot.n)
        self.observer.update(t, q, qd, tau)
        self.law.observe_wrench(self.observer.wrench())
        self._tau = np.asarray(self.law.torque(t, q, qd), dtype=float)
        return self._tau


def observed(law: Any, observer: MomentumObserver) -> ObservedLaw:
    """The ``law`` fed ``observer.wrench()`` each cycle: the estimate as the wrench source of a force law.

    Each ``torque(t, q, qd)`` call updates the observer with the state and the torque returned by the
    previous call (held over the period in between, as a sampled loop applies it), gives the law
    ``observe_wrench(observer.wrench())``, then returns the law's torque. The result has no
    ``observe_wrench`` of its own, so :func:`chasles.simulate` and the Franka drive do not feed it a plant's
    sensor or the arm's estimate; its other attributes are the law's (``path``, ``gravity`` ...). Torque
    clipping by the simulation's ``torque_limits`` is not seen by the observer: run it unclipped, or
    expect the clipped part in the estimate.

    Parameters
    ----------
    law : object
        A controller with ``torque(t, q, qd)`` and ``observe_wrench(w)``.
    observer : MomentumObserver
        The observer, for the same robot as the law's model.

    Returns
    -------
    ObservedLaw
        A controller: ``torque(t, q, qd)``, ``reset()``, ``model``.
    """
    return ObservedLaw(law, observer)
