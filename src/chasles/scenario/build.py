"""The one builder: a :class:`~chasles.scenario.RunSpec` -> robot, path, controller, plant -> a judged run.

``chasles run``, ``chasles compare`` and ``chasles sweep`` all go through
:func:`execute`, so one spec gives the same numbers to the last digit
whichever command runs it. :func:`execute` is :func:`prepare` (build the
plant, controller, path and initial state), :func:`chasles.simulate`, then
:func:`finish` (metrics and verdict); a sweep runs the middle step of many
runs at once with :func:`chasles.simulate_batch` where it can
(:mod:`chasles.sweep`) and finishes each row the same way.

Plants are sub-stepped so that their own integration step is at most
:data:`PLANT_STEP` (MuJoCo: :data:`MUJOCO_STEP`) whatever the control rate:
the control rate is what a scenario varies, not the plant's accuracy. Stiff
friction (:func:`chasles.dynamics.friction_rate` at the start, e.g. URDF
``damping`` on a light wrist) shortens the step further, to what
:func:`chasles.plants.rigid_body.rk4_substeps` asks. The
plant does not enforce joint limits (MuJoCo's limit constraints are off): a
run whose joints leave them ends with status ``"joint_limit"``, reported by
the simulator, instead of being silently held at a stop.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._docstrings import fill
from ..errors import ScenarioError
from . import laws
from .law_timing import law_timed, law_timing

if TYPE_CHECKING:
    from chasles.control.base import Controller
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath
    from chasles.motion.programs import SequencePath
    from chasles.scenario.spec import ControllerSpec, PathSpec, PlantSpec, RobotSpec, Run, RunSpec
    from chasles.sim.closed_loop import SimulationResult
    from chasles.sim.plants.mujoco import MujocoPlant
    from chasles.sim.plants.protocol import Plant
    from chasles.sim.plants.rigid_body import RigidBodyPlant

__all__ = [
    "FORCE_SETPOINT",
    "MUJOCO_STEP",
    "PLANT_STEP",
    "bare_robot",
    "build_controller",
    "controller_path",
    "build_path",
    "build_plant",
    "build_robot",
    "execute",
    "finish",
    "initial_velocity",
    "law_path",
    "locked",
    "prepare",
    "Prepared",
    "program_summary",
    "substeps",
    "task_summary",
    "with_friction",
    "scene_summary",
]

#: The chasles plant's largest integration (RK4) step, s.
PLANT_STEP = 1e-3
#: MuJoCo's largest step, s: smaller, because a regularised Coulomb friction is applied by
#: :class:`~chasles.plants.MujocoPlant` once per MuJoCo step (held within it), where chasles' RK4
#: evaluates it at every stage; at 0.25 ms RK4 is exact to ~1e-14 rad over 1 s.
MUJOCO_STEP = 2.5e-4


def with_friction(robot: SerialRobot, friction: str) -> SerialRobot:
    """``robot`` keeping its full friction, only the viscous part, or none.

    Parameters
    ----------
    robot : SerialRobot
        The robot.
    friction : str
        ``"full"``, ``"viscous"`` or ``"none"``.

    Returns
    -------
    SerialRobot
        The robot with the friction asked for.
    """
    if friction == "full":
        return robot
    zero = np.zeros(robot.n)
    if friction == "viscous":
        return robot.replace(coulomb=zero)
    return robot.replace(viscous=zero, coulomb=zero)


@fill
def build_robot(spec: RobotSpec) -> SerialRobot:
    """The controllers' model robot of a :class:`~chasles.scenario.RobotSpec` (cached per robot).

    %(params_robot_spec)s

    Returns
    -------
    SerialRobot
        The model, with the friction ``spec.friction`` says and the tool
        frame ``spec.tool`` after the tip link (the same object for specs
        that differ only in their start).

    Raises
    ------
    ScenarioError
        If the URDF cannot be loaded as a serial robot (message prefixed ``robot.urdf:``).
    """
    robot = _robot(spec.model, spec.urdf, spec.tip_link, spec.base_link, spec.friction, spec.locked_joints, spec.tool)
    if getattr(spec, "payload", None) is not None:
        from ..model import library as models

        p = np.asarray(spec.payload, dtype=float)
        robot = models.with_payload(robot, p[0], p[1:4], p[4:].reshape(3, 3))
    return robot


@fill
def bare_robot(spec: RobotSpec) -> SerialRobot:
    """:func:`build_robot` without the ``[robot] payload``: what plants built from the model start from.

    %(params_robot_spec)s

    Returns
    -------
    SerialRobot
    """
    return build_robot(dataclasses.replace(spec, payload=None))


@functools.lru_cache(maxsize=16)
def _robot(model, urdf, tip_link, base_link, friction, locked_joints, tool):
    """:func:`build_robot` of the fields that make the robot (a start does not: one load, one warning)."""
    from ..model import library as models

    if model is not None:
        robot = models.by_name(model)
    else:
        from ..errors import URDFError
        from ..model.urdf import load_urdf

        try:
            robot = load_urdf(urdf, base_link=base_link, tip_link=tip_link)
        except URDFError as exc:  # the loader's keyword is the scenario's key here
            key = 'tip_link = "..." in [robot]'
            raise ScenarioError(f"robot.urdf: {str(exc).replace('tip_link=', key)}") from None
    if tool is not None:
        robot = robot.replace(home_pose=robot.home_pose @ np.asarray(tool, dtype=float).reshape(4, 4))
    return locked(with_friction(robot, friction), locked_joints)


def locked(robot: SerialRobot, joints: Any) -> SerialRobot:
    """``robot`` with the ``[robot] locked_joints`` held fixed (itself when there are none).

    Parameters
    ----------
    robot : SerialRobot
        The robot.
    joints : tuple of (str, float)
        Joint name and value, rad (m).

    Returns
    -------
    SerialRobot
        :meth:`~chasles.SerialRobot.locked`, with the others.
    """
    return robot.locked(dict(joints)) if joints else robot


@fill
def build_path(spec: PathSpec, robot: SerialRobot, q0: ArrayLike) -> ScrewPath:
    """The :class:`~chasles.paths.ScrewPath` of a :class:`~chasles.scenario.PathSpec`, from the tool at ``q0``.

    %(params_path_spec)s
    robot : SerialRobot
        The model (its forward kinematics gives the start pose).
    q0 : array_like, shape (n,)
        Start configuration, rad (m).

    Returns
    -------
    chasles.paths.ScrewPath
        The scenario's path.
    """
    from .path_kinds import PATH_KINDS, TIME_OPTIMAL, time_optimal_path

    q0 = np.asarray(q0, dtype=float)
    values = dict(spec.values)
    path = PATH_KINDS[spec.kind].build(values, robot.fk(q0))
    if values.get("timing") == TIME_OPTIMAL:  # the fastest timing under [limits], from q0
        path = time_optimal_path(values, robot, q0, path)
    return path


def law_path(spec: ControllerSpec, path: ScrewPath) -> ScrewPath:
    """The motion a controller is driven along and judged against (the accelerating law has its own).

    Parameters
    ----------
    spec : ControllerSpec
        The controller.
    path : chasles.paths.ScrewPath
        The scenario's path.

    Returns
    -------
    chasles.paths.ScrewPath
        The law's motion.
    """
    return laws.LAWS[spec.law].path_for(path, spec.kwargs)


def controller_path(controller: ControllerSpec, path: PathSpec, robot: SerialRobot, q0: ArrayLike) -> ScrewPath:
    """The motion a controller is driven along: the scenario's path, timed along the law's own joint path if need be.

    Parameters
    ----------
    controller : ControllerSpec
        The controller.
    path : PathSpec
        The scenario's path.
    robot : SerialRobot
        The controllers' model (the closed loop's plant when the path is timed here).
    q0 : array_like, shape (n,)
        The start configuration, rad (m).

    Returns
    -------
    chasles.paths.ScrewPath
        :func:`law_path` of :func:`build_path` when
        :func:`~chasles.scenario.law_timing.law_timed` is False (bit for bit what it was); otherwise the
        :class:`~chasles.paths.TimeOptimalPath` of the law's closed loop
        (:func:`~chasles.scenario.law_timing.law_timing`).

    Raises
    ------
    ScenarioError
        Naming ``path.timing`` and the controller, when no timing exists along the law's joint path or
        the re-timing rounds do not settle.
    """
    if not law_timed(controller, path, robot.n):
        return law_path(controller, build_path(path, robot, q0))
    return law_timing(controller, path, robot, np.asarray(q0, dtype=float))[0]


def build_controller(
    spec: ControllerSpec,
    model: SerialRobot,
    path: ScrewPath,
    torque_limits: ArrayLike | None = None,
    obstacles: tuple = (),
) -> Controller:
    """The controller of a :class:`~chasles.scenario.ControllerSpec`.

    Parameters
    ----------
    spec : ControllerSpec
        The validated controller table.
    model : SerialRobot
        The controllers' model.
    path : chasles.paths.ScrewPath
        The law's motion (:func:`law_path`).
    torque_limits : array_like, shape (n,), optional
        The limits the simulator enforces, N m, passed to a law that takes
        them (:attr:`chasles.laws.Law.torque_limits`).
    obstacles : tuple of Plane or Sphere
        The scenario's ``[[obstacle]]`` tables (``RunSpec.obstacles``): the one place where they
        reach a law. A law with ``limits`` (:class:`chasles.control.Limits`) holds them inside its
        step, with the limits of its table; a law without is only measured against them
        (``min_clearance_m``).

    Returns
    -------
    Controller
        A new controller.
    """
    options = spec.kwargs
    limits = options.get("limits")
    if obstacles and limits is not None:  # the limits inside the law hold the scenario's obstacles too
        import dataclasses

        from ..control.limits import Limits

        limits = Limits.robot() if isinstance(limits, str) else limits
        options = {**options, "limits": dataclasses.replace(limits, obstacles=tuple(obstacles))}
    return laws.LAWS[spec.law].build(model, path, options, torque_limits=torque_limits)


def substeps(period: float, step: float) -> int:
    """Integration steps per control period so that each is at most ``step``.

    Parameters
    ----------
    period : float
        Control period, s.
    step : float
        Largest integration step, s.

    Returns
    -------
    int
        ``ceil(period / step)``, at least 1.
    """
    return max(1, math.ceil(period / step - 1e-9))


def build_plant(
    spec: PlantSpec,
    model: SerialRobot,
    period: float,
    friction: str = "full",
    locked_joints: Any = (),
    q0: ArrayLike | None = None,
) -> tuple[RigidBodyPlant | MujocoPlant, str]:
    """The plant of a :class:`~chasles.scenario.PlantSpec` and a description that names its step.

    Parameters
    ----------
    spec : PlantSpec
        The validated plant table.
    model : SerialRobot
        The controllers' model (the plant's robot unless ``spec.parameters`` names another).
    period : float
        Control period, s.
    friction : str
        The scenario's ``robot.friction`` (applied to another parameter set too).
    locked_joints : tuple of (str, float)
        The scenario's ``robot.locked_joints`` (applied to another parameter set too).
    q0 : array_like, shape (n,), optional
        The run's start: where the plant's friction is stiff there
        (:func:`chasles.dynamics.friction_rate`), the step is shortened further, as
        :func:`chasles.plants.rigid_body.rk4_substeps` chooses it.

    Returns
    -------
    plant : RigidBodyPlant or MujocoPlant
    description : str
        E.g. ``"chasles RK4, 2 steps of 0.5 ms per control period"``.
    """
    from ..model import library as models
    from ..sim.plants import RigidBodyPlant

    if spec.parameters == "model":
        robot = model
    else:
        robot = locked(with_friction(models.by_name(spec.parameters), friction), locked_joints)
    if spec.friction_scale != 1.0:
        s = spec.friction_scale
        robot = robot.replace(viscous=robot.viscous * s, coulomb=robot.coulomb * s)
    if spec.payload_mass > 0:
        robot = models.with_payload(robot, spec.payload_mass, spec.payload_com)
    stiff = 1
    if q0 is not None:
        from ..algorithms.dynamics import friction_rate
        from ..sim.plants.rigid_body import rk4_substeps

        stiff = rk4_substeps(float(friction_rate(robot, q0)), period)
    if spec.engine == "mujoco":
        from ..sim.plants import MujocoPlant

        k = max(stiff, substeps(period, MUJOCO_STEP))
        scene = spec.scene
        if scene is not None:
            from .scene_table import placed_scene

            start = np.zeros(model.n) if q0 is None else np.asarray(q0, dtype=float)
            scene = placed_scene(scene, model.fk(start)[:3, 3])
        plant = MujocoPlant(robot, timestep=period, integrator="RK4", substeps=k, joint_limits=False, scene=scene)
        engine = "MuJoCo RK4" if scene is None else f"MuJoCo RK4 with a {scene.kind}"
    else:
        k = max(stiff, substeps(period, PLANT_STEP))
        plant = RigidBodyPlant(robot, substeps=k)
        engine = "chasles RK4"
    return plant, f"{engine}, {k} step{'s' if k > 1 else ''} of {1e3 * period / k:.4g} ms per control period"


def _task_rows(controller):
    """The tool-frame twist rows a controller holds: a twist law's, a baseline's IK trajectory's, else None."""
    trajectory = getattr(controller, "_trajectory", None)
    return trajectory.rows if trajectory is not None else getattr(controller, "task_rows", None)


def initial_velocity(
    model: SerialRobot, q0: np.ndarray, path: ScrewPath, controller: Controller | None = None
) -> np.ndarray:
    """Joint velocity at which a run starts: on the path's twist, or at rest for a motion from rest.

    Parameters
    ----------
    model : SerialRobot
        The model.
    q0 : numpy.ndarray, shape (n,)
        Start configuration.
    path : chasles.paths.ScrewPath
        The law's motion.
    controller : Controller, optional
        The run's controller: on an arm that is not six-joint (or a reduced
        task) its own rates for the twist (a twist law's ``joint_velocity``,
        a baseline's inverse-kinematics trajectory).

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``J(q0)^-1 V_d(0)`` on a six-joint arm, rad/s.

    Raises
    ------
    SingularConfigurationError
        If ``J(q0)`` is near-singular (below the controller's ``threshold``)
        and the path starts moving: no joint rates start the run on it.
    """
    V0 = path.twist(0.0)
    if path.kind in ("accelerating", "pose_to_pose") or not np.any(V0):
        return np.zeros(model.n)
    rows = _task_rows(controller)
    trajectory = getattr(controller, "_trajectory", None)
    if model.n == 6 and (rows is None or len(rows) == 6):
        from ..algorithms.geometry import SINGULAR_THRESHOLD
        from ..algorithms.task import start_velocity

        threshold = getattr(controller, "threshold", SINGULAR_THRESHOLD)
        return start_velocity(model, q0, V0, (0, 1, 2, 3, 4, 5), threshold, name="the run's start on the path")
    if callable(getattr(controller, "joint_velocity", None)):
        return controller.joint_velocity(q0, V0)  # type: ignore[union-attr]  # checked above
    from ..algorithms.ik import joint_state

    q_rest = q0 if trajectory is not None and trajectory.redundant else None
    return joint_state(model, path, 0.0, q0, task=rows, q_rest=q_rest)[1]


def task_summary(result: SimulationResult, path: ScrewPath | SequencePath, controller: Controller) -> dict:
    """The errors in the directions a reduced task controls and in the free ones (empty for a full task).

    Parameters
    ----------
    result : SimulationResult
        The run.
    path : chasles.paths.ScrewPath
        The law's motion.
    controller : Controller
        The run's controller (its ``free_directions``, or a baseline's task rows).

    Returns
    -------
    dict
        ``task`` (the controlled directions), ``sigma_min`` (of the controlled rows of ``J`` along
        the run, what the verdict judges for a reduced task) and the peaks
        ``controlled_position_peak_mm``, ``controlled_orientation_peak_deg``,
        ``free_position_peak_mm``, ``free_orientation_peak_deg``; ``{}`` when
        every direction is controlled.
    """
    from ..algorithms.task import TASK_COMPONENTS
    from ..sim import metrics

    rows = _task_rows(controller)
    if rows is None or len(rows) == 6:
        return {}
    e = metrics.task_error(result, path, tuple(TASK_COMPONENTS[i] for i in rows))

    def peak(x):
        x = np.asarray(x, dtype=float)
        x = x[np.isfinite(x)]
        return float(np.max(x)) if len(x) else math.nan

    return {
        "task": ", ".join(TASK_COMPONENTS[i] for i in rows),
        "sigma_min": _task_sigma_min(result, getattr(controller, "model", None), rows),
        "controlled_position_peak_mm": peak(e.position_controlled),
        "controlled_orientation_peak_deg": peak(e.angle_controlled),
        "free_position_peak_mm": peak(e.position_free),
        "free_orientation_peak_deg": peak(e.angle_free),
    }


def _task_sigma_min(result, model, rows, samples: int = 2000) -> float:
    """The smallest singular value of the controlled rows of ``J`` along a run (the verdict's, for a reduced task).

    A reduced task is regular where the full ``J`` is not (a 5-joint arm's position rows with coaxial
    wrist joints); the run's ``sigma_min`` is the full ``J``'s. At most ``samples`` steps, evenly spaced.
    """
    from ..algorithms.ik import _task_jacobian

    if model is None or len(result.q) == 0:
        return math.nan
    idx = np.unique(np.linspace(0, len(result.q) - 1, min(samples, len(result.q))).astype(int))
    finite = [i for i in idx if np.all(np.isfinite(result.q[i]))]
    if not finite:
        return math.nan
    return float(min(np.linalg.svd(_task_jacobian(model, result.q[i], rows)[0], compute_uv=False)[-1] for i in finite))


#: The attribute a force law keeps its set force in (N); a law without it is judged against 0 N.
FORCE_SETPOINT = "force_setpoint"


def scene_summary(
    result: SimulationResult, plant: Plant, controller: Controller, path: ScrewPath | SequencePath | None = None
) -> dict:
    """The contact metrics of a run in a MuJoCo scene (:func:`chasles.sim.contact_metrics.contact_summary`).

    Parameters
    ----------
    result : SimulationResult
        The run, with ``wrench``.
    plant : Plant
        The plant; its ``scene`` (if any) gives the true placement.
    controller : Controller
        The law; its ``force_setpoint`` (N), if it has one, is the set force.
    path : chasles.paths.ScrewPath, optional
        The commanded motion (a plane's tangential error).

    Returns
    -------
    dict
        Empty without a scene.
    """
    scene = getattr(plant, "scene", None)
    if scene is None or result.wrench is None:
        return {}
    from ..sim.contact_metrics import contact_summary

    setpoint = getattr(controller, FORCE_SETPOINT, None)
    force = None if setpoint is None else float(np.max(np.abs(setpoint)))
    return contact_summary(result, scene, force, path)


def program_summary(result: SimulationResult, path: ScrewPath | SequencePath) -> dict:
    """A program's per-segment headline: the worst segment and the largest deviations at its joins.

    Parameters
    ----------
    result : SimulationResult
        The run.
    path : chasles.paths.ScrewPath
        The law's motion; a :class:`~chasles.paths.SequencePath` has segments.

    Returns
    -------
    dict
        ``segments`` (how many), ``worst_segment`` (its label), ``worst_segment_peak_mm``,
        ``join_peak_mm`` (the run's largest error over the joins' windows) and
        ``blend_deviation_peak_mm`` (the blends' own largest deviation from the programmed
        corners); ``program_duration_s``, ``program_time_s`` (how far into the program the run
        got), ``program_fraction`` (their ratio, 1 when it ran whole) and ``program_last_line``
        (the label of the segment it was in at its end); ``{}`` for a path without segments.
        Each segment's figures: :func:`chasles.metrics.segment_errors` (``segments.csv`` of the
        command line).
    """
    from ..sim import metrics

    if not hasattr(path, "segments") or len(result.t) == 0:
        return {}
    e = metrics.segment_errors(result, path)  # type: ignore[arg-type]  # a SequencePath (it has segments)
    ran = [seg for seg in e["segments"] if seg["samples"]]
    worst = max(ran, key=lambda seg: seg["position_peak_mm"]) if ran else None
    joins = e["joins"]
    return _program_progress(result, path) | {
        "segments": len(e["segments"]),
        "worst_segment": worst["label"] if worst else "",
        "worst_segment_peak_mm": worst["position_peak_mm"] if worst else math.nan,
        "join_peak_mm": max((j["position_peak_mm"] for j in joins), default=math.nan),
        "blend_deviation_peak_mm": max((j["blend_deviation_mm"] for j in joins), default=0.0),
    }


def _program_progress(result, path) -> dict:
    """How much of a program the run covered: its duration, the time reached, their ratio, the last segment."""
    t = np.asarray(result.t, dtype=float)
    T = float(path.duration)
    step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    reached = float(t[-1])
    # The last sample is within one sample period of the program's end when it ran whole.
    fraction = 1.0 if reached + step * (1.0 + 1e-9) >= T or T <= 0.0 else max(0.0, reached / T)
    seg = path.segments[path.segment_index(min(reached, T))]
    return {
        "program_duration_s": T,
        "program_time_s": min(reached, T),
        "program_fraction": fraction,
        "program_last_line": seg.label or f"segment {seg.index}",
    }


@dataclass
class Prepared:
    """A run built and ready to simulate: what :func:`prepare` makes and :func:`finish` judges.

    Attributes
    ----------
    spec : RunSpec
        The run.
    model : SerialRobot
        The controllers' model.
    path : chasles.paths.ScrewPath
        The law's motion.
    plant : RigidBodyPlant or MujocoPlant
        The plant.
    description : str
        The plant as built, with its step (:func:`build_plant`).
    controller : Controller
        A new controller.
    q0, qd0 : numpy.ndarray, shape (n,)
        The initial state, rad (m) and rad/s.
    options : dict
        The keyword arguments of :func:`chasles.simulate` for this run
        (``duration``, ``control_period``, ``torque_limits``, ``noise``, ``rng``,
        ``stop_at_velocity_limits``).
    started : float
        ``time.perf_counter()`` when preparing began (the row's wall time counts from it).
    """

    spec: RunSpec
    model: SerialRobot
    path: ScrewPath | SequencePath
    plant: Plant
    description: str
    controller: Controller
    q0: np.ndarray
    qd0: np.ndarray
    options: dict
    started: float


@fill
def prepare(spec: RunSpec) -> Prepared:
    """Build the robot, path, plant, controller and initial state of one run (no simulation).

    %(params_spec)s

    Returns
    -------
    Prepared
        ``simulate(p.plant, p.controller, p.q0, p.qd0, **p.options)`` is the run
        :func:`execute` makes; :func:`finish` turns its result into the judged run.
    """
    started = time.perf_counter()
    sim = spec.simulation
    model = build_robot(spec.robot)
    q0 = np.asarray(spec.robot.q0, dtype=float)
    path = controller_path(spec.controller, spec.path, model, q0)
    plant, description = build_plant(
        spec.plant, bare_robot(spec.robot), sim.control_period, spec.robot.friction, spec.robot.locked_joints, q0
    )
    limits: ArrayLike | None = None if sim.torque_limits == "none" else sim.torque_limits
    if isinstance(limits, str):  # "robot": the plant's effort limits, as the simulator applies them
        limits = plant.robot.effort_limits
    controller = build_controller(spec.controller, model, path, torque_limits=limits, obstacles=spec.obstacles)
    qd0 = initial_velocity(model, q0, path, controller)
    options = dict(
        duration=sim.duration,
        control_period=sim.control_period,
        torque_limits=None if sim.torque_limits == "none" else sim.torque_limits,
        noise=sim.noise if any(sim.noise) else None,
        rng=sim.seed,
        # A path that starts beyond the velocity limits is refused by the precheck; run anyway
        # (--no-precheck), it is not stopped at t = 0 and its verdict says velocity_limit.
        stop_at_velocity_limits=bool(np.all(np.abs(qd0) <= plant.robot.velocity_limits)),
    )
    return Prepared(spec, model, path, plant, description, controller, q0, qd0, options, started)


def finish(prepared: Prepared, result: SimulationResult, wall_time: float | None = None) -> Run:
    """Measure and judge a prepared run's :class:`~chasles.simulate.SimulationResult`.

    Parameters
    ----------
    prepared : Prepared
        The run (:func:`prepare`), its controller as the simulation left it
        (its ``diagnostics`` give ``damped_steps``).
    result : SimulationResult
        ``simulate(...)`` of it, or the same run of a batch
        (:meth:`chasles.batch.BatchResult.result`).
    wall_time : float, optional
        The run's wall time, s; default the time since :func:`prepare` began.

    Returns
    -------
    Run
        As :func:`execute` returns.
    """
    from ..sim import metrics
    from ..sim.verdict import judge
    from .spec import Run

    spec, path, plant, controller = prepared.spec, prepared.path, prepared.plant, prepared.controller
    summary = metrics.summary(result, path)
    summary.update(task_summary(result, path, controller))
    summary.update(program_summary(result, path))
    limits_log = getattr(controller, "limits_log", None)
    if limits_log is not None:  # a law with limits: what they did (the verdict says constrained if it relaxed)
        summary["constrained"] = limits_log.message()
    if spec.obstacles:
        from ..algorithms.obstacles import smallest_clearances

        summary["min_clearance_m"] = smallest_clearances(prepared.model, result.q, spec.obstacles).tolist()
    summary.update(scene_summary(result, plant, controller, path))
    verdict = judge(result, summary, plant.robot, spec.simulation.tolerance)
    diagnostics = getattr(controller, "diagnostics", None)
    summary.update(
        status=verdict.status,
        damped_steps=int(getattr(diagnostics, "damped_steps", 0)),
        saturated_samples=int(np.sum(result.saturated)),
        # no ratio for a limit the robot does not have (every velocity limit infinite)
        velocity_ratio=verdict.velocity_ratio if np.any(np.isfinite(plant.robot.velocity_limits)) else math.nan,
        wall_time_s=time.perf_counter() - prepared.started if wall_time is None else wall_time,
    )
    return Run(
        label=spec.label,
        result=result,
        robot=plant.robot,
        path=path,
        summary=summary,
        controller=spec.controller.label,
        plant=spec.plant.label,
        message=verdict.message,
        plant_description=prepared.description,
        obstacles=spec.obstacles,
    )


@fill
def execute(spec: RunSpec, progress: Callable[..., Any] | None = None) -> Run:
    """Build, simulate, measure and judge one run: :func:`finish` of ``simulate`` of :func:`prepare`.

    %(params_spec)s
    progress : callable, optional
        Passed to :func:`chasles.simulate`: ``progress(t)``, the simulated time reached, s.

    Returns
    -------
    Run
        With ``summary`` = :func:`chasles.metrics.summary` plus the verdict's
        ``status``, ``damped_steps``, ``saturated_samples`` and
        ``velocity_ratio``; ``message`` the verdict's.
    """
    from ..sim.closed_loop import simulate

    _warm_up(spec)
    p = prepare(spec)
    result = simulate(p.plant, p.controller, p.q0, p.qd0, progress=progress, **p.options)
    return finish(p, result)


#: The (law, engine, robot) whose compiled kernels a run of this process has loaded (:func:`_warm_up`).
_WARM: set = set()


def _warm_up(spec) -> None:
    """Two control steps of ``spec`` on a throw-away controller, once per law, engine and robot in a process.

    The first run of a law compiles or loads its kernels (seconds); done here, that time is kept out of
    the run's ``wall_time_s``. A warm-up that fails says nothing: the run itself reports it.
    """
    from ..errors import ChaslesError
    from ..sim.closed_loop import simulate

    key = (spec.controller.law, spec.plant.engine, spec.robot)
    if key in _WARM:
        return
    _WARM.add(key)
    try:
        p = prepare(spec)
        options = dict(p.options, duration=min(p.options["duration"], 2 * spec.simulation.control_period))
        simulate(p.plant, p.controller, p.q0, p.qd0, **options)
    except ChaslesError:
        pass
