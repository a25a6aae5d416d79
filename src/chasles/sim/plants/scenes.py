"""Contact scenes for :class:`~chasles.plants.MujocoPlant`: a threaded bolt, a plane.

A scene is what the tool touches. Its *nominal* placement (``point``,
``axis`` or ``normal``) is where the path and the controller believe it is;
``offset`` (m, base frame) and ``tilt_deg`` move the *true* one, which alone
the plant simulates. The tilt turns the axis (normal) by ``tilt_deg`` toward
the base axis most perpendicular to it (:func:`tilted`), about ``point``.

:class:`BoltScene`
    A bolt fixed in the world; the nut is the tool itself (its centre the
    tool point, its axis the tool's z axis; its mass, if any, a payload of
    the plant). MuJoCo has no screw joint between free bodies, so the thread
    is a stiff penalty law evaluated at every MuJoCo step and applied to the
    last link as ``xfrc_applied`` (a force and couple at its centre of mass):

    - engagement: when the nut centre, within :attr:`BoltScene.capture_radius`
      of the axis (the mouth of the lead-in), reaches the bolt's start
      (``s = a . (x - p) >= 0``, ``p`` the start, ``a`` the axis), the
      thread's phase taken where it arrives; it lets go when the nut backs off
      the start by 2 mm; a 1 mm lead-in (chamfer) raises the alignment
      stiffness from 0;
    - the radial wall: a thread has radial play (``clearance``: an M8 x 1.25
      nut and bolt of the 6H/6g fit have at least 14 um), and the 45 degree
      lead-in narrows the room from ``clearance + 1 mm`` at the start to
      ``clearance`` 1 mm in. The nut centre meets a one-sided stiff wall
      (``radial_stiffness``, N/m, damping ``radial_damping``) only beyond that
      room: ``N = max(0, k (r - r_room(s)) + c r')`` toward the axis, nothing
      inside it;
    - alignment stiffness ``tilt_stiffness`` (N m/rad, damping
      ``tilt_damping``) turns the nut's axis onto the bolt's;
    - the thread flank: ``g = s - pitch * theta`` (``theta`` the nut's turn
      about ``a`` since engagement) is held at 0 by ``f = -k g - c g'``
      (``thread_stiffness``, ``thread_damping``), which acts as an axial force
      ``f a`` and a torque ``-pitch f a``: the ideal screw pair (it does no
      work on a motion that keeps ``g = 0``);
    - thread friction: a torque against the turn, ``friction * radius * |f|``
      (regularised by ``tanh(omega / 0.05 rad/s)``): it grows with the axial
      load;
    - the shoulder at ``s = length``: a one-sided stiff stop
      (``shoulder_stiffness``) with face friction ``friction *
      shoulder_radius * N``: once the nut seats, turning it on loads the
      thread against the stop and the torque rises, as a nutrunner sees.

:class:`PlaneScene`
    A rigid box whose top face passes through the true ``point`` with the
    true ``normal``, with Coulomb ``friction`` (a MuJoCo geom, soft contact
    ``solref = (contact_timeconst, 1)`` on the normal, the friction rows'
    time constant :data:`~chasles.plants.scene_physics.FRICTION_TIMECONST`,
    elliptic cone), touched by a sphere of ``tip_radius`` on the last link
    whose far point along the tool's z axis is the tool point. Contacts are
    enabled for these two geoms only (one explicit contact pair).

The wrench :meth:`MujocoPlant.external_wrench` reports is the contact wrench
itself (the penalty wrench of the thread, or the sum of MuJoCo's contact
forces on the tip, ``mj_contactForce``), not what a force-torque sensor at the
flange would read: the tool's weight and inertia are not in it (a sensor's
reading compensated for them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ...errors import ArgumentError

__all__ = [
    "CHAMFER",
    "BoltScene",
    "PlaneScene",
    "SCENE_KINDS",
    "SCENE_MAX_LENGTH",
    "SCENE_MAX_TILT_DEG",
    "SCENE_MAX_VALUE",
    "tilted",
]

#: m: the bolt's lead-in (a 45 degree chamfer): the room across the axis narrows by 1 m per m over it, and the
#: alignment stiffness rises from 0 to the scene's.
CHAMFER = 1e-3

#: The scene kinds of a scenario's ``[scene] kind``.
SCENE_KINDS = ("bolt", "plane")

# The thread friction torque is regularised by tanh(omega / _TURN_RATE): rad/s.
_TURN_RATE = 0.05


def _unit(v, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    norm = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
    if not (np.all(np.isfinite(v)) and norm > 0):
        raise ArgumentError(f"{name} must be 3 finite numbers, not all zero, got {np.asarray(v).tolist()!r}")
    return v / norm


def tilted(axis: ArrayLike, tilt_deg: float) -> np.ndarray:
    """``axis`` turned by ``tilt_deg`` toward the base axis most perpendicular to it.

    That base axis ``e`` is the first of x, y, z with the smallest component of
    ``axis`` (x for a vertical axis); the turn is about ``axis x e``.

    Parameters
    ----------
    axis : array_like, shape (3,)
        A direction, base frame (normalised here).
    tilt_deg : float
        deg.

    Returns
    -------
    numpy.ndarray, shape (3,)
        The unit axis turned (``axis`` itself for a zero tilt).
    """
    a = _unit(axis, "axis")
    e = np.eye(3)[int(np.argmin(np.abs(a)))]
    k = np.cross(a, e)
    k /= np.linalg.norm(k)
    t = math.radians(tilt_deg)
    return a * math.cos(t) + np.cross(k, a) * math.sin(t)


#: The largest value a scene's number may take: a length or distance (m), a tilt (deg), and the rest
#: (stiffness, damping, friction, time constant): bounds far beyond any part, that keep the scene's
#: arithmetic finite.
SCENE_MAX_LENGTH = 100.0
SCENE_MAX_TILT_DEG = 90.0
SCENE_MAX_VALUE = 1e12
_LENGTHS = ("length", "radius", "shoulder_radius", "tip_radius", "size", "clearance")


def _check_real(
    value, name: str, minimum: float = 0.0, positive: bool = False, maximum: float = SCENE_MAX_VALUE
) -> float:
    x = float(value)
    if not (math.isfinite(x) and (x > minimum if positive else x >= minimum) and x <= maximum):
        raise ArgumentError(
            f"{name} must be a finite number {'>' if positive else '>='} {minimum:g} and <= {maximum:g}, got {value!r}"
        )
    return x


def _check_point(value, name: str) -> None:
    x = np.asarray(value, dtype=float)
    if x.shape != (3,) or not np.all(np.isfinite(x)) or np.linalg.norm(x) > SCENE_MAX_LENGTH:
        raise ArgumentError(f"{name} must be 3 finite numbers (m) within {SCENE_MAX_LENGTH:g} m, got {value!r}")


@dataclass(frozen=True)
class _Placed:
    """A scene's nominal ``point`` and the ``offset`` and ``tilt_deg`` of its true placement."""

    point: tuple = (0.0, 0.0, 0.0)
    offset: tuple = (0.0, 0.0, 0.0)
    tilt_deg: float = 0.0

    @property
    def true_point(self) -> np.ndarray:
        """The true ``point``: nominal plus ``offset``, m, base frame, shape (3,)."""
        return np.asarray(self.point, dtype=float) + np.asarray(self.offset, dtype=float)

    def _check(self, direction: str, positive: tuple, nonnegative: tuple) -> None:
        _unit(getattr(self, direction), f"scene.{direction}")
        _check_point(self.point, "scene.point")
        _check_point(self.offset, "scene.offset")
        tilt = float(self.tilt_deg)
        if not (math.isfinite(tilt) and abs(tilt) <= SCENE_MAX_TILT_DEG):
            raise ArgumentError(
                f"scene.tilt_deg must be a finite angle within +-{SCENE_MAX_TILT_DEG:g} deg, got {self.tilt_deg!r}"
            )
        for names, strict in ((positive, True), (nonnegative, False)):
            for name in names:
                top = SCENE_MAX_LENGTH if name in _LENGTHS else SCENE_MAX_VALUE
                _check_real(getattr(self, name), f"scene.{name}", positive=strict, maximum=top)


@dataclass(frozen=True)
class BoltScene(_Placed):
    """A threaded bolt fixed in the world; the tool holds the nut (see the module's notes).

    Parameters
    ----------
    point : tuple of float
        The bolt's start (where the thread begins), nominal, m, base frame.
    offset : tuple of float
        m, base frame: the true bolt is moved by it (unknown to the controller).
    tilt_deg : float
        deg: the true axis is tilted by it (:func:`tilted`).
    axis : tuple of float
        The direction the nut advances as it is run on, nominal, base frame.
    pitch : float
        m/rad of turn about ``axis`` (right-handed; negative for a left-hand thread).
    length : float
        m of thread from ``point`` to the shoulder.
    radial_stiffness, radial_damping : float
        N/m and N s/m of the radial wall: the nut's centre beyond the room the lead-in and the clearance leave.
    tilt_stiffness, tilt_damping : float
        N m/rad and N m s/rad of the nut's axis off the bolt's.
    thread_stiffness, thread_damping : float
        N/m and N s/m of the flank, on ``g = s - pitch * theta``.
    shoulder_stiffness : float
        N/m of the stop at ``s = length``.
    friction : float
        Coefficient of thread and shoulder friction.
    radius, shoulder_radius : float
        m: the thread's mean radius and the shoulder face's.
    clearance : float
        m: the thread's radial play (default 14 um, the least of an M8 x 1.25 6H/6g fit): no radial
        force while the nut centre is within it of the axis (past the lead-in).
    """

    kind: ClassVar[str] = "bolt"
    axis: tuple = (0.0, 0.0, -1.0)
    pitch: float = 1.25e-3 / (2 * math.pi)
    length: float = 0.01
    # the penalty law's stiffness (N/m, N m/rad) and damping (N s/m, N m s/rad)
    radial_stiffness: float = 2e5
    tilt_stiffness: float = 200.0
    thread_stiffness: float = 2e5
    shoulder_stiffness: float = 5e5
    radial_damping: float = 300.0
    tilt_damping: float = 0.5
    thread_damping: float = 300.0
    # friction
    friction: float = 0.15
    radius: float = 0.004
    shoulder_radius: float = 0.006
    clearance: float = 1.4e-5

    def __post_init__(self):
        p = float(self.pitch)
        if not (math.isfinite(p) and p != 0):
            raise ArgumentError(f"scene.pitch must be a finite nonzero number of m/rad, got {self.pitch!r}")
        stiff = ("length", "radial_stiffness", "tilt_stiffness", "thread_stiffness", "shoulder_stiffness", "radius")
        others = ("radial_damping", "tilt_damping", "thread_damping", "friction", "shoulder_radius", "clearance")
        self._check("axis", stiff, others)

    def radial_room(self, s: float) -> float:
        """How far the nut centre may be from the true axis without radial force, at ``s`` m into the thread.

        Parameters
        ----------
        s : float
            m along the true axis from the start.

        Returns
        -------
        float
            ``clearance + max(0, CHAMFER - s)``, m.
        """
        return self.clearance + max(0.0, CHAMFER - s)

    @property
    def capture_radius(self) -> float:
        """m: the nut engages only with its centre this close to the axis, the lead-in's mouth (and ``radius``)."""
        return min(self.radius, self.radial_room(0.0))

    @property
    def true_axis(self) -> np.ndarray:
        """The bolt's true unit axis, base frame, shape (3,)."""
        return tilted(self.axis, self.tilt_deg)

    @property
    def turns_to_seat(self) -> float:
        """Turns of the nut from the thread's start to the shoulder: ``length / (2 pi |pitch|)``."""
        return self.length / (2 * math.pi * abs(self.pitch))


@dataclass(frozen=True)
class PlaneScene(_Placed):
    """A rigid plane with friction, touched by a sphere at the tool point (see the module's notes).

    Parameters
    ----------
    point : tuple of float
        A point of the surface, nominal, m, base frame.
    offset : tuple of float
        m, base frame: the true surface is moved by it (unknown to the controller).
    tilt_deg : float
        deg: the true normal is tilted by it (:func:`tilted`).
    normal : tuple of float
        The surface's outward normal, nominal, base frame.
    friction : float
        Coulomb friction coefficient of tip on surface.
    tip_radius : float
        m, the sphere on the tool.
    size : float
        m, half the side of the surface (a box ``size x size x 0.01``).
    contact_timeconst : float
        s, MuJoCo's contact ``solref`` time constant (stiffer when smaller;
        at least two MuJoCo steps).
    """

    kind: ClassVar[str] = "plane"
    normal: tuple = (0.0, 0.0, 1.0)
    friction: float = 0.3
    tip_radius: float = 0.005
    size: float = 0.5
    contact_timeconst: float = 0.002

    @property
    def true_normal(self) -> np.ndarray:
        """The true surface's unit normal, base frame, shape (3,)."""
        return tilted(self.normal, self.tilt_deg)

    def __post_init__(self):
        self._check("normal", ("tip_radius", "size", "contact_timeconst"), ("friction",))
