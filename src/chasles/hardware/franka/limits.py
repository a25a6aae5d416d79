"""What stops a run on a Franka arm: :class:`SafetyLimits`, and the arm's cycle and rate margin.

The values are checked here, once; :mod:`.monitors` applies them every cycle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._compiled import api as fast
from ...errors import ArgumentError
from ...model.robot import SerialRobot

__all__ = ["CYCLE", "RATE_MARGIN", "SafetyLimits"]

#: The arm's control period, s.
CYCLE = 1e-3
#: The command is rate-limited to this fraction of ``SafetyLimits.torque_rate``.
RATE_MARGIN = 0.9

#: The limits that must be positive finite numbers.
_POSITIVE = ("torque_rate", "rate_lag", "velocity_fraction", "tool_speed", "deadline", "workspace_margin")


@dataclass(frozen=True)
class SafetyLimits:
    """What stops a run. Every limit is checked every cycle.

    Attributes
    ----------
    torque : array_like, shape (n,), optional
        Joint torque limits, N m, on the law's torque (gravity included: the
        joint torque the arm must produce). Default: the model's
        ``effort_limits``.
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

    def __post_init__(self):
        for name in _POSITIVE:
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
        misses = self.max_consecutive_misses
        if int(misses) != misses or misses < 1:
            raise ArgumentError(f"SafetyLimits.max_consecutive_misses must be a positive integer, got {misses!r}")
        object.__setattr__(self, "max_consecutive_misses", int(misses))
        if self.torque is not None:
            object.__setattr__(self, "torque", _torques(self.torque))
        if self.workspace is not None:
            object.__setattr__(self, "workspace", _box(self.workspace))

    def torque_limits(self, robot: SerialRobot) -> np.ndarray:
        """The joint torque limits for ``robot``, shape (n,), N m.

        Parameters
        ----------
        robot : SerialRobot
            The controller's model.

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

    def workspace_box(self, model: SerialRobot, path, move, duration: float) -> np.ndarray:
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
        points = [path.pose(t)[:3, 3] for t in times]
        if move is not None:
            for t in np.linspace(0.0, move.duration, 50):
                points.append(fast.fk(model, np.ascontiguousarray(move.reference(t)[0]))[:3, 3])
        points = np.array(points)
        margin = self.workspace_margin
        return np.array([points.min(axis=0) - margin, points.max(axis=0) + margin])


def _torques(value) -> np.ndarray:
    tau = np.array(value, dtype=float)
    if tau.ndim != 1 or np.any(~np.isfinite(tau)) or np.any(tau <= 0):
        raise ArgumentError(f"SafetyLimits.torque must be positive joint torques (N m), got {value!r}")
    return tau


def _box(value) -> np.ndarray:
    box = np.array(value, dtype=float)
    if box.shape != (2, 3) or np.any(~np.isfinite(box)) or np.any(box[0] >= box[1]):
        raise ArgumentError(
            f"SafetyLimits.workspace must be [[xmin, ymin, zmin], [xmax, ymax, zmax]] (m) with min < max, got {value!r}"
        )
    return box
