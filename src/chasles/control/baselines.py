"""The alternatives the paper compares with (Spong & Vidyasagar, 1989).

All three need the desired motion in coordinates: the joint-space ones call
the inverse kinematics on every tick (warm-started from the previous tick),
which is the work the geodesic laws avoid.

- :class:`ComputedTorqueController`: open loop, ``tau = ID(q_d, qd_d, qdd_d)``.
- :class:`InverseDynamicsController` (S&V 8.3): joint-space PD on top of
  inverse dynamics, ``qdd* = qdd_d + kv (qd_d - qd) + kp (q_d - q)``.
- :class:`TaskSpaceInverseDynamicsController` (S&V 9.4): the same in a local
  chart of SE(3), ``x = (p, phi)`` with ``p`` the tool origin and
  ``phi = log(R R_0')`` the rotation vector relative to the path's start.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import api as fast
from .._docstrings import fill
from ..algorithms import dynamics
from ..algorithms.ik import joint_state
from ..algorithms.task import task_rows
from ..errors import ArgumentError
from ._checks import check_gain, check_law_state, check_law_time, check_model, check_path
from .base import Controller, TwistLaw

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath

__all__ = ["ComputedTorqueController", "InverseDynamicsController", "TaskSpaceInverseDynamicsController"]


class _JointTrajectory:
    """``q_d(t), qd_d(t), qdd_d(t)`` of a path by warm-started inverse kinematics."""

    def __init__(self, model, path, q_guess, ik_tol, task, q_rest):
        ik_tol = se3.as_real(ik_tol, "ik_tol")
        if not (np.isfinite(ik_tol) and ik_tol > 0):
            raise ArgumentError(f"ik_tol must be a positive finite tolerance (rad and m), got {ik_tol!r}")
        self.model, self.path, self.ik_tol = model, path, ik_tol
        self.q_guess0 = None if q_guess is None else model.check_configuration(q_guess, "q_guess").copy()
        self.rows = task_rows(task, model.n)
        self.redundant = len(self.rows) < model.n
        self.q_rest0 = None if q_rest is None else model.check_configuration(q_rest, "q_rest").copy()
        self.reset()

    def reset(self):
        self._last = None if self.q_guess0 is None else self.q_guess0.copy()
        self.q_rest = self.q_rest0

    def __call__(self, t, q_measured):
        guess = q_measured if self._last is None else self._last
        if self.redundant and self.q_rest is None:
            self.q_rest = np.array(q_measured, dtype=float)
        rest = self.q_rest if self.redundant else None
        q, qd, qdd = joint_state(self.model, self.path, t, guess, tol=self.ik_tol, task=self.rows, q_rest=rest)
        self._last = q
        return q, qd, qdd


@fill
class ComputedTorqueController(Controller):
    """Open-loop computed torque: ``tau = ID(q_d(t), qd_d(t), qdd_d(t))``.

    The measured state is used only to seed the first inverse kinematics.

    %(params_model_path)s
    q_guess : array_like, shape (n,), optional
        Seed of the first inverse kinematics (default: the first measured ``q``).
    ik_tol : float
        Inverse-kinematics tolerance on ``|log(g_d g^-1)|``.
    gravity : array_like, shape (3,)
        The gravity the model assumes, m/s^2, base frame.
    friction : bool
        Add the model's friction at ``qd_d``.
    task : str or sequence, optional
        The tool rows the joint trajectory matches
        (:func:`chasles.control.task.task_rows`; default ``"full"`` for
        ``n >= 6``).
    q_rest : array_like, shape (n,), optional
        With more joints than rows: the posture the inverse kinematics keeps
        nearest to (default: the first measured ``q`` after ``reset``).
    """

    def __init__(
        self,
        model: SerialRobot,
        path: ScrewPath,
        q_guess: ArrayLike | None = None,
        ik_tol: float = 1e-12,
        gravity: ArrayLike = dynamics.GRAVITY,
        friction: bool = True,
        *,
        task: str | Sequence[Any] | None = None,
        q_rest: ArrayLike | None = None,
    ) -> None:
        self.model = check_model(model)
        self.path = check_path(path)
        self.gravity = dynamics._check_gravity(gravity)
        self.friction = bool(friction)
        self._trajectory = _JointTrajectory(self.model, path, q_guess, ik_tol, task, q_rest)
        self.task_rows = self._trajectory.rows

    def reset(self) -> None:
        # forget the inverse kinematics' warm start
        self._trajectory.reset()

    def torque(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        # ID(q_d(t), qd_d(t), qdd_d(t)); q and qd only seed the first inverse kinematics
        t, (q, qd) = check_law_time(t), check_law_state(self.model, q, qd)
        q_d, qd_d, qdd_d = self._trajectory(t, q)
        return fast.inverse_dynamics(self.model, q_d, qd_d, qdd_d, gravity=self.gravity, friction=self.friction)


@fill
class InverseDynamicsController(ComputedTorqueController):
    """Joint-space inverse dynamics with PD: ``qdd* = qdd_d + kv (qd_d - qd) + kp (q_d - q)``.

    %(params_model_path)s
    kp : float
        1/s^2.
    kv : float
        1/s.
    **options
        ``q_guess``, ``ik_tol``, ``gravity``, ``friction``, ``task``,
        ``q_rest`` of :class:`ComputedTorqueController`.
    """

    def __init__(self, model: SerialRobot, path: ScrewPath, kp: float, kv: float, **options: Any) -> None:
        super().__init__(model, path, **options)
        self.kp = check_gain(kp, "kp")
        self.kv = check_gain(kv, "kv")

    def torque(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        # ID(q, qd, qdd*) with the PD-corrected qdd*
        t, (q, qd) = check_law_time(t), check_law_state(self.model, q, qd)
        q_d, qd_d, qdd_d = self._trajectory(t, q)
        qdd = qdd_d + self.kv * (qd_d - qd) + self.kp * (q_d - q)
        return fast.inverse_dynamics(self.model, q, qd, qdd, gravity=self.gravity, friction=self.friction)


# --------------------------------------------------------------- SO(3) chart
def _left_jacobian(phi):
    """Left Jacobian of SO(3): ``omega = J_l(phi) dphi/dt`` for ``R = exp(phi)``, spatial omega.

    Written with plain arithmetic so that it also accepts complex ``phi``
    (for the complex-step derivative below).
    """
    th2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2]
    th = np.sqrt(th2)
    if abs(th) < 1e-4:
        a, b = 0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0
    else:
        a, b = (1.0 - np.cos(th)) / th2, (th - np.sin(th)) / (th2 * th)
    W = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])
    return np.eye(3) + a * W + b * (W @ W)


def _left_jacobian_rate(phi, dphi):
    """``d/dt J_l(phi)`` along ``dphi``, exact by the complex step."""
    h = 1e-30
    return np.imag(_left_jacobian(phi + 1j * h * dphi)) / h


@fill
class TaskSpaceInverseDynamicsController(TwistLaw):
    """Inverse dynamics in task space (S&V 9.4), in the chart ``x = (p, phi)`` of SE(3).

    ``p`` is the tool origin and ``phi = log(R R_0')`` the rotation vector of
    the tool relative to ``R_0``, the orientation of the path's start pose;
    the chart covers rotations of less than pi from ``R_0``. The law is
    ``xdd* = xdd_d + kv (xd_d - xd) + kp (x_d - x)``, mapped to the commanded
    twist rate through ``omega = J_l(phi) dphi/dt`` and ``v = dp/dt - omega x p``,
    then to torque like every twist law.

    %(params_model_path)s
    kp : float
        1/s^2.
    kv : float
        1/s.
    **options
        ``gravity``, ``friction``, ``method``, ``singularity``, ``threshold``,
        ``damping``, ``task``, ``inverse``, ``null_space``, ``q_rest`` of
        :class:`~chasles.control.base.TwistLaw`. With a reduced task the
        position rows are exact (the chart law commands the tool point's
        acceleration with the measured ``omega``); the angular rows are the
        rows of the chart law.
    """

    needs_pose = True
    law_name = "task-space inverse dynamics (TaskSpaceInverseDynamicsController)"

    def __init__(self, model: SerialRobot, path: ScrewPath, kp: float, kv: float, **options: Any) -> None:
        super().__init__(model, **options)
        self.path = check_path(path)
        self.kp = check_gain(kp, "kp")
        self.kv = check_gain(kv, "kv")
        self._R0T = np.array(path.pose(0.0))[:3, :3].T

    def _chart(self, g, V):
        """``x, xd`` and the chart quantities of pose ``g`` and spatial twist ``V``."""
        p = g[:3, 3]
        phi = se3._log_rotation(g[:3, :3] @ self._R0T)
        Jl = _left_jacobian(phi)
        w, v = V[:3], V[3:]
        dp = v + se3._cross(w, p)
        dphi = np.linalg.solve(Jl, w)
        return p, phi, dp, dphi, Jl

    def chart_error(self, t: float, g: np.ndarray) -> np.ndarray:
        """``x_d(t) - x`` for tool pose ``g``, shape (6,): (position m, rotation vector rad).

        Parameters
        ----------
        t : float
            Time, s.
        g : numpy.ndarray, shape (4, 4)
            Tool pose, base frame, translation in m.

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``(p_d - p, phi_d - phi)``: position error in m, then the difference of
            the chart's rotation vectors in rad.
        """
        p, phi, *_ = self._chart(g, np.zeros(6))
        gd = self.path.pose(t)
        pd, phid, *_ = self._chart(gd, np.zeros(6))
        return np.concatenate([pd - p, phid - phi])

    def twist_rate(self, t: float, g: np.ndarray | None, V: np.ndarray) -> np.ndarray:
        gd, Vd, dVd = self.path.pose(t), self.path.twist(t), self.path.twist_rate(t)
        p, phi, dp, dphi, Jl = self._chart(g, V)
        pd, phid, dpd, dphid, Jld = self._chart(gd, Vd)
        # Desired chart accelerations, from dV_d/dt.
        wd, dwd, dvd = Vd[:3], dVd[:3], dVd[3:]
        ddpd = dvd + se3._cross(dwd, pd) + se3._cross(wd, dpd)
        ddphid = np.linalg.solve(Jld, dwd - _left_jacobian_rate(phid, dphid) @ dphid)
        ddp = ddpd + self.kv * (dpd - dp) + self.kp * (pd - p)
        ddphi = ddphid + self.kv * (dphid - dphi) + self.kp * (phid - phi)
        # Back to the spatial twist rate.
        w = V[:3]
        dw = _left_jacobian_rate(phi, dphi) @ dphi + Jl @ ddphi
        dv = ddp - se3._cross(dw, p) - se3._cross(w, dp)
        return np.concatenate([dw, dv])
