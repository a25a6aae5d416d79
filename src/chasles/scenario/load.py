"""Scenario files: a robot, a screw motion, controllers and plants, as TOML, parsed into typed specs.

A scenario is validated as a whole before anything runs, one check per key
(:mod:`chasles.fields`); every error is one line naming the key, the bad
value and what is allowed (:class:`~chasles.errors.ScenarioError`, a
``ValueError``). The result is a frozen :class:`Scenario` of frozen specs
(:class:`RobotSpec`, :class:`PathSpec`, :class:`ControllerSpec`,
:class:`PlantSpec`, :class:`SimulationSpec`); :meth:`Scenario.runs` lists its
runs (controllers x plants) as :class:`RunSpec`, which
:func:`chasles.build.execute` turns into a :class:`Run` — the same code a
sweep uses.

The format (every key, with its default)::

    title = "..."                       # optional

    [robot]
    model = "puma560"                   # a built-in model (chasles models), or
    # urdf = "arm.urdf"                 # a URDF file (relative to the scenario file)
    # tip_link = "tool0"                # with base_link = "..." optional
    start = "qn"                        # a named configuration, a list of n joint values, or "auto"
    # tool = { xyz = [0, 0, 0.1], rpy = [0, 0, 0] }   # tool frame after the tip link (m, rad), or a 4x4
    friction = "full"                   # full | viscous | none: which of the model's friction to keep

    [path]
    kind = "helix"                      # line | circle | helix | pose_to_pose  (PATH_KINDS)
    # Positions are relative to the tool's start position (base-frame axes):
    point = [0.0, -0.1, 0.0]            # helix: a point on the axis
    axis = [0.0, 0.0, 1.0]              # helix, circle
    pitch = 0.02                        # helix, m/rad
    rate = 1.0                          # helix, circle: rad/s
    # centre = [...]                    # circle: a point on the axis
    # direction = [...], speed = 0.1    # line
    # translation = [...], rotation = [...], duration = 2.0, timing = "quintic"   # pose_to_pose
    # timing = "time-optimal"           # pose_to_pose, program: the fastest under [limits] (chasles.paths.time_optimal;
    #                                   # a program never faster than its feeds)
    # timing = "time-optimal", span = 6.28   # line, circle, helix: the first span s of the path, fastest
    #                                   # (not six joints, or a reduced task: along each law's own joint path)

    [limits]                            # only with timing = "time-optimal"; the robot's own limits times:
    velocity_scale = 1.0                # factor on its velocity_limits
    torque_scale = 1.0                  # factor on its effort_limits
    # acceleration = [...]              # rad/s^2 (m/s^2), one per joint; none by default
    friction = true                     # count the model's friction in the torque limits

    [gcode]                             # only with kind = "program" and a G-code file
    tool_lengths = { 1 = 0.05 }         # G43 H1: tool 1's length, m, along the tool axis

    [[controller]]                      # one or more
    law = "stabilized"                  # a key of chasles.laws.LAWS
    gain = 10.0                         # the law's options (chasles.laws), defaults there
    # label = "..."

    [[plant]]                           # zero or more; default: the model itself
    label = "exact model"
    # parameters = "model"              # or a built-in model for the plant's parameters
    # payload_mass = 2.0                # kg, unknown to the controllers
    # payload_com = [0.0, 0.0, 0.05]    # m, tool frame
    # friction_scale = 1.0              # plant friction = model friction * scale
    # engine = "chasles"                # or "mujoco"

    # [scene]                           # optional, MuJoCo plants only (chasles.scenario.scene_table)
    # kind = "bolt"                     # bolt | plane: a threaded bolt, a surface
    # point = [0.0, 0.0, -0.0005]       # m from the tool start; axis / normal, pitch, length, friction ...
    # offset = [0.0005, 0.0, 0.0]       # m and tilt_deg: the true scene, unknown to the controller

    [simulation]
    duration = 4.0                      # s (a program's own duration for kind = "program")
    control_rate = 1000.0               # Hz
    torque_limits = "robot"             # "robot", "none" or a list of n values (N m)
    noise = [0.0, 0.0]                  # sensor noise std: rad, rad/s
    seed = 0
    max_steps = 1000000                 # cap on duration * control_rate (memory: ~0.4 kB a step)
    tolerance = {position_mm = 10.0, orientation_deg = 5.0, saturation_fraction = 0.01, sigma_min = 1e-3}
    # with a [scene]: contact_force_max_N, contact_torque_max_Nm (default no limit): jammed / overloaded

The tolerances decide a run's verdict (:mod:`chasles.verdict`).

Every number is checked where it is parsed against its range and its cap
(:mod:`chasles.caps`: a path's rate, speed and acceleration, distances,
durations, the control rate, gains, payload, friction scale, noise), and a
path's motion against the builder's own bounds from the tool's start pose
(:attr:`PathKind.bound`), so that nothing the parser accepts overflows or is
refused later: ``rate = 1e300`` is ``path.rate = 1e+300: expected a positive
number between 1e-09 and 1000``, before any work.

Extending: a new path kind is one :class:`PathKind` in :data:`PATH_KINDS`
(its fields and its builder); a new law one entry of
:data:`chasles.laws.LAWS`; a new robot, plant or simulation key one
:class:`~chasles.fields.Field` in :func:`_robot_fields`, :func:`_plant_fields`
or :func:`_simulation_fields` and the line of :mod:`chasles.build` that uses
it.
"""

from __future__ import annotations

import hashlib
import math
import os
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._docstrings import fill
from ..caps import (
    SCENARIO_MAX_CONTROL_RATE,
    SCENARIO_MAX_DISTANCE,
    SCENARIO_MAX_DURATION,
    SCENARIO_MAX_FRICTION_SCALE,
    SCENARIO_MAX_NOISE,
    SCENARIO_MAX_PAYLOAD,
    SIMULATION_MAX_STEPS,
)
from ..errors import ChaslesError, ScenarioError
from ..sim.verdict import Tolerance

if TYPE_CHECKING:
    from ..model.robot import SerialRobot
from . import laws
from .fields import (
    REQUIRED,
    Field,
    Invalid,
    check_table,
    choice,
    fail,
    file_path,
    integer,
    number,
    resolve_files,
    string,
    vector,
)
from .obstacle_tables import parse_obstacles
from .path_kinds import (
    GCODE_FIELDS,
    LIMIT_FIELDS,
    PATH_KINDS,
    TIME_OPTIMAL,
    is_timed,
    program_duration,
    time_optimal_path,
)
from .scene_table import parse_scene
from .spec import (
    FRICTION,
    MAX_STEPS,
    ControllerSpec,
    IdentifySpec,
    PathSpec,
    PlantSpec,
    RobotSpec,
    RunSpec,
    SimulationSpec,
)

__all__ = [
    "FILE_KINDS",
    "TOLERANCE_FIELDS",
    "Scenario",
    "ScenarioError",
    "check_file_kinds",
    "load_scenario",
    "parse_scenario",
    "scenario_from_dict",
]

#: The keys of ``[simulation] tolerance``, with their defaults (those of :class:`~chasles.sim.verdict.Tolerance`).
TOLERANCE_FIELDS = {
    "position_mm": Field(number(positive=True), default=Tolerance.position_mm, doc="largest peak position error, mm"),
    "orientation_deg": Field(
        number(positive=True), default=Tolerance.orientation_deg, doc="largest peak orientation error, deg"
    ),
    "saturation_fraction": Field(
        number(nonnegative=True, maximum=1.0),
        default=Tolerance.saturation_fraction,
        doc="largest fraction of samples with a clipped torque",
    ),
    "sigma_min": Field(
        number(nonnegative=True),
        default=Tolerance.sigma_min,
        doc="smallest allowed singular value of J along the run (default the twist laws' threshold)",
    ),
    "contact_force_max_N": Field(
        number(positive=True), default=math.inf, doc="largest contact force on the tool in a [scene], N"
    ),
    "contact_torque_max_Nm": Field(
        number(positive=True), default=math.inf, doc="largest contact torque about the tool point in a [scene], N m"
    ),
}

#: The top-level keys of a scenario file ([[obstacle]]: scenario.obstacle_tables; [scene]: scenario.scene_table).
_TOP_KEYS = (
    "title",
    "robot",
    "path",
    "gcode",
    "limits",
    "controller",
    "plant",
    "simulation",
    "identify",
    "obstacle",
    "scene",
)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: frozen specs, ready for :func:`run_scenario`.

    Attributes
    ----------
    title : str
    robot : RobotSpec
    path : PathSpec
    controllers : tuple of ControllerSpec
    plants : tuple of PlantSpec
    simulation : SimulationSpec
    source : str
        Where the scenario came from (a file name), for messages.
    base_dir : pathlib.Path
        Directory relative file names were resolved against.
    text : str
        The TOML text the scenario was parsed from.
    identify : IdentifySpec
        The ``[identify]`` table (defaults where absent), for ``chasles identify``.
    obstacles : tuple of Plane or Sphere
        The ``[[obstacle]]`` tables (:mod:`chasles.scenario.obstacle_tables`), in the file's order.
    """

    title: str
    robot: RobotSpec
    path: PathSpec
    controllers: tuple
    plants: tuple
    simulation: SimulationSpec
    source: str = "<scenario>"
    base_dir: Path = Path(".")
    text: str = ""
    identify: IdentifySpec = field(default_factory=IdentifySpec)
    obstacles: tuple = ()

    def with_controllers(self, tables: list) -> Scenario:
        """This scenario with other controllers, checked as ``[[controller]]`` tables would be.

        Parameters
        ----------
        tables : list of dict
            Controller tables, e.g. ``[{"law": "tracking", "label": "screw tracking"}]``.

        Returns
        -------
        Scenario
            A new scenario; this one is unchanged.
        """
        return replace(
            self, controllers=_parse_controllers(tables, "controller", self.source, self.path, free_roll=False)
        )

    def runs(self) -> list[RunSpec]:
        """Every run of the scenario, controllers outermost.

        Returns
        -------
        list of RunSpec
            ``len(controllers) * len(plants)`` runs.
        """
        several = len(self.plants) > 1
        return [
            RunSpec(
                f"{c.label} / {p.label}" if several else c.label,
                self.robot,
                self.path,
                c,
                p,
                self.simulation,
                obstacles=self.obstacles,
            )
            for c in self.controllers
            for p in self.plants
        ]


# ------------------------------------------------------------------ fields
def _robot_fields() -> dict:
    """The keys of ``[robot]`` (``start`` is checked against the robot, once it is built)."""
    return {
        "model": Field(choice(_model_names()), default=None),
        "urdf": Field(file_path("URDF file"), default=None),
        "tip_link": Field(string("a link name"), default=None),
        "base_link": Field(string("a link name"), default=None),
        "friction": Field(choice(FRICTION), default="full"),
        "locked_joints": Field(_locked_joints, default=()),
        "tool": Field(_tool, default=None),
        "payload": Field(file_path("payload file"), default=None),
    }


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    """URDF's ``rpy``: ``Rz(y) Ry(p) Rx(r)``."""
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _tool(v):
    """``[robot] tool``: ``{ xyz = [...], rpy = [...] }`` (m, rad, as a URDF origin) or a 4x4 pose, as 16 floats."""
    from .. import se3

    if isinstance(v, dict):
        unknown = sorted(set(v) - {"xyz", "rpy"})
        if unknown:
            raise Invalid(_tool.expected, f".{unknown[0]}", v[unknown[0]])  # type: ignore[attr-defined]  # a function attribute
        g = np.eye(4)
        for key in ("xyz", "rpy"):
            try:
                x = vector(3, maximum=SCENARIO_MAX_DISTANCE if key == "xyz" else 1e3)(v.get(key, [0.0, 0.0, 0.0]))
            except Invalid:
                raise Invalid("three finite numbers", f".{key}", v.get(key)) from None
            if key == "xyz":
                g[:3, 3] = x
            else:
                g[:3, :3] = _rpy(*x)
        return tuple(g.ravel().tolist())
    try:
        g = se3.check_pose(np.array(v, dtype=float), "tool")
    except (ValueError, TypeError):
        raise Invalid(_tool.expected) from None  # type: ignore[attr-defined]  # a function attribute
    if g.shape != (4, 4) or np.max(np.abs(g[:3, 3])) > SCENARIO_MAX_DISTANCE:
        raise Invalid(_tool.expected)  # type: ignore[attr-defined]  # a function attribute
    return tuple(np.asarray(g, dtype=float).ravel().tolist())


_tool.expected = "{ xyz = [x, y, z], rpy = [roll, pitch, yaw] } (m, rad) or a 4x4 rigid transform"  # type: ignore[attr-defined]  # a function attribute


def _locked_joints(v):
    """``[robot] locked_joints``: a table joint name -> value (rad or m), as sorted plain pairs."""
    if not isinstance(v, dict):
        raise Invalid("a table of joint name = value (rad or m), e.g. { panda_joint3 = 0.0 }")
    finite = number()
    for k, x in v.items():
        try:
            finite(x)
        except Invalid:
            raise Invalid("a finite joint value (rad or m)", f".{k}", x) from None
    return tuple(sorted((str(k), float(x)) for k, x in v.items()))


_locked_joints.expected = "a table of joint name = value (rad or m)"  # type: ignore[attr-defined]  # a function attribute


def _model_names() -> list:
    from ..model import library as models

    return sorted(models.MODELS)


def _torque_limits(n: int) -> Callable:
    text = f"'robot', 'none' or a list of {n} positive numbers (N m)"
    as_vector = vector(n)

    def convert(v):
        if isinstance(v, str):
            if v not in ("robot", "none"):
                raise Invalid(text)
            return v
        try:
            lim = as_vector(v)
        except Invalid:
            raise Invalid(text) from None
        if any(x <= 0 for x in lim):
            raise Invalid(text)
        return lim

    convert.expected = text  # type: ignore[attr-defined]  # a function attribute
    return convert


def _noise(v):
    out = vector(2)(v)
    if any(x < 0 or x > SCENARIO_MAX_NOISE for x in out):
        raise Invalid(f"two standard deviations between 0 and {SCENARIO_MAX_NOISE:g} (rad, rad/s)")
    return out


_noise.expected = f"a list of 2 finite numbers: standard deviations between 0 and {SCENARIO_MAX_NOISE:g} (rad, rad/s)"  # type: ignore[attr-defined]  # a function attribute


def _plant_fields(n: int) -> dict:
    """The keys of a ``[[plant]]`` table (and of a sweep's plant axes), for an ``n``-joint robot."""
    from ..model import library as models

    same_n = ["model"] + [k for k in sorted(models.MODELS) if models.by_name(k).n == n]
    return {
        "label": Field(string(), default=None),
        "parameters": Field(choice(same_n), default="model"),
        "payload_mass": Field(number(nonnegative=True, maximum=SCENARIO_MAX_PAYLOAD), default=0.0, doc="kg"),
        "payload_com": Field(vector(3, maximum=SCENARIO_MAX_DISTANCE), default=(0.0, 0.0, 0.0), doc="m, tool frame"),
        "friction_scale": Field(number(nonnegative=True, maximum=SCENARIO_MAX_FRICTION_SCALE), default=1.0),
        "engine": Field(choice(("chasles", "mujoco")), default="chasles"),
    }


def _simulation_fields(n: int) -> dict:
    """The keys of ``[simulation]`` (and of a sweep's simulation axes), for an ``n``-joint robot."""
    return {
        "duration": Field(number(positive=True, maximum=SCENARIO_MAX_DURATION), default=4.0, doc="s"),
        "control_rate": Field(number(positive=True, maximum=SCENARIO_MAX_CONTROL_RATE), default=1000.0, doc="Hz"),
        "torque_limits": Field(_torque_limits(n), default="robot"),
        "noise": Field(_noise, default=(0.0, 0.0)),
        "seed": Field(integer(0, maximum=2**63 - 1), default=0),
        "max_steps": Field(integer(1, maximum=SIMULATION_MAX_STEPS), default=MAX_STEPS),
    }


def _check_simulation(sim: SimulationSpec, source: str, where: str = "simulation.control_rate") -> None:
    """The checks across ``[simulation]`` keys: a period within the duration, at most ``max_steps`` steps."""
    if sim.control_period > sim.duration:
        fail(source, where, sim.control_rate, "a rate whose period is shorter than the duration")
    steps = sim.duration * sim.control_rate
    if steps > sim.max_steps:
        fail(
            source,
            where,
            sim.control_rate,
            f"at most simulation.max_steps = {sim.max_steps} control steps in {sim.duration:g} s "
            f"(this rate gives {steps:.3g}); raise max_steps to run it",
        )


# ------------------------------------------------------------------ files a scenario names
#: What each file key of a scenario must be: (the kind, its file name endings, a text file or XML).
FILE_KINDS = {
    ("robot", "urdf"): ("URDF file", (".urdf", ".xml"), "xml"),
    ("robot", "payload"): ("payload file", (".json",), "text"),
    ("path", "file"): (
        "G-code program",
        (".ngc", ".nc", ".gcode", ".gc", ".g", ".tap", ".cnc", ".mpf", ".spf", ".eia", ".iso", ".ptp", ".txt"),
        "text",
    ),
}
#: Folders of the kernel's and devices' pseudo-files: never a scenario's file, whatever its name.
_PSEUDO = ("/proc", "/sys", "/dev")
_SNIFF = 4096


def check_file_kinds(values: dict, where: str, source: str) -> None:
    """Refuse a file a scenario names that is not the kind its key claims, without echoing the file's content.

    A key of :data:`FILE_KINDS` must name a regular file (not a device, a pipe or a file of ``/proc``,
    ``/sys`` or ``/dev``) whose real name (symbolic links followed) ends as that kind's files do, and whose
    first bytes are those of that kind: text without NUL bytes (a program), or XML starting with ``<`` (a
    URDF). Only the file's name, its size and a byte offset appear in messages.

    Parameters
    ----------
    values : dict
        A table's checked values, file keys already absolute (:func:`~chasles.scenario.fields.resolve_files`).
    where : str
        The table's name, ``"robot"`` or ``"path"``.
    source : str
        The scenario file, as messages name it.

    Raises
    ------
    ScenarioError
        Naming the key, the file and what was expected.
    """
    import os
    import stat

    for (table, key), (kind, endings, content) in FILE_KINDS.items():
        if table != where or values.get(key) is None:
            continue
        name = Path(values[key])

        def refuse(why: str, name=name, key=key, kind=kind):
            raise ScenarioError(f"{source}: {where}.{key} = {str(name)!r}: expected a {kind}: {why}")

        real = Path(os.path.realpath(name))
        if any(str(real) == d or str(real).startswith(d + "/") for d in _PSEUDO):
            refuse(f"{real} is a file of the system ({real.parts[1]}), not one of a scenario")
        try:
            info = real.stat()
        except OSError as exc:
            refuse(f"cannot read it ({exc.strerror})")
        if not stat.S_ISREG(info.st_mode):
            refuse("not a regular file")
        if real.suffix.lower() not in endings:
            refuse(f"its name {real.name!r} does not end with one of {', '.join(endings)}")
        try:
            with open(real, "rb") as f:
                head = f.read(_SNIFF)
        except OSError as exc:
            refuse(f"cannot read it ({exc.strerror})")
        problem = _sniff(head, content)
        if problem:
            refuse(problem)


def _sniff(head: bytes, content: str) -> str | None:
    """What is wrong with a file's first bytes for its kind (``"text"`` or ``"xml"``), or None."""
    nul = head.find(b"\0")
    if nul >= 0:
        return f"a binary file (a NUL byte at byte {nul})"
    if content == "xml":
        body = head.removeprefix(b"\xef\xbb\xbf").lstrip()
        if body and not body.startswith(b"<"):
            return "not XML (it does not start with '<')"
    return None


# ------------------------------------------------------------------ parsing
def _load_toml(path, what: str = "scenario") -> tuple[dict, str]:
    """The parsed tables and the text of a TOML file."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such {what} file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None
    return _parse_toml(text, str(path)), text


def _parse_toml(text: str, source: str) -> dict:
    """``tomllib.loads`` with its failures as one-line :class:`ScenarioError`."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{source}: not a scenario: arrays or tables nested too deeply to parse") from None


@fill
def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read and validate a scenario file.

    Parameters
    ----------
    path : str or pathlib.Path
        The scenario's TOML file; relative file names in it are resolved
        against its directory.

    %(returns_scenario)s

    Raises
    ------
    ScenarioError
        If the file is missing, not TOML, or any key is unknown or invalid.
    """
    return _read_file(path, "scenario", scenario_from_dict)


@fill
def parse_scenario(text: str, source: str = "<scenario>", base_dir: str | os.PathLike[str] | None = None) -> Scenario:
    """Validate a scenario given as TOML text; see :func:`load_scenario`.

    %(params_toml_text)s

    %(returns_scenario)s

    Raises
    ------
    ScenarioError
        If the text is not TOML, or any key is unknown or invalid.
    """
    return scenario_from_dict(_parse_toml(text, source), source=source, base_dir=base_dir, text=text)


def _read_file(path, what: str, from_dict):
    """``from_dict`` of a TOML file (a scenario's or a sweep's), its relative names against its directory."""
    data, text = _load_toml(path, what)
    return from_dict(data, source=str(path), base_dir=Path(path).parent, text=text)


def _read_payload(path, source: str) -> tuple:
    """``[robot] payload``: a ``payload.json`` as ``(mass, *com, *inertia)``."""
    from ..errors import ArgumentError
    from ..sim.identify import load

    try:
        p = load(path)
    except ArgumentError as exc:
        fail(source, "robot.payload", str(path), f"a payload.json of chasles identify ({exc})")
    if not p.mass > 0:
        fail(source, "robot.payload", str(path), f"a payload of positive mass, got {p.mass!r} kg")
    return (p.mass, *p.com.tolist(), *p.inertia.ravel().tolist())


def _parse_robot(table, source: str, base_dir: Path) -> tuple[RobotSpec, SerialRobot]:
    """The ``[robot]`` table as a :class:`RobotSpec`, and the model robot it names.

    ``start = "auto"`` gives a provisional start (the first of :func:`chasles.precheck.start_seeds`),
    which :func:`_parse_robot_and_path` replaces by the start it finds.
    """
    from .build import build_robot

    if table is None:
        raise ScenarioError(f"{source}: the [robot] table is missing")
    fields = _robot_fields()
    v = resolve_files(check_table(table, fields, "robot", source, extra=("start",)), fields, "robot", source, base_dir)
    check_file_kinds(v, "robot", source)
    if (v["model"] is None) == (v["urdf"] is None):
        raise ScenarioError(f"{source}: [robot] needs exactly one of model = '...' or urdf = '...'")
    digest = None
    if v["model"] is not None:
        for key in ("tip_link", "base_link"):
            if v[key] is not None:
                raise ScenarioError(f"{source}: robot.{key} applies only to a URDF robot")
    else:
        digest = hashlib.sha1(Path(v["urdf"]).read_bytes()).hexdigest()
    locked = v["locked_joints"]
    spec = RobotSpec(
        v["model"], v["urdf"], v["tip_link"], v["base_link"], v["friction"], None, (), digest, locked, v["tool"]
    )
    if v["payload"] is not None:
        spec = replace(spec, payload=_read_payload(v["payload"], source))
    try:
        robot = build_robot(spec)
    except ScenarioError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    except ValueError as exc:  # robot.locked(): an unknown joint, a value outside its limits
        fail(source, "robot.locked_joints", dict(locked), str(exc))
    start = table.get("start", "qn" if "qn" in robot.configurations else None)
    if start is None:
        raise ScenarioError(
            f'{source}: robot.start is missing: expected a named configuration, {robot.n} values or "auto"'
        )
    if isinstance(start, str) and start == "auto" and "auto" not in robot.configurations:
        from .precheck import start_seeds

        q0 = start_seeds(robot)[0][1]
    elif isinstance(start, str):
        if start not in robot.configurations:
            fail(
                source,
                "robot.start",
                start,
                f'one of {sorted(robot.configurations)}, a list of {robot.n} numbers or "auto"',
            )
        q0 = np.array(robot.configurations[start], dtype=float)
    else:
        q0 = np.array(Field(vector(robot.n)).check(start, "robot.start", source))
    if not robot.within_limits(q0):
        fail(
            source,
            "robot.start",
            q0.round(6).tolist(),
            f"joint values within [{robot.lower.tolist()}, {robot.upper.tolist()}]",
        )
    start = start if isinstance(start, str) else tuple(q0.tolist())
    return replace(spec, start=start, q0=tuple(q0.tolist())), robot


def _parse_path(table, source: str, base_dir: Path, g0, gcode=None, limits=None) -> PathSpec:
    """The ``[path]`` table as a :class:`PathSpec`, its motion from the tool's start pose ``g0`` within the caps.

    ``gcode``: the ``[gcode]`` table (``tool_lengths``), for a G-code program only; ``limits``: the
    ``[limits]`` table, for ``timing = "time-optimal"`` only.
    """
    if table is None:
        raise ScenarioError(f"{source}: the [path] table is missing")
    if not isinstance(table, dict):
        fail(source, "path", table, "a table")
    kind = Field(choice(sorted(PATH_KINDS))).check(table.get("kind"), "path.kind", source)
    pk = PATH_KINDS[kind]
    values = check_table({k: x for k, x in table.items() if k != "kind"}, pk.fields, "path", source)
    values = resolve_files(values, pk.fields, "path", source, base_dir)
    check_file_kinds(values, "path", source)
    if gcode is not None:
        if kind != "program" or values.get("file") is None:
            fail(source, "gcode", gcode, "no [gcode] table: it belongs to [path] kind = 'program' with a G-code file")
        values.update(check_table(gcode, GCODE_FIELDS, "gcode", source))
    problem = pk.check(values) if pk.check else None
    problem = problem or (pk.bound(values, g0) if pk.bound else None)  # the caps, once the fields are sound
    if problem:
        fail(source, f"path.{problem[0]}", table.get(problem[0]), problem[1])
    if values.get("timing") == TIME_OPTIMAL:
        values["limits"] = tuple(check_table(limits or {}, LIMIT_FIELDS, "limits", source).items())
    elif limits is not None:
        fail(source, "limits", limits, f"no [limits] table: it belongs to [path] timing = {TIME_OPTIMAL!r}")
    return PathSpec(kind, tuple(values.items()))


def _check_time_optimal(path: PathSpec, robot: RobotSpec, model, source: str, controllers=()) -> None:
    """A time-optimal path is timed here once (its limits against the robot, a timing that exists), before any run.

    A controller whose law takes its own joint path (not six joints, or a reduced task) has its path
    timed along it (:func:`chasles.scenario.build.controller_path`, kept for the run).
    """
    from .build import controller_path
    from .law_timing import law_timed

    values = dict(path.values)
    if values.get("timing") != TIME_OPTIMAL:
        return
    acc = dict(values["limits"]).get("acceleration")
    if acc is not None and len(acc) != model.n:
        fail(source, "limits.acceleration", list(acc), f"{model.n} positive numbers, one per joint of {model.name!r}")
    q0 = np.asarray(robot.q0, dtype=float)
    own = [c for c in controllers if law_timed(c, path, model.n)]
    for c in own:
        try:
            controller_path(c, path, model, q0)
        except ScenarioError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
    if own and len(own) == len(controllers):
        return
    try:
        time_optimal_path(values, model, q0, PATH_KINDS[path.kind].build(values, model.fk(q0)))
    except ChaslesError as exc:
        fail(source, "path.timing", TIME_OPTIMAL, f"a timing the robot's limits allow: {exc}")


def _parse_robot_and_path(data: dict, source: str, base_dir: Path) -> tuple[RobotSpec, SerialRobot, PathSpec]:
    """``[robot]`` and ``[path]`` (a scenario's or a sweep's): the robot's spec, its model and the path's spec.

    The start is checked against each controller's task (regular there); ``start = "auto"`` is
    found here (:func:`chasles.precheck.find_start`) for the scenario's controllers and simulation.
    """
    robot, model = _parse_robot(data.get("robot"), source, base_dir)
    g0 = model.fk(np.asarray(robot.q0, dtype=float))  # the tool's start: what the path's positions are from
    path = _parse_path(data.get("path"), source, base_dir, g0, data.get("gcode"), data.get("limits"))
    controllers = _start_controllers(data, source, path)
    _check_tasks(controllers, model.n, source)
    if robot.start == "auto" and "auto" not in model.configurations:
        robot = _auto_start(robot, model, data, path, controllers, source)
        g0 = model.fk(np.asarray(robot.q0, dtype=float))
        path = _parse_path(data.get("path"), source, base_dir, g0, data.get("gcode"), data.get("limits"))
    _check_start_sigma(robot, model, controllers, source)
    _check_time_optimal(path, robot, model, source, controllers)
    return robot, model, path


def _start_controllers(data: dict, source: str, path: PathSpec) -> tuple:
    """The controllers the start is checked for: the scenario's (or a sweep's), or none if they do not parse.

    A bad controller table is reported where the controllers are parsed, after the robot and path.
    """
    tables = data.get("controller")
    sweep = data.get("sweep")
    if tables is None and isinstance(sweep, dict):
        tables = sweep.get("controllers")
    try:
        return _parse_controllers(tables, "controller", source, path, free_roll=False)
    except ScenarioError:
        return ()


def _check_tasks(controllers, n: int, source: str) -> None:
    """Every controller's task fits the arm (a 2-joint arm names its task): refused before any work."""
    from ..errors import PrecheckError
    from .precheck import controller_task

    for c in controllers:
        try:
            controller_task(c, n)
        except PrecheckError as exc:
            raise ScenarioError(f"{source}: {exc}") from None


def _check_start_sigma(robot: RobotSpec, model, controllers, source: str) -> None:
    """The start is regular in the rows each controller controls (the arm's default task without controllers)."""
    from ..algorithms.ik import _task_jacobian
    from ..algorithms.task import task_rows
    from ..control import SINGULAR_THRESHOLD
    from .precheck import controller_task

    q0 = np.asarray(robot.q0, dtype=float)
    if controllers:
        tasks = {controller_task(c, model.n)[0] for c in controllers}
    else:
        tasks = {task_rows(None, model.n)} if model.n >= 3 else set()
    for rows in sorted(tasks):
        sigma = float(np.linalg.svd(_task_jacobian(model, q0, rows)[0], compute_uv=False)[-1])
        if sigma < SINGULAR_THRESHOLD:
            what = "J" if len(rows) == 6 else "the controlled rows of J"
            fail(
                source,
                "robot.start",
                q0.round(6).tolist() if robot.start != "auto" else "auto",
                f"a non-singular configuration (smallest singular value of {what} is {sigma:.3g} < "
                f"{SINGULAR_THRESHOLD})",
            )


def _auto_start(robot: RobotSpec, model, data: dict, path: PathSpec, controllers, source: str) -> RobotSpec:
    """``start = "auto"``: the start :func:`chasles.precheck.find_start` finds, or the reason there is none."""
    from .precheck import find_start, run_torque_limits, scenario_motions

    if not controllers:
        raise ScenarioError(f'{source}: robot.start = "auto" needs the controllers, to check their tasks')
    sim = _parse_simulation(data.get("simulation", {}), source, model.n)
    choice = find_start(
        model,
        scenario_motions(robot, path, controllers),
        sim.duration,
        sim.control_period,
        named=_srdf_configurations(robot, model),
        sigma_threshold=sim.tolerance.sigma_min,
        admissible=_path_admissible(path, model),
        torque_limits=run_torque_limits(sim, model),
    )
    if not choice.found:
        raise ScenarioError(f'{source}: robot.start = "auto": {choice.message}')
    return replace(robot, q0=tuple(choice.q0.tolist()), start_note=f'robot.start = "auto": {choice.message}')  # type: ignore[union-attr]  # found


def _srdf_configurations(robot: RobotSpec, model) -> dict:
    """The named configurations an SRDF next to a URDF robot gives (example-robot-data's layout), else none."""
    if robot.urdf is None:
        return {}
    from ..model.library.srdf import srdf_configurations

    return srdf_configurations(robot.urdf, model)


def _path_admissible(path: PathSpec, model):
    """``q0 -> reason``: the path's own caps from the tool pose at ``q0`` (empty when they hold), or None."""
    bound = PATH_KINDS[path.kind].bound
    if bound is None:
        return None

    def admissible(q0) -> str:
        problem = bound(dict(path.values), model.fk(np.asarray(q0, dtype=float)))
        return f"path.{problem[0]}: {problem[1]}" if problem else ""

    return admissible


def _parse_title(data: dict, source: str, default: str) -> str:
    """The optional top-level ``title``."""
    title = data.get("title", default)
    if not isinstance(title, str):
        fail(source, "title", title, "a string")
    return title


def _parse_controller(table, where: str, source: str, path_kind: str, timed: bool) -> ControllerSpec:
    """One ``[[controller]]`` table (or one entry of ``sweep.controllers``) as a :class:`ControllerSpec`."""
    if not isinstance(table, dict):
        fail(source, where, table, "a table")
    name = Field(choice(list(laws.LAWS))).check(table.get("law", REQUIRED), f"{where}.law", source)
    law = laws.LAWS[name]
    if not law.follows_kind(path_kind, timed):
        able = ", ".join(k for k, x in laws.LAWS.items() if x.follows_kind(path_kind, timed))
        why = (
            f"{name} follows only path kinds {list(law.path_kinds)}"
            if law.path_kinds
            else "the geodesic laws follow constant-twist screws"
        )
        what = f"time-optimal {path_kind}" if timed and not PATH_KINDS[path_kind].timed else path_kind
        fail(source, f"{where}.law", name, f"a law that follows a {what} path ({able}): {why}")
    fields = {"label": Field(string(), default=name), **law.options}
    values = check_table({k: x for k, x in table.items() if k != "law"}, fields, where, source)
    problem = law.check(values) if law.check else None
    if problem:
        fail(source, f"{where}.{problem[0]}", values[problem[0]], problem[1])
    label = values.pop("label")
    return ControllerSpec(name, label, tuple(values.items()))


def _check_free_roll(path: PathSpec, controllers, source: str, where: str = "controller") -> None:
    """A program with ``orientation = "free-roll"`` leaves the roll free: only laws with a ``task`` follow it."""
    if path.kind != "program" or dict(path.values).get("orientation") != "free-roll":
        return
    for i, c in enumerate(controllers):
        law = laws.LAWS[c.law]
        if "task" not in law.options or c.law == "segmented":
            able = ", ".join(k for k, x in laws.LAWS.items() if "task" in x.options and k != "segmented")
            fail(source, f"{where}[{i}].law", c.law, f"a law that leaves the roll free ({able}) for free-roll")


def _parse_controllers(tables, where: str, source: str, path, free_roll: bool = True) -> tuple:
    """A list of controller tables, labels distinct, each law able to follow ``path`` (a :class:`PathSpec`).

    ``free_roll``: also refuse laws that hold the roll a free-roll program leaves free (:func:`_check_free_roll`).
    """
    if not isinstance(tables, list) or not tables:
        fail(source, where, tables, f"one or more controller tables ([[controller]] or {where} = [{{law = ...}}])")
    timed = is_timed(path)
    out = tuple(_parse_controller(t, f"{where}[{i}]", source, path.kind, timed) for i, t in enumerate(tables))
    labels = [c.label for c in out]
    if len(set(labels)) != len(labels):
        fail(source, f"{where}[].label", labels, "distinct labels (add label = '...' to tell them apart)")
    if free_roll:
        _check_free_roll(path, out, source, where)
    return out


def _parse_plant(table, where: str, source: str, n: int) -> PlantSpec:
    """One ``[[plant]]`` table as a :class:`PlantSpec`."""
    v = check_table(table, _plant_fields(n), where, source)
    if v["label"] is None:
        v["label"] = f"plant {where[where.index('[') + 1 : -1]}"
    return PlantSpec(**v)


def _parse_simulation(table, source: str, n: int, program: float | None = None) -> SimulationSpec:
    """The ``[simulation]`` table as a :class:`SimulationSpec`; ``program``: a program's duration (s), the default."""
    v = check_table(table, _simulation_fields(n), "simulation", source, extra=("tolerance",))
    if program is not None and isinstance(table, dict) and "duration" not in table:
        _check_program_duration(program, v, source)
        # A whole number of control periods that covers the program (the engine runs whole periods).
        v["duration"] = math.ceil(program * v["control_rate"] - 1e-9) / v["control_rate"]
    tol = check_table(v.pop("tolerance", {}), TOLERANCE_FIELDS, "simulation.tolerance", source)
    sim = SimulationSpec(**v, tolerance=Tolerance(**tol))
    _check_simulation(sim, source)
    return sim


def _check_program_duration(T: float, v: dict, source: str) -> None:
    """A program's duration as the run's (no ``simulation.duration`` given): within the caps, or say what to set."""
    steps = T * v["control_rate"]
    if T > SCENARIO_MAX_DURATION or steps > v["max_steps"]:
        fail(
            source,
            "simulation.duration",
            None,
            f"a duration: the program takes {T:.6g} s ({steps:.6g} control steps at {v['control_rate']:g} Hz), beyond "
            f"simulation.max_steps = {v['max_steps']} or {SCENARIO_MAX_DURATION:g} s; set simulation.duration "
            "(the run then ends incomplete) or a lower control_rate",
        )


def _program_of(path: PathSpec, model, robot) -> float | None:
    """A program path's duration, s (the run's default duration); None for the other kinds."""
    if path.kind != "program":
        return None
    values = dict(path.values)
    g0 = model.fk(np.asarray(robot.q0, dtype=float))
    if values.get("timing") == TIME_OPTIMAL:  # the re-timed program's (checked by _check_time_optimal)
        q0 = np.asarray(robot.q0, dtype=float)
        return time_optimal_path(values, model, q0, PATH_KINDS[path.kind].build(values, g0)).duration
    return program_duration(values, g0)


@fill
def scenario_from_dict(
    data: dict, source: str = "<scenario>", base_dir: str | os.PathLike[str] | None = None, text: str = ""
) -> Scenario:
    """Validate a scenario given as plain data (the tables of a scenario file as dicts).

    Parameters
    ----------
    data : dict
        The parsed tables.
    %(source_base_dir_text)s

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        On any unknown key or bad value.
    """
    base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    check_table(data, {}, "", source, extra=_TOP_KEYS)
    robot, model, path = _parse_robot_and_path(data, source, base_dir)
    if "controller" not in data:
        raise ScenarioError(f"{source}: no [[controller]] given")
    controllers = _parse_controllers(data["controller"], "controller", source, path)
    plants_raw = data.get("plant", [{"label": "exact model"}])
    if isinstance(plants_raw, dict):
        plants_raw = [plants_raw]
    if not isinstance(plants_raw, list) or not plants_raw:
        fail(source, "plant", plants_raw, "one or more [[plant]] tables")
    plants = tuple(_parse_plant(p, f"plant[{i}]", source, model.n) for i, p in enumerate(plants_raw))
    plants = _with_scene(plants, parse_scene(data.get("scene"), source), source)
    simulation = _parse_simulation(data.get("simulation", {}), source, model.n, _program_of(path, model, robot))
    title = _parse_title(data, source, f"{model.name}: {path.kind}")
    identify = _parse_identify(data.get("identify", {}), source, model.n)
    obstacles = parse_obstacles(data.get("obstacle"), source, model)
    return Scenario(title, robot, path, controllers, plants, simulation, source, base_dir, text, identify, obstacles)


def _with_scene(plants: tuple, scene, source: str) -> tuple:
    """The plants with the scenario's ``[scene]``; every one must be a MuJoCo plant."""
    if scene is None:
        return plants
    for i, p in enumerate(plants):
        if p.engine != "mujoco":
            fail(source, f"plant[{i}].engine", p.engine, '"mujoco": a [scene] is simulated by MuJoCo only')
    return tuple(replace(p, scene=scene) for p in plants)


def _identify_fields(n: int) -> dict:
    """The keys of ``[identify]``."""
    d = IdentifySpec()
    return {
        "duration": Field(number(positive=True, maximum=SCENARIO_MAX_DURATION), default=d.duration, doc="s"),
        "harmonics": Field(integer(2, maximum=50), default=d.harmonics, doc="per joint"),
        "periods": Field(integer(1, maximum=100), default=d.periods, doc="repetitions in duration"),
        "margin": Field(number(nonnegative=True, maximum=0.9), default=d.margin, doc="fraction of each limit kept"),
        "position_margin": Field(number(nonnegative=True), default=d.position_margin, doc="rad"),
        "amplitude": Field(number(positive=True), default=d.amplitude, doc="rad from the start"),
        "acceleration": Field(vector(n, nonnegative=True), default=None, doc="rad/s^2 per joint"),
        "velocity": Field(vector(n, nonnegative=True), default=None, doc="rad/s per joint (default the robot's)"),
        "torque": Field(vector(n, nonnegative=True), default=None, doc="N m per joint (default the robot's)"),
        "bandwidth": Field(number(positive=True), default=d.bandwidth, doc="Hz"),
        "friction": Field(choice(("model", "identify", "none")), default=d.friction, doc="the model's, fitted, none"),
        "torque_noise": Field(number(nonnegative=True), default=d.torque_noise, doc="N m RMS (simulation)"),
        "gravity_in_torque": Field(
            choice(("auto", "included", "excluded")), default=d.gravity_in_torque, doc="in a Franka's tau_J"
        ),
    }


def _parse_identify(table, source: str, n: int) -> IdentifySpec:
    """The ``[identify]`` table as an :class:`IdentifySpec`."""
    v = check_table(table, _identify_fields(n), "identify", source)
    for key in ("acceleration", "velocity", "torque"):
        if v[key] is not None and min(v[key]) <= 0:
            fail(source, f"identify.{key}", list(v[key]), f"{n} positive numbers")
    return IdentifySpec(**v)
