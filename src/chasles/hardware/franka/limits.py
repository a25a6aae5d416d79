"""What stops a run on a Franka arm: :class:`SafetyLimits`, and the arm's cycle and rate margin.

The values are checked here, once; :mod:`.monitors` applies them every cycle.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._compiled import api as fast
from ..._docstrings import fill
from ...errors import ArgumentError
from ...model.robot import SerialRobot

__all__ = ["CYCLE", "RATE_MARGIN", "SafetyLimits"]

#: The arm's control period, s.
CYCLE = 1e-3
#: The command is rate-limited to this fraction of ``SafetyLimits.torque_rate``.
RATE_MARGIN = 0.9

#: The limits that must be positive finite numbers.
_POSITIVE = (
    "torque_rate",
    "rate_lag",
    "velocity_fraction",
    "tool_speed",
    "deadline",
    "workspace_margin",
    "tracking_mm",
    "tracking_deg",
)
#: The contact-wrench watchdog's limits (positive finite numbers too).
_CONTACT = ("contact_force_max_N", "contact_torque_max_Nm")


@dataclass(frozen=True)
class SafetyLimits:
    """What stops a run. Every limit is checked every cycle.

    Attributes
    ----------
    torque : array_like, shape (n,), optional
        Joint torque limits, N m, on the law's torque (gravity included: the
        joint torque the arm must produce); a law that asks for more is
        stopped (``torque_limit``). Default: the model's ``effort_limits``.
    saturation : array_like, shape (n,), optional
        Joint torque limits, N m, on the torque *sent* to the arm (gravity
        excluded): the command is clipped to the stricter of these and
        ``torque`` (a scenario's ``[simulation] torque_limits``), and the
        clipped cycles count as saturated. Default: ``torque``.
    torque_rate : float
        The arm's limit on the rate of change of the commanded torque, N m/s
        (Franka: 1000). The command is rate-limited to 90 % of it
        (:data:`RATE_MARGIN`), which also ramps the torque in at the start.
    rate_lag : float
        Stop with status ``"torque_rate"`` when the rate-limited command lags
        the law's by more than this, N m: the arm is no longer doing what the
        law asks.
    velocity_fraction : float
        Stop when a joint exceeds this fraction of its velocity limit.
    position_margin : float
        Stop when a joint comes closer than this to a position limit, rad.
    workspace : array_like, shape (2, 3), optional
        ``[lower corner, upper corner]`` of the box the tool origin must stay
        in, base frame, m. Default: the box around the path and the start-up
        move, grown by ``workspace_margin``.
    workspace_margin : float
        Growth of the default workspace box on every side, m.
    tool_speed : float
        Largest speed of the tool origin, m/s.
    deadline : float
        Compute time allowed from reading a state to writing the command, s.
    max_consecutive_misses : int
        Stop with status ``"deadline"`` after this many missed deadlines in a row.
    tracking_mm, tracking_deg : float
        The tracking watchdog: stop with status ``"tracking"`` when the
        model's tool at the reported joint angles is farther than this from
        the path's pose ``g_d(t)`` (mm, deg; default: the scenario's
        tolerances, 10 mm and 5 deg).
    max_missing_states : int
        The communication watchdog: stop with status ``"arm_lost"`` when the
        arm's next state comes more than this many cycles late (its period
        over ``max_missing_states`` ms), or not at all (libfranka's own
        receive timeout).
    contact_force_max_N, contact_torque_max_Nm : float
        The contact-wrench watchdog: stop with status ``"contact_force"`` or
        ``"contact_torque"`` when the arm's own estimate of the external
        wrench (``O_F_ext_hat_K``, :mod:`.wrench`) has a force larger than
        this (N), or a moment about the tool point larger than this (N m),
        in the start-up move or the law. Defaults 30 N and 10 N m: above
        the estimate's error on a freely moving arm (a few N), below what
        hurts a fixture or a hand.
    sigma_min : float, optional
        Smallest singular value of ``J`` the precheck accepts along the path
        (default :data:`chasles.control.SINGULAR_THRESHOLD`).
    """

    torque: np.ndarray | None = None
    torque_rate: float = 1000.0
    rate_lag: float = 5.0
    velocity_fraction: float = 0.8
    position_margin: float = 0.05
    workspace: np.ndarray | None = None
    workspace_margin: float = 0.05
    tool_speed: float = 0.5
    deadline: float = 0.8e-3
    max_consecutive_misses: int = 3
    saturation: np.ndarray | None = None
    tracking_mm: float = 10.0
    tracking_deg: float = 5.0
    max_missing_states: int = 20
    contact_force_max_N: float = 30.0
    contact_torque_max_Nm: float = 10.0
    sigma_min: float | None = None

    def __post_init__(self):
        for name in _POSITIVE + _CONTACT:
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= 0:
                raise ArgumentError(
                    f"SafetyLimits.{name} must be a positive finite number, got {getattr(self, name)!r}"
                )
            object.__setattr__(self, name, value)
        if self.velocity_fraction > 1:
            raise ArgumentError(f"SafetyLimits.velocity_fraction must be at most 1, got {self.velocity_fraction!r}")
        margin = float(self.position_margin)
        if not np.isfinite(margin) or margin < 0:
            raise ArgumentError(f"SafetyLimits.position_margin must be >= 0 rad, got {self.position_margin!r}")
        object.__setattr__(self, "position_margin", margin)
        for name in ("max_consecutive_misses", "max_missing_states"):
            count = getattr(self, name)
            if not _positive_integer(count):
                raise ArgumentError(f"SafetyLimits.{name} must be a positive integer, got {count!r}")
            object.__setattr__(self, name, int(count))
        if self.sigma_min is not None:
            sigma = float(self.sigma_min)
            if not np.isfinite(sigma) or sigma < 0:
                raise ArgumentError(f"SafetyLimits.sigma_min must be >= 0, got {self.sigma_min!r}")
            object.__setattr__(self, "sigma_min", sigma)
        for name in ("torque", "saturation"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _torques(getattr(self, name), name))
        if self.workspace is not None:
            object.__setattr__(self, "workspace", _box(self.workspace))

    @fill
    def torque_limits(self, robot: SerialRobot) -> np.ndarray:
        """The joint torque limits for ``robot``, shape (n,), N m.

        %(params_controller_model)s

        Returns
        -------
        numpy.ndarray, shape (n,)
            ``torque`` or the robot's effort limits.

        Raises
        ------
        ArgumentError
            If neither gives ``n`` finite limits.
        """
        tau = robot.effort_limits if self.torque is None else self.torque
        if tau.shape != (robot.n,) or np.any(~np.isfinite(tau)):
            raise ArgumentError(
                f"torque limits must be {robot.n} finite values for {robot.name!r}, got {np.asarray(tau).tolist()} "
                "(give SafetyLimits(torque=...))"
            )
        return tau

    @fill
    def sent_limits(self, robot: SerialRobot) -> np.ndarray:
        """The clip of the torque sent to the arm: the stricter of ``saturation`` and :meth:`torque_limits`.

        %(params_controller_model)s

        Returns
        -------
        numpy.ndarray, shape (n,)
            N m.

        Raises
        ------
        ArgumentError
            If ``saturation`` has not ``n`` values.
        """
        tau = self.torque_limits(robot)
        if self.saturation is None:
            return tau
        if self.saturation.shape != (robot.n,):
            raise ArgumentError(
                f"SafetyLimits.saturation must be {robot.n} torques for {robot.name!r}, got {self.saturation.tolist()}"
            )
        return np.minimum(tau, self.saturation)

    def workspace_box(self, model: SerialRobot, path: Any, move: Any, duration: float) -> np.ndarray:
        """The workspace box of a run: ``workspace``, or the box around the path and the start-up move.

        Parameters
        ----------
        model : SerialRobot
            The controller's model (the tool of the start-up move).
        path : object or None
            The law's path (``pose(t)``); ``None`` needs an explicit ``workspace``.
        move : JointMove or None
            The start-up move, if there is one.
        duration : float
            s, of the law.

        Returns
        -------
        numpy.ndarray, shape (2, 3)
            ``[lower corner, upper corner]``, m, base frame.

        Raises
        ------
        ArgumentError
            If there is neither a ``workspace`` nor a path.
        """
        if self.workspace is not None:
            return self.workspace
        if path is None:
            raise ArgumentError("a controller without a path needs an explicit SafetyLimits(workspace=...)")
        times = np.linspace(0.0, duration, max(2, int(duration / 0.01) + 1))
        points: Any = [path.pose(t)[:3, 3] for t in times]  # then their array
        if move is not None:
            for t in np.linspace(0.0, move.duration, 50):
                points.append(fast.fk(model, np.ascontiguousarray(move.reference(t)[0]))[:3, 3])
        points = np.array(points)
        margin = self.workspace_margin
        return np.array([points.min(axis=0) - margin, points.max(axis=0) + margin])


def _positive_integer(value) -> bool:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float)):
        return False
    return bool(np.isfinite(value) and value >= 1 and int(value) == value)


def _torques(value, name: str = "torque") -> np.ndarray:
    try:
        tau = np.array(value, dtype=float)
    except (TypeError, ValueError):
        tau = np.full(1, np.nan)
    if tau.ndim != 1 or np.any(~np.isfinite(tau)) or np.any(tau <= 0):
        raise ArgumentError(f"SafetyLimits.{name} must be positive joint torques (N m), got {value!r}")
    return tau


def _box(value) -> np.ndarray:
    box = np.array(value, dtype=float)
    if box.shape != (2, 3) or np.any(~np.isfinite(box)) or np.any(box[0] >= box[1]):
        raise ArgumentError(
            f"SafetyLimits.workspace must be [[xmin, ymin, zmin], [xmax, ymax, zmax]] (m) with min < max, got {value!r}"
        )
    return box
