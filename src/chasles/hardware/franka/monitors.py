"""The safety monitors of a run on a Franka arm: one object per limit, each asked every cycle.

Each monitor has one method, ``check(cycle)``, that reads the :class:`Cycle`
the loop filled in and returns ``None`` or a :class:`Stop` (a status of
:data:`~chasles.hardware.franka.FRANKA_STATUSES` and what happened). The loop
asks them in stages, as the cycle's figures become known (:class:`Monitors`):

1. ``joint``: the period of the state and the measured joint state
   (:class:`Communication`, :class:`FiniteState`, :class:`JointPosition`,
   :class:`JointVelocity`);
2. ``tool``: the tool of the model at that state (:class:`Workspace`,
   :class:`ToolSpeed`, :class:`Tracking`);
3. ``contact``: the arm's estimate of the external wrench (:class:`ContactWrench`);
4. ``command``: the law's torque (:class:`FiniteCommand`, :class:`TorqueLimit`);
5. ``rate``: the rate-limited command (:class:`TorqueRate`);
6. ``timing``: the compute time of the cycle (:class:`Deadline`).

The first stop ends the run (the loop stamps its text with the time and the phase).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from ..._compiled import api as fast
from ...model.robot import SerialRobot
from .limits import CYCLE, SafetyLimits

__all__ = [
    "Communication",
    "ContactWrench",
    "Cycle",
    "Deadline",
    "FiniteCommand",
    "FiniteState",
    "JointPosition",
    "JointVelocity",
    "Monitor",
    "Monitors",
    "Stop",
    "ToolSpeed",
    "TorqueLimit",
    "TorqueRate",
    "Tracking",
    "Workspace",
    "first_stop",
]


class Stop(NamedTuple):
    """Why a run stops: ``status`` (one of ``FRANKA_STATUSES``) and ``text`` (without the time)."""

    status: str
    text: str


#: A Cycle field before the loop fills it in: None, typed Any so that the field keeps its array type.
_UNFILLED: Any = None


class Cycle:
    """What the monitors read in one cycle; the loop fills it in, stage by stage.

    Attributes
    ----------
    law_phase : bool
        Whether the law runs (``False`` during the start-up move).
    t : float
        Time since the law started, s.
    period : float
        Time since the arm's previous new state, s (the arm's periods).
    repeated : bool
        Whether the state repeats the previous one (the arm's physics did not advance).
    q, qd : numpy.ndarray, shape (n,)
        The measured joint state, rad and rad/s.
    tool : numpy.ndarray, shape (4, 4)
        The model's tool pose at ``q``.
    law : numpy.ndarray
        The torque the law (or the start-up move) asks for, N m, gravity included.
    wrench : numpy.ndarray, shape (6,)
        The arm's estimate of the external wrench, ``(moment about the base
        origin, force)``, base frame, N m and N (:func:`.wrench.state_wrench`;
        NaN when the state has none).
    lag : float
        ``max |wanted - sent|`` of the rate-limited command, N m.
    elapsed : float
        Compute time from reading the state to having the command, s.
    """

    __slots__ = (
        "elapsed",
        "lag",
        "law",
        "law_phase",
        "period",
        "q",
        "qd",
        "repeated",
        "t",
        "tool",
        "wrench",
    )

    def __init__(self) -> None:
        self.law_phase = False
        self.t = self.period = 0.0
        self.repeated = False
        # the loop fills these in before a monitor reads them (None until then)
        self.q: np.ndarray = _UNFILLED
        self.qd: np.ndarray = _UNFILLED
        self.tool: np.ndarray = _UNFILLED
        self.law: np.ndarray = _UNFILLED
        self.wrench: np.ndarray = _UNFILLED
        self.lag = self.elapsed = 0.0


def first_stop(monitors: Sequence[Any], cycle: Cycle) -> Stop | None:
    """The first stop any of ``monitors`` asks for in ``cycle``, or ``None``.

    Parameters
    ----------
    monitors : sequence
        Objects with ``check(cycle)``.
    cycle : Cycle
        This cycle's figures.

    Returns
    -------
    Stop or None
    """
    for monitor in monitors:
        stop = monitor.check(cycle)
        if stop is not None:
            return stop
    return None


def _first_over(status: str, values: np.ndarray, limits: np.ndarray, text: str) -> Stop | None:
    """The stop ``status`` at the first joint whose ``|value|`` exceeds its limit, or ``None``.

    ``text`` is formatted with ``j`` (the joint, from 1), ``value`` and ``limit``.
    """
    over = np.flatnonzero(np.abs(values) > limits)
    if len(over):
        j = int(over[0])
        return Stop(status, text.format(j=j + 1, value=values[j], limit=limits[j]))
    return None


class Monitor(ABC):
    """One limit, checked every cycle."""

    @abstractmethod
    def check(self, c: Cycle) -> Stop | None:
        """Whether this cycle breaks the limit: ``None``, or the stop.

        Parameters
        ----------
        c : Cycle
            This cycle's figures (each monitor reads the few it needs).

        Returns
        -------
        Stop or None
        """


class Communication(Monitor):
    """Stops (``"arm_lost"``) when the arm's state comes more than ``max_missing`` cycles late.

    A state that repeats the previous one is no new state: the time counts on
    (:mod:`.elapsed`). A state that does not come at all ends the session in libfranka (its
    receive timeout), which the session reports with the same status.

    Parameters
    ----------
    max_missing : int
        Cycles.
    cycle : float
        The arm's control period, s.
    """

    def __init__(self, max_missing: int, cycle: float) -> None:
        self.max_missing, self.cycle = max_missing, cycle

    def check(self, c: Cycle) -> Stop | None:
        if c.period > (self.max_missing + 0.5) * self.cycle:
            late = "repeated its previous state for" if c.repeated else "came"
            return Stop(
                "arm_lost",
                f"the arm's state {late} {c.period * 1e3:.1f} ms after the previous one "
                f"(more than {self.max_missing} cycles without a {'new ' if c.repeated else ''}state): "
                "the arm or the link is late",
            )
        return None


class Tracking(Monitor):
    """Stops (``"tracking"``) when the tool is farther from the path's pose than ``position`` or ``angle``.

    The tool is the controller model's at the reported joint angles; the
    path's pose is ``g_d(t)`` at the law's time. Asked during the law only.

    Parameters
    ----------
    path : object
        ``pose(t)``, shape (4, 4).
    position : float
        m.
    angle : float
        rad.
    """

    def __init__(self, path: Any, position: float, angle: float) -> None:
        self.path, self.position, self.angle = path, position, angle
        self.cos_limit = float(np.cos(angle)) if angle < np.pi else -np.inf  # pi: orientation free

    def check(self, c: Cycle) -> Stop | None:
        if not c.law_phase:
            return None
        gd = self.path.pose(c.t)
        dist = float(np.linalg.norm(c.tool[:3, 3] - gd[:3, 3]))
        cos = (float(np.sum(c.tool[:3, :3] * gd[:3, :3])) - 1.0) / 2.0
        if dist > self.position or cos < self.cos_limit:
            angle = float(np.arccos(np.clip(cos, -1.0, 1.0)))
            return Stop(
                "tracking",
                f"the tool is {dist * 1e3:.3f} mm / {np.degrees(angle):.3f} deg from the path "
                f"(the tracking limits {self.position * 1e3:g} mm / {np.degrees(self.angle):g} deg)",
            )
        return None


class FiniteState(Monitor):
    """Stops (``"nonfinite"``) when the arm reports a non-finite joint state."""

    def check(self, c: Cycle) -> Stop | None:
        if not (np.all(np.isfinite(c.q)) and np.all(np.isfinite(c.qd))):
            return Stop("nonfinite", "the arm reported a non-finite state")
        return None


class JointPosition(Monitor):
    """Stops (``"joint_position"``) when a joint comes within ``margin`` of its limits; the hard limits in the move.

    Parameters
    ----------
    model : SerialRobot
        Its ``lower`` and ``upper`` limits.
    margin : float
        rad.
    """

    def __init__(self, model: SerialRobot, margin: float) -> None:
        self.lower, self.upper, self.margin = model.lower, model.upper, margin
        self.lo, self.hi = model.lower + margin, model.upper - margin

    def check(self, c: Cycle) -> Stop | None:
        q = c.q
        if c.law_phase:
            out = np.flatnonzero((q < self.lo) | (q > self.hi))
        else:  # the start-up move may start inside a margin; it takes the arm out
            out = np.flatnonzero((q < self.lower) | (q > self.upper))
        if len(out):
            j = int(out[0])
            return Stop(
                "joint_position",
                f"joint {j + 1} at {q[j]:.4f} rad is within {self.margin} rad of its limits "
                f"[{self.lower[j]:.4f}, {self.upper[j]:.4f}]",
            )
        return None


class JointVelocity(Monitor):
    """Stops (``"joint_velocity"``) when a joint is faster than ``vmax``.

    Parameters
    ----------
    vmax : numpy.ndarray, shape (n,)
        rad/s.
    """

    def __init__(self, vmax: np.ndarray) -> None:
        self.vmax = vmax

    def check(self, c: Cycle) -> Stop | None:
        return _first_over(
            "joint_velocity", c.qd, self.vmax, "joint {j} at {value:.4f} rad/s exceeds {limit:.4f} rad/s"
        )


class Workspace(Monitor):
    """Stops (``"workspace"``) when the tool origin leaves the box.

    Parameters
    ----------
    box : numpy.ndarray, shape (2, 3)
        ``[lower corner, upper corner]``, m, base frame.
    """

    def __init__(self, box: np.ndarray) -> None:
        self.box = box

    def check(self, c: Cycle) -> Stop | None:
        p, box = c.tool[:3, 3], self.box
        if np.any(p < box[0]) or np.any(p > box[1]):
            return Stop(
                "workspace",
                f"the tool at {np.round(p, 4).tolist()} m left the workspace box "
                f"{np.round(box[0], 4).tolist()} - {np.round(box[1], 4).tolist()}",
            )
        return None


class ToolSpeed(Monitor):
    """Stops (``"tool_speed"``) when the tool origin is faster than ``limit``.

    Parameters
    ----------
    model : SerialRobot
        The controller's model (its Jacobian).
    limit : float
        m/s.
    """

    def __init__(self, model: SerialRobot, limit: float) -> None:
        self.model, self.limit = model, limit

    def check(self, c: Cycle) -> Stop | None:
        V = fast.jacobian(self.model, c.q) @ c.qd
        speed = float(np.linalg.norm(V[3:] + np.cross(V[:3], c.tool[:3, 3])))
        if speed > self.limit:
            return Stop("tool_speed", f"tool speed {speed:.4f} m/s exceeds {self.limit} m/s")
        return None


class ContactWrench(Monitor):
    """Stops (``"contact_force"``, ``"contact_torque"``) when the arm's wrench estimate exceeds a limit.

    The force is ``|f|``; the moment is the one about the tool point,
    ``|m - p x f|`` (``p`` the model's tool origin at the reported joints),
    so that a force far from the base origin is not counted as a moment.
    Asked in the start-up move and the law; a state without an estimate
    (NaN) passes.

    Parameters
    ----------
    force_max : float
        N.
    torque_max : float
        N m, about the tool point.
    """

    def __init__(self, force_max: float, torque_max: float) -> None:
        self.force_max, self.torque_max = force_max, torque_max

    def check(self, c: Cycle) -> Stop | None:
        w = c.wrench
        force = float(np.linalg.norm(w[3:]))
        if force > self.force_max:
            return Stop(
                "contact_force",
                f"the arm's external force estimate {force:.3f} N exceeds the contact_force_max_N limit "
                f"{self.force_max:g} N (force {np.round(w[3:], 3).tolist()} N, base frame)",
            )
        torque = float(np.linalg.norm(w[:3] - np.cross(c.tool[:3, 3], w[3:])))
        if torque > self.torque_max:
            return Stop(
                "contact_torque",
                f"the arm's external moment estimate about the tool point {torque:.3f} N m exceeds the "
                f"contact_torque_max_Nm limit {self.torque_max:g} N m",
            )
        return None


class FiniteCommand(Monitor):
    """Stops (``"nonfinite"``) when the law's torque is not ``n`` finite numbers.

    Parameters
    ----------
    n : int
        The number of joints.
    """

    def __init__(self, n: int) -> None:
        self.n = n

    def check(self, c: Cycle) -> Stop | None:
        if c.law.shape != (self.n,) or not np.all(np.isfinite(c.law)):
            return Stop("nonfinite", f"the controller returned {c.law.tolist()}")
        return None


class TorqueLimit(Monitor):
    """Stops (``"torque_limit"``) when the law asks a joint for more than its torque limit.

    Parameters
    ----------
    limits : numpy.ndarray, shape (n,)
        N m.
    """

    def __init__(self, limits: np.ndarray) -> None:
        self.limits = limits

    def check(self, c: Cycle) -> Stop | None:
        return _first_over(
            "torque_limit", c.law, self.limits, "joint {j} torque {value:.3f} N m exceeds {limit:.3f} N m"
        )


class TorqueRate(Monitor):
    """Stops (``"torque_rate"``) when the rate-limited command lags the law's by more than ``rate_lag``.

    Parameters
    ----------
    torque_rate : float
        The arm's limit, N m/s (for the message).
    rate_lag : float
        N m.
    """

    def __init__(self, torque_rate: float, rate_lag: float) -> None:
        self.torque_rate, self.rate_lag = torque_rate, rate_lag

    def check(self, c: Cycle) -> Stop | None:
        if c.lag > self.rate_lag:
            return Stop(
                "torque_rate",
                f"the law's torque changes faster than {self.torque_rate:g} N m/s allows: the rate-limited "
                f"command lags it by {c.lag:.3f} N m (limit {self.rate_lag} N m)",
            )
        return None


class Deadline(Monitor):
    """Counts the cycles over the compute deadline; stops (``"deadline"``) after ``max_consecutive`` in a row.

    Parameters
    ----------
    deadline : float
        s.
    max_consecutive : int
        Missed deadlines in a row that stop the run.

    Attributes
    ----------
    misses : int
        Cycles over the deadline so far.
    """

    def __init__(self, deadline: float, max_consecutive: int) -> None:
        self.deadline, self.max_consecutive = deadline, max_consecutive
        self.misses = self.consecutive = 0

    def check(self, c: Cycle) -> Stop | None:
        if c.elapsed > self.deadline:
            self.misses += 1
            self.consecutive += 1
        else:
            self.consecutive = 0
        if self.consecutive >= self.max_consecutive:
            return Stop(
                "deadline",
                f"{self.consecutive} cycles in a row took longer than the {self.deadline * 1e6:.0f} us deadline "
                f"(last {c.elapsed * 1e6:.0f} us)",
            )
        return None


class Monitors(NamedTuple):
    """The monitors of a run, by the stage of the cycle at which they are asked."""

    joint: tuple
    tool: tuple
    contact: tuple
    command: tuple
    rate: tuple
    timing: tuple

    @classmethod
    def of(
        cls,
        model: SerialRobot,
        limits: SafetyLimits,
        torque_limits: np.ndarray,
        box: np.ndarray,
        path: Any = None,
        task_rows: Sequence[int] = (0, 1, 2, 3, 4, 5),
    ) -> Monitors:
        """Every monitor of a run of ``model`` within ``limits``.

        Parameters
        ----------
        model : SerialRobot
            The controller's model.
        limits : SafetyLimits
            The run's limits.
        torque_limits : numpy.ndarray, shape (n,)
            ``limits.torque_limits(model)``, N m.
        box : numpy.ndarray, shape (2, 3)
            The workspace box, m.
        path : object, optional
            The law's path (the tracking watchdog; none without a path).
        task_rows : sequence of int
            The tool-frame rows the law controls (``Controller.task_rows``):
            the tracking watchdog judges the position only if the law
            controls all three translations, the orientation only if it
            controls all three rotations.

        Returns
        -------
        Monitors
        """
        vmax = limits.velocity_fraction * model.velocity_limits
        tool: tuple[Any, ...] = (Workspace(box), ToolSpeed(model, limits.tool_speed))
        rows = set(task_rows)
        position = limits.tracking_mm * 1e-3 if {3, 4, 5} <= rows else np.inf
        angle = np.radians(limits.tracking_deg) if {0, 1, 2} <= rows else np.pi
        if path is not None and (np.isfinite(position) or angle < np.pi):
            tool += (Tracking(path, position, angle),)
        return cls(
            joint=(
                Communication(limits.max_missing_states, CYCLE),
                FiniteState(),
                JointPosition(model, limits.position_margin),
                JointVelocity(vmax),
            ),
            tool=tool,
            contact=(ContactWrench(limits.contact_force_max_N, limits.contact_torque_max_Nm),),
            command=(FiniteCommand(model.n), TorqueLimit(torque_limits)),
            rate=(TorqueRate(limits.torque_rate, limits.rate_lag),),
            timing=(Deadline(limits.deadline, limits.max_consecutive_misses),),
        )
