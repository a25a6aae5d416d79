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

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import api as fast
from .._compiled import program_layout as _pl
from .._docstrings import fill
from ..caps import PATH_MAX_ANGLE, PATH_MAX_RATE, PATH_MAX_SPEED, PATH_MIN_SPEED
from ..errors import ArgumentError, ArgumentTypeError
from .paths import _Path

__all__ = [
    "MODES",
    "RAMPS",
    "Arc",
    "ArcTranslation",
    "KIND_NAMES",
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


def _unit(x: ArrayLike, name: str) -> np.ndarray:
    v = _vec3(x, name)
    n = math.sqrt(float(v @ v))
    if n == 0.0:
        raise ArgumentError(f"{name} must be a non-zero vector, got {v.tolist()}")
    return v / n


def _finite(x: float, name: str) -> float:
    v = se3.as_float(x, name)
    if not math.isfinite(v):
        raise ArgumentError(f"{name} must be finite, got {x!r}")
    return v


def _optional_positive(x: float | None, name: str) -> float | None:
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


def _pose(g: ArrayLike, name: str) -> np.ndarray:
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

    twist: ArrayLike | None = None

    def _build(self, g):
        s = np.asarray(se3.check_screw(self.twist, "twist"), dtype=np.float64)  # type: ignore[arg-type]  # None: refused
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

    goal: ArrayLike | None = None

    def _build(self, g):
        goal = _pose(self.goal, "goal")  # type: ignore[arg-type]  # None: refused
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


def segment_from_dict(spec: dict) -> Line | Arc | ArcTranslation | Screw | Pose:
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
    fields = set(cls.__dataclass_fields__)  # type: ignore[attr-defined]  # each kind is a dataclass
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

    A view made on access from the path's segment table (:attr:`SequencePath.table`); changing it
    does not change the path.

    Attributes
    ----------
    index : int
        Position in the sequence.
    kind : str
        ``"line"``, ``"arc"``, ``"arc_translation"``, ``"screw"``, ``"pose"`` or ``"dwell"``.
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
    _motion: Any = field(repr=False, compare=False, default=None)
    _timing: Any = field(repr=False, compare=False, default=None)

    @property
    def cruise_twist(self) -> np.ndarray:
        """Spatial twist at the start of the cruise, ``rate * s_k`` for a screw, shape (6,)."""
        return self.rate * self._motion.velocity(0.0)


# ------------------------------------------------------- the segment table
#: Names of the segment kinds, by their code in :attr:`SequencePath.kinds`.
KIND_NAMES = ("line", "arc", "arc_translation", "screw", "pose", "dwell")
_KIND_CODE = {name: i for i, name in enumerate(KIND_NAMES)}
_DWELL = _KIND_CODE["dwell"]


def _pose34(row, at) -> np.ndarray:
    """The (4, 4) pose whose rows 0..2 are ``row[at : at + 12]``."""
    g = np.empty((4, 4))
    g[:3] = np.asarray(row[at : at + 12]).reshape(3, 4)
    g[3] = (0.0, 0.0, 0.0, 1.0)
    return g


def _motion_row(row, m, g) -> None:
    """Write motion ``m`` (started at pose ``g``) into the table row ``row`` (its motion columns)."""
    row[_pl.START : _pl.START + 12] = g[:3].ravel()
    row[_pl.SCREW : _pl.SCREW + 6] = m.screw
    row[_pl.LENGTH], row[_pl.ANGLE] = m.length, m.angle
    if not m.is_screw:
        row[_pl.MOTION] = _pl.CIRCULAR_TRANSLATION
        row[_pl.THETA], row[_pl.ADVANCE] = m.theta, m.advance
        row[_pl.AXIS : _pl.AXIS + 3] = m.axis_dir
        row[_pl.RADIAL : _pl.RADIAL + 3] = m.radial
        row[_pl.BINORMAL : _pl.BINORMAL + 3] = m.binormal


def _motion_of_row(row, kind: int) -> _ScrewMotion | _ArcTranslation:
    """The motion object (``state(sigma)``, ``axis()``, ...) of a table row, as its builder made it."""
    m: _ScrewMotion | _ArcTranslation
    g = _pose34(row, _pl.START)
    if row[_pl.MOTION] == _pl.CIRCULAR_TRANSLATION:
        m = _ArcTranslation.__new__(_ArcTranslation)
        m.start_pose = g
        m.axis_dir = np.array(row[_pl.AXIS : _pl.AXIS + 3])
        m.radial = np.array(row[_pl.RADIAL : _pl.RADIAL + 3])
        m.binormal = np.array(row[_pl.BINORMAL : _pl.BINORMAL + 3])
        m.centre = g[:3, 3] - m.radial  # on the axis, in the start point's plane (as the arc's centre)
        m.theta, m.advance = float(row[_pl.THETA]), float(row[_pl.ADVANCE])
        m.angle, m.length = 0.0, float(row[_pl.LENGTH])
        m.screw = np.array(row[_pl.SCREW : _pl.SCREW + 6])
        return m
    cls = _Dwell if kind == _DWELL else _ScrewMotion
    m = cls.__new__(cls)
    m.start_pose = g
    m.screw = np.array(row[_pl.SCREW : _pl.SCREW + 6])
    m.angle, m.length = float(row[_pl.ANGLE]), float(row[_pl.LENGTH])
    m._zero = np.zeros(6)
    return m


def _ends(rows) -> tuple:
    """``(W0, dW0, W1, dW1)``, each (n, 6): every segment's normalised twist and its rate at sigma 0 and 1."""
    W0 = rows[:, _pl.SCREW : _pl.SCREW + 6].copy()
    dW0 = np.zeros_like(W0)
    W1, dW1 = W0.copy(), dW0.copy()
    arcs = rows[:, _pl.MOTION] == _pl.CIRCULAR_TRANSLATION
    if arcs.any():
        r = rows[arcs]
        theta, adv = r[:, _pl.THETA : _pl.THETA + 1], r[:, _pl.ADVANCE : _pl.ADVANCE + 1]
        axis = r[:, _pl.AXIS : _pl.AXIS + 3]
        radial, binormal = r[:, _pl.RADIAL : _pl.RADIAL + 3], r[:, _pl.BINORMAL : _pl.BINORMAL + 3]
        c, s = np.cos(theta), np.sin(theta)
        rr, arr = c * radial + s * binormal, c * binormal - s * radial
        W0[arcs, :3] = W1[arcs, :3] = 0.0
        W0[arcs, 3:] = theta * binormal + adv * axis
        dW0[arcs, 3:] = -(theta**2) * radial
        W1[arcs, 3:] = theta * arr + adv * axis
        dW1[arcs, 3:] = -(theta**2) * rr
    return W0, dW0, W1, dW1


class _Rows(Sequence):
    """A read-only list view of array columns: ``(a[k], b[k], ...)`` per item, or ``a[k]`` for one column.

    Equal to a list or tuple with the same items (``path.stops == [1, 2]``).
    """

    def __init__(self, *columns, kinds=(int,)):
        self._columns = columns
        self._kinds = kinds

    def __len__(self):
        return len(self._columns[0])

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        items = tuple(f(c[k]) for f, c in zip(self._kinds, self._columns, strict=True))
        return items[0] if len(items) == 1 else items

    def __eq__(self, other):
        if isinstance(other, list | tuple | _Rows):
            return list(self) == list(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # equal to lists, so unhashable as they are

    def __add__(self, other):
        return list(self) + list(other)

    def __radd__(self, other):
        return list(other) + list(self)

    def __repr__(self):
        return repr(list(self))


class _Segments(Sequence):
    """The segments of a :class:`SequencePath` as a read-only sequence of :class:`SegmentSpan`, made on access."""

    def __init__(self, path):
        self._path = path

    def __len__(self):
        return len(self._path.table)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return tuple(self[i] for i in range(*k.indices(len(self))))
        n = len(self)
        if not -n <= k < n:
            raise IndexError(f"segment index {k} out of range for {n} segments")
        return self._path._span(int(k) % n)


class _Labels:
    """Segment labels: a list of strings, or G-code ``"line 14: N140 G3"`` labels kept as numbers."""

    def __init__(self, labels=None, lines=None, blocks=None, words=None):
        self._labels, self._lines, self._blocks, self._words = labels, lines, blocks, words

    def __getitem__(self, k):
        if self._labels is not None:
            return self._labels[k]
        block = self._blocks[k]
        tag = "" if math.isnan(block) else f"N{block:g} "
        return f"line {int(self._lines[k])}: {tag}G{int(self._words[k])}"


# ------------------------------------------------------------------ the path
class SequencePath(_Path):
    """Screw motions one after another: the path that :func:`sequence` builds.

    Build it with :func:`sequence` (or :mod:`chasles.gcode`), which times the
    segments and chooses the blends; the constructor only stores them.

    The segments are stored as one table (:attr:`table`, one row a segment, the columns of
    ``chasles._compiled.program_layout``: about 300 bytes a segment), not as one Python object each;
    :attr:`segments` makes a :class:`SegmentSpan` when one is read.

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
    segments : sequence of SegmentSpan
        The segments, in order (read-only; indexing, slicing, ``len``, iteration).
    table : numpy.ndarray, shape (n, row width)
        The segment table (read-only).
    kinds : numpy.ndarray of int8, shape (n,)
        Each segment's kind, an index into :data:`KIND_NAMES`.
    mode : str
        ``"stop_and_go"`` or ``"blended"``.
    ramp : str
        ``"smooth"`` or ``"constant"``.
    duration : float
        End of the last segment, s; after it the path rests at ``end_pose``.
    start_pose, end_pose : numpy.ndarray, shape (4, 4)
        First and last poses.
    blends : sequence of tuple
        ``(join index j, t_j, half-width h_j)``: segment ``j - 1`` joins ``j`` at ``t_j``.
    stops : sequence of int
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
        self,
        spans: Any,
        mode: str,
        ramp: str,
        blends: Sequence[Sequence[Any]],
        *,
        stops: Sequence[int] = (),
        task: str = "pose",
        tool_axis: ArrayLike = (0.0, 0.0, 1.0),
        meta: dict[str, Any] | None = None,
        params: dict[str, Any] | None = None,
    ) -> None:
        if isinstance(spans, _Packed):
            packed = spans
        else:
            packed = _pack_spans(list(spans), blends, stops)
        self.table = packed.rows
        self.table.flags.writeable = False
        self.kinds = packed.kinds
        self._labels = packed.labels
        self._stop = packed.stop
        self.mode, self.ramp = mode, ramp
        self.start_pose = _pose34(self.table[0], _pl.START)
        self.end_pose = packed.end
        self._t0 = np.append(self.table[:, _pl.T0], packed.duration)
        self.duration = float(packed.duration)
        self.timing = mode
        self.task = task
        self.tool_axis = np.asarray(tool_axis, dtype=float)
        self.meta = dict(meta or {})
        self.params = dict(params or {})
        self.segments = _Segments(self)
        joins = np.flatnonzero(self.table[:, _pl.BLEND] > 0.0)
        self.blends = _Rows(joins, self._t0[joins], self.table[joins, _pl.BLEND], kinds=(int, float, float))
        self.stops = _Rows(np.flatnonzero(self._stop))
        self._objects: dict[int, Any] = {}
        self._cache_t: float | None = None
        self._cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def __repr__(self):
        return f"SequencePath({len(self.table)} segments, {self.mode}, {self.duration:.4g} s)"

    def __getstate__(self):
        state = dict(self.__dict__)
        state["_objects"] = {}
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.table.flags.writeable = False

    def _segment_objects(self, k: int):
        """``(motion, timing, start pose)`` of segment ``k``, made from its row (the last few kept)."""
        got = self._objects.get(k)
        if got is None:
            row = self.table[k]
            got = (
                _motion_of_row(row, int(self.kinds[k])),
                _Timing(float(row[_pl.RATE]), float(row[_pl.RAMP_UP]), float(row[_pl.RAMP_DOWN]), self.ramp),
                _pose34(row, _pl.START),
            )
            if len(self._objects) >= 4:
                self._objects.clear()
            self._objects[k] = got
        return got

    def _compiled_form(self) -> np.ndarray:
        """The program as the compiled law step reads it: the header, the start times, the rows (flat, float64)."""
        head = np.zeros(_pl.HEAD_WIDTH)
        head[_pl.COUNT] = len(self.table)
        head[_pl.RAMP] = _pl.RAMP_CODES[self.ramp]
        head[_pl.DURATION] = self.duration
        head[_pl.END : _pl.END + 12] = self.end_pose[:3].ravel()
        return np.concatenate([head, self.table[:, _pl.T0], self.table.ravel()])

    def _span(self, k: int) -> SegmentSpan:
        row = self.table[k]
        motion, timing, g0 = self._segment_objects(k)
        end = self.end_pose if k == len(self.table) - 1 else _pose34(self.table[k + 1], _pl.START)
        return SegmentSpan(
            index=k,
            kind=KIND_NAMES[self.kinds[k]],
            label=self._labels[k],
            t0=float(self._t0[k]),
            t1=float(self._t0[k + 1]),
            start_pose=g0.copy(),
            end_pose=end.copy(),
            screw=motion.screw.copy(),
            is_screw=bool(row[_pl.MOTION] == _pl.SCREW_MOTION),
            length=float(row[_pl.LENGTH]),
            angle=float(row[_pl.ANGLE]),
            rate=float(row[_pl.RATE]),
            _motion=motion,
            _timing=timing,
        )

    # --------------------------------------------------------------- lookup
    @property
    def is_screw_sequence(self) -> bool:
        """Whether every segment is a one-parameter subgroup (the geodesic laws can follow it)."""
        return bool(np.all(self.table[:, _pl.MOTION] == _pl.SCREW_MOTION))

    @property
    def screws(self) -> np.ndarray:
        """The segments' screws ``s_k``, shape (n, 6), spatial, per unit of sigma."""
        return self.table[:, _pl.SCREW : _pl.SCREW + 6].copy()

    @property
    def spans(self) -> np.ndarray:
        """The segments' time spans ``(t0, t1)``, shape (n, 2), s."""
        return np.stack([self._t0[:-1], self._t0[1:]], axis=1)

    @fill
    def segment_index(self, t: float) -> int:
        """Index of the segment whose span holds ``t`` (0 before the start, the last after the end).

        %(params_t)s

        Returns
        -------
        int
        """
        k = int(self._t0.searchsorted(float(t), "right")) - 1
        last = len(self._t0) - 2
        return 0 if k < 0 else (last if k > last else k)

    def _blend_of_join(self, j: int):
        if 0 < j < len(self.table):
            h = float(self.table[j, _pl.BLEND])
            if h > 0.0:
                return float(self._t0[j]), h
        return None

    @fill
    def blend_at(self, t: float) -> Sequence[Any] | None:
        """``(j, t_j, h_j)`` of the blend active at ``t``, or ``None``.

        %(params_t)s

        Returns
        -------
        tuple or None
            The join index, its time (s) and the blend half-width (s).
        """
        t = float(t)
        return self._blend_near(self.segment_index(t), t)

    def _blend_near(self, k: int, t: float):
        """:meth:`blend_at` for ``t`` in segment ``k``."""
        for j in (k, k + 1):
            b = self._blend_of_join(j)
            if b is not None and abs(t - b[0]) < b[1]:
                return j, b[0], b[1]
        return None

    def segment_progress(self, t: float) -> tuple[int, float, float, float]:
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
        if t >= self.duration:
            return k, 1.0, 0.0, 0.0
        rate, up, down = self.table[k, _pl.RATE : _pl.RAMP_DOWN + 1].tolist()
        s, ds, dds = _Timing(rate, up, down, self.ramp).at(t - float(self._t0[k]))
        return k, s, ds, dds

    # ------------------------------------------------------------ evaluation
    def _segment_state(self, k, tau):
        motion, timing, g0 = self._segment_objects(k)
        s, ds, dds = timing.at(tau)
        D, W, dW = motion.state(s)
        return D @ g0, ds * W, dds * W + ds * ds * dW

    def _blend_state(self, j, tj, h, t):
        ml, _, left_start = self._segment_objects(j - 1)
        mr = self._segment_objects(j)[0]
        u = t - tj
        x = (u + h) / (2.0 * h)
        b0, b1, b2 = _quintic(x)
        b1, b2 = b1 / (2.0 * h), b2 / (4.0 * h * h)
        A, dA, ddA = u * b0, b0 + u * b1, 2.0 * b1 + u * b2
        B, dB, ddB = u * (1.0 - b0), (1.0 - b0) - u * b1, -2.0 * b1 - u * b2
        cl, cr = float(self.table[j - 1, _pl.RATE]), float(self.table[j, _pl.RATE])
        sl = 1.0 + cl * B  # segment k's cruise, B seconds from the corner
        sr = cr * A
        E, Wr, dWr = mr.state(sr)
        Dl, Wl, dWl = ml.state(sl)
        g = E @ (Dl @ left_start)
        Ur, dUr = cr * Wr, cr * cr * dWr
        Ul, dUl = cl * Wl, cl * cl * dWl
        X = _Ad_apply(E, dB * Ul)
        V = dA * Ur + X
        dV = ddA * Ur + dA * dA * dUr + dA * _bracket(Ur, X) + _Ad_apply(E, ddB * Ul + dB * dB * dUl)
        return g, V, dV

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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
            return self._cache  # type: ignore[return-value]  # set with _cache_t
        if t <= 0.0:
            out = (self.start_pose.copy(), np.zeros(6), np.zeros(6))
        elif t >= self.duration:
            out = (self.end_pose.copy(), np.zeros(6), np.zeros(6))
        else:
            b = self.blend_at(t)
            if b is not None:
                out = self._blend_state(b[0], b[1], b[2], t)
            else:
                k = self.segment_index(t)
                out = self._segment_state(k, t - float(self._t0[k]))
        self._cache_t, self._cache = t, out
        return out

    def pose(self, t: float) -> np.ndarray:
        return self.state(t)[0].copy()

    def twist(self, t: float) -> np.ndarray:
        return self.state(t)[1].copy()

    def twist_rate(self, t: float) -> np.ndarray:
        return self.state(t)[2].copy()

    def poses(self, times: ArrayLike) -> np.ndarray:
        return np.array([self.state(t)[0] for t in np.atleast_1d(times)]).reshape(-1, 4, 4)

    @fill
    def programmed_pose(self, t: float) -> np.ndarray:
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
        k = self.segment_index(t)
        return self._segment_state(k, t - float(self._t0[k]))[0]

    def axis_distances(self, times: ArrayLike, points: ArrayLike) -> np.ndarray:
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
            r, d, _ = self._segment_objects(self.segment_index(t))[0].axis()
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
        rows = self.table
        angle = rows[:, _pl.ANGLE]
        turns = angle != 0.0
        if not turns.any():
            return 0.0, 0.0
        r = rows[turns]
        w = r[:, _pl.SCREW : _pl.SCREW + 3] / angle[turns, None]
        R = r[:, _pl.START : _pl.START + 12].reshape(-1, 3, 4)[:, :, :3]
        a = R @ self.tool_axis
        total = np.cumsum(angle[turns] * np.einsum("ij,ij->i", w, a))
        return min(0.0, float(total.min())), max(0.0, float(total.max()))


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


def _check_segment_speed(length, angle, T, what) -> None:
    """Refuse a segment whose mean speed or turning rate over its duration ``T`` (s) exceeds chasles.caps' bounds.

    ``length`` (m) and ``angle`` (rad) are the segment's motion, ``what`` names it.
    """
    v, w = length / T, angle / T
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
    segments: Sequence[Line | Arc | ArcTranslation | Screw | Pose | Dwell | dict[str, Any]],
    *,
    start_pose: ArrayLike,
    mode: str = "stop_and_go",
    ramp: str = "smooth",
    acceleration: float = 0.5,
    angular_acceleration: float = 5.0,
    max_speed: float = math.inf,
    max_angular_speed: float = math.inf,
    blend: str | float = "auto",
    task: str = "pose",
    tool_axis: ArrayLike = (0.0, 0.0, 1.0),
    roll_limits: Any = None,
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
        Shape of the acceleration ramps: ``"smooth"`` (the acceleration rises from zero and falls back, twist rate
        continuous) or ``"constant"`` (the paper's accelerating law: a constant acceleration, jumping at phases).
    acceleration : float
        Largest tangential acceleration of the tool point on the ramps, m/s^2.
    angular_acceleration : float
        Largest angular acceleration of the tool on the ramps, rad/s^2.
    max_speed : float
        Cap on every segment's tool point speed, m/s.
    max_angular_speed : float
        Cap on every segment's turning rate, rad/s.
    blend : "auto" or float
        Half-width of the blends of ``mode="blended"``, s. ``"auto"``: ``1.875 |Delta v| / acceleration`` (and the
        same for the angular velocity), which keeps the blend of two lines exactly at the acceleration limit (its
        peak, at the corner, is ``1.875 |Delta v| / h``), at least 5 ms where only the acceleration changes (a
        tangent join); a join whose blend does not fit in half the cruise of the two segments becomes a stop (both
        ramp, as in stop and go). A number is used as given, limited to half the two segments' cruise.
    task : {"pose", "position+axis"}
        What a controller should hold: the whole pose, or the tool point and axis (the roll about ``tool_axis`` free).
    tool_axis : array_like, shape (3,)
        The tool's axis in the tool frame (default z, the approach axis).
    roll_limits : (float, float), optional
        Lowest and highest roll of the tool about ``tool_axis`` the wrist allows, rad from the start (e.g.
        :func:`chasles.gcode.wrist_roll_limits`); a sequence whose roll leaves them is refused before it runs.
    meta : dict, optional
        Stored as :attr:`SequencePath.meta` (e.g. the program's source).

    Returns
    -------
    SequencePath

    Raises
    ------
    ArgumentError, ArgumentTypeError
        An empty sequence, a segment without a usable speed, a bad option (naming the segment, index and label).
    """
    acc, aacc, vmax, wmax, blend = _sequence_options(
        mode, ramp, task, acceleration, angular_acceleration, max_speed, max_angular_speed, blend
    )
    motions = _motions(segments, _pose(start_pose, "start_pose"), vmax, wmax)
    rows = np.zeros((len(motions), _pl.ROW_WIDTH))
    kinds = np.empty(len(motions), np.int8)
    for i, (spec, m, _, g, _) in enumerate(motions):
        kind = type(spec).__name__.lower() if not isinstance(spec, ArcTranslation) else "arc_translation"
        kinds[i] = _KIND_CODE[kind]
        _motion_row(rows[i], m, g)
    c0 = np.array([mv[2] for mv in motions])
    labels = _Labels([mv[0].label for mv in motions])
    packed = _assemble(rows, kinds, c0, motions[-1][4], labels, mode, ramp, blend, acc, aacc)
    out = _path(packed, mode, ramp, blend, acc, task, tool_axis, meta)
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

    Each is ``(spec, motion, rate 1/T, start pose, end pose)``. A segment's error names it.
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
        built = _spec_motion(i, spec, g, vmax, wmax)
        if built is None:
            continue  # no motion
        m, T = built
        g_end = m.state(1.0)[0] @ g
        motions.append((spec, m, 1.0 / T, g, g_end))
        g = g_end
    if not any(not isinstance(mv[1], _Dwell) for mv in motions):
        raise ArgumentError("a sequence needs at least one segment that moves")
    return motions


def _spec_motion(i, spec, g, vmax, wmax):
    """``(motion, duration T)`` of segment ``i`` (a spec) started at pose ``g``, None if it does not move."""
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
        return None
    T = _segment_duration(spec, m, vmax, wmax, what)
    _check_segment_speed(m.length, m.angle, T, what)
    return m, T


def _table_path(rows, kinds, c0, end, labels, options, task, tool_axis, meta) -> SequencePath:
    """The :class:`SequencePath` of a table whose motion columns are filled (the G-code reader's way in).

    ``options`` is :func:`_sequence_options`' result followed by ``(mode, ramp)``.
    """
    if not np.any(kinds != _DWELL):
        raise ArgumentError("a sequence needs at least one segment that moves")
    acc, aacc, _, _, blend, mode, ramp = options
    packed = _assemble(rows, kinds, c0, end, labels, mode, ramp, blend, acc, aacc)
    return _path(packed, mode, ramp, blend, acc, task, tool_axis, meta)


def _path(packed, mode, ramp, blend, acc, task, tool_axis, meta) -> SequencePath:
    """The :class:`SequencePath` of a packed, timed table."""
    axis = _unit(tool_axis, "tool_axis")
    params = {"mode": mode, "ramp": ramp, "segments": len(packed.rows), "acceleration": acc, "blend": blend}
    return SequencePath(packed, mode, ramp, (), task=task, tool_axis=axis, meta=meta, params=params)


class _Packed:
    """A program's segment table with what goes with it: kinds, labels, stops, end pose, duration."""

    __slots__ = ("duration", "end", "kinds", "labels", "rows", "stop")

    def __init__(self, rows, kinds, labels, stop, end, duration):
        self.rows, self.kinds, self.labels, self.stop = rows, kinds, labels, stop
        self.end, self.duration = end, duration


def _assemble(rows, kinds, c0, end, labels, mode, ramp, blend, acc, aacc) -> _Packed:
    """Time the segments of a table whose motion columns are filled: rates, ramps, blends, stops, start times.

    ``c0`` (n,) is each segment's nominal ``1 / duration``, 1/s; ``end`` the last segment's end pose (4, 4).
    """
    length, angle = rows[:, _pl.LENGTH], rows[:, _pl.ANGLE]
    with np.errstate(divide="ignore"):
        alpha = np.minimum(
            np.where(length > _TINY_LENGTH, acc / np.where(length > 0, length, 1.0), math.inf),
            np.where(angle > _TINY_ANGLE, aacc / np.where(angle > 0, angle, 1.0), math.inf),
        )
    c, Ta, Td, stops, joins, widths = _schedule(rows, kinds, c0, alpha, mode, ramp, blend, acc, aacc)
    Tc = np.maximum(0.0, (1.0 - 0.5 * c * (Ta + Td)) / c)
    T = Ta + Tc + Td
    rows[:, _pl.RATE], rows[:, _pl.RAMP_UP], rows[:, _pl.RAMP_DOWN] = c, Ta, Td
    rows[0, _pl.T0] = 0.0
    np.cumsum(T[:-1], out=rows[1:, _pl.T0])
    rows[joins, _pl.BLEND] = widths
    stop = np.zeros(len(rows), bool)
    stop[sorted(stops)] = True
    duration = float(rows[-1, _pl.T0] + T[-1])
    return _Packed(rows, kinds, labels, stop, np.array(end, dtype=float), duration)


def _pack_spans(spans, blends, stops) -> _Packed:
    """The table of a list of :class:`SegmentSpan` (the public constructor's form)."""
    if not spans or not all(isinstance(s, SegmentSpan) and s._motion is not None for s in spans):
        raise ArgumentTypeError("spans must be a non-empty list of SegmentSpan, as chasles.paths.sequence builds them")
    rows = np.zeros((len(spans), _pl.ROW_WIDTH))
    kinds = np.array([_KIND_CODE[s.kind] for s in spans], np.int8)
    for i, s in enumerate(spans):
        _motion_row(rows[i], s._motion, s.start_pose)
        rows[i, _pl.T0], rows[i, _pl.RATE] = s.t0, s._timing.c
        rows[i, _pl.RAMP_UP], rows[i, _pl.RAMP_DOWN] = s._timing.Ta, s._timing.Td
    for j, _, h in blends:
        rows[j, _pl.BLEND] = h
    stop = np.zeros(len(spans), bool)
    stop[list(stops)] = True
    return _Packed(rows, kinds, _Labels([s.label for s in spans]), stop, spans[-1].end_pose, spans[-1].t1)


def _schedule(rows, kinds, c0, alpha, mode, ramp, blend, acc, aacc) -> tuple:
    """Rates and ramps per segment, the stops, and the blended joins with their half-widths.

    Returns ``(c, Ta, Td, stops, joins, widths)``. Blended joins that cannot be blended within the
    acceleration limits (too little cruise on either side) become stops; each pass only adds stops.
    """
    n = len(rows)
    if n > 1 and mode != "stop_and_go":
        W0, dW0, W1, dW1 = _ends(rows)
        corner = rows[1:, [_pl.START + 3, _pl.START + 7, _pl.START + 11]]
        ends = (W1[:-1], dW1[:-1], W0[1:], dW0[1:], corner)
    stops = set(range(1, n)) if mode == "stop_and_go" else set()
    for j in np.flatnonzero(kinds == _DWELL).tolist():  # the tool comes to rest before a dwell, starts after it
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
