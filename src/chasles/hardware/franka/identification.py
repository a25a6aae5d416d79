"""An identification excitation on a Franka arm, as a drive: :func:`excite`.

The excitation (:func:`chasles.identify.excitation`) is tracked by
:class:`chasles.identify.ExcitationTracker` through the same pieces as :func:`~.driver.drive`: the
model check, the arm's mode, the start-up move to the excitation's rest configuration, the precheck
(here of the joint trajectory itself, :func:`precheck_excitation`: the position limits less
``SafetyLimits.position_margin``, the velocity limits times ``velocity_fraction``, the torque
limits, the workspace box and the tool speed), then the 1 kHz loop with every watchdog of a drive
(the tracking watchdog against the tool pose of the reference, :class:`ExcitationPath`).

Each cycle also keeps the arm's *measured* joint torque, ``RobotState.tau_J`` (N m, link side, from
the joint torque sensors), which the estimate is made from (:class:`MeasuredRecording`). On a real
arm ``tau_J`` includes the weight of the links and of the payload (the torque sensors see it); the
estimate is then made with gravity. franka-sim reports as ``tau_J`` the torque it was commanded and
cancels gravity in its physics (MuJoCo ``gravcomp``), so there the estimate is made without
gravity (``[identify] torque_gravity = false``). The rehearsal arm (``dry_run``) reports
``tau_J`` as a real arm would (the torque sent plus the model's gravity).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Protocol

import numpy as np

from ..._compiled import api as fast
from ...errors import ArgumentError, ArmConditionError, PrecheckError
from ...model.robot import SerialRobot
from ...sim.closed_loop import SimulationResult
from ...sim.identify import Excitation, ExcitationTracker
from .driver import _connect, _released_on_error
from .driver import _plan as drive_plan
from .limits import CYCLE, SafetyLimits
from .loop import ControlLoop, Plan
from .precheck import _in_box, _tool_speed
from .recording import Recording
from .result import FrankaResult
from .session import run_session
from .startup import plan_move

__all__ = [
    "NO_LOAD",
    "ExcitationPath",
    "MeasuredRecording",
    "StoppedExcitation",
    "excite",
    "measured_run",
    "precheck_excitation",
]

#: The load set on the arm before an identification: none (the payload is what is measured).
NO_LOAD = {"mass": 0.0, "F_x_Cload": [0.0, 0.0, 0.0], "load_inertia": [0.0] * 9}
#: Samples per second of the precheck of the excitation.
_CHECK_RATE = 200.0


class StoppedExcitation(Protocol):
    """What an exception :func:`excite` lets through after the arm stopped carries: the run so far.

    Attributes
    ----------
    drive_result : FrankaResult
        The samples recorded (status ``"interrupted"`` or ``"loop_error"``).
    measured : numpy.ndarray, shape (m, n)
        Their ``tau_J``, N m.
    weighed : bool
        As :func:`excite` returns it.
    """

    drive_result: FrankaResult
    measured: np.ndarray
    weighed: bool


class ExcitationPath:
    """The tool motion of an excitation's reference: what the drive's watchdogs and workspace box follow.

    Parameters
    ----------
    model : SerialRobot
        The model (its tool).
    excitation : Excitation
        The joint reference.
    duration : float
        s: the excitation and the rest after it.
    """

    kind = "excitation"
    is_constant_twist = False

    def __init__(self, model: SerialRobot, excitation: Excitation, duration: float):
        self.model, self.excitation, self.duration = model, excitation, float(duration)

    def pose(self, t: float) -> np.ndarray:
        """The tool pose at the reference ``q_d(t)``, 4x4, base frame, m.

        Parameters
        ----------
        t : float
            s.

        Returns
        -------
        numpy.ndarray, shape (4, 4)
        """
        q = self.excitation.state(float(t))[0]
        return fast.fk(self.model, np.ascontiguousarray(q, dtype=float))

    def twist(self, t: float) -> np.ndarray:
        """The reference's spatial twist at time ``t``: ``J(q_d) qd_d``.

        Parameters
        ----------
        t : float
            Time since the excitation started, s.

        Returns
        -------
        numpy.ndarray
            ``(omega, v)``, (6,), rad/s and m/s, base frame.
        """
        q, qd, _ = self.excitation.state(float(t))
        return fast.jacobian(self.model, np.ascontiguousarray(q, dtype=float)) @ qd


class MeasuredRecording(Recording):
    """A drive's :class:`~.recording.Recording` that also keeps the arm's measured joint torque ``tau_J``.

    Parameters
    ----------
    model : SerialRobot
        The controller's model.
    duration : float
        s, of the law.
    offset : numpy.ndarray, shape (4, 4)
        Reported ``O_T_EE`` @ offset = the model's tool frame.
    """

    def __init__(self, model: SerialRobot, duration: float, offset: np.ndarray):
        super().__init__(model, duration, offset)
        self.measured = np.full((self.rows, model.n), np.nan)

    def record(self, t: float, state: Any, *row: Any) -> None:
        """:meth:`Recording.record` of one cycle, and the state's ``tau_J`` (NaN where the state has none).

        Parameters
        ----------
        t : float
            s since the law started.
        state : RobotState
            The arm's state (its ``tau_J``, N m, shape (n,)).
        *row
            ``q, qd, sent, grav, elapsed, limited``, as :meth:`Recording.record` takes them.
        """
        k = self.k
        super().record(t, state, *row)
        if k < self.rows:
            measured = getattr(state, "tau_J", None)
            if measured is not None:
                self.measured[k] = measured


def precheck_excitation(
    model: SerialRobot, excitation: Excitation, duration: float, limits: SafetyLimits, box: np.ndarray
) -> None:
    """Refuse an excitation the arm cannot follow within ``limits``, before it moves.

    Parameters
    ----------
    model : SerialRobot
        The controller's model (its joint, velocity and torque limits).
    excitation : Excitation
        The joint reference.
    duration : float
        s, checked (the excitation and the rest after it).
    limits : SafetyLimits
        The drive's margins: ``position_margin`` rad, ``velocity_fraction``, the torque limits.
    box : numpy.ndarray, shape (2, 3)
        The workspace box, m.

    Raises
    ------
    chasles.errors.PrecheckError
        Naming the time, the joint, the value and the limit.
    """
    times = np.linspace(0.0, duration, max(2, int(duration * _CHECK_RATE) + 1))
    q, qd, qdd = excitation.state(times)
    lower, upper = model.lower + limits.position_margin, model.upper - limits.position_margin
    vmax = limits.velocity_fraction * model.velocity_limits
    tau = np.stack([fast.inverse_dynamics(model, a, b, c, friction=False) for a, b, c in zip(q, qd, qdd, strict=True)])
    tmax = limits.torque_limits(model)
    for what, bad, value, lo, hi in (
        ("position", (q < lower) | (q > upper), q, lower, upper),
        ("velocity", np.abs(qd) > vmax, qd, -vmax, vmax),
        ("torque (the model's)", np.abs(tau) > tmax, tau, -tmax, tmax),
    ):
        if np.any(bad):
            k, j = (int(x[0]) for x in np.nonzero(bad))
            raise PrecheckError(
                f"identification refused before moving: the excitation at t = {times[k]:.3f} s has joint {j + 1} "
                f"{what} {value[k, j]:.4g}, outside [{lo[j]:.4g}, {hi[j]:.4g}] (the drive's margins)"
            )
    path = ExcitationPath(model, excitation, duration)
    _in_box(box, times, lambda t: path.pose(t)[:3, 3], "the excitation")
    _tool_speed(path, times, limits.tool_speed)


def excite(
    model: SerialRobot,
    excitation: Excitation,
    host: str | None = None,
    *,
    settle: float = 0.5,
    friction: bool = False,
    **drive: Any,
) -> tuple[FrankaResult, np.ndarray, bool]:
    """Run ``excitation`` on a Franka arm (or its rehearsal) as a drive, keeping the measured joint torques.

    Parameters
    ----------
    model : SerialRobot
        The model without the payload (the arm's joints).
    excitation : Excitation
        The motion, at rest at its ``q0`` at both ends; the arm moves to ``q0`` first.
    host : str, optional
        The arm's (or franka-sim's) address; not needed with ``dry_run``.
    settle : float
        s at rest at ``q0`` after the motion.
    friction : bool
        The tracker adds the model's friction.
    **drive
        The arm is first told it carries no load (:data:`NO_LOAD`, ``setLoad``). ``limits`` (a :class:`SafetyLimits`, default ``SafetyLimits()``), ``startup_speed`` (0.3 rad/s),
        ``model_rtol`` (0.02), ``realtime`` (True), ``dry_run`` (False), ``pace`` (True) and ``arm``, as
        :func:`~.driver.drive` takes them.

    Returns
    -------
    result : FrankaResult
        The run (``tau``: the torque sent, gravity excluded).
    measured : numpy.ndarray, shape (m, n)
        The arm's ``tau_J`` at each sample, N m (NaN where the arm reported none).
    gravity_in_torque : bool
        Whether ``tau_J`` at rest before the motion was nearer the model's gravity torque than zero
        (a real arm's torque sensors), or not (franka-sim: the torque commanded).

    Raises
    ------
    ModelMismatchError, StartupError, PrecheckError, ArmConditionError
        As :func:`~.driver.drive`, before anything moves.
    KeyboardInterrupt, Exception
        As :func:`~.driver.drive`, after the arm is stopped (``drive_result`` attached, and ``measured`` and
        ``weighed`` as returned, for the samples recorded so far).
    """
    if not isinstance(excitation, Excitation):
        raise ArgumentError(f"excitation must be an Excitation, got {type(excitation).__name__}")
    unknown = set(drive) - {"limits", "startup_speed", "model_rtol", "realtime", "dry_run", "pace", "arm"}
    if unknown:
        raise ArgumentError(f"excite got unknown options {sorted(unknown)}")
    limits = drive.get("limits") or SafetyLimits()
    duration = excitation.duration + float(settle)
    tracker = ExcitationTracker(model, excitation, friction=friction)
    arm = drive.get("arm")
    if arm is None:
        arm = _connect(
            model,
            host,
            excitation.q0,
            drive.get("realtime", True),
            drive.get("dry_run", False),
            drive.get("pace", True),
        )
    # The arm is told it carries no load (a drive may have set one): its model is then the bare model checked.
    with _released_on_error(arm, NO_LOAD):
        weighed = _weighed(arm.read_state(), model)
        plan = _plan(arm, tracker, limits, duration, drive.get("startup_speed", 0.3), drive.get("model_rtol", 0.02))
        loop = ControlLoop(arm, plan)
        loop.recording = MeasuredRecording(plan.model, plan.duration, plan.offset)
        loop.warm_up()
    try:
        result = run_session(arm, loop)
    except BaseException as exc:  # Ctrl-C, SIGTERM, a loop error: the arm stopped, the samples so far kept
        recorded = getattr(exc, "drive_result", None)
        if recorded is not None:
            exc.measured, exc.weighed = loop.recording.measured[: len(recorded.t)].copy(), weighed  # type: ignore[attr-defined]  # attached for the caller
        raise
    return result, loop.recording.measured[: len(result.t)].copy(), weighed


def _weighed(state, model: SerialRobot) -> bool:
    """Whether the state's ``tau_J`` (at rest) is nearer the model's gravity torque than zero."""
    measured = np.asarray(getattr(state, "tau_J", np.zeros(model.n)), dtype=float)
    z = np.zeros(model.n)
    weight = fast.inverse_dynamics(model, np.array(state.q, dtype=float), z, z, friction=False)
    return bool(np.linalg.norm(measured - weight) < np.linalg.norm(measured))


def _plan(arm, tracker, limits: SafetyLimits, duration: float, startup_speed: float, model_rtol: float) -> Plan:
    """The drive's checks before the arm moves (:func:`.driver._plan`), then the excitation's precheck.

    The drive's plan is made without a path (its path precheck traces a tool path by inverse kinematics; the
    excitation is a joint motion, checked as one), in the workspace box around the excitation's tool motion
    and the start-up move; the path is then the excitation's, for the watchdogs.
    """
    model, path = tracker.model, ExcitationPath(tracker.model, tracker.reference, duration)
    if limits.workspace is None:
        q_now = np.array(arm.read_state().q, dtype=float)
        move = None
        if q_now.shape == (model.n,) and np.all(np.isfinite(q_now)):
            move = plan_move(model, q_now, tracker.reference.q0, "move", 0.02, startup_speed, tracker.gravity)
        limits = dataclasses.replace(limits, workspace=limits.workspace_box(model, path, move, duration))
    plan = drive_plan(arm, tracker, limits, duration, tracker.reference.q0, "move", 0.02, startup_speed, model_rtol)
    precheck_excitation(model, tracker.reference, duration, limits, plan.box)
    return dataclasses.replace(plan, path=path)


def measured_run(result: FrankaResult, measured: np.ndarray) -> SimulationResult:
    """The run the estimate is made from: the arm's ``q``, ``dq`` and measured ``tau_J``, every millisecond.

    ``result.t`` is the time of the arm's physics (the loop's clock, :mod:`.elapsed`: on franka-sim under load
    its states come 0 to several physics steps apart, each stamped 1 ms later; a state repeated while the arm
    moves is not recorded). A state equal to the previous sample in ``q`` and ``dq`` (a repeat at rest, where
    the joints cannot tell the time) is left out too; the samples left are interpolated linearly onto the 1 ms
    grid of that time, which the estimate's filter needs.

    Parameters
    ----------
    result : FrankaResult
        The run (:func:`excite`): ``t`` (m,) s of the arm's physics, ``q``, ``qd`` (m, n).
    measured : numpy.ndarray, shape (m, n)
        ``tau_J``, N m.

    Returns
    -------
    SimulationResult
        ``tau`` the measured joint torque; ``status``, ``message`` and ``plant`` those of ``result``.

    Raises
    ------
    chasles.errors.ArmConditionError
        If the arm reported no (or non-finite) joint torques.
    """
    t, measured = np.asarray(result.t, dtype=float), np.asarray(measured, dtype=float)
    if measured.shape != np.shape(result.q) or not np.all(np.isfinite(measured)):
        raise ArmConditionError("the arm reported no finite measured joint torques (RobotState.tau_J) to fit")
    q, qd = np.asarray(result.q, dtype=float), np.asarray(result.qd, dtype=float)
    new = np.concatenate([[True], np.any(np.diff(q, axis=0) != 0, axis=1) | np.any(np.diff(qd, axis=0) != 0, axis=1)])
    t, kept = t[new], {"q": q[new], "qd": qd[new], "tau": measured[new]}
    grid = t[0] + CYCLE * np.arange(round((t[-1] - t[0]) / CYCLE) + 1)
    nearest = np.clip(np.searchsorted(t, grid), 0, len(t) - 1)

    def on_grid(x):
        x = np.asarray(x, dtype=float)
        return np.stack([np.interp(grid, t, x[:, j]) for j in range(x.shape[1])], axis=1)

    return SimulationResult(
        t=grid,
        q=on_grid(kept["q"]),
        qd=on_grid(kept["qd"]),
        tau=on_grid(kept["tau"]),
        poses=np.asarray(result.poses)[new][nearest],
        twists=np.asarray(result.twists)[new][nearest],
        sigma_min=np.asarray(result.sigma_min)[new][nearest],
        status=result.status,
        message=result.message,
        control_period=CYCLE,
        controller=result.controller,
        plant=result.plant,
    )
