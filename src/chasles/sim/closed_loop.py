"""Closed-loop simulation: a controller drives a plant.

The simulator knows the plant protocol (:mod:`chasles.plants`) and the
controller protocol (:mod:`chasles.control`) and nothing about which law it
runs. Under zero-order hold (the default, ``control_period=1e-3``) the
controller is called once per tick with the measured (optionally noisy)
state, its torque is saturated and held while the plant advances. With
``control_period=None`` the controller is evaluated inside the integrator
(continuous control), which is how closed-loop equations are checked exactly.

A run does not raise when it fails: it ends early with a ``status`` and a
``message`` that says what happened, where and when, and keeps every sample
up to the failure, plus the state at the failure as its last sample (the
torque there is NaN: none was applied from it). Every status:

===================  ==========================================================
status               meaning
===================  ==========================================================
``ok``               the run reached its full duration
``singular``         the controller met a near-singular Jacobian
                     (:class:`~chasles.errors.SingularConfigurationError`)
``ik_failed``        the controller's inverse kinematics did not converge
``joint_limit``      a joint left its position limits ``[lower, upper]``
                     (``stop_at_joint_limits``)
``velocity_limit``   a joint's speed exceeded its ``velocity_limits``
                     (``stop_at_velocity_limits``)
``nonfinite``        the controller returned a non-finite torque, or the
                     plant's state became non-finite
``integrator_failed``  the plant's integrator (a ``solve_ivp`` method,
                     MuJoCo) or the continuous-control integrator failed,
                     or needed more than ``max_steps`` evaluations
===================  ==========================================================

Bad options (a negative period, a duration longer than ``max_samples``
allow, ...) raise a :class:`~chasles.errors.ArgumentError` (a ``ValueError``)
or :class:`~chasles.errors.ArgumentTypeError` (also a ``TypeError``) before
any work.

Memory: the result arrays are allocated once at their final size (``m``
samples of ``t``, ``q``, ``qd``, ``tau``, ``poses``, ``twists``,
``sigma_min``, ``saturated``, about ``(3 n + 32) * 8`` bytes a sample) and
the poses, twists and singular values are computed in chunks of
:data:`CHUNK` samples, so a run needs little more than its result. The
number of samples is capped by ``max_samples`` (default
:data:`MAX_SAMPLES`) and of control steps by ``max_steps`` (default
:data:`MAX_STEPS`), checked before the run.
"""

from __future__ import annotations

import array
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import api as fast
from ..algorithms.ik import InverseKinematicsError
from ..caps import SIMULATION_MAX_SAMPLES, SIMULATION_MAX_STEPS, SIMULATION_SUBSTEP_FACTOR
from ..errors import (
    ArgumentError,
    ArgumentTypeError,
    ChaslesError,
    NonfiniteResultError,
    SingularConfigurationError,
)
from ..model.robot import SerialRobot
from .plants import RigidBodyPlant

if TYPE_CHECKING:
    from chasles.control.base import Controller
    from chasles.sim.plants.protocol import Plant

__all__ = ["CHUNK", "MAX_SAMPLES", "MAX_STEPS", "STATUSES", "SimulationResult", "simulate"]

#: Every ``SimulationResult.status`` and what it means (the table of the
#: module docstring).
STATUSES = MappingProxyType(
    {
        "ok": "the run reached its full duration",
        "singular": "the controller met a near-singular Jacobian",
        "ik_failed": "the controller's inverse kinematics did not converge",
        "joint_limit": "a joint left its position limits",
        "velocity_limit": "a joint's speed exceeded its velocity limit",
        "nonfinite": "the controller's torque or the plant's state became non-finite",
        "integrator_failed": "the plant's or the continuous-control integrator failed or ran out of steps",
    }
)

#: Default caps on the result samples and control steps (:mod:`chasles.caps`).
MAX_SAMPLES = SIMULATION_MAX_SAMPLES
MAX_STEPS = SIMULATION_MAX_STEPS
#: Samples post-processed at a time (poses, twists, singular values).
CHUNK = 4096


@dataclass
class SimulationResult:
    """A closed-loop run, sampled at ``m`` instants.

    Attributes
    ----------
    t : numpy.ndarray, shape (m,)
        s.
    q, qd : numpy.ndarray, shape (m, n)
        Plant state (true, without sensor noise).
    tau : numpy.ndarray, shape (m, n)
        Torque applied from each sample on (after saturation), N m. NaN at
        the last sample of a run that failed (no torque was applied from it).
    poses : numpy.ndarray, shape (m, 4, 4)
        Tool poses of the plant.
    twists : numpy.ndarray, shape (m, 6)
        Tool spatial twists of the plant.
    sigma_min : numpy.ndarray, shape (m,)
        Smallest singular value of the plant's Jacobian.
    status : str
        One of :data:`STATUSES`.
    message : str
        What ended the run early, with the time; empty when ``status == "ok"``.
    control_period : float or None
        s; ``None`` for continuous control.
    saturated : numpy.ndarray, shape (m,) of bool
        Whether some joint's torque was clipped at that sample.
    control_time : float
        Wall time spent in ``controller.torque``, s.
    control_steps : int
        Number of ``controller.torque`` calls.
    step_times : numpy.ndarray
        Wall time of each ``controller.torque`` call, s.
    wall_time : float
        Wall time of the whole run, s.
    controller : str
        The controller's class name.
    plant : str
        The plant's description.
    wrench : numpy.ndarray, shape (m, 6), or None
        The external wrench the plant measured at the tool at each sample
        (``plant.external_wrench()``): ``(moment about the base origin,
        force)``, base frame, N m and N; ``None`` for a plant that cannot
        measure one, or under continuous control.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    poses: np.ndarray
    twists: np.ndarray
    sigma_min: np.ndarray
    status: str = "ok"
    message: str = ""
    control_period: float | None = 1e-3
    saturated: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    control_time: float = 0.0
    control_steps: int = 0
    step_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wall_time: float = 0.0
    controller: str = ""
    plant: str = ""
    wrench: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        """Whether the run reached its full duration."""
        return self.status == "ok"

    @property
    def cost_per_step(self) -> float:
        """Median wall time of one ``controller.torque`` call, s.

        The median, not the mean: the first call of a process also loads the
        compiled kernels, which is no part of a control step's cost.
        """
        return float(np.median(self.step_times)) if len(self.step_times) else float("nan")


# ------------------------------------------------------------------ options
def _torque_limits(value, robot: SerialRobot):
    if value is None:
        return None
    if isinstance(value, str):
        if value != "robot":
            raise ArgumentError(f"torque_limits must be None, 'robot' or an array of {robot.n} limits, got {value!r}")
        lim = robot.effort_limits
    else:
        lim = se3.as_real_array(value, "torque_limits")
        if lim.ndim == 0:
            lim = np.full(robot.n, float(lim))
    if lim.shape != (robot.n,) or np.any(np.isnan(lim)) or np.any(lim <= 0):
        raise ArgumentError(f"torque_limits must be {robot.n} positive values (N m), got {np.asarray(lim).tolist()}")
    return lim


def _noise(value):
    if value is None:
        return 0.0, 0.0
    a = se3.as_real_array(value, "noise")
    if a.shape == ():
        a = np.array([float(a), 0.0])
    if a.shape != (2,) or np.any(~np.isfinite(a)) or np.any(a < 0):
        raise ArgumentError(
            f"noise must be (sigma_q, sigma_qd): standard deviations in rad and rad/s, >= 0; got {value!r}"
        )
    return float(a[0]), float(a[1])


def _period(value, name: str, duration: float) -> float:
    x = se3.as_real(value, name)
    if not (math.isfinite(x) and 0 < x <= duration):
        raise ArgumentError(f"{name} must be positive and at most the duration ({duration!r} s), got {value!r}")
    return x


def _tolerance(value, name: str) -> float:
    x = se3.as_real(value, name)
    if not (math.isfinite(x) and x > 0):
        raise ArgumentError(f"{name} must be a positive finite tolerance, got {value!r}")
    return x


def _flag(value, name: str) -> bool:
    if not isinstance(value, bool | np.bool_):
        raise ArgumentTypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def _cap(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise ArgumentError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


def _rng(value):
    if isinstance(value, np.random.Generator):
        return value
    if value is None or (isinstance(value, int | np.integer) and not isinstance(value, bool) and value >= 0):
        return np.random.default_rng(value)
    raise ArgumentTypeError(f"rng must be a numpy.random.Generator, a non-negative int seed or None, got {value!r}")


def _whole_periods(T: float, dt: float) -> int:
    """Whole periods ``dt`` in ``T``; a ratio within rounding of an integer counts as that integer."""
    ratio = T / dt
    if not ratio < 1e15:  # duration=1e308 at 1 ms: an inf ratio (round(inf) raised OverflowError); far above any cap
        return math.ceil(min(ratio, 1e300))
    nearest = round(ratio)
    return int(nearest) if abs(ratio - nearest) <= 1e-9 * max(1.0, ratio) else math.floor(ratio)


def _check_count(count: int, cap: int, what: str, keyword: str, detail: str) -> None:
    if count > cap:
        shown = f"{count:.3g}" if count > 1e15 else str(count)
        raise ArgumentError(
            f"the run needs {shown} {what} ({detail}), more than {keyword}={cap}; "
            f"shorten the run, lengthen the period, or pass a larger {keyword}"
        )


class _NonfiniteTorque(ChaslesError):
    """The controller returned a non-finite torque (ends the run with status "nonfinite")."""


def _failure(exc: Exception, t: float) -> tuple[str, str]:
    # A NaN/inf torque ends the run with status "nonfinite" rather than
    # escaping as a ValueError from the plant's input check.
    if isinstance(exc, _NonfiniteTorque | NonfiniteResultError):
        return "nonfinite", f"t = {t:.4f} s: {exc}"
    if isinstance(exc, SingularConfigurationError):
        return "singular", f"t = {t:.4f} s: {exc}"
    if isinstance(exc, InverseKinematicsError):
        return "ik_failed", f"t = {t:.4f} s: {exc}"
    return "integrator_failed", f"t = {t:.4f} s: {exc}"


class _Limits:
    """The position and velocity checks of a run, with messages naming joint, value, limit and time."""

    def __init__(self, robot: SerialRobot, positions: bool, velocities: bool):
        self.robot = robot
        self.positions = positions and bool(np.any(np.isfinite(robot.lower) | np.isfinite(robot.upper)))
        self.velocities = velocities and bool(np.any(np.isfinite(robot.velocity_limits)))

    def violation(self, q, qd, t) -> tuple[str, str] | None:
        robot = self.robot
        if self.positions:
            bad = np.flatnonzero((q < robot.lower) | (q > robot.upper))
            if len(bad):
                j = int(bad[0])
                return "joint_limit", (
                    f"t = {t:.4f} s: joint {j} ({robot.joint_names[j]!r}) at {q[j]:.6g} left its limits "
                    f"[{robot.lower[j]:.6g}, {robot.upper[j]:.6g}]"
                )
        if self.velocities:
            bad = np.flatnonzero(np.abs(qd) > robot.velocity_limits)
            if len(bad):
                j = int(bad[0])
                return "velocity_limit", (
                    f"t = {t:.4f} s: joint {j} ({robot.joint_names[j]!r}) moves at {qd[j]:.6g} rad/s (m/s), "
                    f"beyond its velocity limit {robot.velocity_limits[j]:.6g}"
                )
        return None


class _Samples:
    """The result arrays, allocated once at their final size and filled in order."""

    def __init__(self, m: int, n: int, wrench: bool = False):
        self.t = np.empty(m)
        self.q = np.empty((m, n))
        self.qd = np.empty((m, n))
        self.tau = np.empty((m, n))
        self.saturated = np.zeros(m, bool)
        self.wrench = np.full((m, 6), np.nan) if wrench else None
        self.count = 0

    def add_wrench(self, w) -> None:
        """The measured wrench of the sample :meth:`add` stores next."""
        self.wrench[self.count] = w  # type: ignore[index]  # only called when measured

    def wrenches(self):
        """The measured wrenches, trimmed to the samples stored (``None`` if none are measured)."""
        return None if self.wrench is None else self.wrench[: self.count].copy()

    def add(self, t, q, qd, tau, clipped=False) -> None:
        k = self.count
        self.t[k] = t
        self.q[k] = q
        self.qd[k] = qd
        self.tau[k] = tau
        self.saturated[k] = clipped
        self.count = k + 1

    def trimmed(self):
        k = self.count
        if k < len(self.t):  # copies, so the unused tail is freed
            return (
                self.t[:k].copy(),
                self.q[:k].copy(),
                self.qd[:k].copy(),
                self.tau[:k].copy(),
                self.saturated[:k].copy(),
            )
        return self.t, self.q, self.qd, self.tau, self.saturated


def _tool_quantities(robot: SerialRobot, q: np.ndarray, qd: np.ndarray):
    """Poses, twists and smallest singular values of the tool, ``CHUNK`` samples at a time."""
    m = len(q)
    poses = np.empty((m, 4, 4))
    twists = np.empty((m, 6))
    sigma = np.empty(m)
    for a in range(0, m, CHUNK):
        b = min(a + CHUNK, m)
        poses[a:b] = fast.fk(robot, q[a:b])
        J = fast.jacobian(robot, q[a:b])
        np.einsum("mij,mj->mi", J, qd[a:b], out=twists[a:b])
        sigma[a:b] = np.linalg.svd(J, compute_uv=False)[:, -1]
    return poses, twists, sigma


def _recorded_result(cls, robot: SerialRobot, t, q, qd, tau, **fields):
    """A ``cls`` (:class:`SimulationResult` or a subclass) of recorded samples, with the tool quantities at them.

    ``poses``, ``twists`` and ``sigma_min`` are :func:`_tool_quantities` of ``robot`` at ``q``, ``qd``;
    ``fields`` are the other fields of ``cls``.
    """
    poses, twists, sigma = _tool_quantities(robot, q, qd)
    return cls(t=t, q=q, qd=qd, tau=tau, poses=poses, twists=twists, sigma_min=sigma, **fields)


def _check_start(robot, q0, qd0, stop_at_joint_limits: bool, stop_at_velocity_limits: bool, run: str = "") -> None:
    """Refuse a start the run would stop at at once: outside the joint limits, or beyond the velocity limits.

    ``run`` (e.g. ``"[3]"``) follows ``q0`` and ``qd0`` in the message, for a batch.
    """
    if stop_at_joint_limits and not robot.within_limits(q0):
        raise ArgumentError(
            f"q0{run} = {np.round(q0, 6).tolist()} is outside the joint limits of {robot.name!r} "
            f"(lower {robot.lower.tolist()}, upper {robot.upper.tolist()})"
        )
    if stop_at_velocity_limits and np.any(np.abs(qd0) > robot.velocity_limits):
        raise ArgumentError(
            f"qd0{run} = {np.round(qd0, 6).tolist()} exceeds the velocity limits of {robot.name!r} "
            f"({robot.velocity_limits.tolist()}); pass stop_at_velocity_limits=False to run anyway"
        )


# ------------------------------------------------------------------ simulate
def simulate(
    plant: Plant | SerialRobot,
    controller: Controller,
    q0: ArrayLike,
    qd0: ArrayLike | None = None,
    duration: float = 1.0,
    *,
    control_period: float | None = 1e-3,
    torque_limits: str | ArrayLike | None = None,
    noise: Any = None,
    rng: np.random.Generator | int | None = None,
    sample_period: float | None = None,
    stop_at_joint_limits: bool = True,
    stop_at_velocity_limits: bool = True,
    rtol: float = 1e-12,
    atol: float = 1e-12,
    max_samples: int = MAX_SAMPLES,
    max_steps: int = MAX_STEPS,
    progress: Callable[[float], object] | None = None,
) -> SimulationResult:
    """Run ``controller`` on ``plant`` from ``(q0, qd0)`` for ``duration`` seconds.

    Parameters
    ----------
    plant : Plant or SerialRobot
        A plant (:mod:`chasles.plants`); a bare robot means
        ``RigidBodyPlant(robot)``.
    controller : Controller
        Anything with ``torque(t, q, qd)`` (and optionally ``reset()``, called
        first).
    q0 : array_like, shape (n,)
        Initial joint positions, rad (m).
    qd0 : array_like, shape (n,), optional
        Initial joint velocities; default zero.
    duration : float
        s, positive.
    control_period : float or None
        Keyword only (as every option below). Zero-order-hold period, s
        (default 1 kHz), at most ``duration``. ``None``: continuous control
        inside the integrator (the plant must offer
        ``acceleration(q, qd, tau)``; no noise).
    torque_limits : None, "robot" or array_like, shape (n,)
        Symmetric saturation ``|tau_i| <= limit_i``; ``"robot"`` uses the
        plant robot's ``effort_limits``.
    noise : float or (float, float), optional
        Standard deviations of the joint position (rad) and velocity (rad/s)
        sensor noise seen by the controller.
    rng : numpy.random.Generator or int, optional
        Source of the noise (seeded for repeatable runs).
    sample_period : float, optional
        Sampling of the result under continuous control, s (default 1 ms),
        positive and at most ``duration``. With a ``control_period`` the
        result holds every control step and this is only checked.
    stop_at_joint_limits : bool
        End the run with status ``"joint_limit"`` when a joint leaves its
        limits (the plant robot's ``lower``, ``upper``).
    stop_at_velocity_limits : bool
        End the run with status ``"velocity_limit"`` when a joint's speed
        exceeds the plant robot's ``velocity_limits``.
    rtol, atol : float
        Integrator tolerances under continuous control, positive.
    max_samples : int
        Refuse, before any work, a run that would store more samples
        (default :data:`MAX_SAMPLES`).
    max_steps : int
        Refuse a zero-order-hold run of more control steps, or of more than
        :data:`chasles.caps.SIMULATION_SUBSTEP_FACTOR` times as many plant
        integration steps (RK4 substeps, MuJoCo steps); end a continuous
        run with ``"integrator_failed"`` after this many right-hand-side
        evaluations (default :data:`MAX_STEPS`).
    progress : callable, optional
        Called as ``progress(t)`` with the simulated time reached, s, each
        time it has grown by a hundredth of ``duration`` (for a progress
        bar; the command line draws one).

    Returns
    -------
    SimulationResult
        Its ``status`` is one of :data:`STATUSES`. A plant with
        ``external_wrench()`` (a measured contact wrench) fills
        ``result.wrench``; a controller with ``observe_wrench(w)`` is given
        that wrench before each ``torque`` call of a sampled loop.

    Raises
    ------
    chasles.errors.ArgumentError, chasles.errors.ArgumentTypeError
        On a bad option or initial state, naming it, before the run starts
        (a ``ValueError``; the second also a ``TypeError``); the first also if
        the controller returns a torque of the wrong shape.
    """
    plant = _check_protocols(plant, controller, control_period)
    robot = plant.robot
    q0, qd0, T = _check_state(robot, q0, qd0, duration)
    stop_at_joint_limits = _flag(stop_at_joint_limits, "stop_at_joint_limits")
    stop_at_velocity_limits = _flag(stop_at_velocity_limits, "stop_at_velocity_limits")
    _check_start(robot, q0, qd0, stop_at_joint_limits, stop_at_velocity_limits)
    limits = _torque_limits(torque_limits, robot)
    sigma_q, sigma_qd = _noise(noise)
    rng = _rng(rng)
    rtol, atol = _tolerance(rtol, "rtol"), _tolerance(atol, "atol")
    max_samples, max_steps = _cap(max_samples, "max_samples"), _cap(max_steps, "max_steps")
    checks = _Limits(robot, stop_at_joint_limits, stop_at_velocity_limits)
    period, count = _schedule(
        plant, q0, qd0, T, control_period, sample_period, bool(sigma_q or sigma_qd), max_samples, max_steps
    )
    if callable(getattr(controller, "reset", None)):
        controller.reset()
    step_times = array.array("d")
    command = _command(controller, robot.n, limits, step_times)
    if progress is not None:
        command = _reporting(command, progress, T)
    started = time.perf_counter()
    if control_period is None:
        out = _run_continuous(plant, command, q0, qd0, T, period, count, rtol, atol, checks, max_steps)
    else:
        feed = _wrench_feed(plant, controller)
        out = _run_sampled(plant, command, q0, qd0, T, period, count, sigma_q, sigma_qd, rng, checks, feed)
    return _result(out, plant, controller, control_period, step_times, started)


def _check_protocols(plant: Plant | SerialRobot, controller: Controller, control_period: float | None) -> Plant:
    """The plant (a bare robot means ``RigidBodyPlant(robot)``), after checking both protocols (and that a law fed
    the measured wrench runs sampled)."""
    if isinstance(plant, SerialRobot):
        plant = RigidBodyPlant(plant)
    for attr in ("reset", "state", "advance"):
        if not callable(getattr(plant, attr, None)):
            raise ArgumentTypeError(f"plant must follow the plant protocol (reset, state, advance); it has no {attr}")
    if not callable(getattr(controller, "torque", None)):
        raise ArgumentTypeError(f"controller must have torque(t, q, qd); got {type(controller).__name__}")
    if control_period is None and all(_wrench_feed(plant, controller)):
        raise ArgumentError(
            "control_period=None: a law that observes the measured wrench (observe_wrench) needs a sampled loop; "
            "give a control period"
        )
    return plant


def _check_state(robot: SerialRobot, q0, qd0, duration) -> tuple[np.ndarray, np.ndarray, float]:
    """``(q0, qd0, duration)`` checked: shapes ``(n,)``, finite; a positive finite duration, s."""
    q0 = robot.check_configuration(q0, "q0")
    qd0 = np.zeros(robot.n) if qd0 is None else robot.check_configuration(qd0, "qd0")
    if q0.shape != (robot.n,) or qd0.shape != (robot.n,):
        raise ArgumentError(f"q0 and qd0 must have shape ({robot.n},), got {q0.shape} and {qd0.shape}")
    T = se3.as_real(duration, "duration")
    if not np.isfinite(T) or T <= 0:
        raise ArgumentError(f"duration must be positive and finite (s), got {duration!r}")
    return q0, qd0, T


def _schedule(plant, q0, qd0, T, control_period, sample_period, noisy, max_samples, max_steps) -> tuple[float, int]:
    """The run's time grid, checked against the caps before any work.

    Continuous control: ``(sample period h, samples)``; zero-order hold: ``(control period dt, steps)``,
    with the plant's integration step checked at the start (``steps_for``) when it has one.
    """
    if control_period is None:
        if noisy:
            raise ArgumentError("sensor noise needs a control period; continuous control has no samples to corrupt")
        if not callable(getattr(plant, "acceleration", None)):
            raise ArgumentError(f"continuous control needs a plant with acceleration(q, qd, tau); {plant!r} has none")
        h = 1e-3 if sample_period is None else _period(sample_period, "sample_period", T)
        samples = _whole_periods(T, h) + 1
        _check_count(samples, max_samples, "samples", "max_samples", f"{T!r} s every {h!r} s")
        return h, samples
    dt = _period(control_period, "control_period", T)
    if sample_period is not None:  # unused under a zero-order hold (a sample per period), but never NaN, 0 or < 0
        _period(sample_period, "sample_period", T)
    steps = _whole_periods(T, dt)
    _check_count(steps, max_steps, "control steps", "max_steps", f"{T!r} s at {dt!r} s")
    _check_count(steps + 1, max_samples, "samples", "max_samples", f"{T!r} s at {dt!r} s")
    _check_integration_work(plant, q0, qd0, dt, steps, max_steps)
    return dt, steps


def _check_integration_work(plant, q0, qd0, dt: float, steps: int, max_steps: int) -> None:
    """Refuse, before any work, a plant step that is unstable or too fine (the plant's ``steps_for`` or
    ``steps_in`` raises), and a run whose integration steps exceed ``caps.SIMULATION_SUBSTEP_FACTOR * max_steps``."""
    substeps = None
    if callable(getattr(plant, "steps_for", None)):  # RigidBodyPlant: RK4 steps per period
        plant.reset(q0, qd0)
        substeps = plant.steps_for(dt)
    elif callable(getattr(plant, "steps_in", None)):  # MujocoPlant: MuJoCo steps per period
        substeps = plant.steps_in(dt)
    cap = SIMULATION_SUBSTEP_FACTOR * max_steps
    if isinstance(substeps, int) and steps * substeps > cap:
        raise ArgumentError(
            f"the run needs {steps * substeps} plant integration steps ({steps} control steps x {substeps} "
            f"steps of the plant each, for its friction or its timestep), more than "
            f"{SIMULATION_SUBSTEP_FACTOR} x max_steps = {cap}; shorten the run, lower the friction, "
            "or pass a larger max_steps"
        )


class _TorqueShapeError(ArgumentError):
    """The controller returned a torque of the wrong shape: a broken controller, raised out of the run."""


def _command(controller, n: int, limits, step_times):
    """``command(t, q, qd) -> (tau, clipped)``: the controller's torque, timed, checked and saturated."""

    def command(t, q, qd):
        start = time.perf_counter()
        tau = np.asarray(controller.torque(t, q, qd), dtype=float)
        step_times.append(time.perf_counter() - start)
        if tau.shape != (n,):
            raise _TorqueShapeError(f"controller returned torque of shape {tau.shape}, expected ({n},)")
        if not np.all(np.isfinite(tau)):
            raise _NonfiniteTorque(f"the controller returned a non-finite torque {tau.tolist()}")
        if limits is None:
            return tau, False
        clipped = np.clip(tau, -limits, limits)
        return clipped, bool(np.any(clipped != tau))

    return command


def _reporting(command, progress, T: float):
    """``command`` that also calls ``progress(t)`` each time ``t`` has grown by ``T / 100`` (t only grows)."""
    if not callable(progress):
        raise ArgumentTypeError(f"progress must be callable as progress(t), got {type(progress).__name__}")
    step, reported = T / 100.0, [0.0]

    def command_reporting(t, q, qd):
        if t - reported[0] >= step:
            reported[0] = t
            progress(t)
        return command(t, q, qd)

    return command_reporting


def _result(out, plant, controller, control_period, step_times, started) -> SimulationResult:
    """The :class:`SimulationResult` of a finished run: samples trimmed, tool quantities added."""
    buffer, status, message = out
    ts, q_arr, qd_arr, taus, sat = buffer.trimmed()
    step_array = np.frombuffer(step_times, dtype=float).copy()
    return _recorded_result(
        SimulationResult,
        plant.robot,
        ts,
        q_arr,
        qd_arr,
        taus,
        status=status,
        message=message,
        control_period=control_period,
        saturated=sat,
        control_time=float(np.sum(step_array)),
        control_steps=len(step_array),
        step_times=step_array,
        wall_time=time.perf_counter() - started,
        controller=type(controller).__name__,
        plant=repr(plant),
        wrench=buffer.wrenches(),
    )


_NAN = float("nan")


def _wrench_feed(plant, controller):
    """``(measure, observe)``: the plant's ``external_wrench`` and the law's ``observe_wrench``, each or ``None``.

    A plant measures a wrench when it has ``external_wrench()`` and its ``measures_wrench`` is not false
    (a :class:`RigidBodyPlant` given no ``external_wrench`` measures nothing).
    """
    measure = getattr(plant, "external_wrench", None) if getattr(plant, "measures_wrench", True) else None
    observe = getattr(controller, "observe_wrench", None)
    return (measure if callable(measure) else None), (observe if callable(observe) else None)


def _run_sampled(plant, command, q0, qd0, T, dt, steps, sigma_q, sigma_qd, rng, checks, feed=(None, None)):
    robot = plant.robot
    n = robot.n
    plant.reset(q0, qd0)
    measure, observe = feed
    buf = _Samples(steps + 1, n, wrench=measure is not None)
    status, message = "ok", ""
    for k in range(steps + 1):
        t = k * dt
        q, qd = plant.state()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            status, message = "nonfinite", f"t = {t:.4f} s: the plant state is not finite"
            break
        if measure is not None:
            w = np.asarray(measure(), dtype=float)
            buf.add_wrench(w)
        stop = checks.violation(q, qd, t)
        if stop is not None:
            status, message = stop
            buf.add(t, q, qd, _NAN)  # the state at the failure, no torque from it
            break
        q_meas = q + sigma_q * rng.standard_normal(n) if sigma_q else q
        qd_meas = qd + sigma_qd * rng.standard_normal(n) if sigma_qd else qd
        if observe is not None and measure is not None:
            observe(w)  # the law sees the wrench measured with the state it acts on
        try:
            tau, clipped = command(t, q_meas, qd_meas)
        except _TorqueShapeError:
            raise
        except (ChaslesError, np.linalg.LinAlgError) as exc:
            status, message = _failure(exc, t)
            buf.add(t, q, qd, _NAN)
            break
        buf.add(t, q, qd, tau, clipped)
        if k == steps:
            break
        try:
            plant.advance(tau, dt)
        except NonfiniteResultError as exc:  # the compiled integrator overflowed from a finite state
            status, message = "nonfinite", f"t = {t:.4f} s: the plant state is not finite ({exc})"
            break
        except (RuntimeError, np.linalg.LinAlgError, FloatingPointError) as exc:
            status, message = "integrator_failed", f"t = {t:.4f} s: {exc}"
            break
    return buf, status, message


class _Stop(Exception):
    """Raised inside the integrator's right-hand side to end a continuous run."""

    def __init__(self, status, message, t, x=None):
        super().__init__(message)
        self.status, self.message, self.t, self.x = status, message, float(t), x


def _run_continuous(plant, command, q0, qd0, T, h, samples, rtol, atol, checks, max_steps):
    from scipy.integrate import solve_ivp

    robot = plant.robot
    n = robot.n
    calls = [0]

    def rhs(t, x):
        q, qd = x[:n], x[n:]
        if not np.all(np.isfinite(x)):
            raise _Stop("nonfinite", f"t = {t:.4f} s: the plant state is not finite", t)
        calls[0] += 1
        if calls[0] > max_steps:
            raise _Stop("integrator_failed", f"t = {t:.4f} s: more than max_steps={max_steps} evaluations", t)
        try:
            tau, _ = command(t, q, qd)
        except _TorqueShapeError:
            raise
        except (ChaslesError, np.linalg.LinAlgError) as exc:
            raise _Stop(*_failure(exc, t), t, x.copy()) from exc
        return np.concatenate([qd, plant.acceleration(q, qd, tau)])

    t_eval = np.arange(samples) * h
    x0 = np.concatenate([q0, qd0])
    status, message, last = "ok", "", None
    try:
        sol = solve_ivp(rhs, (0.0, t_eval[-1]), x0, method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol)
        ts, xs = sol.t, np.asarray(sol.y).T
        if not sol.success:
            status, message = "integrator_failed", sol.message
            # A solver that fails before its first output sample returns
            # ``y = []`` (a list); keep the start state instead.
            if len(ts) == 0:
                ts, xs = np.array([0.0]), x0[None]
    except _Stop as stop:
        # Re-run to just before the failure to keep the samples up to it.
        status, message = stop.status, stop.message
        if stop.x is not None:
            last = (stop.t, stop.x)
        keep = t_eval[t_eval < stop.t]
        ts, xs = np.array([0.0]), x0[None]
        if len(keep) > 1:
            calls[0] = 0
            try:
                sol = solve_ivp(rhs, (0.0, keep[-1]), x0, method="DOP853", t_eval=keep, rtol=rtol, atol=atol)
                ts, xs = sol.t, np.asarray(sol.y).T
            except _Stop:  # failed earlier on the second pass: keep the start only
                pass
    buf = _Samples(len(ts) + 1, n)
    for t, x in zip(ts, xs, strict=True):
        stop = checks.violation(x[:n], x[n:], t)  # type: ignore[misc]  # a new name: the _Stop caught above is gone
        if stop is not None:
            status, message = stop
            buf.add(t, x[:n], x[n:], _NAN)
            return buf, status, message
        # The torque at a kept sample can fail too (the run failed at t = 0,
        # or the controller is stateful): end the samples there instead of
        # raising out of simulate().
        try:
            tau, clipped = command(t, x[:n], x[n:])
        except _TorqueShapeError:
            raise
        except (ChaslesError, np.linalg.LinAlgError) as exc:
            if status == "ok":
                status, message = _failure(exc, t)
            buf.add(t, x[:n], x[n:], _NAN)
            return buf, status, message
        buf.add(t, x[:n], x[n:], tau, clipped)
    if last is not None and (buf.count == 0 or last[0] > buf.t[buf.count - 1]):
        buf.add(last[0], last[1][:n], last[1][n:], _NAN)  # the state where the controller failed
    return buf, status, message
