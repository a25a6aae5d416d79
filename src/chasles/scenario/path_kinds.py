"""The kinds of ``[path]`` a scenario can ask for: each one's keys and how it is built."""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._docstrings import fill
from ..caps import (
    PATH_MAX_ACCELERATION,
    PATH_MAX_ANGLE,
    PATH_MAX_RATE,
    PATH_MAX_SPEED,
    PATH_MAX_SPEED_OVERRIDE,
    PATH_MIN_ACCELERATION,
    PATH_MIN_RATE,
    PATH_MIN_SPEED,
    PATH_MIN_SPEED_OVERRIDE,
    SCENARIO_MAX_DISTANCE,
    SCENARIO_MAX_DURATION,
)
from .fields import REQUIRED, Field, Invalid, boolean, choice, file_path, number, string, vector

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.optimal_timing import TimeOptimalPath
    from chasles.motion.paths import ScrewPath
    from chasles.scenario.spec import PathSpec

__all__ = [
    "GCODE_FIELDS",
    "LIMIT_FIELDS",
    "PATH_KINDS",
    "SEGMENT_FIELDS",
    "PathKind",
    "TIME_OPTIMAL",
    "program_duration",
    "is_timed",
    "time_optimal_path",
]


# ------------------------------------------------------------------ path kinds
@dataclass(frozen=True)
class PathKind:
    """One kind of ``[path]``: its keys and how to build it.

    Attributes
    ----------
    fields : dict of str to Field
        The keys of the table besides ``kind``.
    build : callable
        ``build(values, g0) -> ScrewPath``: ``values`` the checked fields
        (a :func:`~chasles.fields.file_path` field already absolute and
        existing), ``g0`` the tool's start pose (4, 4).
    timed : bool
        A timed motion (rest to rest), which the constant-twist laws do not follow.
    check : callable, optional
        ``check(values) -> (key, message) or None``: a check across fields.
    bound : callable, optional
        ``bound(values, g0) -> (key, message) or None``: the caps on the motion as
        built from the tool's start pose ``g0`` (its twist's rate and speed,
        :data:`chasles.caps.PATH_MAX_RATE` and :data:`~chasles.caps.PATH_MAX_SPEED`),
        checked at parse time in plain floats so that the builder never refuses
        (or overflows on) what the parser accepted.
    """

    fields: dict
    build: Callable
    timed: bool = False
    check: Callable | None = None
    bound: Callable | None = None


def time_optimal_path(values: dict[str, Any], robot: SerialRobot, q0: ArrayLike, path: ScrewPath) -> TimeOptimalPath:
    """``path`` re-timed by :func:`chasles.paths.time_optimal` under the ``limits`` of ``values`` (a ``[limits]`` table).

    Parameters
    ----------
    values : dict
        The checked ``[path]`` values; ``values["limits"]`` the checked ``[limits]`` pairs.
    robot : SerialRobot
        The model: its ``velocity_limits`` and ``effort_limits`` (with link inertias) times the scales.
    q0 : array_like, shape (n,)
        The start configuration, rad (m).
    path : chasles.paths.ScrewPath
        The path as the kind builds it.

    Returns
    -------
    chasles.paths.TimeOptimalPath
        The fastest timing of ``path``.
    """
    from .. import motion as paths

    lim = dict(values.get("limits") or ())
    lim = {k: lim.get(k, f.default) for k, f in LIMIT_FIELDS.items()}
    torque = robot.effort_limits * lim["torque_scale"] if robot.has_dynamics else None
    return paths.time_optimal(
        path,
        robot,
        q0,
        span=values.get("span"),
        velocity=robot.velocity_limits * lim["velocity_scale"],
        acceleration=None if lim["acceleration"] is None else np.asarray(lim["acceleration"], float),
        torque=torque,
        friction=bool(lim["friction"]) and robot.has_dynamics,
    )


def _build_line(v, g0):
    from .. import motion as paths

    return paths.line(g0, direction=v["direction"], speed=v["speed"])


def _build_circle(v, g0):
    from .. import motion as paths

    return paths.circle(g0, centre=g0[:3, 3] + v["centre"], axis=v["axis"], rate=v["rate"])


def _build_helix(v, g0):
    from .. import motion as paths

    return paths.helix(g0, point=g0[:3, 3] + v["point"], axis=v["axis"], pitch=v["pitch"], rate=v["rate"])


def _pose_to_pose_goal(v, g0):
    """The goal pose of ``[path] kind = "pose_to_pose"``: rotated about the tool origin and translated, base axes."""
    from .. import se3

    rot = se3.exp(np.concatenate([v["rotation"], np.zeros(3)]))[:3, :3]
    g1 = np.eye(4)
    g1[:3, :3] = rot @ g0[:3, :3]
    g1[:3, 3] = g0[:3, 3] + v["translation"]
    return g1


def _build_pose_to_pose(v, g0):
    """The rest-to-rest screw; with ``timing = "time-optimal"`` its quintic, re-timed by the scenario's builder."""
    from .. import motion as paths

    timing = "quintic" if v["timing"] == TIME_OPTIMAL else v["timing"]
    return paths.pose_to_pose(g0, _pose_to_pose_goal(v, g0), v["duration"], timing=timing)


def _rotation_below_pi(v):
    if math.hypot(*v["rotation"]) >= math.pi:
        return "rotation", "a rotation vector of angle < pi rad"
    return None


def _pose_to_pose_bound(v, g0):
    """The average twist ``log(g1 g0^-1) / duration`` within the caps (the builder's own check, first)."""
    from .. import se3

    s = se3.log(_pose_to_pose_goal(v, g0) @ se3.inverse(g0))  # finite: rotation < pi, translation capped
    T = v["duration"]
    w, u = math.hypot(*s[:3]), math.hypot(*s[3:])
    if w > PATH_MAX_RATE * T or u > PATH_MAX_SPEED * T:
        shortest = max(w / PATH_MAX_RATE, u / PATH_MAX_SPEED)
        return "duration", (
            f"a duration >= {shortest:.6g} s: the screw turns {w:.6g} rad and moves {u:.6g} m, "
            f"at most {PATH_MAX_RATE:g} rad/s and {PATH_MAX_SPEED:g} m/s on average "
            "(chasles.caps.PATH_MAX_RATE, PATH_MAX_SPEED)"
        )
    return None


def _screw_bound(point_key: str):
    """The bound of a circle's or helix's twist ``rate * screw(axis, g0 + point, pitch)`` (as the builder makes it)."""

    def bound(v, g0):
        rate, pitch = v["rate"], v.get("pitch", 0.0)
        if rate * abs(pitch) > PATH_MAX_SPEED:
            return "pitch", (
                f"|pitch| <= {PATH_MAX_SPEED / rate:.6g} m/rad at rate = {rate:g} rad/s "
                f"(the advance rate * |pitch| at most chasles.caps.PATH_MAX_SPEED = {PATH_MAX_SPEED:g} m/s)"
            )
        norm = math.hypot(*v["axis"])
        w = [x / norm for x in v["axis"]]
        q = [float(g0[i, 3]) + v[point_key][i] for i in range(3)]
        arm = math.hypot(w[1] * q[2] - w[2] * q[1], w[2] * q[0] - w[0] * q[2], w[0] * q[1] - w[1] * q[0])
        speed = rate * math.hypot(arm, pitch)
        if speed > PATH_MAX_SPEED:
            return point_key, (
                f"an axis whose twist moves at most {PATH_MAX_SPEED:g} m/s (chasles.caps.PATH_MAX_SPEED): "
                f"rate * hypot(distance of the axis from the base origin, pitch) is {speed:.6g} m/s"
            )
        return None

    return bound


def _timings():
    from ..motion.paths import TIMINGS

    return (*TIMINGS, TIME_OPTIMAL)


#: ``[path] timing`` of the fastest timing under the joint limits (:func:`chasles.paths.time_optimal`).
TIME_OPTIMAL = "time-optimal"


def _accelerations(v):
    """``[limits] acceleration``: a non-empty list of positive finite numbers (one per joint, checked with the robot)."""
    if not isinstance(v, list) or not v:
        raise Invalid(_accelerations.expected)  # type: ignore[attr-defined]  # a function attribute
    out = tuple(number(positive=True)(x) for x in v)
    return out


_accelerations.expected = "a list of positive numbers, rad/s^2 (m/s^2), one per joint"  # type: ignore[attr-defined]  # a function attribute

#: The keys of the ``[limits]`` table of a time-optimal path: factors on the robot's own limits, and
#: joint accelerations (rad/s^2, one per joint; none by default).
LIMIT_FIELDS = {
    "velocity_scale": Field(number(positive=True, maximum=1e3), default=1.0, doc="factor on the velocity limits"),
    "torque_scale": Field(number(positive=True, maximum=1e3), default=1.0, doc="factor on the effort limits"),
    "acceleration": Field(_accelerations, default=None, doc="rad/s^2 (m/s^2) per joint"),
    "friction": Field(boolean(), default=True, doc="count the model's friction in the torque (the laws compensate it)"),
}


def _work_frame(v):
    """``[path] frame``: ``"tool"``, or a table ``{origin = [m], rpy = [rad]}`` (base frame), as plain data."""
    if v == "tool":
        return v
    if not isinstance(v, dict) or not v or set(v) - {"origin", "rpy"}:
        raise Invalid("'tool' or a table with origin = [x, y, z] (m, base frame) and/or rpy = [roll, pitch, yaw] (rad)")
    checks = {"origin": _POSITION.convert, "rpy": vector(3, maximum=PATH_MAX_ANGLE)}
    out = []
    for k in sorted(v):
        try:
            out.append((k, checks[k](v[k])))
        except Invalid as exc:
            raise Invalid(str(exc), key=f".{k}", value=v[k]) from None
    return tuple(out)


_work_frame.expected = "'tool' or a table {origin = [x, y, z], rpy = [r, p, y]}"  # type: ignore[attr-defined]  # a function attribute


def _twist(v):
    """A segment's ``twist``: 6 finite numbers, the rotation within the rate cap and the translation the speed cap."""
    s = vector(6)(v)
    if math.hypot(*s[:3]) > PATH_MAX_RATE or math.hypot(*s[3:]) > PATH_MAX_SPEED:
        raise Invalid(_twist.expected)  # type: ignore[attr-defined]  # a function attribute
    return s


_twist.expected = (  # type: ignore[attr-defined]  # a function attribute
    f"a list of 6 finite numbers (omega, v) with |omega| <= {PATH_MAX_RATE:g} rad/s and |v| <= {PATH_MAX_SPEED:g} m/s"
)


def _goal(v):
    """A segment's ``goal``: a pose, 4 rows of 4 numbers, its translation within the distance cap."""
    from .. import se3
    from ..errors import ChaslesError

    rows = v if isinstance(v, list) and len(v) == 4 else None
    if rows is None or not all(isinstance(r, list) for r in rows):
        raise Invalid(_goal.expected)  # type: ignore[attr-defined]  # a function attribute
    g = tuple(vector(4)(r) for r in rows)
    if math.hypot(g[0][3], g[1][3], g[2][3]) > SCENARIO_MAX_DISTANCE:
        raise Invalid(_goal.expected)  # type: ignore[attr-defined]  # a function attribute
    try:
        se3.check_pose(np.array(g), "goal")
    except ChaslesError:
        raise Invalid(_goal.expected) from None  # type: ignore[attr-defined]  # a function attribute
    return g


_goal.expected = (  # type: ignore[attr-defined]  # a function attribute
    f"a pose: 4 rows of 4 finite numbers, a rotation and a translation of norm <= {SCENARIO_MAX_DISTANCE:g} m"
)

#: The keys of each kind of inline segment (:func:`chasles.paths.segment_from_dict`), checked at parse time.
_SEGMENT_TIMING = {
    "speed": Field(number(positive=True, minimum=PATH_MIN_SPEED, maximum=PATH_MAX_SPEED), default=None),
    "rate": Field(number(positive=True, minimum=PATH_MIN_RATE, maximum=PATH_MAX_RATE), default=None),
    "duration": Field(number(positive=True, maximum=SCENARIO_MAX_DURATION), default=None),
    "label": Field(string(), default=None),
}


def _arc_fields() -> dict:
    return {
        "axis": Field(vector(3, nonzero=True)),
        "point": Field(vector(3, maximum=SCENARIO_MAX_DISTANCE)),
        "angle": Field(number(magnitude=PATH_MAX_ANGLE), default=None),
        "pitch": Field(number(magnitude=SCENARIO_MAX_DISTANCE), default=None),
    }


SEGMENT_FIELDS = {
    "line": {
        "to": Field(vector(3, maximum=SCENARIO_MAX_DISTANCE), default=None),
        "by": Field(vector(3, maximum=SCENARIO_MAX_DISTANCE), default=None),
    },
    "arc": _arc_fields(),
    "arc_translation": _arc_fields(),
    "screw": {"twist": Field(_twist)},
    "pose": {"goal": Field(_goal)},
}


def _segment(seg, k: int) -> tuple:
    """One inline segment table, every key checked (:data:`SEGMENT_FIELDS`), as sorted plain pairs."""
    from .. import motion as paths

    if not isinstance(seg, dict):
        raise Invalid("a segment table, e.g. {kind = 'line', by = [0.1, 0, 0], speed = 0.05}", f"[{k}]", seg)
    kind = seg.get("kind")
    if kind not in SEGMENT_FIELDS:
        raise Invalid(f"one of {', '.join(repr(x) for x in SEGMENT_FIELDS)}", f"[{k}].kind", kind)
    fields = {**SEGMENT_FIELDS[kind], **_SEGMENT_TIMING}
    for key, value in seg.items():
        if key == "kind":
            continue
        if key not in fields:
            raise Invalid(f"a key of a {kind!r} segment: {', '.join(sorted(fields))}", f"[{k}].{key}", value)
        try:
            fields[key].convert(value)
        except Invalid as exc:
            raise Invalid(str(exc), f"[{k}].{key}", value) from None
    for key, f in fields.items():
        if f.default is REQUIRED and key not in seg:
            raise Invalid(f"{key} = {f.expected} (a {kind!r} segment needs it)", f"[{k}]", seg)
    if kind == "line" and (seg.get("to") is None) == (seg.get("by") is None):
        raise Invalid("exactly one of to = [x, y, z] (a position) or by = [dx, dy, dz] (a displacement)", f"[{k}]", seg)
    try:
        paths.segment_from_dict(seg)
    except (TypeError, ValueError) as exc:
        raise Invalid(str(exc), f"[{k}]", seg) from None
    return tuple((key, _frozen(x)) for key, x in sorted(seg.items()))


def _frozen(x):
    """Lists as tuples, all the way down (a spec is hashed: a pose's rows too)."""
    return tuple(_frozen(y) for y in x) if isinstance(x, list | tuple) else x


def _segments(v):
    """``[path] segments``: a non-empty list of segment tables (:func:`chasles.paths.segment_from_dict`)."""
    if not isinstance(v, list) or not v:
        raise Invalid("a non-empty list of segment tables, e.g. [{kind = 'line', by = [0.1, 0, 0], speed = 0.05}]")
    return tuple(_segment(seg, k) for k, seg in enumerate(v))


_segments.expected = "a non-empty list of segment tables"  # type: ignore[attr-defined]  # a function attribute

# Inline segment keys that are positions: relative to the tool's start position, as [path] point is.
_SEGMENT_POSITIONS = ("to", "point")


def _build_program(v, g0):
    from .. import motion as paths
    from ..motion import gcode

    options = {k: v[k] for k in _PROGRAM_OPTIONS if v.get(k) is not None}
    if v.get("file") is not None:
        frame: Any = v.get("frame") or "tool"
        frame = frame if frame == "tool" else dict(frame)
        if v.get("tool_lengths"):  # from the scenario's [gcode] table
            options["tool_lengths"] = dict(v["tool_lengths"])
        return gcode.load(v["file"], frame=frame, start_pose=g0, orientation=v["orientation"], **options)
    segments = []
    for seg in v["segments"]:
        seg = dict(seg)
        for key in _SEGMENT_POSITIONS:
            if seg.get(key) is not None:
                seg[key] = g0[:3, 3] + np.asarray(seg[key], dtype=float)
        segments.append(paths.segment_from_dict(seg))
    seq_options: dict[str, Any] = {
        k: options[k] for k in ("mode", "ramp", "max_speed", "max_angular_speed") if k in options
    }
    if "max_acceleration" in options:
        seq_options["acceleration"] = options["max_acceleration"]
    if "max_angular_acceleration" in options:
        seq_options["angular_acceleration"] = options["max_angular_acceleration"]
    return paths.sequence(segments, start_pose=g0, **seq_options)


def _program_bound(v, g0):
    """A program must move somewhere (:func:`chasles.paths.sequence` refuses one that does not); a G-code file must read."""
    if v.get("file") is not None:
        return _gcode_bound(v, g0)
    at = (0.0, 0.0, 0.0)  # relative to the tool's start, as the segments' positions are
    for seg in map(dict, v["segments"]):
        if seg["kind"] == "line":
            goal = seg["to"] if seg.get("to") is not None else tuple(a + b for a, b in zip(at, seg["by"], strict=True))
            if math.dist(goal, at) > _TINY_MOVE:
                return None
            at = goal
        elif seg["kind"] in ("arc", "arc_translation"):
            if abs(seg.get("angle") or 0.0) > _TINY_MOVE:
                return None
        elif seg["kind"] != "screw" or math.hypot(*seg["twist"]) * (seg.get("duration") or 1.0) > _TINY_MOVE:
            return None  # a screw that turns or moves, or a pose (its goal is absolute)
    return "segments", f"at least one segment that moves (further than {_TINY_MOVE:g} m or rad)"


def _gcode_bound(v, g0):
    """A G-code program is read at parse time (tens of milliseconds): its own errors name the key ``path.file``."""
    from ..errors import ChaslesError

    try:
        path = _build_program(v, g0)
    except (ChaslesError, ValueError, TypeError) as exc:
        return "file", f"a G-code program chasles can follow: {' '.join(str(exc).split())}"
    _DURATIONS.clear()  # one program at a time: the one just parsed
    _DURATIONS[_program_key(v, g0)] = path.duration
    return None


_DURATIONS: dict = {}


def _program_key(v, g0):
    """What a program's duration depends on: its values, the tool's start and the file as it is now."""
    f = v.get("file")
    info = os.stat(f) if f is not None else None
    stamp = (info.st_mtime_ns, info.st_size) if info is not None else None
    return (tuple(sorted(v.items(), key=lambda kv: kv[0])), np.asarray(g0, dtype=float).tobytes(), stamp)


def program_duration(v: dict[str, Any], g0: np.ndarray) -> float:
    """How long a ``[path] kind = "program"`` takes, s, from its checked values ``v`` and the tool's start ``g0``.

    Parameters
    ----------
    v : dict
        The checked ``[path]`` values.
    g0 : numpy.ndarray, shape (4, 4)
        The tool's start pose, base frame.

    Returns
    -------
    float
        The program's duration, s (its :attr:`~chasles.paths.SequencePath.duration`).
    """
    key = _program_key(v, g0)
    if key not in _DURATIONS:
        _DURATIONS.clear()
        _DURATIONS[key] = _build_program(v, g0).duration
    return _DURATIONS[key]


#: A displacement below this is no motion, m (:mod:`chasles.motion.programs`).
_TINY_MOVE = 1e-12


def _one_program_source(v):
    if (v.get("file") is None) == (v.get("segments") is None):
        return ("file", "exactly one of file = 'part.nc' (G-code) or segments = [...] (inline screw motions)")
    if v.get("segments") is not None and v.get("frame") is not None:
        return ("frame", "a G-code file's work frame; inline segments are placed relative to the tool's start")
    return None


def _tool_lengths(v):
    """``[gcode] tool_lengths = { 1 = 0.05 }``: tool number -> length, m; as sorted ``(number, length)`` pairs."""
    expected = "a table of tool numbers (1, 2, ...) to lengths in m, e.g. { 1 = 0.05, 2 = 0.12 }"
    if not isinstance(v, dict):
        raise Invalid(expected)
    out = []
    for k, x in v.items():
        if not (isinstance(k, str) and k.isascii() and k.isdigit() and 1 <= int(k) <= 1_000_000):
            raise Invalid(expected, key=f".{k}", value=k)
        if isinstance(x, bool) or not isinstance(x, int | float) or not abs(x) <= _MAX_TOOL_LENGTH:
            raise Invalid(f"a length in m, |length| <= {_MAX_TOOL_LENGTH:g}", key=f".{k}", value=x)
        out.append((int(k), float(x)))
    return tuple(sorted(out))


_tool_lengths.expected = "a table of tool numbers to lengths in m"  # type: ignore[attr-defined]  # a function attribute
_MAX_TOOL_LENGTH = 10.0
#: The keys of a scenario's ``[gcode]`` table (with ``[path] kind = "program"`` and a G-code ``file``).
GCODE_FIELDS = {
    "tool_lengths": Field(_tool_lengths, default=(), doc="G43 H tool length offsets: { tool number = m }"),
}


#: Options of ``[path] kind = "program"`` passed on to :func:`chasles.gcode.load` (G-code) or
#: :func:`chasles.paths.sequence` (inline segments; the speed-related ones).
_PROGRAM_OPTIONS = (
    "mode",
    "ramp",
    "speed_override",
    "rapid_speed",
    "max_speed",
    "max_acceleration",
    "max_angular_speed",
    "max_angular_acceleration",
)


_POSITION = Field(vector(3, maximum=SCENARIO_MAX_DISTANCE), doc="m")
_POINT = Field(vector(3, maximum=SCENARIO_MAX_DISTANCE), doc="m, relative to the tool's start position")
_AXIS = Field(vector(3, nonzero=True), doc="direction of the screw axis")
_RATE = Field(number(positive=True, minimum=PATH_MIN_RATE, maximum=PATH_MAX_RATE), doc="rad/s")
_SPEED = Field(number(positive=True, minimum=PATH_MIN_SPEED, maximum=PATH_MAX_SPEED), doc="m/s")
_ACCELERATION = number(positive=True, minimum=PATH_MIN_ACCELERATION, maximum=PATH_MAX_ACCELERATION)

#: ``timing`` and ``span`` of the endless kinds (line, circle, helix): their own constant rate, or the
#: fastest timing of the stretch of ``span`` seconds at that rate.
_ENDLESS_TIMING = {
    "timing": Field(choice(("constant", "time-optimal")), default="constant", doc="'time-optimal': under [limits]"),
    "span": Field(
        number(positive=True, maximum=SCENARIO_MAX_DURATION),
        default=None,
        doc="s at the path's own rate: the stretch a time-optimal timing covers",
    ),
}


def _span_if_time_optimal(v):
    if v.get("timing") == TIME_OPTIMAL and v.get("span") is None:
        return "span", "span = the stretch of the path to time, s at its own rate (timing = 'time-optimal' needs it)"
    if v.get("timing") != TIME_OPTIMAL and v.get("span") is not None:
        return "span", "no span: it belongs to timing = 'time-optimal'"
    return None


@fill
def is_timed(spec: PathSpec) -> bool:
    """Whether a :class:`~chasles.scenario.PathSpec` is a timed motion (rest to rest, or time-optimal).

    %(params_path_spec)s

    Returns
    -------
    bool
        True for a timed kind and for ``timing = "time-optimal"``: the constant-twist laws do not follow it.
    """
    return PATH_KINDS[spec.kind].timed or dict(spec.values).get("timing") == TIME_OPTIMAL


#: Every path kind a scenario may name.
PATH_KINDS = {
    "line": PathKind(
        {"direction": Field(vector(3, nonzero=True)), "speed": _SPEED, **_ENDLESS_TIMING},
        _build_line,
        check=_span_if_time_optimal,
    ),
    "circle": PathKind(
        {"centre": _POINT, "axis": _AXIS, "rate": _RATE, **_ENDLESS_TIMING},
        _build_circle,
        check=_span_if_time_optimal,
        bound=_screw_bound("centre"),
    ),
    "helix": PathKind(
        {"point": _POINT, "axis": _AXIS, "pitch": Field(number(), doc="m/rad"), "rate": _RATE, **_ENDLESS_TIMING},
        _build_helix,
        check=_span_if_time_optimal,
        bound=_screw_bound("point"),
    ),
    "pose_to_pose": PathKind(
        {
            "translation": Field(
                vector(3, maximum=SCENARIO_MAX_DISTANCE), default=(0.0, 0.0, 0.0), doc="m, base-frame axes"
            ),
            "rotation": Field(vector(3), default=(0.0, 0.0, 0.0), doc="rotation vector, rad"),
            "duration": Field(number(positive=True, maximum=SCENARIO_MAX_DURATION), doc="s"),
            "timing": Field(
                choice(_timings()),
                default="quintic",
                doc="'time-optimal': the fastest under [limits] (duration unused)",
            ),
        },
        _build_pose_to_pose,
        timed=True,
        check=_rotation_below_pi,
        bound=_pose_to_pose_bound,
    ),
    "program": PathKind(
        {
            "file": Field(file_path("G-code file"), default=None, doc="a G-code program (see chasles.gcode)"),
            "segments": Field(_segments, default=None, doc="inline screw motions (chasles.paths.segment_from_dict)"),
            "frame": Field(_work_frame, default=None, doc="G-code work frame: 'tool' (default) or {origin, rpy}"),
            "orientation": Field(choice(("fixed", "screw", "free-roll")), default="fixed", doc="tool roll on arcs"),
            "mode": Field(choice(("blended", "stop_and_go")), default=None, doc="joins (default: G-code blended)"),
            "ramp": Field(choice(("smooth", "constant")), default=None, doc="speed ramps"),
            "speed_override": Field(
                number(positive=True, minimum=PATH_MIN_SPEED_OVERRIDE, maximum=PATH_MAX_SPEED_OVERRIDE),
                default=None,
                doc="feed multiplier",
            ),
            "rapid_speed": Field(_SPEED.convert, default=None, doc="G0 speed, m/s"),
            "max_speed": Field(_SPEED.convert, default=None, doc="m/s"),
            "max_acceleration": Field(_ACCELERATION, default=None, doc="m/s^2"),
            "max_angular_speed": Field(_RATE.convert, default=None, doc="rad/s"),
            "max_angular_acceleration": Field(_ACCELERATION, default=None, doc="rad/s^2"),
            "timing": Field(
                choice(("program", TIME_OPTIMAL)),
                default="program",
                doc="'time-optimal': the fastest within the feeds under [limits]",
            ),
        },
        _build_program,
        timed=True,
        check=_one_program_source,
        bound=_program_bound,
    ),
}
