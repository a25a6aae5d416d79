"""Check before work: can the robot follow the path at all? And a start pose from which it can.

Before simulating, :func:`precheck` samples the commanded motion through
inverse kinematics (warm-started from the start configuration, so it stays
on the start's branch) and refuses, with a
:class:`~chasles.errors.PrecheckError` naming the time, the joint and the
limit, a path that is

- unreachable (the inverse kinematics does not converge),
- singular (the smallest singular value of the controlled rows of ``J``
  falls below :data:`chasles.control.SINGULAR_THRESHOLD`),
- outside a joint's position limits, or
- faster than a joint's velocity limit (``qd = J^-1 V_d``).

It solves what the controller itself controls (:func:`controller_task`):
the controller's ``task`` rows (all six for ``n >= 6``, the tool point and
axis for 5 joints, the tool point for 3 or 4, what the table names for 2),
and, with joints left over, the posture its null-space task holds (the start
configuration; none for ``null_space = "none"``). An arm and a task that no
controller can run (a 2-joint arm without a ``task``) is refused here, not
in the middle of a run.

The samples are at the control period, but at most :data:`MAX_SAMPLES` per
path (``duration / MAX_SAMPLES`` apart for longer runs), which bounds the
cost to a few thousand inverse-kinematics solves (about a second). The
command line runs it unless ``--no-precheck`` is given.

:func:`find_start` searches joint space for a start from which the whole path
passes the same check with margins (:data:`START_MARGINS`): the given start,
then the robot's named configurations, ``q = 0`` and the middle of the
joint ranges, then seeded random configurations; ``start = "auto"`` in
``[robot]`` and ``chasles inspect SCENARIO --find-start`` use it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._docstrings import fill
from ..caps import PRECHECK_MAX_SAMPLES
from ..errors import ChaslesError, PrecheckError

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath
    from chasles.scenario.spec import ControllerSpec, PathSpec, RobotSpec, RunSpec, SimulationSpec

__all__ = [
    "COARSE_SAMPLES",
    "IK_LAWS",
    "MAX_SAMPLES",
    "RANDOM_CANDIDATES",
    "SELF_MOTION_STEP",
    "START_MARGINS",
    "Margins",
    "StartChoice",
    "Trace",
    "controller_task",
    "find_start",
    "motion_trace",
    "path_conditioning",
    "run_torque_limits",
    "scenario_motions",
    "start_seeds",
    "precheck",
    "precheck_runs",
    "trace",
]

#: Largest number of samples of one path (:data:`chasles.caps.PRECHECK_MAX_SAMPLES`).
MAX_SAMPLES = PRECHECK_MAX_SAMPLES
#: Random configurations :func:`find_start` tries after its seeds.
RANDOM_CANDIDATES = 300
#: Largest integration step of the self-motion of a redundant arm (:func:`motion_trace`), s.
SELF_MOTION_STEP = 2e-3
#: Samples of the coarse pass that screens a candidate start before the full check.
COARSE_SAMPLES = 80


@dataclass(frozen=True)
class Margins:
    """How far inside its limits a path must stay.

    Attributes
    ----------
    position : float
        Fraction of each joint's range kept clear at both ends (joints with an
        unbounded range: none).
    velocity : float
        Fraction of each velocity limit a joint may use.
    sigma : float
        The smallest singular value must be at least ``sigma`` times the threshold.
    torque : float
        Fraction of each torque limit the model's inverse dynamics may use.
    """

    position: float = 0.0
    velocity: float = 1.0
    sigma: float = 1.0
    torque: float = 1.0


#: The margins :func:`find_start` demands: 5 % of each range clear, 80 % of each
#: velocity and torque limit, twice the singular-value threshold.
START_MARGINS = Margins(position=0.05, velocity=0.8, sigma=2.0, torque=0.8)


@dataclass(frozen=True)
class Trace:
    """The joint motion of a path from one start, as far as it passes the check.

    Attributes
    ----------
    times : numpy.ndarray, shape (m,)
        Sample times reached, s.
    q, qd : numpy.ndarray, shape (m, n)
        Joint positions (rad, m) and rates (rad/s, m/s) there.
    sigma : numpy.ndarray, shape (m,)
        Smallest singular value of the controlled rows of ``J`` there.
    failure : str
        The first violation, ``"t = ... s: ..."``; empty when the whole path passed.
    failed_at : float
        Its time, s (``nan`` when it passed).
    duration : float
        The time checked, s.
    """

    times: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    sigma: np.ndarray
    failure: str
    failed_at: float
    duration: float

    @property
    def ok(self) -> bool:
        """Whether the whole path passed."""
        return not self.failure


def _sample_times(duration: float, period: float, samples: int) -> np.ndarray:
    step = max(period, duration / samples)
    times = np.arange(0.0, duration + 0.5 * step, step)
    return times[times <= duration + 1e-12]


def _torque(model, q, qd, qdd, limits):
    """``(tau, limits)`` of the model's inverse dynamics at a sample, or None without limits or dynamics."""
    if limits is None or not model.has_dynamics or not np.any(np.isfinite(limits)):
        return None
    from ..algorithms.dynamics import inverse_dynamics

    return inverse_dynamics(model, q, qd, qdd), np.asarray(limits, dtype=float)


def _violation(model, t, q, qd, sigma, threshold, margins: Margins, torque=None) -> str:
    """The first limit ``(q, qd, sigma, torque)`` breaks at ``t``, within ``margins``; empty when none."""
    need = threshold * margins.sigma
    if sigma < need:
        return (
            f"t = {t:.4f} s: the path passes a singular configuration (smallest singular value of the "
            f"controlled rows of J {sigma:.3g} < {need:g}) at q = {np.round(q, 4).tolist()}"
        )
    span = model.upper - model.lower
    pad = margins.position * np.where(np.isfinite(span), span, 0.0)  # no margin on an unbounded range
    lo, hi = model.lower + pad, model.upper - pad
    out = np.flatnonzero((q < lo) | (q > hi))
    if out.size:
        j = int(out[0])
        within = "" if margins.position == 0 else f" ({100 * margins.position:g} % of the range kept clear)"
        return (
            f"t = {t:.4f} s: joint {j} ({model.joint_names[j]!r}) at {q[j]:.4g} is outside its limits "
            f"[{model.lower[j]:.4g}, {model.upper[j]:.4g}]{within}"
        )
    vel = np.asarray(model.velocity_limits, dtype=float) * margins.velocity
    fast = np.flatnonzero(np.abs(qd) > vel)
    if fast.size:
        j = int(fast[0])
        share = "" if margins.velocity == 1 else f" ({100 * margins.velocity:g} % of {model.velocity_limits[j]:.4g})"
        return (
            f"t = {t:.4f} s: joint {j} ({model.joint_names[j]!r}) must move at {qd[j]:.4g} rad/s, beyond its "
            f"velocity limit {vel[j]:.4g} rad/s{share}"
        )
    if torque is not None:
        tau, limits = torque
        over = np.flatnonzero(np.abs(tau) > margins.torque * limits)
        if over.size:
            j = int(over[0])
            share = "" if margins.torque == 1 else f" ({100 * margins.torque:g} % of {limits[j]:.4g})"
            return (
                f"t = {t:.4f} s: joint {j} ({model.joint_names[j]!r}) needs {tau[j]:.4g} N m (the model's inverse "
                f"dynamics), beyond its torque limit {margins.torque * limits[j]:.4g} N m{share}"
            )
    return ""


@fill
def trace(
    model: SerialRobot,
    path: ScrewPath,
    q0: ArrayLike,
    duration: float,
    period: float,
    *,
    task: tuple[int, ...] | None = None,
    q_rest: ArrayLike | None = None,
    sigma_threshold: float | None = None,
    margins: Margins = Margins(),
    samples: int = MAX_SAMPLES,
    torque_limits: ArrayLike | None = None,
) -> Trace:
    """The joint motion of ``path`` from ``q0`` as the controller's task solves it, up to the first violation.

    %(params_precheck_motion)s
    task : tuple of int, optional
        The controlled rows (:func:`chasles.algorithms.task.task_rows`); default the arm's default task.
    q_rest : array_like, shape (n,), optional
        The posture that fixes the joints left over (``None``: minimum-norm steps).
    sigma_threshold : float, optional
        Default :data:`chasles.control.SINGULAR_THRESHOLD`.
    margins : Margins
        How far inside the limits to stay (default: none).
    samples : int
        Largest number of samples.
    torque_limits : array_like, shape (n,), optional
        N m: the model's inverse dynamics along the motion must stay within them (with
        ``margins.torque``); ``None``: not checked.

    Returns
    -------
    Trace
        The samples reached and the first violation (empty when none).
    """
    from ..algorithms.ik import _task_jacobian, joint_state
    from ..algorithms.task import task_rows
    from ..control import SINGULAR_THRESHOLD

    threshold = SINGULAR_THRESHOLD if sigma_threshold is None else sigma_threshold
    rows = task_rows(task, model.n)
    q = np.asarray(q0, dtype=float)
    times, qs, qds, sigmas, failure, failed_at = [], [], [], [], "", float("nan")
    for t in _sample_times(duration, period, samples):
        t = float(t)
        try:
            q, qd, qdd = joint_state(model, path, t, q, task=rows, q_rest=q_rest)
        except ChaslesError as exc:
            failure, failed_at = f"t = {t:.4f} s: the path is not reachable: {exc}", t
            break
        sigma = float(np.linalg.svd(_task_jacobian(model, q, rows)[0], compute_uv=False)[-1])
        failure = _violation(model, t, q, qd, sigma, threshold, margins, _torque(model, q, qd, qdd, torque_limits))
        if failure:
            failed_at = t
            break
        times.append(t), qs.append(q), qds.append(qd), sigmas.append(sigma)  # type: ignore[func-returns-value]  # one line
    return _trace_of((times, qs, qds, sigmas), model.n, failure, failed_at, duration)


@fill
def precheck(
    model: SerialRobot,
    path: ScrewPath,
    q0: ArrayLike,
    duration: float,
    period: float,
    sigma_threshold: float | None = None,
    *,
    task: str | Sequence[Any] | None = None,
    q_rest: ArrayLike | None = None,
    margins: Margins = Margins(),
) -> int:
    """Check that ``path`` can be followed from ``q0`` for ``duration``; raise naming the first violation.

    %(params_precheck_motion)s
    sigma_threshold : float, optional
        Smallest allowed singular value of the controlled rows of ``J``;
        default :data:`chasles.control.SINGULAR_THRESHOLD`.
    task : str or sequence, optional
        The controller's task (:func:`chasles.algorithms.task.task_rows`;
        default the arm's default task).
    q_rest : array_like, shape (n,), optional
        The posture the controller holds with joints left over.
    margins : Margins
        How far inside the limits to stay (default: none).

    Returns
    -------
    int
        The number of samples checked.

    Raises
    ------
    PrecheckError
        ``t = ... s: ...`` naming the joint and the limit, or the inverse
        kinematics' failure.
    """
    from ..algorithms.task import task_rows

    try:
        rows = task_rows(task, model.n)
    except ChaslesError as exc:
        raise PrecheckError(str(exc)) from None
    tr = trace(
        model, path, q0, duration, period, task=rows, q_rest=q_rest, sigma_threshold=sigma_threshold, margins=margins
    )
    if not tr.ok:
        raise PrecheckError(tr.failure)
    return len(tr.times)


def _self_motion_trace(
    model, path, q0, duration, period, rows, inverse, threshold, margins, samples, torque_limits=None
) -> Trace:
    """The joints of a redundant arm as the law moves them: its task exact, the rest its own self-motion.

    Integrates (semi-implicit Euler, step the sample spacing) ``qdd = J# (a - Jdot qd) + (I - J# J_t) qdd0``
    with ``J_t`` the controlled rows, ``J#`` the law's generalised inverse (``W^-1 J_t' (J_t W^-1 J_t')^-1``,
    ``W`` the mass matrix for ``"dynamic"``, else ``I``), ``a`` the path's task acceleration with a
    ``kp = 100, kv = 20`` feedback on the task error, and ``qdd0`` the default posture spring toward ``q0``:
    the closed loop of an exact model, without its friction and torque limits.
    """
    from .. import se3
    from .._compiled import api as fast
    from ..algorithms.dynamics import mass_matrix
    from ..algorithms.ik import _task_jacobian, _task_residual
    from ..control import gains
    from ..control.posture import check_null_space

    null = check_null_space("posture", model)
    times = _sample_times(duration, period, samples)
    dt = float(times[1] - times[0]) if len(times) > 1 else period
    steps = max(1, int(np.ceil(dt / SELF_MOTION_STEP - 1e-9)))
    h = dt / steps
    q = np.array(q0, dtype=float)
    moving = path.kind not in ("accelerating", "pose_to_pose") and np.any(path.twist(0.0))

    def inverse_of(q, Jt):
        W = mass_matrix(model, q) if inverse == "dynamic" else np.eye(model.n)
        WiJ = np.linalg.solve(W, Jt.T)
        return WiJ @ np.linalg.inv(Jt @ WiJ)

    def task_jacobian(q):
        Jt, T = _task_jacobian(model, q, rows)
        return Jt, np.eye(6) if T is None else T

    Jt, T = task_jacobian(q)
    qd = inverse_of(q, Jt) @ (T @ path.twist(0.0)) if moving else np.zeros(model.n)
    out: tuple[list, list, list, list] = ([], [], [], [])

    def acceleration(tk, q, qd):
        Jt, T = task_jacobian(q)
        Vd, dVd = path.twist(tk), path.twist_rate(tk)
        e = _task_residual(path.pose(tk), fast.fk(model, q), rows)
        ed = T @ Vd - Jt @ qd
        a = T @ (dVd - se3.bracket(fast.jacobian(model, q) @ qd, Vd) - fast.jacobian_rate_qd(model, q, qd))
        Jp = inverse_of(q, Jt)
        return Jp @ (a + gains.KP * e + gains.KV * ed) + (np.eye(model.n) - Jp @ Jt) @ null(tk, q, qd)  # type: ignore[misc]  # given here

    for t in times:
        t = float(t)
        Jt, T = task_jacobian(q)
        sigma = float(np.linalg.svd(Jt, compute_uv=False)[-1])
        qdd = acceleration(t, q, qd)
        failure = _violation(model, t, q, qd, sigma, threshold, margins, _torque(model, q, qd, qdd, torque_limits))
        if failure:
            return _trace_of(out, model.n, failure, t, duration)
        for x, v in zip(out, (t, q, qd, sigma), strict=True):
            x.append(v)
        for k in range(steps):
            qdd = qdd if k == 0 else acceleration(t + k * h, q, qd)
            qd = qd + h * qdd
            q = q + h * qd
    return _trace_of(out, model.n, "", float("nan"), duration)


def _trace_of(out, n, failure, failed_at, duration) -> Trace:
    """The :class:`Trace` of the sampled lists ``out = (times, qs, qds, sigmas)`` of an ``n``-joint motion."""
    times, qs, qds, sigmas = out
    return Trace(
        np.array(times),
        np.array(qs).reshape(-1, n),
        np.array(qds).reshape(-1, n),
        np.array(sigmas),
        failure,
        failed_at,
        float(duration),
    )


def motion_trace(
    model: SerialRobot,
    path: ScrewPath,
    q0: ArrayLike,
    duration: float,
    period: float,
    rows: tuple[int, ...],
    posture: str,
    sigma_threshold: float | None = None,
    margins: Margins = Margins(),
    samples: int = MAX_SAMPLES,
    torque_limits: ArrayLike | None = None,
) -> Trace:
    """:func:`trace` of a controller's motion, its joints left over moved as :func:`controller_task` says.

    Parameters
    ----------
    model : SerialRobot
        The controllers' model.
    path : chasles.paths.ScrewPath
        The law's motion.
    q0 : array_like, shape (n,)
        Start, rad (m).
    duration, period : float
        s.
    rows : tuple of int
        The controlled rows.
    posture : str
        ``"ik"``, ``"dynamic"``, ``"pseudo"`` or ``"none"`` (:func:`controller_task`).
    sigma_threshold : float, optional
        Default :data:`chasles.control.SINGULAR_THRESHOLD`.
    margins : Margins
        How far inside the limits to stay.
    samples : int
        Largest number of samples.
    torque_limits : array_like, shape (n,), optional
        N m, checked against the model's inverse dynamics; ``None``: not checked.

    Returns
    -------
    Trace
        The samples reached and the first violation.
    """
    from ..control import SINGULAR_THRESHOLD

    threshold = SINGULAR_THRESHOLD if sigma_threshold is None else sigma_threshold
    q0 = np.asarray(q0, dtype=float)
    if len(rows) < model.n and posture in ("dynamic", "pseudo"):
        try:
            return _self_motion_trace(
                model, path, q0, duration, period, rows, posture, threshold, margins, samples, torque_limits
            )
        except np.linalg.LinAlgError:
            return _trace_of(([], [], [], []), model.n, "t = 0 s: the controlled rows of J are singular", 0.0, duration)
    q_rest = q0 if posture == "ik" and len(rows) < model.n else None
    return trace(
        model,
        path,
        q0,
        duration,
        period,
        task=rows,
        q_rest=q_rest,
        sigma_threshold=threshold,
        margins=margins,
        samples=samples,
        torque_limits=torque_limits,
    )


#: Laws whose joints follow an inverse-kinematics trajectory (the nearest solution to the start posture);
#: the others move the joints left over as their own self-motion (:func:`_self_motion_trace`).
IK_LAWS = ("computed_torque", "inverse_dynamics")


def controller_task(controller: ControllerSpec, n: int) -> tuple:
    """The rows a controller of a scenario controls and how it moves the joints left over.

    Parameters
    ----------
    controller : ControllerSpec
        The validated controller table.
    n : int
        Number of joints of the robot.

    Returns
    -------
    rows : tuple of int
        :func:`chasles.algorithms.task.task_rows` of its ``task`` option.
    posture : str
        With joints left over: ``"ik"`` (the inverse-kinematics solution
        nearest to the start posture, the baselines'), ``"dynamic"`` or
        ``"pseudo"`` (the law's generalised inverse, with its null-space
        task ``null_space``), ``"none"`` (minimum-norm steps).

    Raises
    ------
    PrecheckError
        If the task does not fit the arm (a 2-joint arm has no default task),
        naming the controller and the key to set.
    """
    from ..algorithms.task import TASK_COMPONENTS, task_rows

    options = controller.kwargs
    try:
        rows = task_rows(options.get("task"), n)
    except ChaslesError as exc:
        if options.get("task") is None and n < 3:
            example = list(TASK_COMPONENTS[3 : 3 + n])
            raise PrecheckError(
                f"controller {controller.label!r}: a {n}-joint arm has no default task; set task = {example!r} "
                f"(at most {n} of the tool-frame directions {list(TASK_COMPONENTS)}) in its [[controller]] table"
            ) from None
        raise PrecheckError(f"controller {controller.label!r}: {exc}") from None
    if controller.law in IK_LAWS:
        posture = "ik"
    elif options.get("null_space") == "none":
        posture = "none"
    else:
        posture = options.get("inverse") or "dynamic"
    return rows, posture


def _distinct_motions(specs):
    """One spec per distinct (robot, path, own motion), at the finest control rate that drives it."""
    from . import laws
    from .law_timing import law_timed

    finest: dict = {}
    for s in specs:
        own = s.controller.options if laws.LAWS[s.controller.law].own_path else None
        task = s.controller.kwargs.get("task"), s.controller.kwargs.get("null_space")
        key: tuple = (s.robot, s.path, own, task)
        if law_timed(s.controller, s.path, len(s.robot.q0)):  # each law its own timed path
            key = (*key, s.controller)
        if key not in finest or s.simulation.control_period < finest[key].simulation.control_period:
            finest[key] = s
    return finest.values()


def run_torque_limits(simulation: SimulationSpec, model: SerialRobot) -> np.ndarray | None:
    """The torque limits a run's simulator enforces (``[simulation] torque_limits``), N m, or None.

    Parameters
    ----------
    simulation : SimulationSpec
        The run's simulation table.
    model : SerialRobot
        The model (its effort limits for ``"robot"``).

    Returns
    -------
    numpy.ndarray, shape (n,), or None
        ``None`` for ``"none"``.
    """
    limits = simulation.torque_limits
    if isinstance(limits, str):
        return None if limits == "none" else np.asarray(model.effort_limits, dtype=float)
    return np.asarray(limits, dtype=float)


def precheck_runs(specs: Sequence[RunSpec], source: str = "") -> list[str]:
    """:func:`precheck` every distinct motion and task of a list of runs, at the finest control rate among them.

    Parameters
    ----------
    specs : sequence of RunSpec
        The runs (one robot and path; the laws may have motions and tasks of their own).
    source : str
        The scenario file, for the message.

    Returns
    -------
    list of str
        Notes on the laws with limits (``limits =``) whose own motion breaks a joint limit that
        their limits keep: they *need the limits to hold the task* (empty otherwise).

    Raises
    ------
    PrecheckError
        Naming the file, the law whose motion fails, the time, the joint and
        the limit; and how to run anyway. For a law with limits, a position or velocity limit
        that no motion of the task keeps: the path *cannot be done* within them.
    """
    from .build import build_robot, controller_path

    prefix = f"{source}: " if source else ""
    notes: list[str] = []
    for s in _distinct_motions(specs):
        model = build_robot(s.robot)
        q0 = np.asarray(s.robot.q0, dtype=float)
        path = controller_path(s.controller, s.path, model, q0)
        sim = s.simulation
        try:
            rows, posture = controller_task(s.controller, model.n)
            limits = run_torque_limits(sim, model)
            tr = motion_trace(
                model,
                path,
                q0,
                sim.duration,
                sim.control_period,
                rows,
                posture,
                sim.tolerance.sigma_min,
                torque_limits=limits,
            )
            if not tr.ok and s.controller.kwargs.get("limits") is not None:
                note = _with_limits(s, tr)
                if note:
                    notes.append(f"{prefix}{s.controller.label!r}: {note}")
                    continue
            if not tr.ok:
                raise PrecheckError(tr.failure)
        except PrecheckError as exc:
            raise PrecheckError(
                f"{prefix}precheck of the {path.kind} path of {s.controller.label!r}: {exc} "
                "(--no-precheck to run anyway)"
            ) from None
    return notes


#: What a trace's failure says when it breaks a joint's position or velocity limit (the limits a law can keep).
_LIMIT_FAILURES = ("is outside its limits", "beyond its velocity limit")


def _with_limits(spec, tr) -> str:
    """A law with limits whose own motion breaks a joint limit: the note if the task can be held inside them.

    The law runs with its limits on its own model (the plant equal to the model, from the run's start):
    if it keeps its task exactly the path *needs the limits to hold the task* (returns the note); if it
    has to relax the task the path *cannot be done* within the limits, and this raises.
    """
    from ..sim.closed_loop import simulate
    from .build import prepare

    if not any(f in tr.failure for f in _LIMIT_FAILURES):
        return ""
    p = prepare(spec)
    sim = spec.simulation
    result = simulate(p.model, p.controller, p.q0, p.qd0, duration=sim.duration, control_period=sim.control_period)
    log = p.controller.limits_log  # type: ignore[attr-defined]  # a twist law with limits
    if result.status == "ok" and log is not None and log.relaxed_steps == 0:
        return (
            f"needs the limits to hold the task: the law's own motion breaks a limit ({tr.failure}); "
            f"with its limits on its model it holds the task ({log.message()})"
        )
    said = log.message() if log is not None else ""
    raise PrecheckError(
        f"cannot be done within the limits: {tr.failure}; with its limits on its model the run ends "
        f"{result.status}{': ' + said if said else ''} (its verdict would be constrained)"
    )


# ------------------------------------------------------------------ the start search
@dataclass(frozen=True)
class StartChoice:
    """What :func:`find_start` found.

    Attributes
    ----------
    q0 : numpy.ndarray, shape (n,) or None
        The start, rad (m); ``None`` when no candidate passed.
    origin : str
        Where it came from: ``"the given start"``, ``"named configuration 'qn'"``,
        ``"q = 0"``, ``"mid-range"``, ``"random candidate 17"``.
    tried : int
        Candidates checked.
    sigma_min : float
        Smallest singular value of the controlled rows of ``J`` along the path from it.
    message : str
        One line: the start and why, or why there is none and which part of the path is out of reach.
    """

    q0: np.ndarray | None
    origin: str
    tried: int
    sigma_min: float
    message: str

    @property
    def found(self) -> bool:
        """Whether a start was found."""
        return self.q0 is not None


def _box(model) -> tuple[np.ndarray, np.ndarray]:
    """The joint ranges, unbounded ones as ``[-pi, pi]`` (revolute) or ``[-1, 1]`` m (prismatic)."""
    wide = np.array([np.pi if k != "prismatic" else 1.0 for k in model.joint_types])
    lo = np.where(np.isfinite(model.lower), model.lower, -wide)
    hi = np.where(np.isfinite(model.upper), model.upper, wide)
    return lo, hi


def start_seeds(
    model: SerialRobot, given: ArrayLike | None = None, named: dict[str, ArrayLike] | None = None
) -> list[Any] | np.ndarray:
    """The candidate starts of :func:`find_start` before its random ones, in order, within the limits.

    Parameters
    ----------
    model : SerialRobot
        The robot.
    given : array_like, shape (n,), optional
        The scenario's own start, tried first.
    named : dict of str to array_like, optional
        More named configurations (e.g. an SRDF's), after the robot's own.

    Returns
    -------
    list of (str, numpy.ndarray)
        Origin and configuration, rad (m), duplicates dropped.
    """
    lo, hi = _box(model)
    seeds = [] if given is None else [("the given start", np.asarray(given, dtype=float))]
    configurations = {**dict(model.configurations), **(named or {})}
    seeds += [(f"named configuration {k!r}", np.asarray(v, dtype=float)) for k, v in configurations.items()]
    seeds += [("q = 0", np.clip(np.zeros(model.n), lo, hi)), ("mid-range", 0.5 * (lo + hi))]
    out: list = []
    for origin, q in seeds:
        if q.shape == (model.n,) and np.all(np.isfinite(q)) and not any(np.array_equal(q, p) for _, p in out):
            out.append((origin, np.clip(q, lo, hi)))
    return out


def _random_seeds(model, rng, count: int, sigma_need: float):
    """``count`` uniform configurations in the ranges (margins kept), best-conditioned first."""
    lo, hi = _box(model)
    pad = 0.05 * (hi - lo)
    qs = rng.uniform(lo + pad, hi - pad, size=(count, model.n))
    sig = np.array([float(model.smallest_singular_value(q)) if model.n >= 6 else 1.0 for q in qs])
    order = np.argsort(-sig, kind="stable")
    return [(f"random candidate {i + 1}", qs[i]) for i in order if sig[i] >= sigma_need]


def _reach(model, rng) -> float:
    """The farthest the tool point gets from the base origin over random configurations, m."""
    lo, hi = _box(model)
    qs = rng.uniform(lo, hi, size=(400, model.n))
    return float(np.max(np.linalg.norm(model.fk(qs)[..., :3, 3], axis=-1)))


def _span(path, duration: float) -> float:
    """The largest distance of the path's tool point from its start over ``duration``, m."""
    p0 = path.pose(0.0)[:3, 3]
    return max(float(np.linalg.norm(path.pose(float(t))[:3, 3] - p0)) for t in np.linspace(0.0, duration, 50))


def _passes(model, motions, q0, duration, period, threshold, margins, torque_limits=None):
    """The first failing trace of a candidate over its motions, or the last passing one.

    A coarse screen first (:data:`COARSE_SAMPLES` samples; for an arm with joints left over only reach
    and singular values, by inverse kinematics), then :func:`motion_trace` on the precheck's sampling.
    """
    last = None
    screen = Margins(position=-1.0, velocity=np.inf, sigma=margins.sigma)
    for path, rows, posture in motions(q0):
        redundant = len(rows) < model.n
        coarse = "ik" if redundant else posture
        last = motion_trace(
            model, path, q0, duration, period, rows, coarse, threshold, screen if redundant else margins, COARSE_SAMPLES
        )
        if not last.ok:
            return last
    for path, rows, posture in motions(q0):
        last = motion_trace(
            model, path, q0, duration, period, rows, posture, threshold, margins, MAX_SAMPLES, torque_limits
        )
        if not last.ok:
            return last
    return last


def _chosen(q0, origin, tried, tr, margins, threshold, torque_checked) -> StartChoice:
    """The :class:`StartChoice` of a candidate that passed, with the margins it passed by."""
    sigma = float(np.min(tr.sigma)) if len(tr.sigma) else float("nan")
    why = (
        f"the whole path passes the precheck from it with margins ({100 * margins.position:g} % of each "
        f"joint range clear, at most {100 * margins.velocity:g} % of each velocity limit"
        f"{f' and {100 * margins.torque:g} % of each torque limit' if torque_checked else ''}, smallest "
        f"singular value {sigma:.3g} >= {margins.sigma:g} x {threshold:g})"
    )
    q = np.round(q0, 4).tolist()
    return StartChoice(q0, origin, tried, sigma, f"start = {q} ({origin}, candidate {tried}): {why}")


def find_start(
    model: SerialRobot,
    motions: Callable[..., Any],
    duration: float,
    period: float,
    *,
    given: ArrayLike | None = None,
    named: dict[str, ArrayLike] | None = None,
    sigma_threshold: float | None = None,
    margins: Margins = START_MARGINS,
    seed: int = 0,
    candidates: int = RANDOM_CANDIDATES,
    admissible: Callable[..., Any] | None = None,
    torque_limits: ArrayLike | None = None,
) -> StartChoice:
    """A start from which every motion of a scenario passes the precheck with ``margins``.

    Candidates in order: ``given``, the robot's named configurations and
    ``named``, ``q = 0`` and the middle of the ranges (clipped into the
    limits), then ``candidates`` seeded uniform random configurations, the
    best-conditioned first. Each is screened on :data:`COARSE_SAMPLES`
    samples, then checked on the precheck's own sampling; the first that
    passes is the start.

    Parameters
    ----------
    model : SerialRobot
        The controllers' model.
    motions : callable
        ``motions(q0) -> [(path, rows, posture), ...]``: each controller's motion from the tool
        pose at ``q0``, its task rows and whether it holds the start posture (:func:`controller_task`).
    duration, period : float
        The run's duration and control period, s.
    given : array_like, shape (n,), optional
        A start to try first.
    named : dict of str to array_like, optional
        More named configurations (an SRDF's).
    sigma_threshold : float, optional
        Default :data:`chasles.control.SINGULAR_THRESHOLD`.
    margins : Margins
        Default :data:`START_MARGINS`.
    seed : int
        Seed of the random candidates.
    candidates : int
        How many random candidates.
    admissible : callable, optional
        ``admissible(q0) -> str``: a reason to skip a candidate (e.g. a path cap), empty if none.
    torque_limits : array_like, shape (n,), optional
        N m: the model's inverse dynamics along the path within ``margins.torque`` of them.

    Returns
    -------
    StartChoice
        The start and why, or ``q0 = None`` with the reason none exists.
    """
    from ..control import SINGULAR_THRESHOLD

    threshold = SINGULAR_THRESHOLD if sigma_threshold is None else sigma_threshold
    rng = np.random.default_rng(seed)
    pool = start_seeds(model, given, named)
    best, tried = None, 0
    for stage in (pool, None):
        for origin, q0 in (
            stage if stage is not None else _random_seeds(model, rng, candidates, threshold * margins.sigma)
        ):
            if admissible is not None and admissible(q0):
                continue
            tried += 1
            tr = _passes(model, motions, q0, duration, period, threshold, margins, torque_limits)
            if tr.ok:
                return _chosen(q0, origin, tried, tr, margins, threshold, torque_limits is not None)
            if best is None or tr.failed_at > best.failed_at:
                best = tr
    return StartChoice(None, "", tried, float("nan"), _no_start(model, motions, best, tried, duration, rng))


def _no_start(model, motions, best, tried, duration, rng) -> str:
    """Why :func:`find_start` found nothing: the best candidate's first violation, the path's span and the reach."""
    where = ""
    if best is not None:
        what = best.failure.split(" s: ", 1)[-1]
        where = f"; the farthest any got is t = {best.failed_at:.4g} s of {duration:g} s, where {what}"
        if best.failed_at == 0 and "singular" in what:
            where += (
                "; every candidate fails at the start: the controlled rows may be singular everywhere "
                '(a task with fewer rows, e.g. task = "position", may do)'
            )
    size = ""
    try:
        path = motions(np.clip(np.zeros(model.n), *_box(model)))[0][0]
        size = f"; the path moves the tool up to {_span(path, duration):.3g} m from its start, the arm reaches "
        size += f"about {_reach(model, rng):.3g} m from its base"
    except ChaslesError:
        pass
    return f"no start found: none of {tried} candidate starts passes the precheck with margins{where}{size}"


def scenario_motions(robot: RobotSpec, path: PathSpec, controllers: Sequence[ControllerSpec]) -> Callable[..., Any]:
    """The ``motions`` of :func:`find_start` for a scenario's robot, path and controllers.

    Parameters
    ----------
    robot : RobotSpec
        The validated ``[robot]`` table.
    path : PathSpec
        The validated ``[path]`` table (its positions from the tool's start).
    controllers : sequence of ControllerSpec
        The controllers.

    Returns
    -------
    callable
        ``motions(q0) -> [(path, rows, posture), ...]``, one per distinct motion and task.

    Raises
    ------
    PrecheckError
        If a controller's task does not fit the arm (:func:`controller_task`).
    """
    from . import laws
    from .build import build_path, build_robot, controller_path, law_path
    from .law_timing import law_timed

    model = build_robot(robot)
    tasks = [(c, *controller_task(c, model.n)) for c in controllers]

    def motions(q0):
        scenario_path = None
        out, seen = [], set()
        for c, rows, posture in tasks:
            timed_here = law_timed(c, path, model.n)  # each such law's own timing
            key = (c if timed_here else None, c.options if laws.LAWS[c.law].own_path else None, rows, posture)
            if key in seen:
                continue
            seen.add(key)
            if timed_here:
                out.append((controller_path(c, path, model, q0), rows, posture))
                continue
            scenario_path = build_path(path, model, q0) if scenario_path is None else scenario_path
            out.append((law_path(c, scenario_path), rows, posture))
        return out

    return motions


def path_conditioning(scenario: Any) -> tuple[float, float]:  # a Scenario (load imports this module)
    """The smallest singular value of the controlled rows of ``J`` along a scenario's paths from its start.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.

    Returns
    -------
    sigma : float
        The smallest over every controller's motion and task, as far as each passes the precheck.
    t : float
        Where, s.
    """
    from .build import build_robot

    model = build_robot(scenario.robot)
    q0 = np.asarray(scenario.robot.q0, dtype=float)
    sim = scenario.simulation
    best = (float("inf"), float("nan"))
    for path, rows, posture in scenario_motions(scenario.robot, scenario.path, scenario.controllers)(q0):
        tr = motion_trace(model, path, q0, sim.duration, sim.control_period, rows, posture, 0.0, Margins(), 400)
        if len(tr.sigma):
            i = int(np.argmin(tr.sigma))
            best = min(best, (float(tr.sigma[i]), float(tr.times[i])))
    return best
