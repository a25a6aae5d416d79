"""The fastest timing of a path along the joint path a feedback law takes: :func:`time_optimal_closed_loop`.

:func:`chasles.paths.time_optimal` plans along ``J(q) q' = S`` (six joints; the least-norm rates beyond).
A law that resolves the path its own way (an inertia-weighted inverse and a posture in the null space of
a redundant arm; a reduced task such as ``task="position+axis"`` on five joints, whose free directions it
fills) takes another joint path, so the planned limits do not hold on the joint path the closed loop
follows. Here the law itself gives the joint path: it tracks the path in closed loop on the model, and the
path is timed along the joint path it took (``time_optimal(..., joint_path=...)``); the law then tracks the
new timing, and so on, until the joint path moves by less than ``tolerance`` between rounds.

Round 0 runs the path at its own timing (an endless one at its own rate for ``span``) from the law's own
start velocity (:meth:`~chasles.control.Controller.joint_velocity`), so that its start has no transient.
A joint path that depends on the timing (a posture's null-space dynamics) settles in a few rounds; one
that does not (five joints under a five-row task: the rows fix the joint rates) in one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ArgumentError, ArgumentTypeError
from .closed_loop import SimulationResult, simulate

if TYPE_CHECKING:
    from ..control.base import Controller
    from ..model.robot import SerialRobot
    from ..motion.optimal_timing import TimeOptimalPath
    from ..motion.paths import ScrewPath

__all__ = ["time_optimal_closed_loop"]

#: Kept samples of a run's joint path are at least this fraction of the path's span apart in sigma (a
#: run that settles at the end adds samples a hair apart whose difference quotient is noise).
_THIN = 1e-3


def _run_joint_path(plan, run: SimulationResult, end: float) -> tuple[np.ndarray, np.ndarray]:
    """``(sigma, q)`` of a run along ``plan``: samples at least ``_THIN * end`` apart in sigma, ending at ``end``.

    ``q`` at ``end`` is interpolated linearly between the samples about it.
    """
    sig = np.array([min(plan.progress(t)[0], 2.0 * end) for t in run.t])
    past = np.flatnonzero(sig >= end)
    if len(past) == 0 or past[0] == 0:
        raise ArgumentError(f"the closed loop did not reach the path's end (sigma {sig[-1]:.6g} of {end:.6g})")
    i = int(past[0])
    w = (end - sig[i - 1]) / (sig[i] - sig[i - 1])
    q_end = (1.0 - w) * run.q[i - 1] + w * run.q[i]
    keep, last = [0], 0.0
    for k in range(1, i):
        if sig[k] - last >= _THIN * end and end - sig[k] >= _THIN * end:
            keep.append(k)
            last = sig[k]
    return np.append(sig[keep], end), np.vstack([run.q[keep], q_end])


def _round_figures(robot, plan, run: SimulationResult) -> dict[str, Any]:
    """The closed loop's peaks on ``plan``: joint speed and torque over the limits, tool position error, mm."""
    desired = plan.poses(run.t)[:, :3, 3]
    err = 1e3 * float(np.max(np.linalg.norm(run.poses[:, :3, 3] - desired, axis=1)))
    with np.errstate(divide="ignore"):
        v = float(np.max(np.abs(run.qd) / robot.velocity_limits))
        tau = float(np.max(np.abs(run.tau) / robot.effort_limits)) if robot.has_dynamics else float("nan")
    return {
        "duration": plan.duration,
        "status": run.status,
        "velocity_peak": v,
        "torque_peak": tau,
        "position_peak_mm": err,
    }


def _check_arguments(path, law, rounds, tolerance):
    from ..motion.paths import ScrewPath

    if not isinstance(path, ScrewPath):
        raise ArgumentTypeError(f"path must be a chasles.paths.ScrewPath (not a program), got {type(path).__name__}")
    if not callable(law):
        raise ArgumentTypeError(f"law must be a callable timed_path -> Controller, got {type(law).__name__}")
    if not (isinstance(rounds, int | np.integer) and 1 <= rounds <= 20):
        raise ArgumentError(f"rounds must be an integer 1..20, got {rounds!r}")
    if not (isinstance(tolerance, int | float) and 0.0 < tolerance < np.inf):
        raise ArgumentError(f"tolerance must be a positive joint distance, rad, got {tolerance!r}")


def time_optimal_closed_loop(
    path: ScrewPath,
    robot: SerialRobot,
    q0: ArrayLike,
    law: Callable[[Any], Controller],
    *,
    span: float | None = None,
    rounds: int = 4,
    tolerance: float = 1e-4,
    simulate_options: dict | None = None,
    **limits: Any,
) -> tuple[TimeOptimalPath, list[dict[str, Any]]]:
    """The fastest timing of ``path`` along the joint path that ``law`` takes in closed loop on the model.

    Parameters
    ----------
    path : chasles.paths.ScrewPath
        The path (a helix, line, screw, pose-to-pose motion).
    robot : SerialRobot
        The model: the plant of the closed loop and the arm whose limits bind; any number of joints.
    q0 : array_like, shape (n,)
        The start configuration, rad (m); the tool at ``path.start_pose``.
    law : callable
        ``law(timed_path) -> Controller``: the law, built on the path it is given (e.g.
        ``lambda p: ScrewTrackingController(robot, p, task="position+axis")``).
    span : float, optional
        The end of ``sigma`` of an endless path (as :func:`~chasles.paths.time_optimal`).
    rounds : int
        Most re-timings (1-20).
    tolerance : float
        Largest change of the joint path between two rounds, rad (m), at the grid points, that ends the
        rounds.
    simulate_options : dict, optional
        Passed to :func:`~chasles.simulate` (default ``torque_limits="robot"``,
        ``stop_at_velocity_limits=False``).
    **limits
        :func:`~chasles.paths.time_optimal`'s ``velocity``, ``acceleration``, ``torque``, ``scale``,
        ``grid``, ``friction``, ``gravity``.

    Returns
    -------
    timed : chasles.paths.TimeOptimalPath
        The timing of the last round, along the joint path of the round before.
    report : list of dict
        One per round from round 1: ``duration`` (s), ``joint_path_change`` (the largest change of the
        joint path from the round before, rad or m; None for round 1), and the closed loop on that
        round's timing: ``status``, ``velocity_peak`` and ``torque_peak`` (the largest ``|qd|`` and
        ``|tau|`` over the robot's limits, 1 on them) and ``position_peak_mm``.

    Raises
    ------
    ArgumentError
        For ``rounds`` or ``tolerance`` out of range, or a closed loop that does not reach the path's end.
    ArgumentTypeError
        If ``path`` is not a screw path or ``law`` is not callable.
    """
    from ..motion import optimal_timing as ot

    _check_arguments(path, law, rounds, tolerance)
    options = {"torque_limits": "robot", "stop_at_velocity_limits": False, **(simulate_options or {})}
    end = ot._span(path, span)
    q0 = ot._check_start(robot, path, q0, joints_free=True)  # the tool at the path's start
    first = law(path)
    qd0 = first.joint_velocity(q0, path.twist(0.0))  # type: ignore[attr-defined]  # a twist law
    run = simulate(robot, first, q0, qd0, (end if not np.isfinite(path.duration) else path.duration) + 0.05, **options)
    joint = _run_joint_path(_OwnTiming(path), run, end)
    report: list[dict[str, Any]] = []
    previous, probe = None, np.linspace(0.0, end, 501)
    for _ in range(int(rounds)):
        plan = ot.time_optimal(path, robot, q0, span=span, joint_path=joint, **limits)
        run = simulate(robot, law(plan), q0, np.zeros(robot.n), plan.duration + 0.05, **options)
        at_knots = np.array([np.interp(probe, joint[0], joint[1][:, j]) for j in range(robot.n)]).T
        change = None if previous is None else float(np.max(np.abs(at_knots - previous)))
        report.append({**_round_figures(robot, plan, run), "joint_path_change": change})
        previous = at_knots
        if change is not None and change < tolerance:
            break
        joint = _run_joint_path(plan, run, end)
    return plan, report


class _OwnTiming:
    """``progress`` of a path at its own timing: ``sigma = t`` for an endless path, the path's own otherwise."""

    def __init__(self, path):
        self.path = path

    def progress(self, t):
        return (t, 1.0, 0.0) if not np.isfinite(self.path.duration) else self.path.progress(t)
