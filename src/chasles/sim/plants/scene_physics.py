"""The physics of the contact scenes in MuJoCo: the MJCF they add and the thread's penalty law.

:func:`add_scene` writes a scene's geoms into the MJCF of
:func:`~chasles.plants.mjcf.mjcf_from_robot`; :class:`Thread` evaluates the
bolt's thread (:class:`~chasles.plants.scenes.BoltScene`) at a MuJoCo state;
:func:`contact_wrench` sums MuJoCo's contact forces on the tip of a plane
scene. The laws are described in :mod:`chasles.plants.scenes`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

from .scenes import _TURN_RATE, CHAMFER, BoltScene, PlaneScene

__all__ = [
    "CHAMFER",
    "FRICTION_TIMECONST",
    "SEATED_GAP",
    "SURFACE_GEOM",
    "TIP_GEOM",
    "Thread",
    "add_scene",
    "contact_wrench",
    "twist_angle",
]

#: m: the nut is seated when its axial coordinate is within this of the shoulder (or past it).
SEATED_GAP = 1e-4
#: m: the nut leaves the thread when it backs off the start by more than this.
_RELEASE = 2e-3

#: s: the time constant of the plane's friction rows (MuJoCo's ``solreffriction``; the normal row keeps the
#: scene's ``contact_timeconst``). MuJoCo drives each friction row to the reference acceleration ``-2 v_t /
#: timeconst``: with the contact's 2 ms it asks a 40 mm/s slide to stop within about a millisecond, and
#: inside the friction cone the solver meets that in part with normal force, which threw the tip off the
#: surface at every 0.25 ms step (0.2 um of penetration, 21 to 29 N, then no contact: a 6.3 N RMS press
#: about its mean). Coulomb's law has no such coupling: a sliding contact's friction is ``friction *
#: normal force`` whatever the slip rate. At 50 ms the sliding force stays on the cone (the slip is
#: tens of mm/s, far above the creep of a 50 ms friction constraint) and the coupling is gone.
FRICTION_TIMECONST = 0.05

TIP_GEOM = "tool_tip"
SURFACE_GEOM = "scene_surface"


def _nums(xs) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(xs))


def _frame_quat(z) -> np.ndarray:
    """A unit quaternion (w, x, y, z) turning the base z axis onto ``z``."""
    z = np.asarray(z, dtype=float) / np.linalg.norm(z)
    c = float(z[2])
    axis = np.cross([0.0, 0.0, 1.0], z)
    s = float(np.linalg.norm(axis))
    if s < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0]) if c > 0 else np.array([0.0, 1.0, 0.0, 0.0])
    angle = math.atan2(s, c)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis / s])


def add_scene(xml: str, scene: BoltScene | PlaneScene, tool_pose: np.ndarray) -> str:
    """The MJCF ``xml`` with the scene's geoms (a plane scene) and contacts enabled.

    Parameters
    ----------
    xml : str
        From :func:`~chasles.plants.mjcf.mjcf_from_robot` (its last body carries the tool).
    scene : BoltScene or PlaneScene
        The scene.
    tool_pose : numpy.ndarray, shape (4, 4)
        The tool's pose at ``q = 0`` (the robot's home pose), base frame, m.

    Returns
    -------
    str
        The document; unchanged for a bolt (its thread is a force law, not geoms).
    """
    if not isinstance(scene, PlaneScene):
        return xml
    root = ET.fromstring(xml)
    root.find("option/flag").set("contact", "enable")  # type: ignore[union-attr]  # written by mjcf_from_robot
    # the elliptic cone: the pyramidal one puts the friction along its edges (measured: along the base x
    # axis while the tip slid along (37, 15) mm/s), not against the slip
    root.find("option").set("cone", "elliptic")  # type: ignore[union-attr]  # written by mjcf_from_robot
    world = root.find("worldbody")
    assert world is not None  # written by mjcf_from_robot
    bodies = root.findall(".//body")
    last = bodies[-1] if bodies else world
    thickness = 0.01
    n = scene.true_normal
    centre = scene.true_point - n * thickness
    solref = f"{scene.contact_timeconst!r} 1"
    friction = f"{scene.friction!r} 0.005 0.0001"
    ET.SubElement(
        world,
        "geom",
        name=SURFACE_GEOM,
        type="box",
        size=_nums([scene.size, scene.size, thickness]),
        pos=_nums(centre),
        quat=_nums(_frame_quat(n)),
        friction=friction,
        solref=solref,
        condim="3",
    )
    tip = tool_pose[:3, 3] - scene.tip_radius * tool_pose[:3, 2]
    ET.SubElement(
        last,
        "geom",
        name=TIP_GEOM,
        type="sphere",
        size=repr(float(scene.tip_radius)),
        pos=_nums(tip),
        friction=friction,
        solref=solref,
        condim="3",
        mass="0",
        contype="0",  # its only contact is the pair below (explicit pairs ignore contype/conaffinity)
        conaffinity="0",
    )
    contact = root.find("contact")
    if contact is None:
        contact = ET.SubElement(root, "contact")
    mu = repr(float(scene.friction))
    ET.SubElement(
        contact,
        "pair",
        geom1=TIP_GEOM,
        geom2=SURFACE_GEOM,
        condim="3",
        friction=f"{mu} {mu} 0.005 0.0001 0.0001",
        solref=solref,
        solreffriction=f"{FRICTION_TIMECONST!r} 1",
    )
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def contact_wrench(mujoco: Any, model: Any, data: Any) -> np.ndarray:
    """The sum of MuJoCo's contact forces on the tip geom, as a wrench, at the state ``data`` was last computed at.

    Parameters
    ----------
    mujoco : module
        The ``mujoco`` module.
    model, data : mujoco.MjModel, mujoco.MjData
        After ``mj_forward`` (or a step).

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``(moment about the base origin, force)`` the surface applies on the tip, N m and N, base frame.
    """
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TIP_GEOM)
    w = np.zeros(6)
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if tip not in (c.geom1, c.geom2):
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        frame = c.frame.reshape(3, 3)  # rows: the normal (geom1 -> geom2) and two tangents
        force = frame.T @ f6[:3]
        torque = frame.T @ f6[3:]
        sign = 1.0 if c.geom2 == tip else -1.0  # the force computed acts on geom2
        w[:3] += sign * (np.cross(c.pos, force) + torque)
        w[3:] += sign * force
    return w


def twist_angle(R_from: np.ndarray, R_to: np.ndarray, axis: np.ndarray) -> float:
    """The angle about ``axis`` of the rotation ``R_to R_from^T`` (its twist in a swing-twist split), rad.

    Parameters
    ----------
    R_from, R_to : numpy.ndarray, shape (3, 3)
        Orientations, base frame.
    axis : numpy.ndarray, shape (3,)
        Unit axis, base frame.

    Returns
    -------
    float
        In ``(-pi, pi]``.
    """
    Q = R_to @ R_from.T
    w = math.sqrt(max(0.0, 1.0 + Q[0, 0] + Q[1, 1] + Q[2, 2])) / 2
    v = np.array([Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]])
    # the quaternion (w, v / (4 w)); its twist about the axis is 2 atan2(v . axis / (4 w), w)
    along = float(v @ axis)
    return 2.0 * math.atan2(along / (4.0 * w), w) if w > 1e-9 else math.copysign(math.pi, along)


class Thread:
    """The bolt's thread as a penalty law, with its state (engaged, turn since engagement).

    Parameters
    ----------
    scene : BoltScene
        The bolt (its true placement is used).

    Attributes
    ----------
    engaged : bool
    turn : float
        rad about the true axis since engagement.
    """

    def __init__(self, scene: BoltScene) -> None:
        self.scene = scene
        self.p = scene.true_point
        self.a = scene.true_axis
        self.reset()

    def reset(self) -> None:
        """Disengaged, no turn."""
        self.engaged = False
        self.turn = 0.0
        self.s_start = 0.0
        self._R = np.eye(3)

    def update(self, x: np.ndarray, R: np.ndarray) -> None:
        """Follow the nut to pose ``(R, x)`` (after a MuJoCo step): engage, accumulate its turn, release.

        Parameters
        ----------
        x : numpy.ndarray, shape (3,)
            The tool point, m.
        R : numpy.ndarray, shape (3, 3)
            The tool's orientation.
        """
        s = float(self.a @ (x - self.p))
        if not self.engaged:
            off_axis = float(np.linalg.norm(x - self.p - s * self.a))
            if 0.0 <= s <= self.scene.length and off_axis <= self.scene.capture_radius:  # in the lead-in
                self.engaged, self.turn, self.s_start, self._R = True, 0.0, s, R.copy()
            return
        if s < -_RELEASE:
            self.reset()
            return
        self.turn += twist_angle(self._R, R, self.a)
        self._R = R.copy()

    def wrench(self, x: np.ndarray, R: np.ndarray, v: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The force at the tool point and the couple the bolt applies on the nut, N and N m, base frame.

        Parameters
        ----------
        x : numpy.ndarray, shape (3,)
            The tool point, m.
        R : numpy.ndarray, shape (3, 3)
            The tool's orientation (its z axis is the nut's axis).
        v : numpy.ndarray, shape (3,)
            The tool point's velocity, m/s.
        w : numpy.ndarray, shape (3,)
            The tool's angular velocity, rad/s.

        Returns
        -------
        force : numpy.ndarray, shape (3,)
        couple : numpy.ndarray, shape (3,)
            Zero while the nut is not engaged.
        """
        sc, a = self.scene, self.a
        if not self.engaged:
            return np.zeros(3), np.zeros(3)
        r = x - self.p
        s = float(a @ r)
        ramp = min(1.0, max(0.0, s / CHAMFER))
        radial = r - s * a
        off = float(np.linalg.norm(radial))
        force = np.zeros(3)
        depth = off - sc.radial_room(s)
        if depth > 0.0:  # on the wall of the lead-in or of the thread's play: one-sided, toward the axis
            out = radial / off
            normal = max(0.0, sc.radial_stiffness * depth + sc.radial_damping * float(out @ v))
            force = -normal * out
        z = R[:, 2]
        w_perp = w - (a @ w) * a
        couple = ramp * (sc.tilt_stiffness * np.cross(z, a) - sc.tilt_damping * w_perp)
        g = (s - self.s_start) - sc.pitch * self.turn
        gd = float(a @ v) - sc.pitch * float(a @ w)
        f = -sc.thread_stiffness * g - sc.thread_damping * gd
        force += f * a
        couple += -sc.pitch * f * a
        spin = math.tanh(float(a @ w) / _TURN_RATE)
        load = abs(f)
        if s > sc.length:  # the shoulder: a one-sided stop with face friction
            normal = max(0.0, sc.shoulder_stiffness * (s - sc.length) + sc.thread_damping * float(a @ v))
            force -= normal * a
            couple -= sc.friction * sc.shoulder_radius * normal * spin * a
        couple -= sc.friction * sc.radius * load * spin * a
        return force, couple
