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
2. the arm moves from where it is to the path's start configuration with a
   joint-space quintic (a computed-torque move at a bounded speed), or the run
   is refused if it is not already there (``startup="refuse"``).

Safety (:class:`SafetyLimits`), checked every cycle on the arm's measured
state and on the command: joint torque limits, the torque-rate limit the arm
enforces (the command is rate-limited to it; a law that keeps asking for more
is stopped), joint position and velocity margins, a workspace box and a
maximum tool speed, and the per-cycle compute time against a deadline. Any
violation ends the session cleanly: the extra torque is ramped to zero at the
rate limit and the last command carries ``motion_finished``; the result has
the status and a message. Nothing allocates a growing buffer or logs inside
the loop (the garbage collector is paused during the session).

The result (:class:`FrankaResult`) is a :class:`~chasles.SimulationResult`
built from the states the arm reported, so :mod:`chasles.metrics`,
:mod:`chasles.plot` and :mod:`chasles.report` work on it unchanged; it adds
the real-time statistics (:meth:`FrankaResult.cycle_stats`).

``dry_run=True`` runs the same loop, at real-time pace, against chasles' own
:class:`~chasles.plants.RigidBodyPlant` of the controller's model (with the
gravity compensation a Franka arm does), for a rehearsal without an arm.

The pieces it uses are modules of their own: :mod:`.limits`, :mod:`.model_check`,
:mod:`.startup` (the start-up move or refusal), :mod:`.ramp`, :mod:`.arm` and
:mod:`.rehearsal` (the connections) and :mod:`.result`.
"""

from __future__ import annotations

import gc
import time

import numpy as np

from ... import se3  # noqa: F401
from ..._compiled import api as fast
from ...errors import ChaslesError
from ...model.robot import SerialRobot
from .arm import _PylibfrankaArm
from .limits import CYCLE, RATE_MARGIN, SafetyLimits
from .model_check import ModelCheck, ModelMismatchError, check_model, pose_from_column_major, reported_offsets
from .ramp import ramp_in
from .rehearsal import PLANT_COULOMB_VELOCITY, _PlantArm  # noqa: F401
from .result import FRANKA_STATUSES, FrankaResult
from .startup import JointMove, StartupError

__all__ = [
    "FRANKA_STATUSES",
    "FrankaResult",
    "RATE_MARGIN",
    "JointMove",
    "ModelCheck",
    "ModelMismatchError",
    "SafetyLimits",
    "StartupError",
    "check_model",
    "drive",
    "ramp_in",
]


# ------------------------------------------------------------------ drive
def drive(
    controller,
    host: str | None = None,
    *,
    duration: float | None = None,
    q_start=None,
    limits: SafetyLimits | None = None,
    startup: str = "move",
    start_tolerance: float = 0.02,
    startup_speed: float = 0.3,
    model_rtol: float = 0.02,
    realtime: bool = True,
    dry_run: bool = False,
    pace: bool = True,
    arm=None,
) -> FrankaResult:
    """Run ``controller`` on a Franka arm at ``host`` for ``duration`` s, or until its path ends.

    Parameters
    ----------
    controller : Controller
        Any chasles controller (``torque(t, q, qd)``, ``model``; ``gravity``
        and ``path`` when it has them) whose model has the arm's joints.
    host : str, optional
        The arm's (or franka-sim's) address; not needed with ``dry_run``.
    duration : float, optional
        s; default: the controller's ``path.duration`` (an error if that is
        infinite or there is no path).
    q_start : array_like, shape (n,), optional
        The configuration at which the law starts: its tool pose must be the
        path's ``pose(0)`` (within 1 mm / 0.1 deg). Default: the arm's current
        configuration (then the arm must already be at the path's start).
    limits : SafetyLimits, optional
        Default ``SafetyLimits()`` (workspace box around the path).
    startup : {"move", "refuse"}
        Farther than ``start_tolerance`` from ``q_start``: move there first with
        a joint-space quintic (:class:`JointMove`), or refuse
        (:class:`StartupError`) without moving.
    start_tolerance : float
        rad, largest joint distance from ``q_start`` that needs no move.
    startup_speed : float
        Peak joint speed of the start-up move, rad/s.
    model_rtol : float
        Relative tolerance of :func:`check_model`.
    realtime : bool
        Ask pylibfranka for real-time scheduling (``RealtimeConfig.kEnforce``;
        a real arm needs it). ``False`` for franka-sim on a desktop kernel.
    dry_run : bool
        Rehearse against chasles' RigidBodyPlant of the controller's model.
    pace : bool
        With ``dry_run``, keep real-time pace (1 ms per cycle).
    arm : object, optional
        A connection object (for tests); overrides ``host`` and ``dry_run``.

    Returns
    -------
    FrankaResult
        ``status`` one of :data:`FRANKA_STATUSES`, with a ``message`` when not ``"ok"``.

    Raises
    ------
    ModelMismatchError
        The model disagrees with the arm's (nothing was sent to the arm).
    StartupError
        The arm is not at the start and ``startup="refuse"``, or the start
        configuration is outside the safety limits.
    ValueError
        Bad arguments, before anything is sent.
    """
    model = getattr(controller, "model", None)
    if not isinstance(model, SerialRobot) or not callable(getattr(controller, "torque", None)):
        raise ValueError("controller must have torque(t, q, qd) and a SerialRobot model")
    if startup not in ("move", "refuse"):
        raise ValueError(f"startup must be 'move' or 'refuse', got {startup!r}")
    limits = SafetyLimits() if limits is None else limits
    if not isinstance(limits, SafetyLimits):
        raise ValueError(f"limits must be a SafetyLimits, got {type(limits).__name__}")
    torque_limits = limits.torque_limits(model)
    path = getattr(controller, "path", None)
    if duration is None:
        duration = float(getattr(path, "duration", np.inf)) if path is not None else np.inf
        if not np.isfinite(duration):
            raise ValueError("give a duration: the controller has no path, or its path never ends")
    duration = float(duration)
    if not np.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration must be positive and finite (s), got {duration!r}")
    gravity = np.array(getattr(controller, "gravity", (0.0, 0.0, -9.81)), dtype=float)

    if arm is None:
        if dry_run:
            q0 = model.configurations.get("qr") if q_start is None else q_start
            if q0 is None:
                raise ValueError("a dry run needs q_start")
            arm = _PlantArm(model, q0, pace=pace)
        else:
            if not host:
                raise ValueError("give the arm's host (or dry_run=True)")
            arm = _PylibfrankaArm(host, realtime)

    # ---- before anything moves: the model, the start, the limits
    try:
        state = arm.read_state()
        q_now = np.array(state.q, dtype=float)
        if q_now.shape != (model.n,):
            raise ValueError(f"the arm has {q_now.shape[0]} joints; the model {model.name!r} has {model.n}")
        check = check_model(model, state, arm.model, gravity=gravity, rtol=model_rtol)
        if not check.ok:
            raise ModelMismatchError(f"the model {model.name!r} disagrees with the arm's: {check.summary()}", check)
        offset = reported_offsets(state)[check.frame]
        q_start = (
            q_now.copy() if q_start is None else model.check_configuration(np.array(q_start, dtype=float), "q_start")
        )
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
        far = float(np.max(np.abs(q_start - q_now)))
        move = None
        if far > start_tolerance:
            if startup == "refuse":
                raise StartupError(
                    f"the arm is {far:.4f} rad from the start configuration (tolerance {start_tolerance} rad) "
                    "and startup='refuse'"
                )
            move = JointMove(
                model, q_now, q_start, JointMove.duration_for(q_now, q_start, startup_speed), gravity=gravity
            )
        box = limits.workspace_box(model, path, move, duration)
        vmax = limits.velocity_fraction * model.velocity_limits
        hard_lo, hard_hi = model.lower, model.upper
    except BaseException:
        arm.close()  # a refusal releases the arm (it serves one client)
        raise

    # ---- the session
    n = model.n
    rows = int(np.ceil(duration / CYCLE)) + 2
    T = np.zeros(rows)
    Q, QD, TAU, SENT = (np.zeros((rows, n)) for _ in range(4))
    REPORTED = np.zeros((rows, 4, 4))
    STEP = np.zeros(rows)
    LIMITED = np.zeros(rows, dtype=bool)
    zeros = np.zeros(n)
    # 90 % of the limit: the arm judges its own cycle, and a command at the limit itself is a violation
    step = RATE_MARGIN * limits.torque_rate * CYCLE
    prev = np.zeros(n)
    status, message = "ok", ""
    k = 0
    misses = consecutive = lost = 0
    t_arm = 0.0
    move_time = move.duration + 0.3 if move is not None else 0.0
    phase_law = move is None
    law_start_arm, law_start_wall = 0.0, None
    errors = arm.errors()
    # Warm-up before the session: the first calls of a law load and compile
    # its kernels, milliseconds that must not land in a 1 ms cycle.
    for i in range(20):
        try:
            controller.torque(i * CYCLE, q_start.copy(), zeros.copy())
        except ChaslesError:  # the loop reports it, with the arm stopped cleanly
            break
        if move is not None:
            move.torque(0.0, q_now.copy(), zeros.copy())
        fast.inverse_dynamics(model, q_start.copy(), zeros, zeros, gravity=gravity, friction=False)
        np.cross(fast.jacobian(model, q_start.copy())[:3, 0], zeros[:3])
    if callable(getattr(controller, "reset", None)):
        controller.reset()
    startup_info = {"duration": 0.0}

    def stop(kind, text):
        return (
            kind,
            f"t = {t_arm - law_start_arm if phase_law else t_arm:.4f} s ({'law' if phase_law else 'start-up move'}): {text}",
        )

    gc_was_enabled = gc.isenabled()
    gc.disable()
    arm.start()
    try:
        while True:
            state, period = arm.read_once()
            tick = time.perf_counter()
            t_arm += period
            if period > 1.5 * CYCLE:
                lost += round(period / CYCLE) - 1
            q = np.array(state.q)
            qd = np.array(state.dq)
            if not phase_law and t_arm >= move_time:
                phase_law = True
                law_start_arm = t_arm
                startup_info = {"duration": t_arm, "final_error": float(np.max(np.abs(q - q_start)))}
            if phase_law and law_start_wall is None:
                law_start_wall = tick
                law_start_arm = t_arm
            t = t_arm - law_start_arm
            if phase_law and t > duration + 0.5 * CYCLE:
                break
            # measured-state limits
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
                status, message = stop("nonfinite", "the arm reported a non-finite state")
                break
            out = np.flatnonzero((q < lo) | (q > hi)) if phase_law else np.flatnonzero((q < hard_lo) | (q > hard_hi))
            if len(out):
                j = int(out[0])
                status, message = stop(
                    "joint_position",
                    f"joint {j + 1} at {q[j]:.4f} rad is within {limits.position_margin} rad of its limits "
                    f"[{model.lower[j]:.4f}, {model.upper[j]:.4f}]",
                )
                break
            fast_joint = np.flatnonzero(np.abs(qd) > vmax)
            if len(fast_joint):
                j = int(fast_joint[0])
                status, message = stop(
                    "joint_velocity", f"joint {j + 1} at {qd[j]:.4f} rad/s exceeds {vmax[j]:.4f} rad/s"
                )
                break
            g = fast.fk(model, q)
            p = g[:3, 3]
            if np.any(p < box[0]) or np.any(p > box[1]):
                status, message = stop(
                    "workspace",
                    f"the tool at {np.round(p, 4).tolist()} m left the workspace box "
                    f"{np.round(box[0], 4).tolist()} - {np.round(box[1], 4).tolist()}",
                )
                break
            V = fast.jacobian(model, q) @ qd
            speed = float(np.linalg.norm(V[3:] + np.cross(V[:3], p)))
            if speed > limits.tool_speed:
                status, message = stop("tool_speed", f"tool speed {speed:.4f} m/s exceeds {limits.tool_speed} m/s")
                break
            # the command
            try:
                law = controller.torque(t, q, qd) if phase_law else move.torque(t_arm, q, qd)
            except ChaslesError as exc:
                kind = "singular" if "singular" in type(exc).__name__.lower() else "controller_error"
                status, message = stop(kind, str(exc))
                break
            law = np.asarray(law, dtype=float)
            if law.shape != (n,) or not np.all(np.isfinite(law)):
                status, message = stop("nonfinite", f"the controller returned {law.tolist()}")
                break
            over = np.flatnonzero(np.abs(law) > torque_limits)
            if len(over):
                j = int(over[0])
                status, message = stop(
                    "torque_limit", f"joint {j + 1} torque {law[j]:.3f} N m exceeds {torque_limits[j]:.3f} N m"
                )
                break
            grav = fast.inverse_dynamics(model, q, zeros, zeros, gravity=gravity, friction=False)
            wanted = law - grav
            sent = prev + np.clip(wanted - prev, -step, step)
            lag = float(np.max(np.abs(wanted - sent)))
            if lag > limits.rate_lag:
                status, message = stop(
                    "torque_rate",
                    f"the law's torque changes faster than {limits.torque_rate:g} N m/s allows: the rate-limited "
                    f"command lags it by {lag:.3f} N m (limit {limits.rate_lag} N m)",
                )
                break
            command = arm.command(sent)
            elapsed = time.perf_counter() - tick
            if elapsed > limits.deadline:
                misses += 1
                consecutive += 1
            else:
                consecutive = 0
            if consecutive >= limits.max_consecutive_misses:
                status, message = stop(
                    "deadline",
                    f"{consecutive} cycles in a row took longer than the {limits.deadline * 1e6:.0f} us deadline "
                    f"(last {elapsed * 1e6:.0f} us)",
                )
                break
            arm.write(command)
            prev = sent
            if phase_law and k < rows:
                T[k] = t
                Q[k] = q
                QD[k] = qd
                TAU[k] = sent + grav
                SENT[k] = sent
                REPORTED[k] = pose_from_column_major(state.O_T_EE) @ offset
                STEP[k] = elapsed
                LIMITED[k] = lag > 0.0
                k += 1
    except errors as exc:
        status, message = stop("robot_error", f"{type(exc).__name__}: {exc}")
    finally:
        wall_end = time.perf_counter()
        try:
            if status != "robot_error":
                try:
                    _finish(arm, prev, step)
                except errors as exc:
                    if status == "ok":
                        status, message = stop("robot_error", f"while stopping: {type(exc).__name__}: {exc}")
        finally:
            arm.close()
            if gc_was_enabled:
                gc.enable()
    wall = wall_end - law_start_wall if law_start_wall is not None else 0.0
    arm_time = T[k - 1] if k else 0.0
    q_arr, qd_arr = Q[:k].copy(), QD[:k].copy()
    J = model.jacobian(q_arr) if k else np.zeros((0, 6, n))
    return FrankaResult(
        t=T[:k].copy(),
        q=q_arr,
        qd=qd_arr,
        tau=TAU[:k].copy(),
        poses=model.fk(q_arr) if k else np.zeros((0, 4, 4)),
        twists=np.einsum("mij,mj->mi", J, qd_arr),
        sigma_min=np.linalg.svd(J, compute_uv=False)[:, -1] if k else np.zeros(0),
        status=status,
        message=message,
        control_period=CYCLE,
        saturated=LIMITED[:k].copy(),
        control_time=float(np.sum(STEP[:k])),
        control_steps=k,
        step_times=STEP[:k].copy(),
        wall_time=wall,
        controller=type(controller).__name__,
        plant=f"Franka arm at {arm.host}" if arm.host != "dry-run" else f"dry run: RigidBodyPlant({model.name})",
        tau_sent=SENT[:k].copy(),
        reported_poses=REPORTED[:k].copy(),
        deadline=limits.deadline,
        deadline_misses=misses,
        lost_cycles=lost,
        arm_time=float(arm_time),
        realtime_factor=float(arm_time / wall) if wall > 0 else float("nan"),
        model_check=check,
        startup=startup_info,
        path=path,
        host=arm.host,
    )


def _finish(arm, prev, step):
    """Ramp the extra torque to zero at the rate limit, then end the motion with a zero command."""
    sent = np.array(prev, dtype=float)
    for _ in range(int(np.ceil(np.max(np.abs(sent), initial=0.0) / step))):
        arm.read_once()
        sent = sent - np.clip(sent, -step, step)
        arm.write(arm.command(sent))
    arm.read_once()
    arm.write(arm.command(np.zeros_like(sent)), finished=True)
