"""Run a chasles controller on a Franka arm (FR3, Panda) at 1 kHz through ``pylibfranka``.

One torque-control session, every millisecond::

    state, period = control.readOnce()        # blocks until the arm's next state
    tau_law = controller.torque(t, q, dq)     # any chasles controller
    control.writeOnce(Torques(tau_law - G(q)))

**Where is gravity.** A Franka arm compensates its own weight: the torque it
is sent is *added to* its internal gravity compensation. chasles' laws return
the full joint torque, gravity included, so the torque sent is the law's
torque minus the gravity term of the controller's model, ``G(q)`` (computed
with the controller's ``gravity`` vector). The model check at the start
(:func:`check_model`) makes sure that model's gravity is the arm's.

Before the law starts:

1. the arm's own ``Model`` (mass matrix, Coriolis, gravity) is compared with
   the controller's model at the start state; a disagreement refuses to run,
   with the figures (:class:`ModelMismatchError`). The tool pose of the model
   is compared with the pose the arm reports (``O_T_EE``), which also tells
   which frame the arm reports (the flange on a real arm with no end effector
   configured, ``link7`` in franka-sim);
2. the arm's mode must be ``Idle`` (not in a reflex, the brakes open, the
   user stop released): otherwise :class:`~chasles.errors.ArmConditionError`
   with the remedy;
3. the arm moves from where it is to the path's start configuration with a
   joint-space quintic (a computed-torque move at a bounded speed), or the run
   is refused if it is not already there (``startup="refuse"``);
4. the precheck (:func:`.precheck.precheck_drive`): the path from the start
   (reach, joint and velocity limits less the drive's margins, singular
   values), the start-up move and the workspace box; a refusal is a
   :class:`~chasles.errors.PrecheckError`, nothing sent.

Safety (:class:`SafetyLimits`), checked every cycle on the arm's measured
state and on the command: joint torque limits, the torque-rate limit the arm
enforces (the command is rate-limited to it; a law that keeps asking for more
is stopped), joint position and velocity margins, a workspace box and a
maximum tool speed, the per-cycle compute time against a deadline, the
tracking error against the path (the tracking watchdog) and the period of the
arm's states (the communication watchdog); the torque sent is clipped to the
stricter of ``SafetyLimits.saturation`` and the torque limits. Any
violation ends the session cleanly: the extra torque is ramped to zero at the
rate limit and the last command carries ``motion_finished``; the result has
the status and a message. Nothing allocates a growing buffer or logs inside
the loop (the garbage collector is paused during the session).

However the session ends (:mod:`.session`), the result has the samples
recorded up to the end. The result (:class:`FrankaResult`) is a :class:`~chasles.SimulationResult`
built from the states the arm reported, so :mod:`chasles.metrics`,
:mod:`chasles.plot` and :mod:`chasles.report` work on it unchanged; it adds
the real-time statistics (:meth:`FrankaResult.cycle_stats`).

``dry_run=True`` runs the same loop, at real-time pace, against chasles' own
:class:`~chasles.plants.RigidBodyPlant` of the controller's model (with the
gravity compensation a Franka arm does), for a rehearsal without an arm.

:func:`drive` composes the pieces, each a module with one job:
:mod:`.limits` (the limit values), :mod:`.model_check`, :mod:`.startup` (the
start-up move or refusal), :mod:`.arm` and :mod:`.rehearsal` (the
connections), :mod:`.monitors` (one object per limit), :mod:`.rate` (the
torque-rate limit and the clean stop), :mod:`.loop` (one 1 kHz cycle; the
law's time from :mod:`.elapsed`, the cycles the arm's physics advanced),
:mod:`.recording` (the rows of a run), :mod:`.session` (start, cycles, stop,
release) and :mod:`.result`; :mod:`.ramp` re-times a path to start at rest.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ...errors import ArgumentError, ArgumentTypeError, ArmConditionError
from ...model.robot import SerialRobot
from .arm import _PylibfrankaArm
from .limits import CYCLE, RATE_MARGIN, SafetyLimits
from .load import set_load
from .loop import ControlLoop, Plan
from .model_check import ModelCheck, ModelMismatchError, check_model, reported_offsets
from .precheck import precheck_drive
from .ramp import ramp_in
from .rehearsal import _PlantArm
from .result import FRANKA_STATUSES, FrankaResult
from .session import run_session
from .startup import JointMove, StartupError, check_start, plan_move

if TYPE_CHECKING:
    from chasles.control.base import Controller

__all__ = [
    "CYCLE",
    "FRANKA_STATUSES",
    "RATE_MARGIN",
    "check_model",
    "drive",
    "FrankaResult",
    "JointMove",
    "ModelCheck",
    "ModelMismatchError",
    "ramp_in",
    "SafetyLimits",
    "StartupError",
]


def drive(
    controller: Controller,
    host: str | None = None,
    *,
    duration: float | None = None,
    q_start: ArrayLike | None = None,
    limits: SafetyLimits | None = None,
    startup: str = "move",
    start_tolerance: float = 0.02,
    startup_speed: float = 0.3,
    model_rtol: float = 0.02,
    realtime: bool = True,
    dry_run: bool = False,
    pace: bool = True,
    arm: Any = None,
    load: dict[str, Any] | None = None,
) -> FrankaResult:
    """Run ``controller`` on a Franka arm at ``host`` for ``duration`` s, or until its path ends.

    Parameters
    ----------
    controller : Controller
        Any chasles controller (``torque(t, q, qd)``, ``model``; ``gravity`` and ``path`` when it has them)
        whose model has the arm's joints.
    host : str, optional
        The arm's (or franka-sim's) address; not needed with ``dry_run``.
    duration : float, optional
        s; default: the controller's ``path.duration`` (which must be finite).
    q_start : array_like, shape (n,), optional
        The configuration at which the law starts: its tool pose must be the path's ``pose(0)`` (within
        1 mm / 0.1 deg). Default: the arm's current configuration (then it must be at the path's start).
    limits : SafetyLimits, optional
        Default ``SafetyLimits()``.
    startup : {"move", "refuse"}
        Not at ``q_start`` (:func:`.startup.plan_move`): move there first
        (:class:`JointMove`), or refuse (:class:`StartupError`).
    start_tolerance : float
        rad, largest joint distance from ``q_start`` that needs no move.
    startup_speed : float
        Peak joint speed of the start-up move, rad/s.
    model_rtol : float
        Relative tolerance of :func:`check_model`.
    realtime : bool
        Ask pylibfranka for real-time scheduling (``RealtimeConfig.kEnforce``;
        a real arm needs it). ``False`` for franka-sim on a desktop kernel.
    dry_run, pace : bool
        Rehearse against chasles' RigidBodyPlant of the controller's model;
        keep real-time pace (1 ms per cycle) in it.
    arm, load : object, optional
        A connection (for tests; overrides ``host`` and ``dry_run``); the payload set on the arm before
        the model check (``setLoad``, :func:`.load.set_load`; the model should carry it too).

    Returns
    -------
    FrankaResult
        ``status`` one of :data:`FRANKA_STATUSES`, with a ``message`` when not ``"ok"``.

    Raises
    ------
    ModelMismatchError, StartupError, PrecheckError
        Refusals before anything is sent: the model disagrees with the arm's; the arm is not at the start
        and ``startup="refuse"``, or the start is outside the limits; the path, the start-up move or the
        workspace box cannot be done within the limits.
    ArmConditionError
        No real-time kernel, no connection, the arm not ``Idle`` (a reflex, the brakes, the user stop): the
        message names the remedy.
    ArgumentError, ArgumentTypeError
        Bad arguments, before anything is sent.
    KeyboardInterrupt, Exception
        Ctrl-C, SIGTERM or an error in the loop, after the arm is stopped; the result so far is the
        exception's ``drive_result``.
    """
    limits, duration = _checked(controller, startup, limits, duration)
    if arm is None:
        arm = _connect(controller.model, host, q_start, realtime, dry_run, pace)
    with _released_on_error(arm, load):
        plan = _plan(arm, controller, limits, duration, q_start, startup, start_tolerance, startup_speed, model_rtol)
        loop = ControlLoop(arm, plan)
        loop.warm_up()
    return run_session(arm, loop)


def _checked(controller, startup, limits, duration):
    """``(limits, duration)`` of a run of ``controller`` with the defaults filled in; refuses a bad argument."""
    model = getattr(controller, "model", None)
    if not isinstance(model, SerialRobot) or not callable(getattr(controller, "torque", None)):
        raise ArgumentTypeError("controller must have torque(t, q, qd) and a SerialRobot model")
    if startup not in ("move", "refuse"):
        raise ArgumentError(f"startup must be 'move' or 'refuse', got {startup!r}")
    limits = SafetyLimits() if limits is None else limits
    if not isinstance(limits, SafetyLimits):
        raise ArgumentTypeError(f"limits must be a SafetyLimits, got {type(limits).__name__}")
    limits.sent_limits(model)
    path = getattr(controller, "path", None)
    if duration is None:
        duration = float(getattr(path, "duration", np.inf)) if path is not None else np.inf
        if not np.isfinite(duration):
            raise ArgumentError("give a duration: the controller has no path, or its path never ends")
    duration = float(duration)
    if not np.isfinite(duration) or duration <= 0:
        raise ArgumentError(f"duration must be positive and finite (s), got {duration!r}")
    return limits, duration


def _connect(model: SerialRobot, host, q_start, realtime: bool, dry_run: bool, pace: bool):
    """The connection: the rehearsal arm (``dry_run``) or the arm at ``host``."""
    if dry_run:
        q0 = model.configurations.get("qr") if q_start is None else q_start
        if q0 is None:
            raise ArgumentError("a dry run needs q_start")
        return _PlantArm(model, q0, pace=pace)
    if not host:
        raise ArgumentError("give the arm's host (or dry_run=True)")
    return _PylibfrankaArm(host, realtime)


@contextmanager
def _released_on_error(arm, load=None):
    """Set ``load`` on ``arm`` (when given), then close ``arm`` if the block raises: a refusal releases the arm."""
    try:
        if load is not None:
            set_load(arm, load)
        yield
    except BaseException:
        arm.close()
        raise


def _plan(arm, controller, limits, duration, q_start, startup, start_tolerance, startup_speed, model_rtol) -> Plan:
    """Before anything moves: the model check, the start, the start-up move and the workspace box."""
    model, path = controller.model, getattr(controller, "path", None)
    gravity = np.array(getattr(controller, "gravity", (0.0, 0.0, -9.81)), dtype=float)
    state = arm.read_state()
    q_now = np.array(state.q, dtype=float)
    if q_now.shape != (model.n,):
        raise ArgumentError(f"the arm has {q_now.shape[0]} joints; the model {model.name!r} has {model.n}")
    not_ready = arm.not_ready(state) if callable(getattr(arm, "not_ready", None)) else None
    if not_ready:
        raise ArmConditionError(not_ready)
    check = check_model(model, state, arm.model, gravity=gravity, rtol=model_rtol)
    if not check.ok:
        raise ModelMismatchError(f"the model {model.name!r} disagrees with the arm's: {check.summary()}", check)
    offset = reported_offsets(state)[check.frame]
    q_start = q_now.copy() if q_start is None else model.check_configuration(np.array(q_start, dtype=float), "q_start")
    check_start(model, path, limits, q_start, q_now)
    move = plan_move(model, q_now, q_start, startup, start_tolerance, startup_speed, gravity)
    box = limits.workspace_box(model, path, move, duration)
    precheck_drive(model, path, q_start, duration, limits, move, box)
    return Plan(
        controller=controller,
        model=model,
        path=path,
        duration=duration,
        gravity=gravity,
        limits=limits,
        torque_limits=limits.torque_limits(model),
        sent_limits=limits.sent_limits(model),
        box=box,
        q_now=q_now,
        q_start=q_start,
        move=move,
        check=check,
        offset=offset,
    )
