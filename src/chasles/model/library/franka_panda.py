"""The Franka Emika Panda (7 joints), from Franka's published URDF."""

from __future__ import annotations

import numpy as np

from ... import se3
from ..inertia import SpatialInertia
from ..robot import SerialRobot

__all__ = ["panda"]

_SOURCE = (
    "Franka Emika Panda: franka_ros franka_description/robots/panda/panda.urdf.xacro (Apache-2.0), "
    "as shipped by example-robot-data (panda_description/urdf/panda.urdf): kinematics, link inertials, limits"
)

# (xyz, rpy) of each joint's origin in its parent link's frame; every axis is the child's z.
_JOINTS = [
    ((0.0, 0.0, 0.333), (0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (-np.pi / 2, 0.0, 0.0)),
    ((0.0, -0.316, 0.0), (np.pi / 2, 0.0, 0.0)),
    ((0.0825, 0.0, 0.0), (np.pi / 2, 0.0, 0.0)),
    ((-0.0825, 0.384, 0.0), (-np.pi / 2, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (np.pi / 2, 0.0, 0.0)),
    ((0.088, 0.0, 0.0), (np.pi / 2, 0.0, 0.0)),
]
# Link inertials in the link frame: mass kg, centre of mass m, (ixx, ixy, ixz, iyy, iyz, izz) kg m^2 about it.
_LINKS = [
    (4.970684, (0.003875, 0.002081, -0.04762), (0.70337, -0.000139, 0.006772, 0.70661, 0.019169, 0.009117)),
    (0.646926, (-0.003141, -0.02872, 0.003495), (0.007962, -0.003925, 0.010254, 0.02811, 0.000704, 0.025995)),
    (3.228604, (2.7518e-02, 3.9252e-02, -6.6502e-02), (0.037242, -0.004761, -0.011396, 0.036155, -0.012805, 0.01083)),
    (3.587895, (-5.317e-02, 1.04419e-01, 2.7454e-02), (0.025853, 0.007796, -0.001332, 0.019552, 0.008641, 0.028323)),
    (1.225946, (-1.1953e-02, 4.1065e-02, -3.8437e-02), (0.035549, -0.002117, -0.004037, 0.029474, 0.000229, 0.008627)),
    (1.666555, (6.0149e-02, -1.4117e-02, -1.0517e-02), (0.001964, 0.000109, -0.001158, 0.004354, 0.000341, 0.005433)),
    (0.735522, (1.0517e-02, -4.252e-03, 6.1597e-02), (0.012516, -0.000428, -0.001196, 0.010027, -0.000741, 0.004815)),
]
_FLANGE = 0.107  # panda_joint8: link7 -> link8 (flange), m along z
_HAND_YAW = -np.pi / 4  # panda_hand_joint
_HAND = (0.73, (-0.01, 0.0, 0.03), (0.001, 0.0, 0.0, 0.0025, 0.0, 0.0017))
_FINGER_Z = 0.0584  # finger joints' origin in the hand frame (fingers closed, q = 0)
_FINGER = (0.015, (0.0, 0.0, 0.0), (2.375e-06, 0.0, 0.0, 2.375e-06, 0.0, 7.5e-07))
_TCP = 0.1034  # panda_hand_tcp_joint, m along the hand's z

_LIMITS = (
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
)


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _frame(xyz, rpy):
    g = np.eye(4)
    g[:3, :3] = _rpy(*rpy)
    g[:3, 3] = xyz
    return g


def _inertial(g, mass, com, moments):
    ixx, ixy, ixz, iyy, iyz, izz = moments
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    R = g[:3, :3]
    return SpatialInertia.from_mass_com_inertia(mass, g[:3, :3] @ np.array(com) + g[:3, 3], R @ inertia @ R.T)


def panda() -> SerialRobot:
    """The Franka Emika Panda, 7 revolute joints, with its hand (fingers closed) as the tool.

    Returns
    -------
    SerialRobot
        Joint screws and link inertias from the URDF's origins and
        ``<inertial>`` elements (base frame = ``panda_link0``, which is
        fixed and so carries no inertia); link 7 also carries the hand
        (0.73 kg) and both fingers (0.015 kg each) at ``q = 0`` (closed), as
        a loader that locks the finger joints at zero does. Tool frame =
        ``panda_hand_tcp`` (0.1034 m beyond the hand, on the flange axis,
        turned -45 deg about it). Joint limits, velocity limits
        (2.175 / 2.61 rad/s) and effort limits (87 / 12 N m) as in the URDF;
        viscous friction 0.003 N m s/rad per joint (the URDF's
        ``<dynamics damping>``). Named configurations ``qr`` (Franka's
        "ready" pose ``(0, -pi/4, 0, -3 pi/4, 0, pi/2, pi/4)``) and ``qn``
        (the same).

    Notes
    -----
    The URDF's inertias are the community-identified values distributed
    with ``franka_ros`` (Franka publishes no official inertial data); they
    are used unchanged. Armature is zero (the URDF has none).
    """
    g = np.eye(4)
    screws, inertias = [], []
    for (xyz, rpy), link in zip(_JOINTS, _LINKS, strict=True):
        g = g @ _frame(xyz, rpy)
        screws.append(se3.screw(g[:3, 2], g[:3, 3]))
        inertias.append(_inertial(g, *link))
    hand = g @ _frame((0.0, 0.0, _FLANGE), (0.0, 0.0, 0.0)) @ _frame((0.0, 0.0, 0.0), (0.0, 0.0, _HAND_YAW))
    fingers = hand @ _frame((0.0, 0.0, _FINGER_Z), (0.0, 0.0, 0.0))
    inertias[-1] = inertias[-1] + _inertial(hand, *_HAND) + _inertial(fingers, *_FINGER) + _inertial(fingers, *_FINGER)
    tool = hand @ _frame((0.0, 0.0, _TCP), (0.0, 0.0, 0.0))
    ready = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
    return SerialRobot.from_screws(
        screws,
        tool,
        inertias=inertias,
        viscous=np.full(7, 0.003),
        lower=[lo for lo, _ in _LIMITS],
        upper=[hi for _, hi in _LIMITS],
        velocity_limits=[2.175] * 4 + [2.61] * 3,
        effort_limits=[87.0] * 4 + [12.0] * 3,
        joint_names=tuple(f"panda_joint{i}" for i in range(1, 8)),
        name="panda",
        source=_SOURCE,
        configurations={"qr": ready, "qn": ready},
    )
