"""Sequences of screw motions: robot programs, one segment after another.

:func:`sequence` chains segments — lines, arcs and helices, general screws,
pose-to-pose moves — each with its own speed, into one path
(:class:`SequencePath`) with the protocol of every chasles path: ``pose(t)``,
``twist(t)``, ``twist_rate(t)``, and per segment its screw and time span. The
tool's pose is continuous everywhere and its spatial twist too (C1; the
commanded twist rate is continuous as well with the default ramps). Two ways
to join segments:

``"stop_and_go"``
    Every segment starts and ends at rest. On segment ``k`` the pose is
    ``g(t) = exp(sigma_k(t) s_k) g_k`` exactly: it accelerates along its screw,
    cruises, decelerates, with a time scaling ``sigma_k`` whose ramps are
    ``ramp="smooth"`` (``dsigma/dt`` a cubic smoothstep: the acceleration rises
    from and falls back to zero, so the commanded twist rate, hence the torque,
    is continuous) or ``ramp="constant"`` (constant acceleration: the
    paper's accelerating law ``V = a t s`` is exactly the first phase; the
    acceleration jumps at the phase changes).

``"blended"``
    The program starts and ends at rest (ramps on the first and last
    segments) and keeps its speed through the joins: around the join ``j`` at
    time ``t_j`` between segments ``k`` and ``k + 1`` the pose over
    ``|t - t_j| <= h_j`` is ``g(t) = G_{k+1}(a(t)) G_k(b(t)) c_j``, where
    ``c_j`` is the programmed corner, ``G_k(b)`` the displacement of segment
    ``k``'s cruise ``b`` seconds from the corner, ``a = u beta``,
    ``b = u (1 - beta)``, ``u = t - t_j`` and ``beta`` the quintic smoothstep
    from 0 to 1 across the window. The blend is C2 at its ends (it leaves
    segment ``k`` and joins ``k + 1`` with equal pose, twist and twist rate),
    passes through the corner at ``t_j`` and keeps each segment's time span;
    :meth:`SequencePath.blend_deviations` reports the largest distance and
    angle between the blended and the programmed pose. A join with too little
    cruise on either side to blend within the acceleration limits stops
    instead (listed in :attr:`SequencePath.stops`).

Segments (keyword-only arguments; geometric arguments in the order of
:func:`chasles.se3.screw`, ``axis`` then ``point``):

- :class:`Line` ``(to= | by=)``: the tool point to a position, orientation kept;
- :class:`Arc` ``(axis=, point=, angle=, pitch=0)``: a screw motion about a
  fixed axis by any angle (several turns allowed): circle (pitch 0) or helix;
  the tool turns with the arc;
- :class:`ArcTranslation` ``(axis=, point=, angle=, pitch=0)``: the tool point
  on the same circle or helix, orientation fixed (a circular translation: not
  a one-parameter subgroup);
- :class:`Screw` ``(twist=, duration=)``: constant spatial twist;
- :class:`Pose` ``(goal=)``: the screw motion to a pose (Chasles);
- :class:`Dwell` ``(duration=)``: the tool holds still (G-code ``G4``); the tool stops before and
  starts from rest after it, in either mode.

Each takes its speed as ``speed`` (m/s of the tool point along its path),
``rate`` (rad/s of rotation) or ``duration`` (s); given several, the slowest
wins. A segment with no motion (zero length and angle) is dropped.

Examples
--------
>>> import numpy as np
>>> from chasles import paths
>>> g0 = np.eye(4)
>>> prog = paths.sequence(
...     [paths.Line(to=[0.1, 0, 0], speed=0.05),
...      paths.Arc(axis=[0, 0, 1], point=[0.1, 0.05, 0], angle=2 * np.pi, pitch=0.002 / np.pi, speed=0.05)],
...     start_pose=g0, mode="stop_and_go", acceleration=0.5)
>>> len(prog.segments), bool(np.allclose(prog.pose(prog.duration)[:3, 3], [0.1, 0, 0.004]))
(2, True)
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from .. import se3
from .._compiled import api as fast
from .._docstrings import fill
from ..caps import PATH_MAX_ANGLE, PATH_MAX_RATE, PATH_MAX_SPEED, PATH_MIN_SPEED
from ..errors import ArgumentError, ArgumentTypeError
from .paths import _Path

__all__ = [
    "MODES",
    "RAMPS",
    "Arc",
    "ArcTranslation",
    "Dwell",
    "Line",
    "Pose",
    "Screw",
    "SegmentSpan",
    "SequencePath",
    "segment_from_dict",
    "sequence",
]

#: How segments are joined.
MODES = ("stop_and_go", "blended")
#: Shapes of the acceleration ramps.
RAMPS = ("smooth", "constant")

# Ramp duration per unit of (cruise rate / acceleration limit): the smooth ramp's
# peak acceleration is 1.5 times its mean.
_RAMP_FACTOR = {"smooth": 1.5, "constant": 1.0}
# Lengths and angles below these count as no motion (m, rad).
_TINY_LENGTH = 1e-12
_TINY_ANGLE = 1e-12


# ------------------------------------------------------------- small algebra
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _Ad_apply(g, s):
    """``Ad(g) s`` without the 6x6 matrix."""
    R, p = g[:3, :3], g[:3, 3]
    w = R @ s[:3]
    return np.concatenate([w, _cross(p, w) + R @ s[3:]])


def _bracket(a, b):
    return np.concatenate([_cross(a[:3], b[:3]), _cross(a[:3], b[3:]) + _cross(a[3:], b[:3])])


def _vec3(x, name):
    try:
        v = np.array(x, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentTypeError(f"{name} must be 3 numbers, got {x!r}") from None
    if v.shape != (3,) or not (math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])):
        raise ArgumentError(f"{name} must be 3 finite numbers (shape (3,)), got {v.tolist()}")
    return v


def _unit(x, name):
    v = _vec3(x, name)
    n = math.sqrt(float(v @ v))
    if n == 0.0:
        raise ArgumentError(f"{name} must be a non-zero vector, got {v.tolist()}")
    return v / n


def _finite(x, name):
    v = se3.as_float(x, name)
    if not math.isfinite(v):
        raise ArgumentError(f"{name} must be finite, got {x!r}")
    return v


def _optional_positive(x, name):
    if x is None:
        return None
    v = _finite(x, name)
    if v <= 0.0:
        raise ArgumentError(f"{name} must be positive, got {x!r}")
    # A speed or rate at least the paths' floor (caps.PATH_MIN_SPEED = PATH_MIN_RATE): 5e-324 divided by zero.
    # (A tiny duration is refused by the speed it makes, naming PATH_MAX_SPEED.)
    if name in ("speed", "rate") and v < PATH_MIN_SPEED:
        raise ArgumentError(f"{name} must be at least {PATH_MIN_SPEED:g}, got {x!r}")
    return v


def _pose(g, name):
    return np.array(se3.check_single_pose(g, name), dtype=float)


# ------------------------------------------------------------------ motions
class _ScrewMotion:
    """``D(sigma) = exp(sigma s)``: a one-parameter subgroup, sigma in [0, 1]."""

    is_screw = True

    def __init__(self, start_pose, s):
        self.start_pose = start_pose
        self.screw = s
        w, v = s[:3], s[3:]
        self.angle = math.sqrt(float(w @ w))
        # The tool point's speed is the same all along a screw motion.
        u = v + _cross(w, start_pose[:3, 3])
        self.length = math.sqrt(float(u @ u))
        self._zero = np.zeros(6)

    def displacement(self, sigma):
        return fast.exp(sigma * self.screw)

    def state(self, sigma):
        """``(D, dD/dsigma D^-1, its sigma-derivative)`` at ``sigma``."""
        if sigma == 0.0:
            return np.eye(4), self.screw, self._zero
        return fast.exp(sigma * self.screw), self.screw, self._zero

    def velocity(self, sigma):
        return self.screw

    def acceleration(self, sigma):
        return self._zero

    def axis(self):
        """``(point, direction)`` of the line the tool point turns about or travels."""
        w, v = self.screw[:3], self.screw[3:]
        if self.angle == 0.0:
            return self.start_pose[:3, 3].copy(), v / np.linalg.norm(v), True
        return _cross(w, v) / self.angle**2, w / self.angle, False


class _Dwell(_ScrewMotion):
    """The tool holding still (a G4 dwell): the zero screw, ``D(sigma) = I``."""

    def __init__(self, start_pose):
        super().__init__(start_pose, np.zeros(6))

    def axis(self):
        """The tool point and the tool's approach axis: a dwell has no axis of its own."""
        return self.start_pose[:3, 3].copy(), self.start_pose[:3, 2].copy(), True


class _ArcTranslation:
    """The tool point on a circle or helix, orientation fixed: ``D(sigma)`` a pure translation."""

    is_screw = False

    def __init__(self, start_pose, axis, point, angle, advance):
        self.start_pose = start_pose
        self.axis_dir, self.centre = axis, point
        self.theta, self.advance = float(angle), float(advance)
        r = start_pose[:3, 3] - point
        self.radial = r - axis * (axis @ r)  # from the axis to the start point, perpendicular
        self.binormal = _cross(axis, self.radial)
        radius = float(np.linalg.norm(self.radial))
        self.angle = 0.0  # the orientation does not turn
        self.length = math.hypot(abs(self.theta) * radius, self.advance)
        # The screw the tool point follows (for axis distances and reports): theta (a, c x a + pitch a).
        pitch = self.advance / self.theta if self.theta else 0.0
        self.screw = self.theta * np.concatenate([axis, _cross(point, axis) + pitch * axis])

    def state(self, sigma):
        # With the radial vector r perpendicular to the unit axis a, Rodrigues is r cos + (a x r) sin.
        phi = sigma * self.theta
        c, s = math.cos(phi), math.sin(phi)
        rr = c * self.radial + s * self.binormal
        arr = c * self.binormal - s * self.radial  # a x rr
        g = np.eye(4)
        g[:3, 3] = rr - self.radial + sigma * self.advance * self.axis_dir
        W = np.zeros(6)
        W[3:] = self.theta * arr + self.advance * self.axis_dir
        dW = np.zeros(6)
        dW[3:] = -(self.theta**2) * rr
        return g, W, dW

    def displacement(self, sigma):
        return self.state(sigma)[0]

    def velocity(self, sigma):
        return self.state(sigma)[1]

    def acceleration(self, sigma):
        return self.state(sigma)[2]

    def axis(self):
        return self.centre.copy(), self.axis_dir.copy(), False


# ------------------------------------------------------------ segment specs
@dataclass(frozen=True)
class _Spec:
    speed: float | None = None
    rate: float | None = None
    duration: float | None = None
    label: str = ""

    def _timing_args(self):
        return (
            _optional_positive(self.speed, "speed"),
            _optional_positive(self.rate, "rate"),
            _optional_positive(self.duration, "duration"),
        )


@dataclass(frozen=True)
class Line(_Spec):
    """A straight move of the tool point, orientation kept.

    Attributes
    ----------
    to : array_like, shape (3,), optional
        Goal position of the tool point, m, base frame.
    by : array_like, shape (3,), optional
        Displacement instead of ``to``, m, base frame.
    speed : float, optional
        Tool point speed, m/s.
    rate : float, optional
        Not used by a line (it does not turn); accepted for uniformity.
    duration : float, optional
        s.
    label : str
        A name for reports (e.g. the G-code line).
    """

    to: object = None
    by: object = None

    def _build(self, g):
        if (self.to is None) == (self.by is None):
            raise ArgumentError("Line needs exactly one of to= (a position) or by= (a displacement)")
        d = _vec3(self.by, "by") if self.by is not None else _vec3(self.to, "to") - g[:3, 3]
        return _ScrewMotion(g, np.concatenate([np.zeros(3), d]))


def _arc_geometry(spec):
    """``(unit axis, point, angle, pitch)`` of an :class:`Arc` or :class:`ArcTranslation`, checked."""
    return (
        _unit(spec.axis, "axis"),
        _vec3(spec.point, "point"),
        _angle(spec.angle),
        _finite(spec.pitch, "pitch"),
    )


def _angle(angle) -> float:
    """An arc's turn, rad, within ``+-caps.PATH_MAX_ANGLE`` (at -1e308 its square overflowed: an OverflowError)."""
    theta = _finite(angle, "angle")
    if not abs(theta) <= PATH_MAX_ANGLE:
        raise ArgumentError(f"angle must be within +-{PATH_MAX_ANGLE:g} rad, got {angle!r}")
    return theta


@dataclass(frozen=True)
class Arc(_Spec):
    """A screw motion about a fixed axis by ``angle``: the tool point on a circle or helix, the tool turning with it.

    Attributes
    ----------
    axis : array_like, shape (3,)
        Direction of the axis, base frame; normalised. The turn is right-handed about it.
    point : array_like, shape (3,)
        A point on the axis, m, base frame.
    angle : float
        Signed angle of the turn, rad; any size (several turns).
    pitch : float
        Advance along ``axis`` per radian, m/rad (0: a circle).
    speed, rate, duration : float, optional
        Tool point speed (m/s), turning rate (rad/s) or duration (s).
    label : str
        A name for reports.
    """

    axis: object = None
    point: object = None
    angle: float = 0.0
    pitch: float = 0.0

    def _build(self, g):
        a, r, theta, p = _arc_geometry(self)
        return _ScrewMotion(g, theta * se3.screw(a, r, p))


@dataclass(frozen=True)
class ArcTranslation(_Spec):
    """The tool point on the circle or helix of :class:`Arc`, the tool's orientation fixed.

    A circular translation: not a one-parameter subgroup of SE(3), so the
    geodesic laws cannot follow it; screw tracking and the baselines can.

    Attributes
    ----------
    axis : array_like, shape (3,)
        Direction of the axis, base frame; normalised.
    point : array_like, shape (3,)
        A point on the axis, m, base frame.
    angle : float
        Signed angle, rad; any size.
    pitch : float
        Advance along ``axis`` per radian, m/rad.
    speed, rate, duration : float, optional
        Tool point speed (m/s), angular rate of the point about the axis
        (rad/s) or duration (s).
    label : str
        A name for reports.
    """

    axis: object = None
    point: object = None
    angle: float = 0.0
    pitch: float = 0.0

    def _build(self, g):
        a, r, theta, p = _arc_geometry(self)
        return _ArcTranslation(g, a, r, theta, p * theta)


@dataclass(frozen=True)
class Screw(_Spec):
    """Constant spatial twist ``twist`` for ``duration`` seconds (at the nominal speed).

    Attributes
    ----------
    twist : array_like, shape (6,)
        ``(omega, v)``, rad/s and m/s, base frame.
    duration : float
        s (required unless ``speed`` or ``rate`` is given, which then rescale).
    speed, rate : float, optional
        Tool point speed (m/s) or turning rate (rad/s) instead.
    label : str
        A name for reports.
    """

    twist: object = None

    def _build(self, g):
        s = np.asarray(se3.check_screw(self.twist, "twist"), dtype=float)
        if s.shape != (6,):
            raise ArgumentError(f"twist must have shape (6,), got {s.shape}")
        T = _optional_positive(self.duration, "duration")
        return _ScrewMotion(g, s * (T if T is not None else 1.0))


@dataclass(frozen=True)
class Pose(_Spec):
    """The single screw motion to ``goal`` (``s = log(goal g^-1)``, rotation at most pi).

    Attributes
    ----------
    goal : array_like, shape (4, 4)
        Goal pose, base frame, m.
    speed, rate, duration : float, optional
        Tool point speed (m/s), turning rate (rad/s) or duration (s).
    label : str
        A name for reports.
    """

    goal: object = None

    def _build(self, g):
        goal = _pose(self.goal, "goal")
        return _ScrewMotion(g, fast.log(goal @ se3.inverse(g)))


@dataclass(frozen=True)
class Dwell(_Spec):
    """The tool holds still for ``duration`` seconds (G-code ``G4 P``): the joins on both sides stop.

    Attributes
    ----------
    duration : float
        s, positive.
    speed, rate : None
        Not taken: a dwell does not move (given, they are an error).
    label : str
        A name for reports.
    """

    def _build(self, g):
        _optional_positive(self.duration, "duration")
        if self.duration is None or self.speed is not None or self.rate is not None:
            raise ArgumentError(f"a dwell takes duration= (s) only, got {self!r}")
        return _Dwell(g)


_KINDS = {
    "line": Line,
    "arc": Arc,
    "arc_translation": ArcTranslation,
    "screw": Screw,
    "pose": Pose,
    "dwell": Dwell,
}


def segment_from_dict(spec: dict):
    """A segment from a plain dict, e.g. one entry of a scenario file's ``segments`` list.

    Parameters
    ----------
    spec : dict
        ``{"kind": "line" | "arc" | "arc_translation" | "screw" | "pose", ...}`` and
        the keyword arguments of that segment class (:class:`Line`,
        :class:`Arc`, :class:`ArcTranslation`, :class:`Screw`, :class:`Pose`).

    Returns
    -------
    Line, Arc, ArcTranslation, Screw or Pose

    Raises
    ------
    ValueError
        For an unknown kind or argument (the message lists the valid ones).
    """
    if not isinstance(spec, dict):
        raise ArgumentTypeError(f"a segment spec must be a dict, got {type(spec).__name__}")
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind not in _KINDS:
        raise ArgumentError(f"segment kind must be one of {sorted(_KINDS)}, got {kind!r}")
    cls = _KINDS[kind]
    fields = set(cls.__dataclass_fields__)
    bad = sorted(set(spec) - fields)
    if bad:
        raise ArgumentError(f"unknown argument(s) {bad} for a {kind!r} segment; expected some of {sorted(fields)}")
    return cls(**spec)


# ------------------------------------------------------------------ timing
class _Timing:
    """``sigma(tau)`` on ``[0, T]``: optional ramp up, cruise at ``c``, optional ramp down."""

    __slots__ = ("T", "Ta", "Tc", "Td", "c", "ramp", "sa")

    def __init__(self, c, Ta, Td, ramp):
        self.c, self.Ta, self.Td, self.ramp = c, Ta, Td, ramp
        self.sa = 0.5 * c * Ta  # sigma covered by a ramp
        self.Tc = max(0.0, (1.0 - 0.5 * c * (Ta + Td)) / c)
        self.T = Ta + self.Tc + Td

    def _up(self, tau, Tr):
        c = self.c
        if self.ramp == "constant":
            a = c / Tr
            return 0.5 * a * tau * tau, a * tau, a
        x = tau / Tr
        return c * Tr * (x**3 - 0.5 * x**4), c * (3 * x * x - 2 * x**3), c / Tr * (6 * x - 6 * x * x)

    def at(self, tau):
        """``(sigma, dsigma/dt, d2sigma/dt2)`` at local time ``tau`` (cruise extended outside [0, T])."""
        c = self.c
        if self.Ta > 0.0 and tau <= self.Ta:
            if tau <= 0.0:
                return 0.0, 0.0, 0.0
            return self._up(tau, self.Ta)
        tc_end = self.Ta + self.Tc
        if self.Td > 0.0 and tau >= tc_end:
            r = self.T - tau
            if r <= 0.0:
                return 1.0, 0.0, 0.0
            s, ds, dds = self._up(r, self.Td)
            return 1.0 - s, ds, -dds
        base = 0.5 * c * self.Ta if self.Ta > 0.0 else 0.0
        return base + c * (tau - self.Ta), c, 0.0


def _quintic(u):
    return u**3 * (10 - 15 * u + 6 * u * u), 30 * u * u * (1 - u) ** 2, 60 * u * (1 - u) * (1 - 2 * u)


@dataclass(eq=False)
class SegmentSpan:
    """One segment of a :class:`SequencePath`: its motion, screw and time span.

    Attributes
    ----------
    index : int
        Position in the sequence.
    kind : str
        ``"line"``, ``"arc"``, ``"arc_translation"``, ``"screw"`` or ``"pose"``.
    label : str
        The name given (e.g. the G-code line).
    t0, t1 : float
        Time span, s: the segment's nominal start and end.
    start_pose, end_pose : numpy.ndarray, shape (4, 4)
        Programmed poses at ``t0`` and ``t1``.
    screw : numpy.ndarray, shape (6,)
        ``s_k`` with ``g(t) = exp(sigma(t) s_k) g_k``, sigma from 0 to 1 (for an
        arc translation: the screw its tool point follows).
    is_screw : bool
        Whether the motion is a one-parameter subgroup (the geodesic laws apply).
    length : float
        Path length of the tool point, m.
    angle : float
        Rotation of the tool, rad.
    rate : float
        Cruise ``dsigma/dt``, 1/s.
    """

    index: int
    kind: str
    label: str
    t0: float
    t1: float
    start_pose: np.ndarray
    end_pose: np.ndarray
    screw: np.ndarray
    is_screw: bool
    length: float
    angle: float
    rate: float
    _motion: object = field(repr=False, compare=False, default=None)
    _timing: object = field(repr=False, compare=False, default=None)

    @property
    def cruise_twist(self) -> np.ndarray:
        """Spatial twist at the start of the cruise, ``rate * s_k`` for a screw, shape (6,)."""
        return self.rate * self._motion.velocity(0.0)


# ------------------------------------------------------------------ the path
class SequencePath(_Path):
    """Screw motions one after another: the path that :func:`sequence` builds.

    Build it with :func:`sequence` (or :mod:`chasles.gcode`), which times the
    segments and chooses the blends; the constructor only stores them.

    Parameters
    ----------
    spans : sequence of SegmentSpan
        The timed segments, in order, each starting where the previous ends.
    mode : str
        ``"stop_and_go"`` or ``"blended"``.
    ramp : str
        ``"smooth"`` or ``"constant"``.
    blends : sequence of tuple
        ``(j, t_j, h_j)``: the blended joins.
    stops : sequence of int
        The joins where the tool stops.
    task : str
        ``"pose"`` or ``"position+axis"``.
    tool_axis : array_like, shape (3,)
        The tool's axis in the tool frame.
    meta : dict, optional
        Where the program came from.
    params : dict, optional
        The options it was built with (for reports).

    Attributes
    ----------
    segments : tuple of SegmentSpan
        The segments, in order.
    mode : str
        ``"stop_and_go"`` or ``"blended"``.
    ramp : str
        ``"smooth"`` or ``"constant"``.
    duration : float
        End of the last segment, s; after it the path rests at ``end_pose``.
    start_pose, end_pose : numpy.ndarray, shape (4, 4)
        First and last poses.
    blends : list of tuple
        ``(join index j, t_j, half-width h_j)``: segment ``j - 1`` joins ``j`` at ``t_j``.
    stops : list of int
        Joins ``j`` where the tool stops (every join in stop-and-go; in blended
        mode those with too little cruise on either side to blend within the
        acceleration limits).
    task : str
        ``"pose"``, or ``"position+axis"`` when the roll about the tool axis
        is not controlled (see :mod:`chasles.gcode`, ``orientation="free-roll"``).
    tool_axis : numpy.ndarray, shape (3,)
        The free axis in the tool frame when ``task == "position+axis"``.
    meta : dict
        Where the program came from (e.g. the G-code file, its records).
    kind : str
        ``"sequence"``.

    Notes
    -----
    ``pose``, ``twist`` and ``twist_rate`` at one time are computed together
    and the last one kept, so a controller calling all three per tick pays once.
    """

    kind = "sequence"
    is_constant_twist = False

    def __init__(
        self, spans, mode, ramp, blends, *, stops=(), task="pose", tool_axis=(0.0, 0.0, 1.0), meta=None, params=None
    ):
        self.segments = tuple(spans)
        self.mode, self.ramp = mode, ramp
        self.blends = list(blends)
        self.stops = list(stops)
        self.start_pose = self.segments[0].start_pose
        self.end_pose = self.segments[-1].end_pose
        self.duration = self.segments[-1].t1
        self.timing = mode
        self.task = task
        self.tool_axis = np.asarray(tool_axis, dtype=float)
        self.meta = dict(meta or {})
        self.params = dict(params or {})
        self._starts = [s.t0 for s in self.segments]
        self._blend_at = {j: (tj, h) for j, tj, h in self.blends}
        self._cache_t = None
        self._cache = None

    def __repr__(self):
        return f"SequencePath({len(self.segments)} segments, {self.mode}, {self.duration:.4g} s)"

    # --------------------------------------------------------------- lookup
    @property
    def is_screw_sequence(self) -> bool:
        """Whether every segment is a one-parameter subgroup (the geodesic laws can follow it)."""
        return all(s.is_screw for s in self.segments)

    @property
    def screws(self) -> np.ndarray:
        """The segments' screws ``s_k``, shape (n, 6), spatial, per unit of sigma."""
        return np.array([s.screw for s in self.segments])

    @property
    def spans(self) -> np.ndarray:
        """The segments' time spans ``(t0, t1)``, shape (n, 2), s."""
        return np.array([(s.t0, s.t1) for s in self.segments])

    @fill
    def segment_index(self, t) -> int:
        """Index of the segment whose span holds ``t`` (0 before the start, the last after the end).

        %(params_t)s

        Returns
        -------
        int
        """
        return max(0, bisect.bisect_right(self._starts, float(t)) - 1)

    @fill
    def blend_at(self, t):
        """``(j, t_j, h_j)`` of the blend active at ``t``, or ``None``.

        %(params_t)s

        Returns
        -------
        tuple or None
            The join index, its time (s) and the blend half-width (s).
        """
        t = float(t)
        k = self.segment_index(t)
        for j in (k, k + 1):
            b = self._blend_at.get(j)
            if b is not None and abs(t - b[0]) < b[1]:
                return j, b[0], b[1]
        return None

    def segment_progress(self, t):
        """``(k, sigma, dsigma/dt, d2sigma/dt2)`` of the segment active at ``t``, ignoring blends.

        Parameters
        ----------
        t : float
            Time, s (finite).

        Returns
        -------
        k : int
            Segment index.
        sigma : float
            Progress along ``s_k``, 0 to 1.
        dsigma, ddsigma : float
            Its first and second time derivatives, 1/s and 1/s^2.
        """
        t = _finite(t, "t")
        k = self.segment_index(t)
        seg = self.segments[k]
        if t >= self.duration:
            return k, 1.0, 0.0, 0.0
        s, ds, dds = seg._timing.at(t - seg.t0)
        return k, s, ds, dds

    # ------------------------------------------------------------ evaluation
    def _segment_state(self, seg, tau):
        s, ds, dds = seg._timing.at(tau)
        D, W, dW = seg._motion.state(s)
        return D @ seg.start_pose, ds * W, dds * W + ds * ds * dW

    def _blend_state(self, j, tj, h, t):
        left, right = self.segments[j - 1], self.segments[j]
        u = t - tj
        x = (u + h) / (2.0 * h)
        b0, b1, b2 = _quintic(x)
        b1, b2 = b1 / (2.0 * h), b2 / (4.0 * h * h)
        A, dA, ddA = u * b0, b0 + u * b1, 2.0 * b1 + u * b2
        B, dB, ddB = u * (1.0 - b0), (1.0 - b0) - u * b1, -2.0 * b1 - u * b2
        ml, mr = left._motion, right._motion
        cl, cr = left.rate, right.rate
        sl = 1.0 + cl * B  # segment k's cruise, B seconds from the corner
        sr = cr * A
        E, Wr, dWr = mr.state(sr)
        Dl, Wl, dWl = ml.state(sl)
        g = E @ (Dl @ left.start_pose)
        Ur, dUr = cr * Wr, cr * cr * dWr
        Ul, dUl = cl * Wl, cl * cl * dWl
        X = _Ad_apply(E, dB * Ul)
        V = dA * Ur + X
        dV = ddA * Ur + dA * dA * dUr + dA * _bracket(Ur, X) + _Ad_apply(E, ddB * Ul + dB * dB * dUl)
        return g, V, dV

    def state(self, t):
        """``(g_d, V_d, dV_d/dt)`` at ``t``: pose (4, 4), spatial twist (6,), its rate (6,).

        Parameters
        ----------
        t : float
            Time, s (finite; before 0 and after :attr:`duration` the path rests).

        Returns
        -------
        g : numpy.ndarray, shape (4, 4)
            Desired pose, base frame, m.
        V : numpy.ndarray, shape (6,)
            Desired spatial twist ``(omega, v)``, rad/s and m/s.
        dV : numpy.ndarray, shape (6,)
            Its rate, rad/s^2 and m/s^2.
        """
        t = _finite(t, "t")
        if t == self._cache_t:
            return self._cache
        if t <= 0.0:
            out = (self.start_pose.copy(), np.zeros(6), np.zeros(6))
        elif t >= self.duration:
            out = (self.end_pose.copy(), np.zeros(6), np.zeros(6))
        else:
            b = self.blend_at(t)
            if b is not None:
                out = self._blend_state(b[0], b[1], b[2], t)
            else:
                seg = self.segments[self.segment_index(t)]
                out = self._segment_state(seg, t - seg.t0)
        self._cache_t, self._cache = t, out
        return out

    def pose(self, t) -> np.ndarray:
        return self.state(t)[0].copy()

    def twist(self, t) -> np.ndarray:
        return self.state(t)[1].copy()

    def twist_rate(self, t) -> np.ndarray:
        return self.state(t)[2].copy()

    def poses(self, times) -> np.ndarray:
        return np.array([self.state(t)[0] for t in np.atleast_1d(times)]).reshape(-1, 4, 4)

    @fill
    def programmed_pose(self, t) -> np.ndarray:
        """The pose of the segments themselves at ``t``, without blends, shape (4, 4).

        %(params_t)s

        Returns
        -------
        numpy.ndarray, shape (4, 4)
            Base frame, m. Equal to :meth:`pose` outside the blends.
        """
        t = _finite(t, "t")
        if t <= 0.0:
            return self.start_pose.copy()
        if t >= self.duration:
            return self.end_pose.copy()
        seg = self.segments[self.segment_index(t)]
        return self._segment_state(seg, t - seg.t0)[0]

    def axis_distances(self, times, points) -> np.ndarray:
        """Distance of each point from the axis of the segment active at its time, m; shape (m,).

        For a line the axis is the line the tool point travels.

        Parameters
        ----------
        times : array_like, shape (m,)
            s.
        points : array_like, shape (m, 3)
            Tool positions, m, base frame.

        Returns
        -------
        numpy.ndarray, shape (m,)
            m.
        """
        times = np.atleast_1d(np.asarray(times, dtype=float))
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        out = np.empty(len(times))
        for i, (t, p) in enumerate(zip(times, points, strict=True)):
            r, d, _ = self.segments[self.segment_index(t)]._motion.axis()
            rel = p - r
            out[i] = np.linalg.norm(rel - (rel @ d) * d)
        return out

    def blend_deviations(self, samples: int = 65) -> list[dict]:
        """Largest distance between the blended and the programmed pose, per blend.

        Parameters
        ----------
        samples : int
            Samples across each blend window (at least 3).

        Returns
        -------
        list of dict
            One per blend: ``join`` (index of the segment it enters), ``t``
            (join time, s), ``half_width`` (s), ``position_m`` (largest
            distance of the tool point from where the programmed segments put
            it at the same time, m) and ``angle_rad`` (largest rotation angle
            between the two orientations, rad). At ``t`` itself the blend is
            exactly at the programmed corner.
        """
        n = int(samples)
        if n < 3:
            raise ArgumentError(f"samples must be at least 3, got {samples!r}")
        out = []
        for j, tj, h in self.blends:
            dp, da = 0.0, 0.0
            for t in np.linspace(tj - h, tj + h, n):
                g = self.state(t)[0]
                gp = self.programmed_pose(t)
                dp = max(dp, float(np.linalg.norm(g[:3, 3] - gp[:3, 3])))
                c = 0.5 * (np.trace(g[:3, :3] @ gp[:3, :3].T) - 1.0)
                da = max(da, float(np.arccos(min(1.0, max(-1.0, c)))))
            out.append({"join": j, "t": tj, "half_width": h, "position_m": dp, "angle_rad": da})
        return out

    def roll_range(self) -> tuple[float, float]:
        """Lowest and highest accumulated turn of the tool about its own axis, rad, from the start.

        Each segment turns the tool by ``angle * (w . a)``: its rotation about
        the tool's axis ``a`` (:attr:`tool_axis` in the tool frame) at the
        segment's start, ``w`` the unit rotation axis. Exact when every turn is
        about the tool axis (a G17 arc with the tool along -Z); a tilting turn
        counts by its component.

        Returns
        -------
        low, high : float
            rad; ``(0, 0)`` for a sequence that never turns the tool.
        """
        total, low, high = 0.0, 0.0, 0.0
        for seg in self.segments:
            if seg.angle == 0.0:
                continue
            w = seg.screw[:3] / seg.angle
            a = seg.start_pose[:3, :3] @ self.tool_axis
            total += seg.angle * float(w @ a)
            low, high = min(low, total), max(high, total)
        return low, high


# --------------------------------------------------------------- the builder
def _segment_duration(spec, motion, max_speed, max_rate, what):
    speed, rate, duration = spec._timing_args()
    candidates = []
    if duration is not None:
        candidates.append(duration)
    if speed is not None and motion.length > _TINY_LENGTH:
        candidates.append(motion.length / speed)
    if rate is not None:
        turn = motion.angle if motion.is_screw else abs(getattr(motion, "theta", 0.0))
        if turn > _TINY_ANGLE:
            candidates.append(turn / rate)
    if not candidates:
        raise ArgumentError(
            f"{what}: give speed= (m/s of the tool point), rate= (rad/s) or duration= (s) "
            f"that applies to its motion (length {motion.length:.3g} m, angle {motion.angle:.3g} rad)"
        )
    T = max(candidates)
    T = max(T, motion.length / max_speed, motion.angle / max_rate)
    return T


def _check_segment_speed(motion, T, what) -> None:
    """Refuse a segment whose mean speed or turning rate over its duration ``T`` (s) exceeds chasles.caps' bounds."""
    v, w = motion.length / T, motion.angle / T
    if v > PATH_MAX_SPEED or w > PATH_MAX_RATE:
        raise ArgumentError(
            f"{what}: moves at {v:.6g} m/s and turns at {w:.6g} rad/s, beyond the bounds {PATH_MAX_SPEED:g} m/s "
            f"and {PATH_MAX_RATE:g} rad/s (chasles.caps.PATH_MAX_SPEED, PATH_MAX_RATE)"
        )


def _accel_limit(motion, acceleration, angular_acceleration):
    # Normalised acceleration limit of sigma: the tool point's tangential
    # acceleration and the angular one within their limits.
    alphas = []
    if motion.length > _TINY_LENGTH:
        alphas.append(acceleration / motion.length)
    if motion.angle > _TINY_ANGLE:
        alphas.append(angular_acceleration / motion.angle)
    return min(alphas) if alphas else math.inf


def _point_velocity(V, p):
    return V[3:] + _cross(V[:3], p)


# Shortest blend (s) of a join whose twist rate changes though its twist does not
# (e.g. a line entering an arc tangentially): spreads the change of acceleration.
_MIN_BLEND = 0.005
# Peak of the blend's acceleration per (change of velocity / half-width): for two
# translations it is exactly 1.875 |v2 - v1| / h, at the corner.
_BLEND_PEAK = 1.875


def _timings(c0, alpha, stops, ramp):
    """Arrays ``(c, Ta, Td)`` per segment: ramps at the program's ends and at the stops, cruise elsewhere."""
    n = len(c0)
    factor = _RAMP_FACTOR[ramp]
    up = np.zeros(n, bool)
    down = np.zeros(n, bool)
    up[0] = down[-1] = True
    if len(stops):
        j = np.asarray(sorted(stops))
        up[j] = True
        down[j - 1] = True
    ramps = up.astype(float) + down
    # A ramp next to a blend takes at most half the segment, leaving cruise for the blend.
    room = np.where(ramps == 2, 1.0, 0.5)
    with np.errstate(divide="ignore", invalid="ignore"):
        need = factor * c0 * c0 * ramps / (2.0 * alpha)
        c = np.where(need > room, np.sqrt(2.0 * alpha * room / (factor * np.maximum(ramps, 1))), c0)
        Tr = np.where(np.isfinite(alpha), factor * c / alpha, 0.0)
    Ta, Td = np.where(up, Tr, 0.0), np.where(down, Tr, 0.0)
    Tc = np.maximum(0.0, (1.0 - 0.5 * c * (Ta + Td)) / c)
    return c, Ta, Td, Tc


def _blends(ends, c, Tc, stops, blend, acc, aacc):
    """``(joins, half-widths)`` to blend, and the joins that must stop instead."""
    W1, dW1, W0, dW0, corner = ends
    cl, cr = c[:-1, None], c[1:, None]
    V1, V2 = cl * W1, cr * W0
    dV = V2 - V1
    dA = cr * cr * dW0 - cl * cl * dW1
    # Change of the tool point's velocity at the corner, and of the angular velocity.
    dv = np.linalg.norm(dV[:, 3:] + np.cross(dV[:, :3], corner), axis=1)
    dw = np.linalg.norm(dV[:, :3], axis=1)
    same = (np.abs(dV).max(axis=1) < 1e-12) & (np.abs(dA).max(axis=1) < 1e-12)  # already C2
    room = 0.5 * np.minimum(Tc[:-1], Tc[1:])
    joins = np.arange(1, len(c))
    stopped = np.zeros(len(joins), bool)
    if len(stops):
        stopped[np.asarray(sorted(stops)) - 1] = True
    todo = ~stopped & ~same
    if blend == "auto":
        h = np.maximum(np.maximum(_BLEND_PEAK * dv / acc, _BLEND_PEAK * dw / aacc), _MIN_BLEND)
        new = todo & (h > room)
        keep = todo & ~new & (h > 0)
    else:
        h = np.minimum(blend, room)
        new = np.zeros(len(joins), bool)
        keep = todo & (h > 0)
    return joins[keep], h[keep], set(joins[new].tolist())


def sequence(
    segments,
    *,
    start_pose,
    mode: str = "stop_and_go",
    ramp: str = "smooth",
    acceleration: float = 0.5,
    angular_acceleration: float = 5.0,
    max_speed: float = math.inf,
    max_angular_speed: float = math.inf,
    blend="auto",
    task: str = "pose",
    tool_axis=(0.0, 0.0, 1.0),
    roll_limits=None,
    meta: dict | None = None,
) -> SequencePath:
    """Screw motions one after another, pose and twist continuous at every join.

    Parameters
    ----------
    segments : sequence of Line, Arc, ArcTranslation, Screw, Pose, Dwell or dict
        The moves, in order, each starting where the previous one ends; dicts go through :func:`segment_from_dict`.
    start_pose : array_like, shape (4, 4)
        Tool pose at ``t = 0``, base frame, m.
    mode : {"stop_and_go", "blended"}
        How segments are joined (see the module docstring).
    ramp : {"smooth", "constant"}
        Shape of the acceleration ramps: ``"smooth"`` (the acceleration rises from zero and
        falls back, twist rate continuous) or ``"constant"`` (the paper's accelerating law:
        constant acceleration, which jumps at the phase changes).
    acceleration : float
        Largest tangential acceleration of the tool point on the ramps, m/s^2.
    angular_acceleration : float
        Largest angular acceleration of the tool on the ramps, rad/s^2.
    max_speed : float
        Cap on every segment's tool point speed, m/s.
    max_angular_speed : float
        Cap on every segment's turning rate, rad/s.
    blend : "auto" or float
        Half-width of the blends of ``mode="blended"``, s. ``"auto"``: ``1.875 |Delta v| /
        acceleration`` (and the same for the angular velocity), which keeps the blend of two
        lines exactly at the acceleration limit (its peak, at the corner, is ``1.875 |Delta v| /
        h``), at least 5 ms where only the acceleration changes (a tangent join); a join whose
        blend does not fit in half the cruise of the two segments becomes a stop (both ramp, as
        in stop and go). A number is used as given, limited to half the two segments' cruise.
    task : {"pose", "position+axis"}
        What a controller should hold: the whole pose, or the tool point and axis (the roll about ``tool_axis`` free).
    tool_axis : array_like, shape (3,)
        The tool's axis in the tool frame (default z, the approach axis).
    roll_limits : (float, float), optional
        Lowest and highest roll of the tool about ``tool_axis`` the wrist allows, rad from the
        start (e.g. :func:`chasles.gcode.wrist_roll_limits`); a sequence whose accumulated roll
        (:meth:`SequencePath.roll_range`) leaves them is refused before anything runs.
    meta : dict, optional
        Stored as :attr:`SequencePath.meta` (e.g. the program's source).

    Returns
    -------
    SequencePath

    Raises
    ------
    ValueError
        For an empty sequence, a segment without a usable speed, or a bad option (naming the segment, index and label).
    """
    acc, aacc, vmax, wmax, blend = _sequence_options(
        mode, ramp, task, acceleration, angular_acceleration, max_speed, max_angular_speed, blend
    )
    motions = _motions(segments, _pose(start_pose, "start_pose"), vmax, wmax)
    c, Ta, Td, stops, joins, widths = _schedule(motions, mode, ramp, blend, acc, aacc)
    spans = _spans(motions, c, Ta, Td, ramp)
    blends = [(j, spans[j].t0, h) for j, h in zip(joins.tolist(), widths.tolist(), strict=True)]
    axis = _unit(tool_axis, "tool_axis")
    params = {"mode": mode, "ramp": ramp, "segments": len(motions), "acceleration": acc, "blend": blend}
    out = SequencePath(
        spans, mode, ramp, blends, stops=sorted(stops), task=task, tool_axis=axis, meta=meta, params=params
    )
    if roll_limits is not None and (excess := _roll_excess(out, roll_limits)) is not None:
        raise ArgumentError(f"the sequence {excess}")
    return out


def _roll_excess(path, roll_limits) -> str | None:
    """How a path's roll (:meth:`SequencePath.roll_range`, rad) leaves ``roll_limits``, for a message; None if it does not."""
    lo, hi = _roll_bounds(roll_limits)
    low, high = path.roll_range()
    if low < lo - 1e-9 or high > hi + 1e-9:
        return (
            f"rolls the tool about its axis from {low:.4g} to {high:.4g} rad "
            f"({low / (2 * math.pi):.3g} to {high / (2 * math.pi):.3g} turns), beyond the wrist's "
            f"[{lo:.4g}, {hi:.4g}] rad"
        )
    return None


def _roll_bounds(roll_limits) -> tuple[float, float]:
    """``(lowest, highest)`` roll (rad) of a ``roll_limits`` pair, or an ArgumentTypeError."""
    if isinstance(roll_limits, str | bytes | dict) or not hasattr(roll_limits, "__len__") or len(roll_limits) != 2:
        raise ArgumentTypeError(f"roll_limits must be a pair (lowest, highest) of rolls in rad, got {roll_limits!r}")
    return se3.as_float(roll_limits[0], "roll_limits[0]"), se3.as_float(roll_limits[1], "roll_limits[1]")


def _sequence_options(mode, ramp, task, acceleration, angular_acceleration, max_speed, max_angular_speed, blend):
    """The options of :func:`sequence` checked: ``(acceleration, angular_acceleration, max_speed, max_rate, blend)``."""
    if mode not in MODES:
        raise ArgumentError(f"mode must be one of {MODES}, got {mode!r}")
    if ramp not in RAMPS:
        raise ArgumentError(f"ramp must be one of {RAMPS}, got {ramp!r}")
    if task not in ("pose", "position+axis"):
        raise ArgumentError(f"task must be 'pose' or 'position+axis', got {task!r}")
    if acceleration is None or angular_acceleration is None:
        raise ArgumentTypeError(
            f"acceleration and angular_acceleration must be positive numbers (m/s^2, rad/s^2), "
            f"got {acceleration!r} and {angular_acceleration!r}"
        )
    acc = _optional_positive(acceleration, "acceleration")
    aacc = _optional_positive(angular_acceleration, "angular_acceleration")
    vmax = se3.as_float(max_speed, "max_speed")
    wmax = se3.as_float(max_angular_speed, "max_angular_speed")
    if not (vmax > 0) or not (wmax > 0):
        raise ArgumentError(
            f"max_speed and max_angular_speed must be positive, got {max_speed!r}, {max_angular_speed!r}"
        )
    if not (isinstance(blend, str) and blend == "auto"):
        blend = _optional_positive(blend, "blend")
    return acc, aacc, vmax, wmax, blend


def _motions(segments, g, vmax, wmax) -> list:
    """The segments that move, built one after the other from pose ``g``.

    Each is ``(spec, motion, rate 1/T, start pose, end pose, (W0, dW0, W1, dW1))``: the normalised
    twist and its rate at the start and end of the motion. A segment's error names it.
    """
    if isinstance(segments, (str, bytes, dict, _Spec)) or not hasattr(segments, "__iter__"):
        raise ArgumentTypeError(
            f"segments must be a list of segments (Line, Arc, ... or dicts), got {type(segments).__name__}"
        )
    motions = []
    for i, spec in enumerate(segments):
        if isinstance(spec, dict):
            spec = segment_from_dict(spec)
        if not isinstance(spec, _Spec):
            raise ArgumentTypeError(
                f"segment {i} must be a Line, Arc, ArcTranslation, Screw, Pose, Dwell or dict, got {spec!r}"
            )
        what = f"segment {i}" + (f" ({spec.label})" if spec.label else "")
        try:
            with np.errstate(all="ignore"):  # a motion too large to measure is refused below
                m = spec._build(g)
        except TypeError as exc:  # an ArgumentTypeError is one too
            raise ArgumentTypeError(f"{what}: {exc}") from None
        except ValueError as exc:
            raise ArgumentError(f"{what}: {exc}") from None
        if not (math.isfinite(m.length) and math.isfinite(m.angle)):
            raise ArgumentError(
                f"{what}: the motion is too large (length {m.length:.3g} m, angle {m.angle:.3g} rad): {spec!r}"
            )
        if m.length <= _TINY_LENGTH and m.angle <= _TINY_ANGLE and not isinstance(m, _Dwell):
            continue  # no motion
        T = _segment_duration(spec, m, vmax, wmax, what)
        _check_segment_speed(m, T, what)
        D1, W1, dW1 = m.state(1.0)
        g_end = D1 @ g
        _, W0, dW0 = m.state(0.0)
        motions.append((spec, m, 1.0 / T, g, g_end, (W0, dW0, W1, dW1)))
        g = g_end
    if not any(not isinstance(mv[1], _Dwell) for mv in motions):
        raise ArgumentError("a sequence needs at least one segment that moves")
    return motions


def _schedule(motions, mode, ramp, blend, acc, aacc) -> tuple:
    """Rates and ramps per segment, the stops, and the blended joins with their half-widths.

    Returns ``(c, Ta, Td, stops, joins, widths)``. Blended joins that cannot be blended within the
    acceleration limits (too little cruise on either side) become stops; each pass only adds stops.
    """
    n = len(motions)
    c0 = np.array([mv[2] for mv in motions])
    alpha = np.array([_accel_limit(mv[1], acc, aacc) for mv in motions])
    if n > 1:
        ends = (
            np.array([mv[5][2] for mv in motions[:-1]]),
            np.array([mv[5][3] for mv in motions[:-1]]),
            np.array([mv[5][0] for mv in motions[1:]]),
            np.array([mv[5][1] for mv in motions[1:]]),
            np.array([mv[3][:3, 3] for mv in motions[1:]]),
        )
    stops = set(range(1, n)) if mode == "stop_and_go" else set()
    for j, mv in enumerate(motions):  # the tool comes to rest before a dwell and starts from rest after it
        if isinstance(mv[1], _Dwell):
            stops |= {k for k in (j, j + 1) if 0 < k < n}
    joins, widths = np.zeros(0, int), np.zeros(0)
    while True:
        c, Ta, Td, Tc = _timings(c0, alpha, stops, ramp)
        if n == 1 or mode == "stop_and_go":
            break
        joins, widths, new = _blends(ends, c, Tc, stops, blend, acc, aacc)
        if not new:
            break
        stops |= new
    return c, Ta, Td, stops, joins, widths


def _spans(motions, c, Ta, Td, ramp) -> list:
    """One :class:`SegmentSpan` per motion, end to end in time from ``t = 0``."""
    spans = []
    t = 0.0
    for i, (spec, m, _, g0, g1, _) in enumerate(motions):
        timing = _Timing(float(c[i]), float(Ta[i]), float(Td[i]), ramp)
        kind = type(spec).__name__.lower() if not isinstance(spec, ArcTranslation) else "arc_translation"
        spans.append(
            SegmentSpan(
                index=i,
                kind=kind,
                label=spec.label,
                t0=t,
                t1=t + timing.T,
                start_pose=g0,
                end_pose=g1,
                screw=m.screw,
                is_screw=m.is_screw,
                length=m.length,
                angle=m.angle,
                rate=timing.c,
                _motion=m,
                _timing=timing,
            )
        )
        t += timing.T
    return spans
