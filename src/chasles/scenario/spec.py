"""The frozen specs of a run: robot, path, controller, plant, simulation, and the judged :class:`Run`.

Plain, picklable, hashable data: :func:`chasles.scenario.load_scenario` makes them from a file,
:func:`chasles.scenario.build.execute` turns one :class:`RunSpec` into a judged :class:`Run`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..caps import SCENARIO_MAX_STEPS
from ..sim.verdict import Tolerance

if TYPE_CHECKING:
    from ..model.robot import SerialRobot
    from ..motion.paths import ScrewPath
    from ..motion.programs import SequencePath
    from ..sim.closed_loop import SimulationResult

__all__ = [
    "FRICTION",
    "MAX_STEPS",
    "ControllerSpec",
    "IdentifySpec",
    "PathSpec",
    "PlantSpec",
    "RobotSpec",
    "Run",
    "RunSpec",
    "SimulationSpec",
]

#: Values of ``robot.friction``: what friction the model (and the plant built from it) keeps.
FRICTION = ("full", "viscous", "none")
#: Default cap on the control steps of one run (:data:`chasles.caps.SCENARIO_MAX_STEPS`).
MAX_STEPS = SCENARIO_MAX_STEPS


# ------------------------------------------------------------------ specs
@dataclass(frozen=True)
class RobotSpec:
    """The validated ``[robot]`` table.

    Attributes
    ----------
    model : str or None
        A built-in model (:data:`chasles.models.MODELS`), or ``None`` for a URDF robot.
    urdf : str or None
        Absolute path of the URDF file.
    tip_link, base_link : str or None
        URDF links.
    friction : str
        One of :data:`FRICTION`.
    start : str or tuple of float
        As written: a named configuration or joint values.
    q0 : tuple of float
        The start configuration, rad (m).
    urdf_sha1 : str or None
        SHA-1 of the URDF file's bytes (what identifies the robot in a sweep).
    locked_joints : tuple of (str, float)
        Joints held fixed (:meth:`chasles.SerialRobot.locked`): name and value,
        rad (m); the robot the controllers and plants see has the others.
    tool : tuple of float or None
        ``[robot] tool``: the tool frame in the tip link's frame, the 16
        entries of a 4x4 pose row by row (m); ``None`` for none.
    start_note : str
        How ``start = "auto"`` chose the start (empty otherwise); not part
        of the spec's identity.
    payload : tuple of float or None
        ``[robot] payload``: the identified payload the model carries, as
        ``(mass, *com, *inertia)`` (13 numbers, kg, m, kg m^2 about the centre
        of mass, tool frame), read from a ``payload.json``; plants built from
        the model do not carry it (their own ``payload_mass`` is the true load).
    """

    model: str | None
    urdf: str | None
    tip_link: str | None
    base_link: str | None
    friction: str
    start: object
    q0: tuple
    urdf_sha1: str | None = None
    locked_joints: tuple = ()
    tool: tuple | None = None
    start_note: str = field(default="", compare=False)
    payload: tuple | None = None

    @property
    def label(self) -> str:
        """The robot's short name: the model, or the URDF file's stem."""
        return self.model or Path(self.urdf).stem  # type: ignore[arg-type]  # a URDF where no model


@dataclass(frozen=True)
class PathSpec:
    """The validated ``[path]`` table: a kind of :data:`PATH_KINDS` and its checked values.

    Attributes
    ----------
    kind : str
    values : tuple of (str, object)
        Key -> checked value (SI units), in the kind's field order.
    """

    kind: str
    values: tuple

    def __getitem__(self, key: str):
        return dict(self.values)[key]


@dataclass(frozen=True)
class ControllerSpec:
    """One validated ``[[controller]]`` table.

    Attributes
    ----------
    law : str
        A key of :data:`chasles.laws.LAWS`.
    label : str
    options : tuple of (str, object)
        The law's options, checked, defaults filled in (``None``: the
        constructor's default).
    """

    law: str
    label: str
    options: tuple

    @property
    def kwargs(self) -> dict:
        """The options as a dict."""
        return dict(self.options)


@dataclass(frozen=True)
class PlantSpec:
    """One validated ``[[plant]]`` table (or one point of a sweep's plant axes).

    Attributes
    ----------
    label : str
    parameters : str
        ``"model"`` (the controllers' model) or a built-in model's name.
    payload_mass : float
        kg, unknown to the controllers.
    payload_com : tuple of float
        m, tool frame.
    friction_scale : float
        Plant friction = model friction * scale.
    engine : str
        ``"chasles"`` or ``"mujoco"``.
    scene : BoltScene or PlaneScene or None
        The scenario's ``[scene]`` (MuJoCo only), its ``point`` relative to
        the tool's start (:mod:`chasles.scenario.scene_table`).
    """

    label: str = "exact model"
    parameters: str = "model"
    payload_mass: float = 0.0
    payload_com: tuple = (0.0, 0.0, 0.0)
    friction_scale: float = 1.0
    engine: str = "chasles"
    scene: Any = None


@dataclass(frozen=True)
class IdentifySpec:
    """The validated ``[identify]`` table: the excitation and the fit of ``chasles identify``.

    Attributes
    ----------
    duration : float
        s of excitation.
    harmonics : int
        Per joint, >= 2.
    periods : int
        Repetitions of the period in ``duration``.
    margin : float
        Fraction of each velocity, acceleration and torque limit kept free.
    position_margin : float
        rad kept inside the joint limits.
    amplitude : float
        Largest excursion of a joint from the start, rad.
    acceleration : tuple of float or None
        Joint acceleration limits, rad/s^2, one per joint (the models carry none); None: unbounded.
    velocity, torque : tuple of float or None
        Joint velocity (rad/s) and torque (N m) limits; None: the robot's.
    bandwidth : float
        Hz, the zero-phase low-pass of the fit.
    friction : str
        ``"model"``, ``"identify"`` or ``"none"`` (:data:`chasles.identify.FRICTION_OPTIONS`).
    torque_noise : float
        N m RMS added to the simulated joint torques the fit sees (a sensor's noise).
    gravity_in_torque : str
        On a Franka arm (``chasles identify --robot franka``): whether the measured joint torque
        ``tau_J`` includes the weight of the arm and payload: ``"included"`` (a real arm's torque
        sensors), ``"excluded"`` (franka-sim, which cancels gravity in its physics and reports the
        torque commanded) or ``"auto"``: included if ``tau_J`` at rest before the motion is nearer
        the model's gravity torque than zero.
    """

    duration: float = 15.0
    harmonics: int = 5
    periods: int = 3
    margin: float = 0.2
    position_margin: float = 0.1
    amplitude: float = 1.0
    acceleration: tuple | None = None
    velocity: tuple | None = None
    torque: tuple | None = None
    bandwidth: float = 10.0
    friction: str = "model"
    torque_noise: float = 0.0
    gravity_in_torque: str = "auto"


@dataclass(frozen=True)
class SimulationSpec:
    """The validated ``[simulation]`` table.

    Attributes
    ----------
    duration : float
        s.
    control_rate : float
        Hz.
    torque_limits : str or tuple of float
        ``"robot"``, ``"none"`` or one limit per joint, N m.
    noise : tuple of float
        Sensor noise standard deviations, rad and rad/s.
    seed : int
    max_steps : int
        Cap on ``duration * control_rate``.
    tolerance : Tolerance
        What the verdict demands.
    """

    duration: float = 4.0
    control_rate: float = 1000.0
    torque_limits: str | float | tuple = "robot"
    noise: tuple = (0.0, 0.0)
    seed: int = 0
    max_steps: int = MAX_STEPS
    tolerance: Tolerance = field(default_factory=Tolerance)

    @property
    def control_period(self) -> float:
        """``1 / control_rate``, s."""
        return 1.0 / self.control_rate


@dataclass(frozen=True)
class RunSpec:
    """One run: everything :func:`chasles.build.execute` needs, as plain frozen data (picklable).

    Attributes
    ----------
    label : str
    robot : RobotSpec
    path : PathSpec
    controller : ControllerSpec
    plant : PlantSpec
    simulation : SimulationSpec
    """

    label: str
    robot: RobotSpec
    path: PathSpec
    controller: ControllerSpec
    plant: PlantSpec
    simulation: SimulationSpec


#: The default summary of a Run: None, typed Any so that the field keeps its dict type.
_NO_SUMMARY: Any = None


@dataclass(frozen=True)
class Run:
    """One finished run: the result, what it was measured against, and its verdict.

    The one run type of chasles: :func:`chasles.build.execute` makes it, the
    command line, :mod:`chasles.plot` and :mod:`chasles.report` draw it
    (:func:`chasles.plot.as_runs` makes one from a dict or any object with
    these attributes).

    Attributes
    ----------
    label : str
        Legend entry: the controller's label, with ``" / plant"`` when the
        scenario has several plants.
    result : SimulationResult
        The closed-loop run.
    robot : SerialRobot
        The plant's (true) robot.
    path : chasles.paths.ScrewPath
        The desired motion the controller followed.
    summary : dict or None
        :func:`chasles.metrics.summary` of the run, with the verdict's
        ``status`` and the columns ``damped_steps``, ``saturated_samples`` and
        ``velocity_ratio``.
    controller : str
        The controller's label.
    plant : str
        The plant's label.
    message : str
        The verdict's message (empty when ``ok``).
    plant_description : str
        The plant as built, with its integrator step.
    """

    label: str
    result: SimulationResult
    robot: SerialRobot
    path: ScrewPath | SequencePath
    summary: dict[str, Any] = _NO_SUMMARY  # None until the run is measured (scenario.build.finish)
    controller: str = ""
    plant: str = ""
    message: str = ""
    plant_description: str = ""

    @property
    def status(self) -> str:
        """The verdict's status (the engine's when there is no summary)."""
        return self.summary["status"] if self.summary else getattr(self.result, "status", "ok")

    @property
    def ok(self) -> bool:
        """Whether the verdict is ``"ok"``."""
        return self.status == "ok"
