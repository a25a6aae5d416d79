"""Write a :class:`~chasles.SerialRobot` as a MuJoCo model (MJCF XML).

The construction is exact. A robot's home screws ``s_i(0)`` and link
inertias are given in the base frame at ``q = 0``, so every MuJoCo body is
placed at ``pos = 0`` with the identity orientation relative to its parent:
at home all body frames coincide with the base frame, and MuJoCo's
``qpos = q`` is chasles' joint vector with the same zero.

- joint ``i``, revolute: a ``hinge`` with ``axis = omega`` through the point
  ``omega x v`` (the foot of the perpendicular from the origin to the axis);
- joint ``i``, prismatic: a ``slide`` with ``axis = v``;
- helical joints have no MuJoCo counterpart and are refused;
- link ``i``: an ``inertial`` with the mass, ``pos`` = centre of mass and
  ``fullinertia`` = rotational inertia about the centre of mass (base axes);
- per joint: ``armature`` = :attr:`~chasles.SerialRobot.armature`,
  ``damping`` = :attr:`~chasles.SerialRobot.viscous`, ``frictionloss`` =
  :attr:`~chasles.SerialRobot.coulomb` and, if finite, the limits as
  ``range``;
- a site ``tool`` in the last body at the home pose ``M`` of the tool.

The model has no geoms, no contacts and no actuators: torques are meant to be
written to ``MjData.qfrc_applied`` (as :class:`~chasles.plants.MujocoPlant`
does), which MuJoCo adds to the generalised forces unchanged.

Two differences from chasles' model are unavoidable and documented:

- Coulomb friction with ``coulomb_velocity == 0`` (the ideal ``sign``) becomes
  MuJoCo's ``frictionloss``; a regularised one (``coulomb tanh(qd / v)``) is
  left out of the MJCF and applied by :class:`~chasles.plants.MujocoPlant`.
- MuJoCo's ``frictionloss`` is dry friction solved as a constraint, not the
  torque ``coulomb * sign(qd)``. Written with :data:`FRICTION_SOLIMP` (all
  but hard), it slides at ``coulomb`` as chasles' does, on light joints too;
  near ``qd = 0`` it sticks, where ``sign(0) = 0`` does not;
- MuJoCo rejects moving bodies with a principal moment of inertia below
  ``1e-15`` kg m^2 (point masses, thin rods) and inertias that break the
  triangle inequality ``A + B >= C`` of the principal moments; such
  moments are raised to ``min_inertia`` (default ``1e-12`` kg m^2) and the
  two minor moments raised until ``A + B`` exceeds ``C`` by 1e-12 of ``C``
  (chasles already bounds the violation to 1e-6 relative). Only inertia is
  added, never removed; every other inertia is written digit for digit.

Examples
--------
>>> import numpy as np
>>> from chasles import SerialRobot, SpatialInertia, se3
>>> link = SpatialInertia.from_mass_com_inertia(1.0, [0.5, 0, 0], np.diag([0.01, 0.02, 0.02]))
>>> robot = SerialRobot.from_screws([se3.screw([0, 0, 1], [0, 0, 0])], np.eye(4), inertias=[link])
>>> xml = mjcf_from_robot(robot, timestep=1e-3)
>>> '<joint name="joint1" type="hinge"' in xml
True
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
from numpy.typing import ArrayLike

from ...algorithms import dynamics
from ...errors import ArgumentError, ArgumentTypeError
from ...model.inertia import SpatialInertia
from ...model.robot import SerialRobot

__all__ = [
    "FRICTION_SOLIMP",
    "INTEGRATORS",
    "MUJOCO_MIN_INERTIA",
    "canonical_integrator",
    "mjcf_from_robot",
]

#: MuJoCo's integrators, as spelled in MJCF (``<option integrator=...>``).
INTEGRATORS = ("RK4", "implicit", "implicitfast", "Euler")

#: The smallest principal moment MuJoCo accepts for a moving body (its
#: ``mjMINVAL``), kg m^2.
MUJOCO_MIN_INERTIA = 1e-15

#: ``solimpfriction`` of every joint with a ``frictionloss``: the friction constraint all but hard
#: (impedance 0.9999 instead of MuJoCo's default 0.9-0.95). With the default, the constraint's
#: regularisation scales with the joint's inverse inertia, and on a light wrist (7.6e-4 kg m^2, the
#: Unitree Z1's last joint) sliding friction was 0.63 of ``coulomb``; with this it is ``coulomb``.
FRICTION_SOLIMP = "0.9999 0.9999 0.001 0.5 2"

# A one-sided joint limit is written with this stand-in for the missing side
# (rad or m): MuJoCo's ``range`` needs two finite numbers.
_FAR = 1e10


def canonical_integrator(integrator: str) -> str:
    """MuJoCo's spelling of an integrator name, matched case-insensitively.

    Parameters
    ----------
    integrator : str
        One of :data:`INTEGRATORS`, in any case.

    Returns
    -------
    str
        The name as MJCF spells it.

    Raises
    ------
    chasles.errors.ArgumentError
        If ``integrator`` is not one of :data:`INTEGRATORS`.
    """
    names = {name.lower(): name for name in INTEGRATORS}
    key = integrator.lower() if isinstance(integrator, str) else None
    if key not in names:
        raise ArgumentError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    return names[key]


def _num(x: float) -> str:
    # repr is the shortest string that parses back to the same double.
    return repr(float(x))


def _nums(xs) -> str:
    return " ".join(_num(x) for x in np.ravel(xs))


def _mujoco_inertia(Ic: np.ndarray, min_inertia: float) -> np.ndarray:
    """``Ic`` itself, or ``Ic`` plus the least inertia that MuJoCo's compiler accepts.

    MuJoCo recomputes the principal moments from the 3x3 matrix and checks
    ``A + B >= C`` exactly, so a body on the boundary (a thin plate, a rod)
    may pass or fail by round-off; such bodies keep a margin of ``1e-12``
    of their largest moment.
    """
    moments, axes = np.linalg.eigh(Ic)
    margin = 1e-12 * max(float(moments[-1]), min_inertia)
    new = np.maximum(moments, min_inertia)
    deficit = new[2] - new[0] - new[1] + margin
    if moments[0] >= min_inertia and deficit <= 0:
        return Ic
    if deficit > 0:  # add inertia about the two minor axes, never remove any
        new[:2] += deficit / 2
    return axes @ np.diag(new) @ axes.T


def mjcf_from_robot(
    robot: SerialRobot,
    timestep: float,
    integrator: str = "RK4",
    gravity: ArrayLike = dynamics.GRAVITY,
    joint_limits: bool = True,
    min_inertia: float = 1e-12,
) -> str:
    """MJCF XML of a serial robot: one body per link, nested base to tip.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias; revolute and prismatic joints only.
    timestep : float
        MuJoCo's step ``<option timestep>``, s, positive.
    integrator : str
        One of :data:`INTEGRATORS` (case-insensitive).
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    joint_limits : bool
        Write finite joint limits as ``range`` with ``limited="true"``
        (a one-sided limit gets ``+-1e10`` on the open side). ``False``
        writes every joint unlimited, as chasles' own plant is.
    min_inertia : float
        Floor on the principal moments of a link's rotational inertia,
        kg m^2, at least :data:`MUJOCO_MIN_INERTIA`; only applied to links
        that MuJoCo would otherwise reject.

    Returns
    -------
    str
        The MJCF document; ``mujoco.MjModel.from_xml_string`` compiles it.

    Raises
    ------
    chasles.errors.ArgumentError
        If the robot has no inertias or a helical joint, or an argument is
        out of range; the message names it
        (:class:`~chasles.errors.ArgumentTypeError` if ``robot`` is not a
        :class:`~chasles.SerialRobot`).
    """
    integrator, gravity = _check_model_options(robot, timestep, integrator, gravity, min_inertia)
    root = ET.Element("mujoco", model=robot.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="false", inertiafromgeom="false")
    option = ET.SubElement(root, "option", timestep=_num(timestep), integrator=integrator, gravity=_nums(gravity))
    # No contacts (there are no geoms anyway); no silent reset of a diverged
    # state: the plant reports it instead.
    ET.SubElement(option, "flag", contact="disable", autoreset="disable")
    parent = ET.SubElement(root, "worldbody")
    for i in range(robot.n):
        body = ET.SubElement(parent, "body", name=f"link{i + 1}", pos="0 0 0")
        ET.SubElement(body, "joint", **_joint(robot, i, joint_limits))
        link = SpatialInertia(robot.inertias[i])  # type: ignore[index]  # checked: the robot has dynamics
        Ic = _mujoco_inertia(link.rotational_inertia, min_inertia)
        full = [Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[0, 2], Ic[1, 2]]
        ET.SubElement(body, "inertial", mass=_num(link.mass), pos=_nums(link.com), fullinertia=_nums(full))
        parent = body
    M = robot.home_pose
    xyaxes = np.concatenate([M[:3, 0], M[:3, 1]])
    ET.SubElement(parent, "site", name="tool", pos=_nums(M[:3, 3]), xyaxes=_nums(xyaxes))
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def _check_model_options(robot, timestep, integrator, gravity, min_inertia) -> tuple[str, np.ndarray]:
    """Refuse what MuJoCo cannot represent; the integrator's MJCF name and the gravity, checked."""
    if not isinstance(robot, SerialRobot):
        raise ArgumentTypeError(f"robot must be a SerialRobot, got {type(robot).__name__}")
    if not robot.has_dynamics:
        raise ArgumentError(f"a MuJoCo model needs link inertias; robot {robot.name!r} has none")
    for i, kind in enumerate(robot.joint_types):
        if kind not in ("revolute", "prismatic"):
            raise ArgumentError(
                f"joint {i} ({robot.joint_names[i]!r}) is {kind}: helical joints are not available in MuJoCo "
                "(it has hinge and slide joints only); use revolute and prismatic joints"
            )
    if not (np.isfinite(timestep) and timestep > 0):
        raise ArgumentError(f"timestep must be positive and finite, got {timestep!r}")
    integrator = canonical_integrator(integrator)
    gravity = dynamics._check_gravity(gravity)
    if not min_inertia >= MUJOCO_MIN_INERTIA:
        raise ArgumentError(
            f"min_inertia must be at least {MUJOCO_MIN_INERTIA} kg m^2 (MuJoCo's floor), got {min_inertia!r}"
        )
    if len(set(robot.joint_names)) != robot.n:
        raise ArgumentError(f"MuJoCo needs distinct joint names, got {robot.joint_names}")
    return integrator, gravity


def _joint(robot, i: int, joint_limits: bool) -> dict:
    """The attributes of joint ``i``'s ``<joint>``: axis, armature, damping, dry friction and limits."""
    s = robot.screws[i]
    w, v = s[:3], s[3:]
    joint = {"name": robot.joint_names[i]}
    if robot.joint_types[i] == "revolute":
        joint.update(type="hinge", axis=_nums(w), pos=_nums(np.cross(w, v)))
    else:
        joint.update(type="slide", axis=_nums(v), pos="0 0 0")
    joint.update(armature=_num(robot.armature[i]), damping=_num(robot.viscous[i]))
    # Ideal dry friction (coulomb_velocity 0) is MuJoCo's frictionloss
    # constraint; a regularised one is a force law, which MujocoPlant applies.
    friction = robot.coulomb[i] if robot.coulomb_velocity[i] == 0 else 0.0
    joint.update(frictionloss=_num(friction))
    if friction > 0:
        joint.update(solimpfriction=FRICTION_SOLIMP)
    lo, hi = robot.lower[i], robot.upper[i]
    if joint_limits and (np.isfinite(lo) or np.isfinite(hi)):
        lo, hi = (lo if np.isfinite(lo) else -_FAR), (hi if np.isfinite(hi) else _FAR)
        joint.update(limited="true", range=f"{_num(lo)} {_num(hi)}")
    else:
        joint.update(limited="false")
    return joint
