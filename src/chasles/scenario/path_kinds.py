"""The kinds of ``[path]`` a scenario can ask for: each one's keys and how it is built."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .fields import Field, Invalid, choice, file_path, number, vector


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
    """

    fields: dict
    build: Callable
    timed: bool = False
    check: Callable | None = None


def _build_line(v, g0):
    from .. import motion as paths

    return paths.line(g0, direction=v["direction"], speed=v["speed"])


def _build_circle(v, g0):
    from .. import motion as paths

    return paths.circle(g0, centre=g0[:3, 3] + v["centre"], axis=v["axis"], rate=v["rate"])


def _build_helix(v, g0):
    from .. import motion as paths

    return paths.helix(g0, point=g0[:3, 3] + v["point"], axis=v["axis"], pitch=v["pitch"], rate=v["rate"])


def _build_pose_to_pose(v, g0):
    from .. import motion as paths
    from .. import se3

    # Rotate about the tool origin and translate, in base-frame axes.
    rot = se3.exp(np.concatenate([v["rotation"], np.zeros(3)]))[:3, :3]
    g1 = np.eye(4)
    g1[:3, :3] = rot @ g0[:3, :3]
    g1[:3, 3] = g0[:3, 3] + v["translation"]
    return paths.pose_to_pose(g0, g1, v["duration"], timing=v["timing"])


def _rotation_below_pi(v):
    if np.linalg.norm(v["rotation"]) >= np.pi:
        return "rotation", "a rotation vector of angle < pi rad"
    return None


def _timings():
    from ..motion.paths import TIMINGS

    return TIMINGS


def _work_frame(v):
    """``[path] frame``: ``"tool"``, or a table ``{origin = [m], rpy = [rad]}`` (base frame), as plain data."""
    if v == "tool":
        return v
    if not isinstance(v, dict) or not v or set(v) - {"origin", "rpy"}:
        raise Invalid("'tool' or a table with origin = [x, y, z] (m, base frame) and/or rpy = [roll, pitch, yaw] (rad)")
    return tuple((k, vector(3)(v[k])) for k in sorted(v))


_work_frame.expected = "'tool' or a table {origin = [x, y, z], rpy = [r, p, y]}"


def _segments(v):
    """``[path] segments``: a non-empty list of segment tables (:func:`chasles.paths.segment_from_dict`)."""
    from .. import motion as paths

    if not isinstance(v, list) or not v:
        raise Invalid("a non-empty list of segment tables, e.g. [{kind = 'line', by = [0.1, 0, 0], speed = 0.05}]")
    out = []
    for k, seg in enumerate(v):
        try:
            paths.segment_from_dict(seg)
        except (TypeError, ValueError) as exc:
            raise Invalid(f"segment {k}: {exc}") from None
        out.append(tuple((key, tuple(x) if isinstance(x, list) else x) for key, x in sorted(seg.items())))
    return tuple(out)


_segments.expected = "a non-empty list of segment tables"

# Inline segment keys that are positions: relative to the tool's start position, as [path] point is.
_SEGMENT_POSITIONS = ("to", "point")


def _build_program(v, g0):
    from .. import motion as paths
    from ..motion import gcode

    options = {k: v[k] for k in _PROGRAM_OPTIONS if v.get(k) is not None}
    if v.get("file") is not None:
        frame = v.get("frame") or "tool"
        frame = frame if frame == "tool" else dict(frame)
        return gcode.load(v["file"], frame=frame, start_pose=g0, orientation=v["orientation"], **options)
    segments = []
    for seg in v["segments"]:
        seg = dict(seg)
        for key in _SEGMENT_POSITIONS:
            if seg.get(key) is not None:
                seg[key] = g0[:3, 3] + np.asarray(seg[key], dtype=float)
        segments.append(paths.segment_from_dict(seg))
    seq_options = {k: options[k] for k in ("mode", "ramp", "max_speed", "max_angular_speed") if k in options}
    if "max_acceleration" in options:
        seq_options["acceleration"] = options["max_acceleration"]
    if "max_angular_acceleration" in options:
        seq_options["angular_acceleration"] = options["max_angular_acceleration"]
    return paths.sequence(segments, start_pose=g0, **seq_options)


def _one_program_source(v):
    if (v.get("file") is None) == (v.get("segments") is None):
        return ("file", "exactly one of file = 'part.nc' (G-code) or segments = [...] (inline screw motions)")
    if v.get("segments") is not None and v.get("frame") is not None:
        return ("frame", "a G-code file's work frame; inline segments are placed relative to the tool's start")
    return None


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


_POINT = Field(vector(3), doc="m, relative to the tool's start position")
_AXIS = Field(vector(3, nonzero=True), doc="direction of the screw axis")
_RATE = Field(number(positive=True), doc="rad/s")

#: Every path kind a scenario may name.
PATH_KINDS = {
    "line": PathKind(
        {"direction": Field(vector(3, nonzero=True)), "speed": Field(number(positive=True), doc="m/s")}, _build_line
    ),
    "circle": PathKind({"centre": _POINT, "axis": _AXIS, "rate": _RATE}, _build_circle),
    "helix": PathKind(
        {"point": _POINT, "axis": _AXIS, "pitch": Field(number(), doc="m/rad"), "rate": _RATE}, _build_helix
    ),
    "pose_to_pose": PathKind(
        {
            "translation": Field(vector(3), default=(0.0, 0.0, 0.0), doc="m, base-frame axes"),
            "rotation": Field(vector(3), default=(0.0, 0.0, 0.0), doc="rotation vector, rad"),
            "duration": Field(number(positive=True), doc="s"),
            "timing": Field(choice(_timings()), default="quintic"),
        },
        _build_pose_to_pose,
        timed=True,
        check=_rotation_below_pi,
    ),
    "program": PathKind(
        {
            "file": Field(file_path("G-code file"), default=None, doc="a G-code program (see chasles.gcode)"),
            "segments": Field(_segments, default=None, doc="inline screw motions (chasles.paths.segment_from_dict)"),
            "frame": Field(_work_frame, default=None, doc="G-code work frame: 'tool' (default) or {origin, rpy}"),
            "orientation": Field(choice(("fixed", "screw", "free-roll")), default="fixed", doc="tool roll on arcs"),
            "mode": Field(choice(("blended", "stop_and_go")), default=None, doc="joins (default: G-code blended)"),
            "ramp": Field(choice(("smooth", "constant")), default=None, doc="speed ramps"),
            "speed_override": Field(number(positive=True), default=None, doc="feed multiplier"),
            "rapid_speed": Field(number(positive=True), default=None, doc="G0 speed, m/s"),
            "max_speed": Field(number(positive=True), default=None, doc="m/s"),
            "max_acceleration": Field(number(positive=True), default=None, doc="m/s^2"),
            "max_angular_speed": Field(number(positive=True), default=None, doc="rad/s"),
            "max_angular_acceleration": Field(number(positive=True), default=None, doc="rad/s^2"),
        },
        _build_program,
        timed=True,
        check=_one_program_source,
    ),
}
