"""A plant that integrates chasles' own rigid-body dynamics."""

from __future__ import annotations

import numpy as np

from .. import dynamics, fast
from ..robot import SerialRobot

__all__ = ["INTEGRATORS", "RigidBodyPlant"]

#: ``"rk4"``: classical fixed-step Runge-Kutta with ``substeps`` steps per
#: ``advance``; the others are :func:`scipy.integrate.solve_ivp` methods with
#: ``rtol``/``atol``.
INTEGRATORS = ("rk4", "RK45", "DOP853", "Radau")


class RigidBodyPlant:
    """The robot ``A qdd + B[qd, qd] + C + friction = tau`` integrated in time.

    Parameters
    ----------
    robot : SerialRobot
        The true robot, with inertias.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    integrator : str
        One of :data:`INTEGRATORS`, matched case-insensitively (as
        :class:`~chasles.plants.MujocoPlant`'s names: ``"RK4"`` works for both). ``"rk4"`` (default) is fast and, at a
        1 ms step, accurate to about 1e-10 rad over seconds on a PUMA-sized
        arm; ``"DOP853"`` with tight tolerances is the reference.
    substeps : int
        RK4 steps per :meth:`advance` call.
    rtol, atol : float
        Tolerances of the ``solve_ivp`` integrators.
    """

    def __init__(
        self,
        robot: SerialRobot,
        gravity=dynamics.GRAVITY,
        integrator: str = "rk4",
        substeps: int = 1,
        rtol: float = 1e-10,
        atol: float = 1e-12,
    ):
        if not isinstance(robot, SerialRobot):
            raise ValueError(f"robot must be a SerialRobot, got {type(robot).__name__}")
        if not robot.has_dynamics:
            raise ValueError(f"the plant needs a robot with inertias; {robot.name!r} has none")
        # Names match case-insensitively, as MujocoPlant's ("RK4" is "rk4").
        names = {name.lower(): name for name in INTEGRATORS}
        if not isinstance(integrator, str) or integrator.lower() not in names:
            raise ValueError(f"integrator must be one of {INTEGRATORS} (any case), got {integrator!r}")
        integrator = names[integrator.lower()]
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {substeps!r}")
        if not (rtol > 0 and atol > 0):
            raise ValueError(f"rtol and atol must be positive, got rtol={rtol!r}, atol={atol!r}")
        self.robot = robot
        self.gravity = dynamics._check_gravity(gravity)
        self.integrator = integrator
        self.substeps = int(substeps)
        self.rtol, self.atol = float(rtol), float(atol)
        self._q = np.zeros(robot.n)
        self._qd = np.zeros(robot.n)

    def __repr__(self) -> str:
        return f"RigidBodyPlant({self.robot!r}, integrator={self.integrator!r})"

    def reset(self, q, qd) -> None:
        """Set the joint positions and velocities, shapes ``(n,)``.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions, rad or m.
        qd : array_like, shape (n,)
            Joint velocities, rad/s or m/s.

        Raises
        ------
        ValueError
            If a shape is not ``(n,)`` or a value is not finite.
        """
        q = self.robot.check_configuration(q)
        qd = self.robot.check_configuration(qd, "qd")
        if q.shape != (self.robot.n,) or qd.shape != (self.robot.n,):
            raise ValueError(f"q and qd must have shape ({self.robot.n},), got {q.shape} and {qd.shape}")
        self._q, self._qd = q.astype(float).copy(), qd.astype(float).copy()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)``, copies, shapes ``(n,)``."""
        return self._q.copy(), self._qd.copy()

    def acceleration(self, q, qd, tau) -> np.ndarray:
        """Forward dynamics ``qdd(q, qd, tau)``, shape ``(n,)``.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions, rad or m.
        qd : array_like, shape (n,)
            Joint velocities, rad/s or m/s.
        tau : array_like, shape (n,)
            Joint torques, N m (N for prismatic joints).

        Returns
        -------
        numpy.ndarray, shape (n,)
            Joint accelerations of the plant's robot, with its friction and the
            plant's gravity, rad/s^2 (m/s^2).
        """
        return fast.forward_dynamics(self.robot, q, qd, tau, gravity=self.gravity)

    def advance(self, tau, duration: float) -> None:
        """Integrate for ``duration`` s with ``tau`` (shape ``(n,)``, N m) held constant.

        Parameters
        ----------
        tau : array_like, shape (n,)
            Joint torques, N m (N for prismatic joints), held over the interval.
        duration : float
            Time to integrate over, s, positive.

        Raises
        ------
        ValueError
            If ``duration`` is not positive or ``tau`` has a wrong shape.
        RuntimeError
            If a ``solve_ivp`` integrator fails.
        """
        tau = self.robot.check_configuration(tau, "tau")
        if not duration > 0:
            raise ValueError(f"duration must be positive, got {duration!r}")
        if self.integrator == "rk4":
            self._q, self._qd = fast.rk4_step(
                self.robot, self._q, self._qd, tau, duration, substeps=self.substeps, gravity=self.gravity
            )
            return
        from scipy.integrate import solve_ivp

        n = self.robot.n

        def rhs(_t, x):
            return np.concatenate([x[n:], self.acceleration(x[:n], x[n:], tau)])

        sol = solve_ivp(
            rhs,
            (0.0, duration),
            np.concatenate([self._q, self._qd]),
            method=self.integrator,
            rtol=self.rtol,
            atol=self.atol,
        )
        if not sol.success:
            raise RuntimeError(f"the plant's integrator failed: {sol.message}")
        self._q, self._qd = sol.y[:n, -1].copy(), sol.y[n:, -1].copy()
