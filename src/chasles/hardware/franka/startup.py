"""Getting the arm to where the law starts: the start-up move (:class:`JointMove`) or a refusal.

Before the law runs, the tool at ``q_start`` must be at the path's start pose,
``q_start`` inside the joint limits less the margin and the arm inside its
hard limits (:func:`check_start`). An arm farther than ``start_tolerance``
from ``q_start`` is moved there by a joint-space quintic, or the run is
refused without moving (:func:`plan_move`). A refusal is a
:class:`StartupError`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..._compiled import api as fast
from ...errors import ArgumentError, ArgumentTypeError, ChaslesError
from ...model.robot import SerialRobot
from .limits import SafetyLimits

__all__ = ["START_POSE_TOLERANCE", "JointMove", "StartupError", "check_start", "plan_move"]


class StartupError(ChaslesError):
    """The arm is not where the run must start (``startup="refuse"``), or the start is unsafe."""


class JointMove:
    """A joint-space quintic from ``q0`` to ``q1``, tracked by computed torque on ``model``.

    ``q_d(t) = q0 + (q1 - q0) (10 x^3 - 15 x^4 + 6 x^5)``, ``x = t / duration``,
    and ``tau = ID(q, qd, qdd_d + kp (q_d - q) + kv (qd_d - qd))`` with the
    model's gravity and friction: the closed loop is ``e'' + kv e' + kp e = 0``
    for a perfect model. It holds ``q1`` after ``duration``. Works for any
    number of joints (the start-up move of :func:`~chasles.hardware.franka.drive`).

    Parameters
    ----------
    model : SerialRobot
        With inertias.
    q0, q1 : array_like, shape (n,)
        Start and end configurations, rad (m).
    duration : float
        s, positive.
    kp : float
        1/s^2.
    kv : float
        1/s.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    """

    def __init__(
        self,
        model: SerialRobot,
        q0: ArrayLike,
        q1: ArrayLike,
        duration: float,
        kp: float = 400.0,
        kv: float = 40.0,
        gravity: ArrayLike = (0, 0, -9.81),
    ) -> None:
        if not isinstance(model, SerialRobot):
            raise ArgumentTypeError("model must be a SerialRobot with inertias")
        if not model.has_dynamics:
            raise ArgumentError("model must be a SerialRobot with inertias")
        self.model = model
        self.q0 = model.check_configuration(np.array(q0, dtype=float), "q0").copy()
        self.q1 = model.check_configuration(np.array(q1, dtype=float), "q1").copy()
        if self.q0.shape != (model.n,) or self.q1.shape != (model.n,):
            raise ArgumentError(f"q0 and q1 must have shape ({model.n},)")
        self.duration = float(duration)
        if not np.isfinite(self.duration) or self.duration <= 0:
            raise ArgumentError(f"duration must be positive (s), got {duration!r}")
        self.kp, self.kv = float(kp), float(kv)
        self.gravity = np.array(gravity, dtype=float)

    def reference(self, t: float) -> Any:
        """``(q_d, qd_d, qdd_d)`` at ``t``.

        Parameters
        ----------
        t : float
            s.

        Returns
        -------
        tuple of numpy.ndarray, each shape (n,)
            rad, rad/s, rad/s^2.
        """
        T = self.duration
        x = min(max(t / T, 0.0), 1.0)
        d = self.q1 - self.q0
        s = 10 * x**3 - 15 * x**4 + 6 * x**5
        ds = (30 * x**2 - 60 * x**3 + 30 * x**4) / T
        dds = (60 * x - 180 * x**2 + 120 * x**3) / T**2
        return self.q0 + s * d, ds * d, dds * d

    def reset(self) -> None:
        """Nothing to forget."""

    def torque(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Computed torque of the move at ``t`` for the measured state.

        Parameters
        ----------
        t : float
            s.
        q : array_like, shape (n,)
            rad.
        qd : array_like, shape (n,)
            rad/s.

        Returns
        -------
        numpy.ndarray, shape (n,)
            N m, gravity included.
        """
        qr, qdr, qddr = self.reference(t)
        qdd = qddr + self.kp * (qr - q) + self.kv * (qdr - qd)
        return fast.inverse_dynamics(self.model, q, qd, qdd, gravity=self.gravity)

    @staticmethod
    def duration_for(q0: ArrayLike, q1: ArrayLike, speed: float) -> float:
        """The quintic's duration whose peak joint speed is ``speed``.

        Parameters
        ----------
        q0, q1 : array_like, shape (n,)
            rad.
        speed : float
            rad/s.

        Returns
        -------
        float
            s, at least 0.5.
        """
        return max(0.5, 1.875 * float(np.max(np.abs(np.asarray(q1) - np.asarray(q0)))) / float(speed))


#: The tool at the arm's configuration farther than this from the tool at ``q_start`` needs a start-up move (m, rad).
START_POSE_TOLERANCE = (5e-4, np.radians(0.05))


def _tool_distance(model: SerialRobot, qa, qb):
    """``(m, rad)`` between the model's tool at ``qa`` and at ``qb``."""
    ga, gb = (
        fast.fk(model, np.ascontiguousarray(qa, dtype=float)),
        fast.fk(model, np.ascontiguousarray(qb, dtype=float)),
    )
    dist = float(np.linalg.norm(ga[:3, 3] - gb[:3, 3]))
    return dist, float(np.arccos(np.clip((np.trace(ga[:3, :3].T @ gb[:3, :3]) - 1) / 2, -1, 1)))


def check_start(model: SerialRobot, path: Any, limits: SafetyLimits, q_start: np.ndarray, q_now: np.ndarray) -> None:
    """Refuse a start the law cannot take: the tool off the path's start, or a joint outside its limits.

    Parameters
    ----------
    model : SerialRobot
        The controller's model.
    path : object or None
        The law's path (``pose(0)`` is its start), if it has one.
    limits : SafetyLimits
        Its ``position_margin``.
    q_start : numpy.ndarray, shape (n,)
        The configuration at which the law starts, rad.
    q_now : numpy.ndarray, shape (n,)
        The arm's configuration, rad.

    Raises
    ------
    StartupError
        If the tool at ``q_start`` is more than 1 mm / 0.1 deg from the path's
        start pose, ``q_start`` is within ``position_margin`` of a joint limit,
        or the arm is outside a joint limit.
    """
    if path is not None:
        gs, gd = fast.fk(model, np.ascontiguousarray(q_start)), path.pose(0.0)
        dist = float(np.linalg.norm(gs[:3, 3] - gd[:3, 3]))
        angle = float(np.arccos(np.clip((np.trace(gs[:3, :3].T @ gd[:3, :3]) - 1) / 2, -1, 1)))
        if dist > 1e-3 or angle > np.radians(0.1):
            raise StartupError(
                f"the tool at q_start is {dist * 1e3:.2f} mm / {np.degrees(angle):.2f} deg from the path's start pose; "
                "give the configuration at which the path starts"
            )
    lo, hi = model.lower + limits.position_margin, model.upper - limits.position_margin
    # The start must be inside the margins; the arm itself may be in one (the
    # start-up move, which checks only the hard limits, takes it out).
    for name, q, a, b in (
        ("q_start", q_start, lo, hi),
        ("the arm's configuration", q_now, model.lower, model.upper),
    ):
        bad = np.flatnonzero((q < a) | (q > b))
        if len(bad):
            j = int(bad[0])
            raise StartupError(
                f"{name} has joint {j + 1} at {q[j]:.4f} rad, outside [{a[j]:.4f}, {b[j]:.4f}] "
                f"(the joint limits [{model.lower[j]:.4f}, {model.upper[j]:.4f}] less {limits.position_margin} rad "
                "for the start)"
            )


def plan_move(
    model: SerialRobot,
    q_now: np.ndarray,
    q_start: np.ndarray,
    startup: str,
    start_tolerance: float,
    startup_speed: float,
    gravity: ArrayLike,
) -> JointMove | None:
    """The start-up move from ``q_now`` to ``q_start``, ``None`` if the arm is there, or a refusal.

    Parameters
    ----------
    model : SerialRobot
        The controller's model.
    q_now : numpy.ndarray, shape (n,)
        The arm's configuration, rad.
    q_start : numpy.ndarray, shape (n,)
        The configuration at which the law starts, rad.
    startup : {"move", "refuse"}
        Move there, or refuse.
    start_tolerance : float
        rad, largest joint distance that needs no move.
    startup_speed : float
        Peak joint speed of the move, rad/s.
    gravity : array_like, shape (3,)
        m/s^2, base frame (the move's computed torque).

    Returns
    -------
    JointMove or None

    Raises
    ------
    StartupError
        If a move is needed and ``startup="refuse"``.

    Notes
    -----
    A move is needed when a joint is farther than ``start_tolerance`` from
    ``q_start``, or when the tool at ``q_now`` is farther than
    :data:`START_POSE_TOLERANCE` from the tool at ``q_start``: a law started
    there would begin with that error, and a stiff law asks for a torque step
    the arm's rate limit refuses (0.019 rad on joint 2 of an FR3 at ``qr``
    puts the flange 1.6 cm off, a 76 N m step with ``kp`` 3600).
    """
    far = float(np.max(np.abs(q_start - q_now)))
    dist, angle = _tool_distance(model, q_now, q_start)
    if far > start_tolerance or dist > START_POSE_TOLERANCE[0] or angle > START_POSE_TOLERANCE[1]:
        if startup == "refuse":
            raise StartupError(
                f"the arm is {far:.4f} rad from the start configuration (tolerance {start_tolerance} rad), its "
                f"tool {dist * 1e3:.2f} mm / {np.degrees(angle):.3f} deg from the start's (tolerance "
                f"{START_POSE_TOLERANCE[0] * 1e3:g} mm / {np.degrees(START_POSE_TOLERANCE[1]):g} deg), "
                "and startup='refuse'"
            )
        return JointMove(model, q_now, q_start, JointMove.duration_for(q_now, q_start, startup_speed), gravity=gravity)
    return None
