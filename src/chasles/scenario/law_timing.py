"""A scenario's time-optimal path timed along each controller's own joint path (:func:`law_timing`).

For six joints under the full task, ``[path] timing = "time-optimal"`` plans along ``J(q) q' = S`` once
(:func:`~chasles.scenario.build.build_path`) and every controller follows that one timing. A law on a
redundant arm (its inverse and null-space posture) or under a reduced task (``task = "position+axis"``
on five joints, ...) takes another joint path, so here each such controller gets its own timing:
:func:`chasles.sim.law_timing.time_optimal_closed_loop` runs the controller, built on the model as the
scenario builds it, along the path and re-times the path along the joint path it took, until it settles.
The timings are kept per (controller, path, model, start), so that the load check, the precheck and the
run time each one once.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ChaslesError, ScenarioError
from . import laws

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.scenario.spec import ControllerSpec, PathSpec

__all__ = ["KEPT", "ROUNDS", "law_timed", "law_timing"]

#: Most re-timing rounds (a posture's null-space dynamics on a 7-joint arm takes about five to settle).
ROUNDS = 8

#: Timings already found, by (controller, path, model, start): each is a few closed-loop runs, so the
#: load check, the precheck and the run time each once; the oldest is dropped beyond :data:`KEPT`.
_TIMED: dict = {}
KEPT = 16


def law_timed(controller: ControllerSpec, path: PathSpec, n: int) -> bool:
    """Whether a controller's time-optimal path is timed along its own joint path.

    Parameters
    ----------
    controller : ControllerSpec
        The validated controller table (its law and ``task``).
    path : PathSpec
        The validated ``[path]`` table (its ``timing``).
    n : int
        How many joints the robot moves.

    Returns
    -------
    bool
        True for ``timing = "time-optimal"`` on a robot with ``n != 6`` joints or under a reduced task,
        for a law that follows the scenario's path (not its own motion).
    """
    from ..algorithms.task import task_rows
    from .path_kinds import TIME_OPTIMAL

    if dict(path.values).get("timing") != TIME_OPTIMAL or laws.LAWS[controller.law].own_path:
        return False
    return n != 6 or len(task_rows(controller.kwargs.get("task"), n)) < 6


def _key(controller, path, robot, q0):
    inertias = b"" if robot.inertias is None else np.asarray(robot.inertias).tobytes()
    return (
        repr(controller),
        repr(path),
        robot.name,
        robot.screws.tobytes(),
        robot.velocity_limits.tobytes(),
        robot.effort_limits.tobytes(),
        inertias,
        np.asarray(q0, float).tobytes(),
    )


def _timed(controller, path, robot, q0):
    """The closed-loop timing and its rounds' report (refused with the key ``path.timing``)."""
    from ..sim.law_timing import time_optimal_closed_loop
    from .path_kinds import LIMIT_FIELDS, PATH_KINDS

    values = dict(path.values)
    lim = dict(values.get("limits") or ())
    lim = {k: lim.get(k, f.default) for k, f in LIMIT_FIELDS.items()}
    law = laws.LAWS[controller.law]
    untimed = PATH_KINDS[path.kind].build(values, robot.fk(q0))
    where = f"path.timing = 'time-optimal' for controller {controller.label!r}"
    try:
        timed, report = time_optimal_closed_loop(
            untimed,
            robot,
            q0,
            lambda p: law.build(robot, p, controller.kwargs, torque_limits=robot.effort_limits),
            span=values.get("span"),
            rounds=ROUNDS,
            velocity=robot.velocity_limits * lim["velocity_scale"],
            acceleration=None if lim["acceleration"] is None else np.asarray(lim["acceleration"], float),
            torque=robot.effort_limits * lim["torque_scale"] if robot.has_dynamics else None,
            friction=bool(lim["friction"]) and robot.has_dynamics,
        )
    except ChaslesError as exc:
        raise ScenarioError(f"{where}: no timing along the law's joint path: {exc}") from None
    change = report[-1]["joint_path_change"]
    if change is None or change >= 1e-4:
        raise ScenarioError(
            f"{where}: the law's joint path did not settle in {len(report)} rounds of re-timing (it still "
            f"moved {change if change is not None else float('nan'):.3g} rad); expected a joint path that "
            "settles: lower [limits] velocity_scale / torque_scale, or give the controller a full task"
        )
    return timed, report


def law_timing(controller: ControllerSpec, path: PathSpec, robot: SerialRobot, q0: ArrayLike) -> tuple:
    """The timing of a controller whose law takes its own joint path (:func:`law_timed`), and its rounds.

    Parameters
    ----------
    controller : ControllerSpec
        A controller that :func:`law_timed` selects.
    path : PathSpec
        A ``timing = "time-optimal"`` path (a screw path, not a program).
    robot : SerialRobot
        The model, both plant and law's model of the closed loop that gives the joint path.
    q0 : array_like, shape (n,)
        Where the joint path starts, rad (m).

    Returns
    -------
    timed : chasles.paths.TimeOptimalPath
        The path timed along the law's joint path (kept: the same object on each call).
    report : list of dict
        :func:`~chasles.sim.law_timing.time_optimal_closed_loop`'s rounds.

    Raises
    ------
    ScenarioError
        Naming ``path.timing`` and the controller, when no timing exists along the law's joint path or
        the re-timing rounds do not settle.
    """
    q0 = np.asarray(q0, dtype=float)
    key = _key(controller, path, robot, q0)
    if key not in _TIMED:
        if len(_TIMED) >= KEPT:
            del _TIMED[next(iter(_TIMED))]
        _TIMED[key] = _timed(controller, path, robot, q0)
    return _TIMED[key]
