"""The one builder: a :class:`~chasles.scenario.RunSpec` -> robot, path, controller, plant -> a judged run.

``chasles run``, ``chasles compare`` and ``chasles sweep`` all go through
:func:`execute`, so one spec gives the same numbers to the last digit
whichever command runs it.

Plants are sub-stepped so that their own integration step is at most
:data:`PLANT_STEP` (MuJoCo: :data:`MUJOCO_STEP`) whatever the control rate:
the control rate is what a scenario varies, not the plant's accuracy. The
plant does not enforce joint limits (MuJoCo's limit constraints are off): a
run whose joints leave them ends with status ``"joint_limit"``, reported by
the simulator, instead of being silently held at a stop.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np

from . import laws
from .errors import ScenarioError

__all__ = [
    "MUJOCO_STEP",
    "PLANT_STEP",
    "build_controller",
    "build_path",
    "build_plant",
    "build_robot",
    "execute",
    "initial_velocity",
    "law_path",
    "substeps",
    "with_friction",
]

#: The chasles plant's largest integration (RK4) step, s.
PLANT_STEP = 1e-3
#: MuJoCo's largest step, s: smaller, because a regularised Coulomb friction is applied by
#: :class:`~chasles.plants.MujocoPlant` once per MuJoCo step (held within it), where chasles' RK4
#: evaluates it at every stage; at 0.25 ms RK4 is exact to ~1e-14 rad over 1 s.
MUJOCO_STEP = 2.5e-4


def with_friction(robot, friction: str):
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


@functools.lru_cache(maxsize=16)
def build_robot(spec):
    """The controllers' model robot of a :class:`~chasles.scenario.RobotSpec` (cached per spec).

    Parameters
    ----------
    spec : RobotSpec
        The validated ``[robot]`` table.

    Returns
    -------
    SerialRobot
        The model, with the friction ``spec.friction`` says.

    Raises
    ------
    ScenarioError
        If the URDF cannot be loaded as a serial robot (message prefixed ``robot.urdf:``).
    """
    from . import models

    if spec.model is not None:
        return with_friction(models.by_name(spec.model), spec.friction)
    from .errors import URDFError
    from .urdf import load_urdf

    try:
        robot = load_urdf(spec.urdf, base_link=spec.base_link, tip_link=spec.tip_link)
    except URDFError as exc:
        raise ScenarioError(f"robot.urdf: {exc}") from None
    return with_friction(robot, spec.friction)


def build_path(spec, robot, q0):
    """The :class:`~chasles.paths.ScrewPath` of a :class:`~chasles.scenario.PathSpec`, from the tool at ``q0``.

    Parameters
    ----------
    spec : PathSpec
        The validated ``[path]`` table.
    robot : SerialRobot
        The model (its forward kinematics gives the start pose).
    q0 : array_like, shape (n,)
        Start configuration, rad (m).

    Returns
    -------
    chasles.paths.ScrewPath
        The scenario's path.
    """
    from .scenario import PATH_KINDS

    g0 = robot.fk(np.asarray(q0, dtype=float))
    return PATH_KINDS[spec.kind].build(dict(spec.values), g0)


def law_path(spec, path):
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


def build_controller(spec, model, path, torque_limits=None):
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

    Returns
    -------
    Controller
        A new controller.
    """
    return laws.LAWS[spec.law].build(model, path, spec.kwargs, torque_limits=torque_limits)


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


def build_plant(spec, model, period: float, friction: str = "full"):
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

    Returns
    -------
    plant : RigidBodyPlant or MujocoPlant
    description : str
        E.g. ``"chasles RK4, 2 steps of 0.5 ms per control period"``.
    """
    from . import models
    from .plants import RigidBodyPlant

    robot = model if spec.parameters == "model" else with_friction(models.by_name(spec.parameters), friction)
    if spec.friction_scale != 1.0:
        s = spec.friction_scale
        robot = robot.replace(viscous=robot.viscous * s, coulomb=robot.coulomb * s)
    if spec.payload_mass > 0:
        robot = models.with_payload(robot, spec.payload_mass, spec.payload_com)
    if spec.engine == "mujoco":
        from .plants import MujocoPlant

        k = substeps(period, MUJOCO_STEP)
        plant = MujocoPlant(robot, timestep=period, integrator="RK4", substeps=k, joint_limits=False)
        engine = "MuJoCo RK4"
    else:
        k = substeps(period, PLANT_STEP)
        plant = RigidBodyPlant(robot, substeps=k)
        engine = "chasles RK4"
    return plant, f"{engine}, {k} step{'s' if k > 1 else ''} of {1e3 * period / k:.4g} ms per control period"


def initial_velocity(model, q0, path) -> np.ndarray:
    """Joint velocity at which a run starts: on the path's twist, or at rest for a motion from rest.

    Parameters
    ----------
    model : SerialRobot
        The model.
    q0 : numpy.ndarray, shape (n,)
        Start configuration.
    path : chasles.paths.ScrewPath
        The law's motion.

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``J(q0)^-1 V_d(0)``, rad/s.
    """
    if path.kind in ("accelerating", "pose_to_pose"):
        return np.zeros(model.n)
    return np.linalg.solve(model.jacobian(q0), path.twist(0.0))


def execute(spec):
    """Build, simulate, measure and judge one run.

    Parameters
    ----------
    spec : RunSpec
        The run (:meth:`chasles.scenario.Scenario.runs`, :meth:`chasles.sweep.Sweep.plan`).

    Returns
    -------
    Run
        With ``summary`` = :func:`chasles.metrics.summary` plus the verdict's
        ``status``, ``damped_steps``, ``saturated_samples`` and
        ``velocity_ratio``; ``message`` the verdict's.
    """
    from . import metrics
    from .scenario import Run
    from .simulate import simulate
    from .verdict import judge

    started = time.perf_counter()
    sim = spec.simulation
    model = build_robot(spec.robot)
    q0 = np.asarray(spec.robot.q0, dtype=float)
    path = law_path(spec.controller, build_path(spec.path, model, q0))
    plant, description = build_plant(spec.plant, model, sim.control_period, spec.robot.friction)
    limits = None if sim.torque_limits == "none" else sim.torque_limits
    if isinstance(limits, str):  # "robot": the plant's effort limits, as the simulator applies them
        limits = plant.robot.effort_limits
    controller = build_controller(spec.controller, model, path, torque_limits=limits)
    result = simulate(
        plant,
        controller,
        q0,
        initial_velocity(model, q0, path),
        duration=sim.duration,
        control_period=sim.control_period,
        torque_limits=None if sim.torque_limits == "none" else sim.torque_limits,
        noise=sim.noise if any(sim.noise) else None,
        rng=sim.seed,
    )
    summary = metrics.summary(result, path)
    verdict = judge(result, summary, plant.robot, sim.tolerance)
    diagnostics = getattr(controller, "diagnostics", None)
    summary.update(
        status=verdict.status,
        damped_steps=int(getattr(diagnostics, "damped_steps", 0)),
        saturated_samples=int(np.sum(result.saturated)),
        velocity_ratio=verdict.velocity_ratio,
        wall_time_s=time.perf_counter() - started,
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
        plant_description=description,
    )
