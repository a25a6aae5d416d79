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
"""

from __future__ import annotations

import gc
import time
from dataclasses import dataclass, field

import numpy as np

from ... import se3
from ..._compiled import api as fast
from ...errors import ChaslesError
from ...model.robot import SerialRobot
from ...sim.closed_loop import SimulationResult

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

#: Every ``FrankaResult.status``.
FRANKA_STATUSES = (
    "ok",
    "torque_limit",
    "torque_rate",
    "joint_position",
    "joint_velocity",
    "workspace",
    "tool_speed",
    "deadline",
    "nonfinite",
    "singular",
    "controller_error",
    "robot_error",
)

#: The arm's control period, s.
CYCLE = 1e-3
#: The command is rate-limited to this fraction of ``SafetyLimits.torque_rate``.
RATE_MARGIN = 0.9
#: franka-sim reports ``link7`` as ``O_T_EE``; the flange is 0.107 m along its z.
_FLANGE_FROM_LINK7 = 0.107
#: Velocity of each joint at which the Coriolis term is compared, rad/s.
_PROBE_SPEED = 0.5


class ModelMismatchError(ChaslesError):
    """The controller's model disagrees with the arm's own; nothing was sent to the arm.

    Attributes
    ----------
    check : ModelCheck
        The figures.
    """

    def __init__(self, message: str, check: ModelCheck):
        super().__init__(message)
        self.check = check


class StartupError(ChaslesError):
    """The arm is not where the run must start (``startup="refuse"``), or the start is unsafe."""


# ----------------------------------------------------------------- limits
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
        for name in ("torque_rate", "rate_lag", "velocity_fraction", "tool_speed", "deadline", "workspace_margin"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"SafetyLimits.{name} must be a positive finite number, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        if self.velocity_fraction > 1:
            raise ValueError(f"SafetyLimits.velocity_fraction must be at most 1, got {self.velocity_fraction!r}")
        margin = float(self.position_margin)
        if not np.isfinite(margin) or margin < 0:
            raise ValueError(f"SafetyLimits.position_margin must be >= 0 rad, got {self.position_margin!r}")
        object.__setattr__(self, "position_margin", margin)
        misses = self.max_consecutive_misses
        if int(misses) != misses or misses < 1:
            raise ValueError(f"SafetyLimits.max_consecutive_misses must be a positive integer, got {misses!r}")
        object.__setattr__(self, "max_consecutive_misses", int(misses))
        if self.torque is not None:
            tau = np.array(self.torque, dtype=float)
            if tau.ndim != 1 or np.any(~np.isfinite(tau)) or np.any(tau <= 0):
                raise ValueError(f"SafetyLimits.torque must be positive joint torques (N m), got {self.torque!r}")
            object.__setattr__(self, "torque", tau)
        if self.workspace is not None:
            box = np.array(self.workspace, dtype=float)
            if box.shape != (2, 3) or np.any(~np.isfinite(box)) or np.any(box[0] >= box[1]):
                raise ValueError(
                    "SafetyLimits.workspace must be [[xmin, ymin, zmin], [xmax, ymax, zmax]] (m) with min < max, "
                    f"got {self.workspace!r}"
                )
            object.__setattr__(self, "workspace", box)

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
        ValueError
            If neither gives ``n`` finite limits.
        """
        tau = robot.effort_limits if self.torque is None else self.torque
        if tau.shape != (robot.n,) or np.any(~np.isfinite(tau)):
            raise ValueError(
                f"torque limits must be {robot.n} finite values for {robot.name!r}, got {np.asarray(tau).tolist()} "
                "(give SafetyLimits(torque=...))"
            )
        return tau


# ------------------------------------------------------------ model check
@dataclass
class ModelCheck:
    """How the controller's model compares with the arm's own ``Model`` at the start state.

    Attributes
    ----------
    mass_error, coriolis_error, gravity_error : float
        ``max |chasles - arm|`` of the mass matrix (kg m^2; the model's
        armature, which the arm's link-side model does not have, taken off
        its diagonal), the Coriolis
        torque at a probe velocity (N m) and the gravity torque (N m).
    mass_scale, coriolis_scale, gravity_scale : float
        ``max |arm|`` of each, for the relative figures.
    pose_error : float
        Distance of the model's tool origin from the reported one, m.
    angle_error : float
        Rotation between the two, rad.
    frame : str
        What the arm reports as ``O_T_EE``: ``"flange"`` or ``"link7"``
        (franka-sim), composed with the arm's ``F_T_EE``.
    gravity : numpy.ndarray, shape (3,)
        The gravity vector the comparison used, m/s^2.
    gravity_reported : bool
        Whether the arm reported it (``O_ddP_O``); franka-sim reports zero, and
        the controller's gravity is used for both models.
    rtol : float
        The relative tolerance applied.
    ok : bool
        Whether every figure is within tolerance.
    """

    mass_error: float
    mass_scale: float
    coriolis_error: float
    coriolis_scale: float
    gravity_error: float
    gravity_scale: float
    pose_error: float
    angle_error: float
    frame: str
    gravity: np.ndarray
    gravity_reported: bool
    rtol: float
    ok: bool

    def summary(self) -> str:
        """One line with every figure.

        Returns
        -------
        str
            Errors, relative errors and the frame.
        """
        rel = [e / max(s, 1e-12) for e, s in self.pairs()]
        return (
            f"mass matrix max error {self.mass_error:.3g} kg m^2 ({rel[0]:.2%}), "
            f"Coriolis {self.coriolis_error:.3g} N m ({rel[1]:.2%}) at {_PROBE_SPEED} rad/s per joint, "
            f"gravity {self.gravity_error:.3g} N m ({rel[2]:.2%}) with g = {np.round(self.gravity, 4).tolist()} m/s^2"
            f"{'' if self.gravity_reported else ' (the arm reported no gravity vector)'}; "
            f"tool {self.pose_error * 1e3:.3f} mm / {np.degrees(self.angle_error):.3f} deg from the reported "
            f"O_T_EE ({self.frame}); tolerance {self.rtol:.2%}"
        )

    def pairs(self):
        """``(error, scale)`` of the mass matrix, Coriolis and gravity.

        Returns
        -------
        list of tuple of float
            Three ``(max |chasles - arm|, max |arm|)`` pairs.
        """
        return [
            (self.mass_error, self.mass_scale),
            (self.coriolis_error, self.coriolis_scale),
            (self.gravity_error, self.gravity_scale),
        ]


def _pose_from_column_major(values) -> np.ndarray:
    return np.array(values, dtype=float).reshape(4, 4).T


def check_model(
    model: SerialRobot,
    state,
    arm_model,
    gravity=(0.0, 0.0, -9.81),
    rtol: float = 0.02,
    pose_tolerance: float = 1e-3,
    angle_tolerance: float = np.radians(0.1),
) -> ModelCheck:
    """Compare ``model`` with the arm's ``Model`` at ``state``; never raises on a mismatch.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, ``n`` joints as the arm.
    state : pylibfranka.RobotState
        A state read from the arm (its ``dq`` and ``O_ddP_O`` are changed for
        the probes and restored).
    arm_model : pylibfranka.Model
        ``robot.load_model()``: ``mass(state)``, ``coriolis(state)``,
        ``gravity(state)``.
    gravity : array_like, shape (3,)
        The controller's gravity, m/s^2, base frame; used for both models when
        the arm reports none (franka-sim's ``O_ddP_O`` is zero).
    rtol : float
        Largest ``max |chasles - arm| / max |arm|`` of each quantity.
    pose_tolerance : float
        Largest distance of the model's tool origin from the reported one, m.
    angle_tolerance : float
        Largest rotation between them, rad.

    Returns
    -------
    ModelCheck
    """
    n = model.n
    q = np.array(state.q, dtype=float)
    if q.shape != (n,):
        raise ValueError(f"the arm has {q.shape[0]} joints; the model {model.name!r} has {n}")
    g = np.array(gravity, dtype=float)
    saved_dq, saved_g = list(state.dq), list(state.O_ddP_O)
    reported = bool(np.linalg.norm(saved_g) > 1e-6)
    try:
        if reported:
            g = np.array(saved_g, dtype=float)
        else:
            state.O_ddP_O = [float(x) for x in g]
        probe = _PROBE_SPEED * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
        state.dq = [float(x) for x in probe]
        mass_arm = np.array(arm_model.mass(state), dtype=float).reshape(n, n).T
        coriolis_arm = np.array(arm_model.coriolis(state), dtype=float)
        gravity_arm = np.array(arm_model.gravity(state), dtype=float)
    finally:
        state.dq, state.O_ddP_O = saved_dq, saved_g
    zeros = np.zeros(n)
    # The arm's Model is the link-side rigid-body model; a motor armature the
    # controller's model carries (franka-sim has one) is not in it.
    mass = fast.mass_matrix(model, q) - np.diag(model.armature)
    coriolis = fast.inverse_dynamics(model, q, probe, zeros, gravity=np.zeros(3), friction=False)
    grav = fast.inverse_dynamics(model, q, zeros, zeros, gravity=g, friction=False)
    pose_error, angle_error, frame = _frame_error(model, state)
    errors = (
        (float(np.max(np.abs(mass - mass_arm))), float(np.max(np.abs(mass_arm)))),
        (float(np.max(np.abs(coriolis - coriolis_arm))), float(np.max(np.abs(coriolis_arm)))),
        (float(np.max(np.abs(grav - gravity_arm))), float(np.max(np.abs(gravity_arm)))),
    )
    ok = all(e <= rtol * max(s, 1e-9) for e, s in errors) and pose_error <= pose_tolerance
    ok = ok and angle_error <= angle_tolerance
    return ModelCheck(
        mass_error=errors[0][0],
        mass_scale=errors[0][1],
        coriolis_error=errors[1][0],
        coriolis_scale=errors[1][1],
        gravity_error=errors[2][0],
        gravity_scale=errors[2][1],
        pose_error=pose_error,
        angle_error=angle_error,
        frame=frame,
        gravity=g,
        gravity_reported=reported,
        rtol=float(rtol),
        ok=bool(ok),
    )


def _reported_offsets(state) -> dict:
    """Tool (flange) pose = reported ``O_T_EE`` @ offset, for each frame the arm may report."""
    ee_inv = se3.inverse(_pose_from_column_major(state.F_T_EE))
    link7 = np.eye(4)
    link7[2, 3] = _FLANGE_FROM_LINK7
    return {"flange": ee_inv, "link7": ee_inv @ link7}


def _frame_error(model: SerialRobot, state):
    g = fast.fk(model, np.array(state.q, dtype=float))
    reported = _pose_from_column_major(state.O_T_EE)
    best = None
    for frame, offset in _reported_offsets(state).items():
        tool = reported @ offset
        dist = float(np.linalg.norm(tool[:3, 3] - g[:3, 3]))
        cos = np.clip((np.trace(tool[:3, :3].T @ g[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
        angle = float(np.arccos(cos))
        if best is None or dist + angle < best[0] + best[1]:
            best = (dist, angle, frame)
    return best


# ------------------------------------------------------------------ paths
@dataclass(frozen=True, eq=False)
class _RampedPath:
    """``path`` re-timed so that it starts at rest: ``g_d(t) = path.pose(s(t))``."""

    path: object
    ramp: float

    def _timing(self, t):
        # s' rises from 0 to 1 over the ramp by a quintic smooth step, so the
        # desired acceleration (and the torque) starts at zero and is C^1.
        T = self.ramp
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        if t >= T:
            return t - 0.5 * T, 1.0, 0.0
        x = t / T
        speed = 10 * x**3 - 15 * x**4 + 6 * x**5
        dspeed = (30 * x**2 - 60 * x**3 + 30 * x**4) / T
        s = T * (2.5 * x**4 - 3 * x**5 + x**6)
        return s, speed, dspeed

    @property
    def duration(self) -> float:
        return float(getattr(self.path, "duration", np.inf)) + 0.5 * self.ramp

    @property
    def is_constant_twist(self) -> bool:
        return False

    def __getattr__(self, name):
        # screw, start_pose, kind, pitch, params: the geometric motion is the
        # original's (metrics read them)
        if name in ("path", "ramp"):
            raise AttributeError(name)
        return getattr(self.path, name)

    def progress(self, t):
        s, ds, dds = self._timing(float(t))
        sig, dsig, ddsig = self.path.progress(s)
        return sig, dsig * ds, ddsig * ds * ds + dsig * dds

    def pose(self, t):
        return self.path.pose(self._timing(float(t))[0])

    def poses(self, times):
        return np.array([self.pose(t) for t in np.atleast_1d(times)])

    def twist(self, t):
        s, ds, _ = self._timing(float(t))
        return ds * self.path.twist(s)

    def twist_rate(self, t):
        s, ds, dds = self._timing(float(t))
        # d/dt (s' V(s)) = s'' V(s) + s'^2 dV/ds(s)
        return dds * self.path.twist(s) + ds * ds * self.path.twist_rate(s)


def ramp_in(path, ramp: float):
    """``path`` re-timed to start at rest and reach its own speed after ``ramp`` seconds.

    ``g_d(t) = path.pose(s(t))`` with ``s'(t)`` rising from 0 to 1 by a
    quintic smooth step over ``[0, ramp]`` and ``s(t) = t - ramp / 2`` after
    it: the same geometric motion, the desired acceleration continuous from
    rest. A helix started at speed from rest asks for a torque step the arm's
    torque-rate limit (1000 N m/s) refuses.

    Parameters
    ----------
    path : object
        ``pose(t)``, ``twist(t)``, ``twist_rate(t)`` (a
        :class:`~chasles.paths.ScrewPath`).
    ramp : float
        Duration of the ramp, s, positive.

    Returns
    -------
    object
        A path with ``pose``, ``twist``, ``twist_rate``, ``duration`` (the
        original's plus ``ramp / 2``) and ``start_pose``.
    """
    ramp = float(ramp)
    if not np.isfinite(ramp) or ramp <= 0:
        raise ValueError(f"ramp must be a positive duration in s, got {ramp!r}")
    for attr in ("pose", "twist", "twist_rate"):
        if not callable(getattr(path, attr, None)):
            raise ValueError(f"path must have pose(t), twist(t) and twist_rate(t); {path!r} has no {attr}")
    return _RampedPath(path, ramp)


# -------------------------------------------------------- start-up motion
class JointMove:
    """A joint-space quintic from ``q0`` to ``q1``, tracked by computed torque on ``model``.

    ``q_d(t) = q0 + (q1 - q0) (10 x^3 - 15 x^4 + 6 x^5)``, ``x = t / duration``,
    and ``tau = ID(q, qd, qdd_d + kp (q_d - q) + kv (qd_d - qd))`` with the
    model's gravity and friction: the closed loop is ``e'' + kv e' + kp e = 0``
    for a perfect model. It holds ``q1`` after ``duration``. Works for any
    number of joints (the start-up move of :func:`drive`).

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
        self, model: SerialRobot, q0, q1, duration: float, kp: float = 400.0, kv: float = 40.0, gravity=(0, 0, -9.81)
    ):
        if not isinstance(model, SerialRobot) or not model.has_dynamics:
            raise ValueError("model must be a SerialRobot with inertias")
        self.model = model
        self.q0 = model.check_configuration(np.array(q0, dtype=float), "q0").copy()
        self.q1 = model.check_configuration(np.array(q1, dtype=float), "q1").copy()
        if self.q0.shape != (model.n,) or self.q1.shape != (model.n,):
            raise ValueError(f"q0 and q1 must have shape ({model.n},)")
        self.duration = float(duration)
        if not np.isfinite(self.duration) or self.duration <= 0:
            raise ValueError(f"duration must be positive (s), got {duration!r}")
        self.kp, self.kv = float(kp), float(kv)
        self.gravity = np.array(gravity, dtype=float)

    def reference(self, t: float):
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

    def torque(self, t: float, q, qd) -> np.ndarray:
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
    def duration_for(q0, q1, speed: float) -> float:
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


# ----------------------------------------------------------------- result
@dataclass
class FrankaResult(SimulationResult):
    """A run on an arm: a :class:`~chasles.SimulationResult` from the reported states, plus real-time figures.

    ``t``, ``q``, ``qd`` are what the arm reported; ``poses`` and ``twists``
    the controller model's tool at them; ``tau`` the joint torque applied (the
    sent torque plus the model's gravity); ``step_times`` the compute time of
    each cycle (read to write).

    Attributes
    ----------
    tau_sent : numpy.ndarray, shape (m, n)
        The torque written to the arm (gravity excluded, rate-limited), N m.
    reported_poses : numpy.ndarray, shape (m, 4, 4)
        The arm's own ``O_T_EE`` moved to the model's tool frame.
    deadline : float
        The compute deadline per cycle, s.
    deadline_misses : int
        Cycles whose compute time exceeded it.
    lost_cycles : int
        Cycles the arm reported as skipped (a period longer than 1 ms).
    arm_time : float
        Time the arm advanced during the law, s.
    realtime_factor : float
        ``arm_time`` over the wall time of the law, 1 on a real arm.
    model_check : ModelCheck or None
    startup : dict
        ``duration`` (s) and ``final_error`` (rad) of the start-up move, or
        ``{"duration": 0.0}``.
    path : object or None
        The path the law followed (for :mod:`chasles.metrics`).
    host : str
        The arm's address, or ``"dry-run"``.
    """

    tau_sent: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    reported_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    deadline: float = 0.8e-3
    deadline_misses: int = 0
    lost_cycles: int = 0
    arm_time: float = 0.0
    realtime_factor: float = float("nan")
    model_check: ModelCheck | None = None
    startup: dict = field(default_factory=dict)
    path: object = None
    host: str = ""

    def cycle_stats(self) -> dict:
        """Compute time per cycle: p50, p99 and worst (us), deadline misses, lost cycles, real-time factor.

        Returns
        -------
        dict
            ``p50_us``, ``p99_us``, ``worst_us``, ``cycles``,
            ``deadline_us``, ``deadline_misses``, ``lost_cycles``,
            ``realtime_factor``.
        """
        times = self.step_times * 1e6
        has = len(times) > 0
        return {
            "p50_us": float(np.percentile(times, 50)) if has else float("nan"),
            "p99_us": float(np.percentile(times, 99)) if has else float("nan"),
            "worst_us": float(np.max(times)) if has else float("nan"),
            "cycles": len(times),
            "deadline_us": self.deadline * 1e6,
            "deadline_misses": int(self.deadline_misses),
            "lost_cycles": int(self.lost_cycles),
            "realtime_factor": float(self.realtime_factor),
        }


# ------------------------------------------------------------ connections
class _PylibfrankaArm:
    """The arm through pylibfranka."""

    def __init__(self, host: str, realtime: bool):
        try:
            import pylibfranka
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError('chasles.robots.franka needs pylibfranka: pip install "chasles[franka]"') from exc
        self._pf = pylibfranka
        config = pylibfranka.RealtimeConfig.kEnforce if realtime else pylibfranka.RealtimeConfig.kIgnore
        self.robot = pylibfranka.Robot(host, config)
        self.model = self.robot.load_model()
        self.control = None
        self.host = host

    def read_state(self):
        return self.robot.read_once()

    def start(self):
        self.control = self.robot.start_torque_control()

    def read_once(self):
        state, period = self.control.readOnce()
        return state, period.to_sec()

    def command(self, tau):
        return self._pf.Torques([float(x) for x in tau])

    def write(self, command, finished: bool = False):
        command.motion_finished = finished
        self.control.writeOnce(command)

    def errors(self):
        return (self._pf.ControlException, self._pf.NetworkException, self._pf.CommandException)

    def close(self):
        # Dropping the last reference to the Robot disconnects it.
        self.control = self.model = self.robot = None


class _PlantState:
    """The fields of a pylibfranka RobotState that :func:`drive` reads."""

    __slots__ = ("F_T_EE", "O_T_EE", "O_ddP_O", "dq", "q", "time")

    def __init__(self, robot, q, dq, t):
        self.q, self.dq, self.time = list(q), list(dq), t
        self.O_T_EE = list(fast.fk(robot, np.array(q, dtype=float)).T.ravel())
        self.F_T_EE = list(np.eye(4).ravel())
        self.O_ddP_O = [0.0, 0.0, -9.81]


class _PlantModel:
    """pylibfranka's Model interface on a chasles robot (column-major mass matrix)."""

    def __init__(self, robot):
        self.robot = robot

    def mass(self, state):
        # Link side, as the arm's Model: without the motor armature.
        mass = fast.mass_matrix(self.robot, np.array(state.q)) - np.diag(self.robot.armature)
        return list(mass.T.ravel())

    def coriolis(self, state):
        z = np.zeros(self.robot.n)
        return list(
            fast.inverse_dynamics(
                self.robot, np.array(state.q), np.array(state.dq), z, gravity=np.zeros(3), friction=False
            )
        )

    def gravity(self, state):
        z = np.zeros(self.robot.n)
        return list(
            fast.inverse_dynamics(self.robot, np.array(state.q), z, z, gravity=np.array(state.O_ddP_O), friction=False)
        )


#: Regularisation of ideal Coulomb friction in the rehearsal arm, rad/s.
PLANT_COULOMB_VELOCITY = 1e-3


class _PlantArm:
    """A rehearsal arm: chasles' RigidBodyPlant stepped 1 ms per command, paced to real time.

    The plant has no gravity: a Franka arm compensates its own, and the torque
    it is sent excludes it. Ideal Coulomb friction (``coulomb_velocity`` 0)
    is regularised in the plant as ``coulomb tanh(qd / 1e-3 rad/s)``: the
    ideal ``sign(qd)`` at rest makes a fixed-step integrator's result depend
    on the sign of round-off in the torque.
    """

    def __init__(self, robot: SerialRobot, q0, pace: bool = True):
        from ...sim.plants import RigidBodyPlant

        self.robot = robot
        cv = np.where(robot.coulomb_velocity > 0, robot.coulomb_velocity, PLANT_COULOMB_VELOCITY)
        self.plant = RigidBodyPlant(robot.replace(coulomb_velocity=cv), gravity=np.zeros(3))
        self.plant.reset(np.array(q0, dtype=float), np.zeros(robot.n))
        self.model = _PlantModel(robot)
        self.pace = pace
        self.host = "dry-run"
        self._t = 0.0
        self._next = None

    def read_state(self):
        q, dq = self.plant.state()
        return _PlantState(self.robot, q, dq, self._t)

    def start(self):
        self._next = time.perf_counter()
        self._first = True

    def read_once(self):
        if self.pace:
            self._next += CYCLE
            while time.perf_counter() < self._next:
                pass
        period = 0.0 if self._first else CYCLE
        self._first = False
        return self.read_state(), period

    def command(self, tau):
        return np.array(tau, dtype=float)

    def write(self, command, finished: bool = False):
        self.plant.advance(command, CYCLE)
        self._t += CYCLE

    def errors(self):
        return (RuntimeError,)

    def close(self):
        pass


# ------------------------------------------------------------------ drive
def _default_workspace(model, path, move, duration, margin):
    times = np.linspace(0.0, duration, max(2, int(duration / 0.01) + 1))
    points = [path.pose(t)[:3, 3] for t in times] if path is not None else []
    if move is not None:
        for t in np.linspace(0.0, move.duration, 50):
            points.append(fast.fk(model, np.ascontiguousarray(move.reference(t)[0]))[:3, 3])
    points = np.array(points)
    return np.array([points.min(axis=0) - margin, points.max(axis=0) + margin])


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
        offset = _reported_offsets(state)[check.frame]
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
        box = limits.workspace
        if box is None:
            if path is None:
                raise ValueError("a controller without a path needs an explicit SafetyLimits(workspace=...)")
            box = _default_workspace(model, path, move, duration, limits.workspace_margin)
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
                REPORTED[k] = _pose_from_column_major(state.O_T_EE) @ offset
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
