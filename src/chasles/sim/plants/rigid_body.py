"""A plant that integrates chasles' own rigid-body dynamics."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from ..._compiled import api as fast
from ..._docstrings import fill
from ...algorithms import dynamics
from ...caps import PLANT_MAX_SUBSTEPS
from ...errors import ArgumentError, ArgumentTypeError, NonfiniteResultError
from ...model.robot import SerialRobot
from .protocol import Plant, checked_state

__all__ = [
    "AUTO_STEP_RATE",
    "INTEGRATORS",
    "RK4_STABILITY",
    "DRY_STEP",
    "check_substeps",
    "dry_friction_step",
    "has_dry_friction",
    "RigidBodyPlant",
    "rk4_substeps",
]

#: ``"rk4"``: classical fixed-step Runge-Kutta with ``substeps`` steps per
#: ``advance``; the others are :func:`scipy.integrate.solve_ivp` methods with
#: ``rtol``/``atol``.
INTEGRATORS = ("rk4", "RK45", "DOP853", "Radau")

#: Classical RK4 is stable on a decaying mode ``exp(-lambda t)`` for steps up to ``h lambda = 2.785``
#: (the real root of ``|1 + z + z^2/2 + z^3/6 + z^4/24| = 1``); beyond, the mode grows every step.
RK4_STABILITY = 2.785293563405282
#: ``substeps="auto"`` keeps ``h * dynamics.friction_rate(robot, q)`` at or below this, half of
#: :data:`RK4_STABILITY`: room for the rate to grow as ``A(q)`` changes along the run, and RK4 then
#: damps that fast mode within 15 % of ``exp(-h lambda)``.
AUTO_STEP_RATE = RK4_STABILITY / 2


def rk4_substeps(rate: float, duration: float) -> int:
    """The fewest RK4 steps over ``duration`` whose step keeps ``h * rate <= AUTO_STEP_RATE``.

    Parameters
    ----------
    rate : float
        The fastest friction rate, 1/s (:func:`chasles.dynamics.friction_rate`).
    duration : float
        The interval to integrate, s, positive.

    Returns
    -------
    int
        At least 1.

    Raises
    ------
    chasles.errors.ArgumentError
        If ``rate`` is not finite (a joint with friction that moves no inertia), or the steps needed exceed
        :data:`chasles.caps.PLANT_MAX_SUBSTEPS` (a friction so stiff that the run would take hours).
    """
    if not math.isfinite(rate):
        raise ArgumentError(
            f"the friction rate is {rate!r} /s: a joint with friction moves no inertia (a singular mass matrix), "
            "and no explicit step integrates it"
        )
    needed = duration * rate / AUTO_STEP_RATE - 1e-9
    if needed > PLANT_MAX_SUBSTEPS:  # compared as a float: 1e300 steps is no int worth making
        raise ArgumentError(
            f"the plant's friction damps a joint motion at {rate:.4g} /s (dynamics.friction_rate): RK4 would need "
            f"{math.ceil(needed):.4g} substeps per {1e3 * duration:.4g} ms control period, more than "
            f"chasles.caps.PLANT_MAX_SUBSTEPS = {PLANT_MAX_SUBSTEPS}; lower the friction (friction_scale) or the "
            "control period"
        )
    return max(1, math.ceil(needed))


def _unstable_step_message(who: str, rate: float, period: float, steps: int) -> str:
    h = period / steps
    stable = max(1, math.ceil(period * rate / RK4_STABILITY))
    return (
        f"an RK4 step of {1e3 * h:.4g} ms is unstable for {who}: its friction damps a joint motion at "
        f"{rate:.4g} /s (dynamics.friction_rate), and RK4 diverges beyond h * rate = {RK4_STABILITY:.3f} "
        f"(here {h * rate:.3g}); a period of {1e3 * period:.4g} ms needs at least {stable} substeps, "
        f"substeps='auto' takes {rk4_substeps(rate, period)}"
    )


def check_substeps(substeps: int | str, error: bool = True) -> int | str | None:
    """``substeps`` as a positive ``int``, or ``"auto"``; refused otherwise, naming it.

    Parameters
    ----------
    substeps : int or "auto"
        RK4 steps per ``advance``, or ``"auto"`` (the fewest that are stable for the joint friction).
    error : bool
        Raise on a bad value (default); else return ``None`` for it.

    Returns
    -------
    int or str or None
        ``substeps`` as an ``int``, or ``"auto"`` (``None`` for a bad value with ``error=False``).

    Raises
    ------
    chasles.errors.ArgumentError
        If ``substeps`` is not ``"auto"`` nor an integer from 1 to :data:`chasles.caps.PLANT_MAX_SUBSTEPS`.
    """
    if substeps != "auto" and (
        isinstance(substeps, bool | str)
        or not isinstance(substeps, int | float | np.integer | np.floating)
        or not 1 <= substeps <= PLANT_MAX_SUBSTEPS
        or int(substeps) != substeps
    ):
        if not error:
            return None
        raise ArgumentError(
            f"substeps must be a positive integer or 'auto', got {substeps!r} "
            f"(at most chasles.caps.PLANT_MAX_SUBSTEPS = {PLANT_MAX_SUBSTEPS})"
        )
    return substeps if substeps == "auto" else int(substeps)


class RigidBodyPlant(Plant):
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
    substeps : int or "auto"
        RK4 steps per :meth:`advance` call. ``"auto"`` (default): one step per
        call unless the robot's friction is stiff, then the fewest steps with
        ``h * dynamics.friction_rate(robot, q) <= AUTO_STEP_RATE`` at the
        configuration of the last :meth:`reset` (:func:`rk4_substeps`). A
        number whose step exceeds RK4's stability limit there is refused at
        :meth:`advance`, naming the number needed.
    rtol, atol : float
        Tolerances of the ``solve_ivp`` integrators.
    external_wrench : callable or array_like, shape (6,), optional
        The wrench the environment applies at the tool, ``w(q, qd) -> (6,)``
        or a constant: ``(moment about the base origin, force)``, base frame,
        N m and N (a contact or a push the controller does not model). It
        acts on the joints as ``J(q)^T w`` (``J`` the spatial Jacobian), at
        every integrator stage; :meth:`external_wrench` reports it (a sensor
        without noise). With dry friction it is held over each ``advance``
        at its value at the start.

    Notes
    -----
    :meth:`reset`, :meth:`state` and :meth:`advance` are those of the
    :class:`~chasles.plants.Plant` protocol. :meth:`advance` refuses an RK4
    step beyond the stability limit (:meth:`steps_for`) and raises a
    ``RuntimeError`` when a ``solve_ivp`` integrator fails.

    With ``integrator="rk4"``, a robot with ideal dry friction (a joint with
    ``coulomb > 0`` and ``coulomb_velocity == 0``: :func:`has_dry_friction`)
    is integrated as stick-slip by :func:`dry_friction_step` instead, in steps
    of at most :data:`DRY_STEP` (or ``substeps`` a call, if more).
    """

    def __init__(
        self,
        robot: SerialRobot,
        gravity: ArrayLike = dynamics.GRAVITY,
        integrator: str = "rk4",
        substeps: int | str = "auto",
        rtol: float = 1e-10,
        atol: float = 1e-12,
        external_wrench: Callable[[np.ndarray, np.ndarray], ArrayLike] | ArrayLike | None = None,
    ) -> None:
        if not isinstance(robot, SerialRobot):
            raise ArgumentTypeError(f"robot must be a SerialRobot, got {type(robot).__name__}")
        if not robot.has_dynamics:
            raise ArgumentError(f"the plant needs a robot with inertias; {robot.name!r} has none")
        # Names match case-insensitively, as MujocoPlant's ("RK4" is "rk4").
        names = {name.lower(): name for name in INTEGRATORS}
        if not isinstance(integrator, str) or integrator.lower() not in names:
            raise ArgumentError(f"integrator must be one of {INTEGRATORS} (any case), got {integrator!r}")
        integrator = names[integrator.lower()]
        substeps = check_substeps(substeps)  # type: ignore[assignment]  # error=True: never None
        if not (rtol > 0 and atol > 0):
            raise ArgumentError(f"rtol and atol must be positive, got rtol={rtol!r}, atol={atol!r}")
        self.robot = robot
        self.gravity = dynamics._check_gravity(gravity)
        self.integrator = integrator
        self.substeps = substeps
        self.rtol, self.atol = float(rtol), float(atol)
        self._wrench = _check_wrench_source(external_wrench)
        self._q = np.zeros(robot.n)
        self._qd = np.zeros(robot.n)
        self._rate = float(dynamics.friction_rate(robot, self._q))
        self._steps: tuple[float | None, int] = (None, 0)  # (duration, RK4 steps) of the last steps_for

    def __repr__(self) -> str:
        pushed = "" if self._wrench is None else ", external_wrench=..."
        return f"RigidBodyPlant({self.robot!r}, integrator={self.integrator!r}{pushed})"

    @property
    def measures_wrench(self) -> bool:
        """Whether the plant was given an ``external_wrench`` (:func:`chasles.simulate` records it only then)."""
        return self._wrench is not None

    def external_wrench(self) -> np.ndarray:
        """The wrench the environment applies at the tool in the current state, shape ``(6,)``.

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``(moment about the base origin, force)``, base frame, N m and N;
            zero for a plant without ``external_wrench``.
        """
        if self._wrench is None:
            return np.zeros(6)
        return self._wrench_at(self._q, self._qd)

    def _wrench_at(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        source = self._wrench
        w = np.asarray(source(q.copy(), qd.copy()) if callable(source) else source, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            raise ArgumentError(f"external_wrench(q, qd) must return 6 finite numbers, got {w.tolist()!r}")
        return w

    def _joint_torque(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``tau`` plus the joint torques of the external wrench, ``J(q)^T w(q, qd)``."""
        if self._wrench is None:
            return tau
        return tau + self.robot.jacobian(q).T @ self._wrench_at(q, qd)

    def reset(self, q: ArrayLike, qd: ArrayLike) -> None:
        q, qd = checked_state(self.robot, q, qd)
        self._q, self._qd = q.astype(float).copy(), qd.astype(float).copy()
        self._rate = float(dynamics.friction_rate(self.robot, self._q))
        self._steps = (None, 0)

    def steps_for(self, duration: float) -> int:
        """RK4 steps :meth:`advance` takes over ``duration`` s (the ``substeps`` given, or the automatic choice).

        Parameters
        ----------
        duration : float
            The interval, s, positive.

        Returns
        -------
        int
            At least 1; 1 for the ``solve_ivp`` integrators, which choose their own steps.

        Raises
        ------
        chasles.errors.ArgumentError
            If a given ``substeps`` makes an RK4 step beyond the stability limit
            of the robot's friction at the configuration of the last :meth:`reset`.
        """
        if self.integrator != "rk4":
            return 1
        if self._steps[0] == duration:  # every control period of a run: one choice per reset
            return self._steps[1]
        automatic = rk4_substeps(self._rate, duration)
        if self.substeps != "auto" and duration / self.substeps * self._rate > RK4_STABILITY:  # type: ignore[operator]  # an int
            raise ArgumentError(_unstable_step_message(repr(self.robot.name), self._rate, duration, self.substeps))  # type: ignore[arg-type]  # an int
        self._steps = (duration, automatic if self.substeps == "auto" else self.substeps)  # type: ignore[assignment]  # an int
        return self._steps[1]

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self._q.copy(), self._qd.copy()

    @fill
    def acceleration(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """Forward dynamics ``qdd(q, qd, tau)``, shape ``(n,)``.

        %(params_plant_state)s
        tau : array_like, shape (n,)
            Joint torques, N m (N for prismatic joints).

        Returns
        -------
        numpy.ndarray, shape (n,)
            Joint accelerations of the plant's robot, with its friction and the
            plant's gravity, rad/s^2 (m/s^2).
        """
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        tau = self._joint_torque(q, qd, np.asarray(tau, dtype=float))
        return fast.forward_dynamics(self.robot, q, qd, tau, gravity=self.gravity)

    def advance(self, tau: ArrayLike, duration: float) -> None:
        tau = self.robot.check_configuration(tau, "tau")
        if not duration > 0:
            raise ArgumentError(f"duration must be positive, got {duration!r}")
        if self.integrator == "rk4" and has_dry_friction(self.robot):
            # first order: at least one step per DRY_STEP, more if asked for
            steps = max(1, math.ceil(duration / DRY_STEP - 1e-9), 0 if self.substeps == "auto" else self.substeps)
            tau = self._joint_torque(self._q, self._qd, tau)  # held over the call
            self._q, self._qd = dry_friction_step(self.robot, self._q, self._qd, tau, duration, steps, self.gravity)  # type: ignore[arg-type]  # steps: an int
            return
        if self.integrator == "rk4" and self._wrench is not None:
            self._q, self._qd = self._rk4_pushed(tau, duration, self.steps_for(duration))
            return
        if self.integrator == "rk4":
            self._q, self._qd = fast.rk4_step(
                self.robot, self._q, self._qd, tau, duration, substeps=self.steps_for(duration), gravity=self.gravity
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

    def _rk4_pushed(self, tau: np.ndarray, duration: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
        """Classical RK4 with the external wrench evaluated at every stage (in Python: it may be any callable)."""
        q, qd = self._q.copy(), self._qd.copy()
        h = duration / steps
        for _ in range(steps):
            k1q, k1v = qd, self.acceleration(q, qd, tau)
            k2q, k2v = qd + h / 2 * k1v, self.acceleration(q + h / 2 * k1q, qd + h / 2 * k1v, tau)
            k3q, k3v = qd + h / 2 * k2v, self.acceleration(q + h / 2 * k2q, qd + h / 2 * k2v, tau)
            k4q, k4v = qd + h * k3v, self.acceleration(q + h * k3q, qd + h * k3v, tau)
            q = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
            qd = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise NonfiniteResultError(
                f"the plant's state became non-finite under the external wrench from q = {self._q}"
            )
        return q, qd


def _check_wrench_source(value):
    """``external_wrench`` as given: ``None``, a callable, or a constant finite ``(6,)`` array."""
    if value is None or callable(value):
        return value
    try:
        w = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentTypeError(
            f"external_wrench must be a callable w(q, qd) or 6 numbers, got {type(value).__name__}"
        ) from None
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ArgumentError(
            f"external_wrench must be 6 finite numbers (moment, force), got {np.asarray(value).tolist()!r}"
        )
    return w


#: Longest step of :func:`dry_friction_step` in :meth:`RigidBodyPlant.advance`, s: 0.1 ms (ten steps a 1 kHz
#: period; a larger ``substeps`` gives more).
DRY_STEP = 1e-4


@fill
def has_dry_friction(robot: SerialRobot) -> bool:
    """Whether a joint of ``robot`` has ideal dry friction (``coulomb > 0``, ``coulomb_velocity == 0``).

    %(params_robot)s

    Returns
    -------
    bool
        True if :class:`RigidBodyPlant` integrates it with :func:`dry_friction_step`.
    """
    return bool(np.any((robot.coulomb > 0) & (robot.coulomb_velocity == 0)))


def dry_friction_step(
    robot: SerialRobot,
    q: np.ndarray,
    qd: np.ndarray,
    tau: np.ndarray,
    duration: float,
    substeps: int,
    gravity: ArrayLike = dynamics.GRAVITY,
) -> tuple[np.ndarray, ...]:
    """Advance ``A qdd + h(q, qd) + viscous qd + coulomb Sgn(qd) = tau`` over ``duration``, dry friction as stick-slip.

    Ideal dry friction is set-valued: a sliding joint feels ``coulomb sign(qd)``,
    a joint at rest any torque in ``[-coulomb, coulomb]`` that keeps it at rest.
    An explicit integrator of ``coulomb sign(qd)`` chatters about rest by
    ``h coulomb / A_ii`` a step (on a light wrist, rad/s at 0.1 ms); this is
    the time-stepping of Moreau and Jean instead. Each of ``substeps`` steps
    ``h`` solves, with ``M = A(q) + h diag(viscous)`` and ``p`` the friction
    impulses, ``M v+ = A(q) qd + h (tau - h(q, qd)) - p``, ``|p_i| <= h
    coulomb_i`` and ``p_i = h coulomb_i sign(v+_i)`` where ``v+_i != 0``
    (projected Gauss-Seidel on ``M^-1``, exact to 1e-13 of the impulse
    bound), then ``q += h v+``. Viscous friction is implicit (no step limit),
    a regularised Coulomb term explicit. First order in ``h``, as MuJoCo's
    ``frictionloss``, which it matches (``tests/test_friction_holds.py``).

    Parameters
    ----------
    robot : SerialRobot
        The robot, with inertias.
    q, qd : numpy.ndarray, shape (n,)
        Joint coordinates (rad or m) and rates (rad/s or m/s) at the start.
    tau : numpy.ndarray, shape (n,)
        Joint torques held over ``duration``, N m (N).
    duration : float
        s, positive.
    substeps : int
        Steps over ``duration``, >= 1.
    gravity : array_like, shape (3,)
        m/s^2, base frame.

    Returns
    -------
    tuple of numpy.ndarray
        ``(q, qd)`` at the end, shapes (n,) and (n,).
    """
    from ..._compiled import friction_kernels
    from ..._compiled.kernels import L_COUL, L_CVEL, L_VISC

    p = fast._packed(robot)
    dry = (p.links[:, L_COUL] > 0) & (p.links[:, L_CVEL] == 0)
    bound = np.where(dry, p.links[:, L_COUL], 0.0)
    smooth = p.links.copy()
    smooth[:, L_VISC] = 0.0
    smooth[dry, L_COUL] = 0.0
    q_out, qd_out = np.empty(robot.n), np.empty(robot.n)
    q, qd, tau = (np.ascontiguousarray(x, dtype=float) for x in (q, qd, tau))
    g = np.ascontiguousarray(gravity, dtype=float)
    if friction_kernels.dry_step(p.links, smooth, bound, q, qd, tau, g, float(duration), int(substeps), q_out, qd_out):
        raise NonfiniteResultError(f"the stick-slip step of {robot.name!r} gave a non-finite state from q = {q}")
    return q_out, qd_out
