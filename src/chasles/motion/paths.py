"""Screw motions a user asks for: lines, circles, helices, pose to pose.

Every path is an object with

- ``pose(t)``: the desired tool pose ``g_d(t)``, shape (4, 4);
- ``twist(t)``: its spatial twist ``V_d = dg_d/dt g_d^-1``, shape (6,);
- ``twist_rate(t)``: ``dV_d/dt``, shape (6,);

and the IK-free description of the motion: ``start_pose`` and the unit-time
``screw`` ``s`` with ``g_d(t) = exp(sigma(t) s) g_d(0)``, where ``sigma`` is
``t`` for the constant-speed paths, a timing law for :func:`pose_to_pose`.
All twists are spatial (base frame), ``(omega, v)``.

Examples
--------
>>> import numpy as np
>>> from chasles import paths
>>> h = paths.helix(np.eye(4), point=[0.5, 0, 0], axis=[0, 0, 1], pitch=0.02, rate=1.0)
>>> g = h.pose(2 * np.pi)           # one turn: back over the start, 2 pi * 0.02 m higher
>>> np.round(g[:3, 3], 6).tolist()
[0.0, 0.0, 0.125664]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import api as fast
from .._compiled import timing
from .._compiled.timing import TIMING_CODES
from ..caps import CONTROL_MAX_TIME, PATH_MAX_ACCELERATION, PATH_MAX_RATE, PATH_MAX_SPEED, PATH_MIN_DURATION
from ..errors import ArgumentError

__all__ = [
    "TIMINGS",
    "ScrewPath",
    "accelerating",
    "circle",
    "helix",
    "line",
    "pose_to_pose",
    "screw_motion",
]

#: Timing laws of :func:`pose_to_pose`: each starts and ends at rest.
TIMINGS = ("quintic", "cubic", "trapezoid")


def _check_time(t) -> float:
    # The laws' bound (chasles.caps.CONTROL_MAX_TIME): at t = 1e308 exp(t s) overflowed and a law's torque was NaN.
    x = se3.as_real(t, "t")
    if not np.isfinite(x):
        raise ArgumentError(f"t must be a finite time in s, got {t!r}")
    if not abs(x) <= CONTROL_MAX_TIME:
        raise ArgumentError(f"t must be within |t| <= {CONTROL_MAX_TIME:g} s, got {t!r}")
    return x


class _Path:
    """What every path answers (:class:`ScrewPath`, :class:`~chasles.motion.programs.SequencePath`,
    :class:`~chasles.motion.excitation.RockingPath`): the desired tool motion in the base frame."""

    def pose(self, t) -> np.ndarray:
        """Desired tool pose ``g_d(t)``, shape (4, 4).

        Parameters
        ----------
        t : float
            Time, s (finite; a timed motion rests at its end points before its
            start and after its end).

        Returns
        -------
        numpy.ndarray, shape (4, 4)
            ``g_d(t)``, base frame, translation in m.
        """
        raise NotImplementedError

    def twist(self, t) -> np.ndarray:
        """Desired spatial twist ``V_d(t) = dg_d/dt g_d^-1``, shape (6,).

        Parameters
        ----------
        t : float
            Time, s, as for :meth:`pose` (the twist is zero where a timed
            motion rests).

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``(omega, v)`` in the base frame, rad/s and m/s.
        """
        raise NotImplementedError

    def twist_rate(self, t) -> np.ndarray:
        """``dV_d/dt``, shape (6,).

        The time derivative of :meth:`twist`, in the base frame.

        Parameters
        ----------
        t : float
            Time, s, as for :meth:`pose`.

        Returns
        -------
        numpy.ndarray, shape (6,)
            Rate of the desired spatial twist, rad/s^2 and m/s^2 (zero where a
            timed motion rests).
        """
        raise NotImplementedError

    def poses(self, times) -> np.ndarray:
        """``g_d`` at each time, shape (m, 4, 4).

        Parameters
        ----------
        times : array_like of float, shape (m,)
            Times, s.

        Returns
        -------
        numpy.ndarray, shape (m, 4, 4)
            The desired tool poses, base frame, translation in m.
        """
        raise NotImplementedError


@dataclass(frozen=True, eq=False)
class ScrewPath(_Path):
    """``g_d(t) = exp(sigma(t) screw) start_pose``: a re-timed screw motion.

    Build with :func:`line`, :func:`circle`, :func:`helix`,
    :func:`screw_motion`, :func:`accelerating` or :func:`pose_to_pose`.

    Attributes
    ----------
    start_pose : numpy.ndarray, shape (4, 4)
        ``g_d(0)``.
    screw : numpy.ndarray, shape (6,)
        The screw per unit of ``sigma``, spatial.
    kind : str
        ``"line"``, ``"circle"``, ``"helix"``, ``"screw"``, ``"accelerating"`` or
        ``"pose_to_pose"``.
    timing : str
        ``"constant"`` (``sigma = t``), ``"accelerating"`` (``sigma = a t^2 / 2``)
        or one of :data:`TIMINGS` (``sigma`` from 0 to 1 over ``duration``).
    duration : float
        Length of the timed motion in s (``inf`` for the constant ones).
    acceleration : float
        ``a`` of the accelerating timing, 1/s^2.
    params : dict
        The parameters the path was built from (for reports).
    """

    start_pose: np.ndarray
    screw: np.ndarray
    kind: str
    timing: str = "constant"
    duration: float = np.inf
    acceleration: float = 0.0
    params: dict | None = None

    def __post_init__(self):
        g0 = np.array(se3.check_pose(self.start_pose, "start_pose"))
        s = np.array(se3.check_screw(self.screw, "screw"))
        if g0.shape != (4, 4) or s.shape != (6,):
            raise ArgumentError(f"start_pose must be (4, 4) and screw (6,), got {g0.shape} and {s.shape}")
        g0.setflags(write=False)
        s.setflags(write=False)
        object.__setattr__(self, "start_pose", g0)
        object.__setattr__(self, "screw", s)

    # --------------------------------------------------------------- timing
    def progress(self, t: float) -> tuple[float, float, float]:
        """``(sigma, dsigma/dt, d2sigma/dt2)`` at time ``t``.

        Parameters
        ----------
        t : float
            Time, s (finite; before 0 and after ``duration`` a timed motion rests
            at its end points).

        Returns
        -------
        sigma : float
            Parameter along the screw (dimensionless for the timed motions, s for
            the constant one: ``sigma = t``).
        dsigma : float
            ``dsigma/dt``, 1/s (1 for the constant timing).
        ddsigma : float
            ``d2sigma/dt2``, 1/s^2.

        Raises
        ------
        ValueError
            If ``t`` is not finite.
        """
        t = _check_time(t)
        return timing.progress(TIMING_CODES[self.timing], self.duration, self.acceleration, t)

    # ------------------------------------------------------------ the path
    def pose(self, t: float) -> np.ndarray:
        sigma, _, _ = self.progress(t)
        return fast.exp(sigma * self.screw) @ self.start_pose

    def twist(self, t: float) -> np.ndarray:  # dsigma/dt * screw
        return self.progress(t)[1] * self.screw

    def twist_rate(self, t: float) -> np.ndarray:  # d2sigma/dt2 * screw
        return self.progress(t)[2] * self.screw

    def poses(self, times: ArrayLike) -> np.ndarray:  # a scalar time counts as m = 1
        sig = np.array([self.progress(t)[0] for t in np.atleast_1d(times)])
        return se3._exp(sig[:, None] * self.screw) @ self.start_pose

    @property
    def is_constant_twist(self) -> bool:
        """Whether ``V_d`` is the same at every time (a one-parameter subgroup)."""
        return self.timing == "constant"

    @property
    def pitch(self) -> float:
        """Pitch of the screw, m/rad (``inf`` for a line)."""
        return float(se3.pitch(self.screw))


def _pose(g: ArrayLike, name: str = "start_pose") -> np.ndarray:

    return se3.check_single_pose(g, name)


def _positive(x, name, limit=None, unit=""):
    x = se3.as_real(x, name)
    if not np.isfinite(x) or x == 0.0:
        raise ArgumentError(f"{name} must be finite and non-zero, got {x!r}")
    if limit is not None and abs(x) > limit:
        raise ArgumentError(f"{name} = {x!r} {unit} is beyond the bound {limit:g} {unit} (chasles.caps.PATH_MAX_*)")
    return x


def _scaled_norm(x) -> float:
    """``|x|`` computed as ``m |x / m|`` (``m`` the largest magnitude), which overflows only beyond 1.8e308."""
    m = float(np.max(np.abs(x)))
    if m == 0.0:
        return 0.0
    with np.errstate(over="ignore"):
        return m * float(np.linalg.norm(x / m))


def _bounded_twist(s, name):
    # A component beyond the bound is refused without squaring it (1e300 would overflow).
    big = np.max(np.abs(s[:3])) > PATH_MAX_RATE or np.max(np.abs(s[3:])) > PATH_MAX_SPEED
    norm = _scaled_norm if big else np.linalg.norm
    w, v = float(norm(s[:3])), float(norm(s[3:]))
    if big or w > PATH_MAX_RATE or v > PATH_MAX_SPEED:
        raise ArgumentError(
            f"{name} turns at {w:.6g} rad/s and moves at {v:.6g} m/s, beyond the bounds "
            f"{PATH_MAX_RATE:g} rad/s and {PATH_MAX_SPEED:g} m/s (chasles.caps.PATH_MAX_RATE, PATH_MAX_SPEED)"
        )


def _turn(start_pose, kind, axis, point_name, point, pitch, rate) -> ScrewPath:
    """The constant-rate turn of :func:`circle` (pitch 0) and :func:`helix` about the axis through ``point``."""
    s = _positive(rate, "rate", PATH_MAX_RATE, "rad/s") * se3.screw(axis, point, pitch)
    _bounded_twist(s, f"the {kind}")
    g0 = _pose(start_pose)
    params = {point_name: np.asarray(point, float).tolist(), "axis": np.asarray(axis, float).tolist()}
    if kind == "helix":
        params["pitch"] = pitch
    params["rate"] = float(rate)
    return ScrewPath(g0, s, kind, params=params)


def screw_motion(start_pose: ArrayLike, twist: ArrayLike) -> ScrewPath:
    """The motion with constant spatial twist: ``g_d(t) = exp(t twist) start_pose``.

    Parameters
    ----------
    start_pose : array_like, shape (4, 4)
        Tool pose at ``t = 0``, base frame, translation in m.
    twist : array_like, shape (6,)
        Spatial twist ``(omega, v)``, rad/s and m/s.

    Returns
    -------
    ScrewPath
        The motion, ``kind == "screw"``, timing ``"constant"``.
    """
    s = se3.check_screw(twist, "twist")
    if s.shape != (6,) or not np.any(s):
        raise ArgumentError(f"twist must be a non-zero (6,) screw, got {s.tolist()}")
    _bounded_twist(s, "twist")
    return ScrewPath(_pose(start_pose), s, "screw", params={"twist": s.tolist()})


def line(start_pose: ArrayLike, *, direction: ArrayLike, speed: float) -> ScrewPath:
    """A straight line at constant speed, orientation fixed.

    Parameters
    ----------
    start_pose : array_like, shape (4, 4)
        Tool pose at ``t = 0``, base frame, translation in m.
    direction : array_like, shape (3,)
        Direction of travel in the base frame; normalised.
    speed : float
        m/s (negative reverses the direction).

    Returns
    -------
    ScrewPath
        The line, ``kind == "line"``, timing ``"constant"``.
    """
    s = _positive(speed, "speed", PATH_MAX_SPEED, "m/s") * se3.translation(direction)
    return ScrewPath(
        _pose(start_pose), s, "line", params={"direction": np.asarray(direction, float).tolist(), "speed": float(speed)}
    )


def circle(start_pose: ArrayLike, *, axis: ArrayLike, centre: ArrayLike, rate: float) -> ScrewPath:
    """A turn about a fixed axis (pitch 0): the tool point moves on a circle.

    Parameters
    ----------
    start_pose : array_like, shape (4, 4)
        Tool pose at ``t = 0``, base frame, translation in m.
    axis : array_like, shape (3,)
        Axis direction; normalised. The turn is right-handed about it.
    centre : array_like, shape (3,)
        A point on the axis, m, base frame.
    rate : float
        rad/s.

    Returns
    -------
    ScrewPath
        The circle, ``kind == "circle"``, timing ``"constant"``.
    """
    if se3.check_vector3(centre, "centre").shape != (3,):
        raise ArgumentError(f"centre must have shape (3,), got {np.shape(centre)}")
    return _turn(start_pose, "circle", axis, "centre", centre, 0.0, rate)


def helix(start_pose: ArrayLike, *, axis: ArrayLike, point: ArrayLike, pitch: float, rate: float) -> ScrewPath:
    """A helix: turning at ``rate`` about the axis through ``point``, advancing ``pitch`` m/rad.

    Parameters
    ----------
    start_pose : array_like, shape (4, 4)
        Tool pose at ``t = 0``, base frame, translation in m.
    axis : array_like, shape (3,)
        Axis direction; normalised.
    point : array_like, shape (3,)
        A point on the helix axis, m, base frame.
    pitch : float
        m/rad (one turn advances ``2 pi pitch``).
    rate : float
        rad/s.

    Returns
    -------
    ScrewPath
        The helix, ``kind == "helix"``, timing ``"constant"``.
    """
    p = se3.as_real(pitch, "pitch")
    if not np.isfinite(p):
        raise ArgumentError(f"pitch must be finite (use line() for a translation), got {pitch!r}")
    return _turn(start_pose, "helix", axis, "point", point, p, rate)


def accelerating(start_pose: ArrayLike, twist: ArrayLike, acceleration: float) -> ScrewPath:
    """Start from rest and speed up along a screw: ``g_d = exp(a t^2/2 twist) start_pose``.

    The motion of :class:`~chasles.control.AcceleratingGeodesicController`:
    ``V_d = a t twist``.

    Parameters
    ----------
    start_pose : array_like, shape (4, 4)
        Tool pose at ``t = 0``, base frame, translation in m.
    twist : array_like, shape (6,)
        The screw, spatial.
    acceleration : float
        ``a``, 1/s^2.

    Returns
    -------
    ScrewPath
        The motion, ``kind == "accelerating"``, timing ``"accelerating"``:
        ``V_d(t) = a t twist``.
    """
    s = se3.check_screw(twist, "twist")
    if s.shape != (6,) or not np.any(s):
        raise ArgumentError(f"twist must be a non-zero (6,) screw, got {s.tolist()}")
    a = _positive(acceleration, "acceleration", PATH_MAX_ACCELERATION, "1/s^2")
    return ScrewPath(
        _pose(start_pose),
        s,
        "accelerating",
        timing="accelerating",
        acceleration=a,
        params={"twist": s.tolist(), "acceleration": a},
    )


def pose_to_pose(g0: ArrayLike, g1: ArrayLike, duration: float, timing: str = "quintic") -> ScrewPath:
    """The single screw motion from ``g0`` to ``g1`` (Chasles), starting and ending at rest.

    Parameters
    ----------
    g0, g1 : array_like, shape (4, 4)
        Start and goal poses.
    duration : float
        s, positive. After it the path stays at ``g1``.
    timing : str
        One of :data:`TIMINGS`: ``"quintic"`` (zero velocity and acceleration
        at both ends), ``"cubic"`` (zero velocity) or ``"trapezoid"``
        (constant acceleration for the first and last quarters).

    Returns
    -------
    ScrewPath
        The motion, ``kind == "pose_to_pose"``: ``pose(0) == g0`` and
        ``pose(t) == g1`` for ``t >= duration``.

    Notes
    -----
    ``s = log(g1 g0^-1)`` is the spatial screw with ``exp(s) g0 = g1``; the
    rotation angle is at most pi, so this is the shortest such screw.
    """
    g0 = _pose(g0, "g0")
    g1 = _pose(g1, "g1")
    T = se3.as_real(duration, "duration")
    if not PATH_MIN_DURATION <= T <= CONTROL_MAX_TIME:  # 1e308 s overflowed T**2 in the timing
        raise ArgumentError(
            f"duration must be positive and finite, from {PATH_MIN_DURATION:g} to {CONTROL_MAX_TIME:g} s "
            f"(chasles.caps), got {duration!r}"
        )
    if not isinstance(timing, str) or timing not in TIMINGS:
        raise ArgumentError(f"timing must be one of {TIMINGS}, got {timing!r}")
    s = se3.log(g1 @ se3.inverse(g0))
    _bounded_twist(s / T, "the pose-to-pose motion (on average)")
    return ScrewPath(
        g0, s, "pose_to_pose", timing=timing, duration=T, params={"goal": g1.tolist(), "duration": T, "timing": timing}
    )
