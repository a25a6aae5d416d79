"""The Universal Robots UR5 (CB-series), from UR's published parameters."""

from __future__ import annotations

import numpy as np

from ..robot import SerialRobot
from ._dh import DHLink, dh_to_poe, link_inertia

__all__ = ["ur5"]

_JOINT_NAMES = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")

#: Solid-cylinder (radius, length) per link, m: ur_description ``config/ur5/physical_parameters.yaml``.
_CYLINDERS = [(0.075, 0.178), (0.06, 0.425), (0.06, 0.39225), (0.06, 0.095), (0.06, 0.085), (0.0375, 0.0305)]
#: Axis of each cylinder in its DH link frame: the link's own joint axis for
#: the shoulder and wrists, along the link for the upper arm and forearm.
_CYLINDER_AXES = (1, 0, 0, 1, 1, 2)


def _cylinder_inertia(mass: float, radius: float, length: float, axis: int) -> np.ndarray:
    across = mass * (3.0 * radius**2 + length**2) / 12.0
    inertia = np.full(3, across)
    inertia[axis] = mass * radius**2 / 2.0
    return np.diag(inertia)


def ur5() -> SerialRobot:
    """The UR5 (CB3) with Universal Robots' published kinematic and mass data.

    Returns
    -------
    SerialRobot
        Six revolute joints; tool frame = DH frame 6 (the tool flange).
        Joint limits +/- 2 pi, velocity limits pi rad/s (180 deg/s) on every
        joint, effort limits (150, 150, 150, 28, 28, 28) N m. Named
        configurations ``qz`` (zero) and ``qr`` (as the Robotics Toolbox
        ``UR5``: ``(180, 0, 0, 0, 90, 0)`` deg).

    Notes
    -----
    Standard DH (UR's table; m, rad)::

        joint   d          a          alpha
        1       0.089159   0           pi/2
        2       0         -0.425       0
        3       0         -0.39225     0
        4       0.10915    0           pi/2
        5       0.09465    0          -pi/2
        6       0.0823     0           0

    Link masses (3.7, 8.393, 2.33, 1.219, 1.219, 0.1879) kg and centres of
    mass in the DH link frames are UR's. UR publish no inertia tensors for
    the UR5; each link is given that of a solid cylinder of its mass about
    its centre of mass, with the radius and length of ur_description's
    cylinder approximation (``config/ur5/physical_parameters.yaml``; where a
    link is listed twice there, the later entry, which a YAML loader keeps),
    its axis along the link's joint axis (shoulder, wrists) or along the
    link (upper arm, forearm). No friction or rotor inertia is published:
    both are zero.

    References
    ----------
    - Universal Robots, "DH parameters for calculations of kinematics and
      dynamics" (support article; UR5 CB3 row).
    - ros-industrial/universal_robot, ``ur_description/config/ur5``
      (``physical_parameters.yaml``, ``joint_limits.yaml``; velocity and
      effort limits from the UR5 user manual and UR's "max joint torques").
    """
    d = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
    a = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
    alpha = [np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0]
    screws, frames, home, kinds = dh_to_poe([DHLink(d=d[i], a=a[i], alpha=alpha[i]) for i in range(6)])
    masses = [3.7, 8.393, 2.33, 1.219, 1.219, 0.1879]
    coms = [
        [0.0, -0.02561, 0.00193],
        [0.2125, 0.0, 0.11336],
        [0.15, 0.0, 0.0265],
        [0.0, -0.0018, 0.01634],
        [0.0, 0.0018, 0.01634],
        [0.0, 0.0, -0.001159],
    ]
    links = [
        link_inertia(
            frames[i],
            masses[i],
            coms[i],
            _cylinder_inertia(masses[i], *_CYLINDERS[i], _CYLINDER_AXES[i]),
            name=_JOINT_NAMES[i] + " link",
        )
        for i in range(6)
    ]
    return SerialRobot.from_screws(
        screws,
        home,
        kinds,
        inertias=links,
        lower=np.full(6, -2 * np.pi),
        upper=np.full(6, 2 * np.pi),
        velocity_limits=np.full(6, np.pi),
        effort_limits=[150.0, 150.0, 150.0, 28.0, 28.0, 28.0],
        joint_names=_JOINT_NAMES,
        name="UR5",
        source="Universal Robots DH & mass table (UR5 CB3); inertias: ur_description cylinders",
        configurations={"qz": np.zeros(6), "qr": np.array([np.pi, 0.0, 0.0, 0.0, np.pi / 2, 0.0])},
    )
