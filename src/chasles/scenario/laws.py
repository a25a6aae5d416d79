"""The registry of control laws: the one place a law's name, class, default gains and options are written.

Scenario and sweep files (``law = "..."``), ``chasles compare``, the
benchmarks and the list of laws in the command-line guide all read :data:`LAWS`. An entry is a
:class:`Law`:

- ``name``: the key of ``[[controller]] law = ...``;
- ``title``: its label in ``chasles compare`` and the benchmark tables;
- ``controller``: ``"module:Class"`` under :mod:`chasles.control`, imported when built;
- ``follows``: what the constructor is given, ``"twist"`` (the path's constant
  twist, or its screw), ``"screw"`` (the path's screw), ``"path"`` (the whole
  timed path) or ``"none"`` (the initial joint velocity sets the motion);
- ``constant_twist``: the law only follows constant-twist screw motions (line,
  circle, helix), not a timed path such as ``pose_to_pose``;
- ``options``: key -> :class:`~chasles.fields.Field`, the keys a controller
  table may set, with their defaults (``None``: the constructor's own);
- ``own_path``: the law runs on a motion of its own derived from the path
  (the accelerating law: from rest along the same screw), which it is judged
  against;
- ``torque_limits``: the constructor takes the run's torque limits
  (``torque_limits=``), so that the law stops adapting or integrating on
  a clipped step;
- ``path_kinds``: the ``[path]`` kinds the law can follow (empty: any the
  other rules allow), e.g. the segment-wise laws follow only programs;
- ``contact``: a contact law (impedance, hybrid force/motion), meant for a
  plant that measures the external wrench; ``chasles compare`` leaves it out.

Adding a law is one entry here (its class takes ``model`` first, then what
``follows`` names, then the option keywords).

Examples
--------
>>> from chasles.laws import LAWS
>>> LAWS["tracking"].defaults
{'kp': 100.0, 'kv': 20.0, 'singularity': 'raise'}
>>> [law.name for law in LAWS.values() if not law.constant_twist]
['tracking', 'adaptive', 'integral', 'segmented', 'computed_torque', 'inverse_dynamics', 'task_space', 'impedance', 'hybrid']
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from numpy.typing import ArrayLike

from ..caps import (
    CONTROL_MAX_GAIN,
    CONTROL_MIN_GAIN,
    PATH_MAX_ACCELERATION,
    PATH_MIN_ACCELERATION,
    SCENARIO_MAX_PAYLOAD,
)
from ..control import gains
from ..errors import ArgumentError
from .fields import Field, Invalid, boolean, choice, number

if TYPE_CHECKING:
    from chasles.control.base import Controller
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath

__all__ = ["LAWS", "Law", "compare_laws", "law"]

_SINGULARITY = Field(choice(("raise", "damped")), default="raise", doc="near a singular J: raise, or damp")
_IK_TOL = Field(number(positive=True, maximum=1e-3), default=None, doc="inverse kinematics tolerance (log norm)")


def _task(v):
    """``task``: a named task or a list of tool-frame twist components (:mod:`chasles.control.task`)."""
    from ..algorithms.task import TASK_COMPONENTS, TASKS

    if isinstance(v, str) and v in TASKS:
        return v
    if isinstance(v, list) and v and all(isinstance(c, str) and c in TASK_COMPONENTS for c in v):
        if len(set(v)) == len(v):
            return tuple(v)
    raise Invalid(_task.expected)  # type: ignore[attr-defined]  # a function attribute


_task.expected = (  # type: ignore[attr-defined]  # a function attribute
    "'full', 'position', 'position+axis' or a list of distinct components of "
    "omega_x, omega_y, omega_z, v_x, v_y, v_z (tool frame)"
)
#: The tool directions a law controls, for arms that are not six-joint (default by joint count:
#: "full" for n >= 6, "position+axis" for 5 joints, "position" for 3-4).
_TASK = Field(_task, default=None, doc="controlled tool directions (default by joint count)")
#: Arms that are not six-joint: the task, and for n > 6 the generalised inverse and the null-space task.
_REDUNDANT = {
    "task": _TASK,
    "inverse": Field(choice(("dynamic", "pseudo")), default=None, doc="n > 6: inertia-weighted or plain inverse"),
    "null_space": Field(choice(("posture", "none")), default=None, doc="n > 6: hold the start posture, or nothing"),
}


def _limits(v):
    """``limits``: ``"robot"``, ``"none"``, or a table of :class:`chasles.control.Limits`' fields."""
    from ..control.limits import Limits
    from ..errors import ChaslesError

    if isinstance(v, str) and v in ("robot", "none"):
        return None if v == "none" else "robot"
    keys = ("position_margin", "velocity", "acceleration", "torque", "relax", "damper_rate")
    if isinstance(v, dict) and v and set(v) <= set(keys):
        try:
            return Limits(**v)
        except ChaslesError as error:
            raise Invalid(f"{_limits.expected} ({error})") from None  # type: ignore[attr-defined]  # a function attribute
    raise Invalid(_limits.expected)  # type: ignore[attr-defined]  # a function attribute


_limits.expected = (  # type: ignore[attr-defined]  # a function attribute
    "'robot', 'none' or a table of position_margin, velocity, acceleration, torque, relax, damper_rate"
)
#: The twist laws' options: those of the arms that are not six-joint, and the limits inside the law.
_TWIST_LAW = {
    **_REDUNDANT,
    "limits": Field(_limits, default=None, doc="limits kept inside each step: 'robot', 'none' or a table"),
}


def _gain(default: float, doc: str, positive: bool = True) -> Field:
    minimum = CONTROL_MIN_GAIN if positive else None
    bounds = number(positive=positive, nonnegative=True, minimum=minimum, maximum=CONTROL_MAX_GAIN)
    return Field(bounds, default=default, doc=doc)


def _screw_frame_gains(unit: str, positive: bool) -> Callable:
    """``stiffness``, ``damping``, ``inertia``: one number, ``[rotation, translation]`` or 6 diagonal entries."""
    sign = "> 0" if positive else ">= 0"
    text = (
        f"a number, a list [rotation, translation] or 6 numbers, each {sign} and at most "
        f"{CONTROL_MAX_GAIN:g} ({unit}, screw frame)"
    )

    def convert(v):
        values = [v] if not isinstance(v, list) else v
        ok = len(values) in (1, 2, 6) and all(
            isinstance(x, int | float) and not isinstance(x, bool) and x == x and x <= CONTROL_MAX_GAIN for x in values
        )
        if not ok or any((x <= 0 if positive else x < 0) for x in values):
            raise Invalid(text)
        return float(values[0]) if len(values) == 1 else tuple(float(x) for x in values)

    convert.expected = text  # type: ignore[attr-defined]  # a function attribute
    return convert


def _force_directions(v):
    """``force_directions``: a name or a list of distinct names of the screw frame's wrench directions."""
    from ..control.hybrid import WRENCH_DIRECTIONS

    names = (v,) if isinstance(v, str) else tuple(v) if isinstance(v, list) else ()
    strings = all(isinstance(n, str) for n in names)
    if not names or not strings or len(set(names)) < len(names) or not set(names) <= set(WRENCH_DIRECTIONS):
        raise Invalid(_force_directions.expected)  # type: ignore[attr-defined]  # a function attribute
    return names


_force_directions.expected = (  # type: ignore[attr-defined]  # a function attribute
    "a name or a list of distinct names of moment_x, moment_y, moment_z, force_x, force_y, force_z (screw frame)"
)


def _set_force(v):
    """``force``: the set wrench, one number or one per direction, N or N m."""
    values = [v] if not isinstance(v, list) else v
    if values and all(isinstance(x, int | float) and not isinstance(x, bool) and abs(x) <= 1e4 for x in values):
        return float(values[0]) if not isinstance(v, list) else tuple(float(x) for x in values)
    raise Invalid(_set_force.expected)  # type: ignore[attr-defined]  # a function attribute


_set_force.expected = "a number or a list of numbers within +-1e4 (N or N m), one per force direction"  # type: ignore[attr-defined]


def _one_force_per_direction(v):
    """The hybrid law's ``force`` list has one value per ``force_directions`` name."""
    force, directions = v.get("force"), v.get("force_directions") or ("force_z",)
    directions = (directions,) if isinstance(directions, str) else directions
    if isinstance(force, tuple) and len(force) != len(directions):
        return "force", f"one value per force direction ({len(directions)}: {', '.join(directions)})"
    return None


_IMPEDANCE = {
    "stiffness": Field(
        _screw_frame_gains("N m/rad, N/m", positive=False), default=gains.IMPEDANCE_STIFFNESS, doc="K, screw frame"
    ),
    "damping": Field(
        _screw_frame_gains("N m s/rad, N s/m", positive=True), default=gains.IMPEDANCE_DAMPING, doc="D, screw frame"
    ),
    "tank": Field(boolean(), default=None, doc="an energy tank guards the non-passive part"),
    "singularity": _SINGULARITY,
    "task": _TASK,
    "null_space": _REDUNDANT["null_space"],
}


def _real_poles(v):
    """The adaptive law's ``kv^2 >= 4 kp`` (its constructor refuses complex poles)."""
    if v["kv"] ** 2 < 4 * v["kp"]:
        return "kp", f"a gain with kv^2 >= 4 kp (real poles): kp <= {v['kv'] ** 2 / 4:g} at kv = {v['kv']:g}"
    return None


def _integral_stable(v):
    """The integral law's ``ki < kp kv`` (a stable loop) and its full task."""
    if v["ki"] > 0 and v["ki"] >= v["kp"] * v["kv"]:
        return "ki", f"a gain below kp kv = {v['kp'] * v['kv']:g} (a stable loop)"
    if v.get("task") not in (None, "full"):
        return "task", "'full': the integral law integrates the whole pose error (screw tracking for a reduced task)"
    return None


@dataclass(frozen=True)
class Law:
    """One control law of the registry (see the module docstring).

    Attributes
    ----------
    name, title, controller, follows : str
    constant_twist : bool
    options : dict of str to Field
    own_path : bool
    path_kinds : tuple of str
    torque_limits : bool
    check : callable, optional
        ``check(options) -> (key, expected) or None``: a check across the
        checked options (the constructor's own, made at parse time).
    contact : bool
        A contact law (left out of ``chasles compare``).
    """

    name: str
    title: str
    controller: str
    follows: str
    constant_twist: bool
    options: dict = field(default_factory=dict)
    own_path: bool = False
    path_kinds: tuple = ()
    torque_limits: bool = False
    check: Callable[[dict], str | None] | None = None
    contact: bool = False

    def follows_kind(self, path_kind: str, timed: bool) -> bool:
        """Whether this law can follow a ``[path]`` of kind ``path_kind``.

        Parameters
        ----------
        path_kind : str
            A key of :data:`chasles.scenario.PATH_KINDS`.
        timed : bool
            Whether that kind is a timed motion (not a constant twist).

        Returns
        -------
        bool
        """
        if self.path_kinds:
            return path_kind in self.path_kinds
        return not (timed and self.constant_twist)

    @property
    def defaults(self) -> dict:
        """Option -> default, for the options that have one.

        Returns
        -------
        dict
            E.g. ``{"gain": 10.0, "singularity": "raise"}``.
        """
        return {k: f.default for k, f in self.options.items() if f.default is not None}

    def controller_class(self) -> Any:
        """The controller class, imported on first use.

        Returns
        -------
        type
            A class of :mod:`chasles.control`.
        """
        module, name = self.controller.split(":")
        return getattr(importlib.import_module(f"chasles.control.{module}"), name)

    def path_for(self, path: ScrewPath, options: dict) -> ScrewPath:
        """The motion this law is driven along and judged against.

        Parameters
        ----------
        path : chasles.paths.ScrewPath
            The scenario's path.
        options : dict
            The controller's checked options.

        Returns
        -------
        chasles.paths.ScrewPath
            ``path`` itself, or the law's own motion (``own_path``).
        """
        if not self.own_path:
            return path
        from ..motion import paths

        return paths.accelerating(path.start_pose, path.screw, options["acceleration"])

    def build(
        self, model: SerialRobot, path: ScrewPath, options: dict, torque_limits: ArrayLike | None = None
    ) -> Controller:
        """The controller of this law on ``model`` following ``path``.

        Parameters
        ----------
        model : SerialRobot
            The controllers' model.
        path : chasles.paths.ScrewPath
            The motion from :meth:`path_for`.
        options : dict
            Option -> value; ``None`` values are left to the constructor.
        torque_limits : array_like, shape (n,), optional
            The run's torque limits, N m, for a law that takes them.

        Returns
        -------
        Controller
            A new controller.
        """
        kwargs = {k: v for k, v in options.items() if v is not None}
        # A path that leaves directions free (a G-code program with orientation = "free-roll") sets the
        # task of a law that takes one, unless the controller table names its own.
        path_task = getattr(path, "task", None)
        if "task" in self.options and "task" not in kwargs and path_task not in (None, "pose", "full"):
            kwargs["task"] = path_task
        if self.torque_limits and torque_limits is not None:
            kwargs["torque_limits"] = torque_limits
        cls = self.controller_class()
        if self.follows == "none":
            return cls(model, **kwargs)
        if self.follows == "twist":
            return cls(model, path.twist(0.0) if path.is_constant_twist else path.screw, **kwargs)
        if self.follows == "screw":
            return cls(model, path.screw, **kwargs)
        return cls(model, path, **kwargs)


#: Every law, by name, in the order the command-line guide and ``chasles compare`` list them.
LAWS = MappingProxyType(
    {
        law.name: law
        for law in (
            Law(
                "geodesic",
                "geodesic",
                "geodesic:GeodesicController",
                "none",
                True,
                {"singularity": _SINGULARITY, **_TWIST_LAW},
            ),
            Law(
                "stabilized",
                "stabilized",
                "geodesic:StabilizedGeodesicController",
                "twist",
                True,
                {"gain": _gain(gains.GAIN, "twist feedback gain, 1/s"), "singularity": _SINGULARITY, **_TWIST_LAW},
            ),
            Law(
                "accelerating",
                "accelerating",
                "geodesic:AcceleratingGeodesicController",
                "screw",
                True,
                {
                    "acceleration": Field(
                        number(positive=True, minimum=PATH_MIN_ACCELERATION, maximum=PATH_MAX_ACCELERATION),
                        default=1.0,
                        doc="acceleration along the screw, 1/s^2",
                    ),
                    "gain": _gain(gains.GAIN, "twist feedback gain, 1/s"),
                    "singularity": _SINGULARITY,
                    **_TWIST_LAW,
                },
                own_path=True,
            ),
            Law(
                "tracking",
                "screw tracking",
                "tracking:ScrewTrackingController",
                "path",
                False,
                {
                    "kp": _gain(gains.KP, "pose gain, 1/s^2", positive=False),
                    "kv": _gain(gains.KV, "twist gain, 1/s"),
                    "singularity": _SINGULARITY,
                    **_TWIST_LAW,
                },
            ),
            Law(
                "adaptive",
                "adaptive screw tracking",
                "adaptive:AdaptiveScrewTrackingController",
                "path",
                False,
                {
                    "kp": _gain(gains.KP, "pose gain, 1/s^2 (kv^2 >= 4 kp)"),
                    "kv": _gain(gains.KV, "twist gain, 1/s"),
                    "adapt": Field(
                        choice(("payload", "all")), default="payload", doc="estimate the payload or every link"
                    ),
                    "gamma": _gain(gains.GAMMA, "adaptation gain"),
                    "max_payload": Field(
                        number(positive=True, maximum=SCENARIO_MAX_PAYLOAD),
                        default=None,
                        doc="largest payload mass, kg",
                    ),
                    "adapt_friction": Field(boolean(), default=None, doc="also estimate viscous and Coulomb friction"),
                    "singularity": _SINGULARITY,
                    "task": _TASK,
                    "null_space": _REDUNDANT["null_space"],
                    "limits": _TWIST_LAW["limits"],
                },
                torque_limits=True,
                check=_real_poles,
            ),
            Law(
                "integral",
                "integral screw tracking",
                "adaptive:IntegralScrewTrackingController",
                "path",
                False,
                {
                    "kp": _gain(gains.KP, "pose gain, 1/s^2", positive=False),
                    "kv": _gain(gains.KV, "twist gain, 1/s"),
                    "ki": _gain(gains.KI, "integral gain, 1/s^3 (ki < kp kv)", positive=False),
                    "integral_limit": _gain(gains.INTEGRAL_LIMIT, "anti-windup bound on ki times the integral, 1/s^2"),
                    "singularity": _SINGULARITY,
                    **_TWIST_LAW,
                },
                torque_limits=True,
                check=_integral_stable,
            ),
            Law(
                "segmented",
                "segment-wise stabilized",
                "segmented:SequenceController",
                "path",
                False,
                {
                    "segment_law": Field(
                        choice(("stabilized", "geodesic", "tracking")),
                        default="stabilized",
                        doc="the law run on each segment's screw",
                    ),
                    "gain": _gain(gains.GAIN, "twist feedback gain, 1/s"),
                    "kp": _gain(gains.KP, "pose gain of law = tracking, 1/s^2", positive=False),
                    "kv": _gain(gains.KV, "twist gain of law = tracking, 1/s"),
                    "singularity": _SINGULARITY,
                    **_REDUNDANT,
                },
                path_kinds=("program",),
            ),
            Law(
                "computed_torque",
                "computed torque",
                "baselines:ComputedTorqueController",
                "path",
                False,
                {"ik_tol": _IK_TOL, "task": _TASK},
            ),
            Law(
                "inverse_dynamics",
                "joint-space ID+PD",
                "baselines:InverseDynamicsController",
                "path",
                False,
                {
                    "kp": _gain(gains.KP, "joint position gain, 1/s^2", positive=False),
                    "kv": _gain(gains.KV, "joint velocity gain, 1/s"),
                    "ik_tol": _IK_TOL,
                    "task": _TASK,
                },
            ),
            Law(
                "task_space",
                "task-space ID",
                "baselines:TaskSpaceInverseDynamicsController",
                "path",
                False,
                {
                    "kp": _gain(gains.KP, "position and orientation gain, 1/s^2", positive=False),
                    "kv": _gain(gains.KV, "velocity gain, 1/s"),
                    "singularity": _SINGULARITY,
                    **_REDUNDANT,
                },
            ),
            Law(
                "impedance",
                "screw impedance",
                "impedance:ScrewImpedanceController",
                "path",
                False,
                {
                    **_IMPEDANCE,
                    "inertia": Field(
                        _screw_frame_gains("kg m^2, kg", positive=True),
                        default=None,
                        doc="shaped inertia M, screw frame (needs the measured wrench); unset: the arm's own",
                    ),
                },
                contact=True,
            ),
            Law(
                "hybrid",
                "hybrid force/motion",
                "hybrid:HybridScrewController",
                "path",
                False,
                {
                    "force_directions": Field(_force_directions, default="force_z", doc="regulated in force"),
                    "force": Field(_set_force, default=10.0, doc="set wrench the tool applies, N or N m"),
                    "kf": _gain(gains.FORCE_KP, "proportional gain on the force error", positive=False),
                    "ki": _gain(gains.FORCE_KI, "integral gain on the force error, 1/s", positive=False),
                    "integral_limit": _gain(gains.FORCE_INTEGRAL_LIMIT, "anti-windup bound on ki z, N or N m"),
                    **_IMPEDANCE,
                },
                check=_one_force_per_direction,
                contact=True,
            ),
        )
    }
)


def law(name: str) -> Law:
    """The registry entry of ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`LAWS`.

    Returns
    -------
    Law
        The entry.

    Raises
    ------
    ArgumentError
        If there is no such law; the message lists the laws.
    """
    if name not in LAWS:
        raise ArgumentError(f"law = {name!r}: expected one of {', '.join(repr(k) for k in LAWS)}")
    return LAWS[name]


def compare_laws(path_kind: str, timed: bool) -> list[Law]:
    """The laws ``chasles compare`` runs: every law that follows the scenario's own path, with default gains.

    Parameters
    ----------
    path_kind : str
        The scenario's ``[path]`` kind.
    timed : bool
        Whether it is a timed motion (``pose_to_pose``, ``program``), which
        the constant-twist laws do not follow.

    Returns
    -------
    list of Law
        In registry order; laws with a motion of their own and the contact laws are left out.
    """
    return [x for x in LAWS.values() if not x.own_path and not x.contact and x.follows_kind(path_kind, timed)]
