"""The Stanford (Scheinman) arm: a spherical arm with a prismatic third joint."""

from __future__ import annotations

import numpy as np

from ..robot import SerialRobot
from ._dh import DHLink, dh_to_poe, link_inertia

__all__ = ["stanford_arm"]

_DEG = np.pi / 180.0
_INCH = 0.0254
_JOINT_NAMES = ("waist", "shoulder", "boom", "wrist_1", "wrist_2", "wrist_3")


#: Standard DH table (m, rad).
_DH = (
    DHLink(d=0.412, alpha=-np.pi / 2),
    DHLink(d=0.154, alpha=np.pi / 2),
    DHLink(d=0.0, offset=-np.pi / 2, prismatic=True),
    DHLink(alpha=-np.pi / 2),
    DHLink(alpha=np.pi / 2),
    DHLink(d=0.263),
)
#: Link masses, kg.
_MASSES = (9.29, 5.01, 4.25, 1.08, 0.630, 0.51)
#: Centres of mass in the DH link axes, m (as published: see the Notes of :func:`stanford_arm`).
_COMS = (
    (0.0, 0.0175, -0.1105),
    (0.0, -1.054, 0.0),
    (0.0, 0.0, -6.447),
    (0.0, 0.092, -0.054),
    (0.0, 0.566, 0.003),
    (0.0, 0.0, 1.554),
)
#: (Ixx, Iyy, Izz, Ixy, Iyz, Ixz) about the centre of mass, link axes, kg m^2.
_INERTIAS = (
    (0.276, 0.255, 0.071, 0, 0, 0),
    (0.108, 0.018, 0.100, 0, 0, 0),
    (2.51, 2.51, 0.006, 0, 0, 0),
    (0.002, 0.001, 0.001, 0, 0, 0),
    (0.003, 0.0004, 0.0026, 0, 0, 0),  # Izz 0 in the source: see the Notes of stanford_arm
    (0.013, 0.013, 0.0003, 0, 0, 0),
)
#: Reflected rotor inertias Jm (gear ratios unknown, taken as 1), kg m^2 (kg for the boom).
_ARMATURE = (0.953, 2.193, 0.782, 0.106, 0.097, 0.020)


def _qlim() -> np.ndarray:
    """Joint limits, shape (6, 2): rad, and for the boom (joint 3) m, 12 in to 50 in."""
    qlim = np.array([[-170, 170], [-170, 170], [0, 0], [-170, 170], [-90, 90], [-170, 170]], float) * _DEG
    qlim[2] = [12 * _INCH, (12 + 38) * _INCH]
    return qlim


def stanford_arm() -> SerialRobot:
    """Paul's Stanford arm with its published dynamic parameters.

    Returns
    -------
    SerialRobot
        Joints R R P R R R; joint 3 slides the boom (``q3`` in m, limits
        12 in to 50 in). Tool frame = DH frame 6, 0.263 m past the wrist
        centre. Named configuration ``qz`` (all zero; its ``q3 = 0`` lies
        outside the boom's travel, as in the toolbox).

    Notes
    -----
    Standard DH (m, rad)::

        joint   theta    d        a    alpha
        1       q1       0.412    0    -pi/2
        2       q2       0.154    0     pi/2
        3      -pi/2     q3       0     0        (prismatic)
        4       q4       0        0    -pi/2
        5       q5       0        0     pi/2
        6       q6       0.263    0     0

    The table, masses, centres of mass, inertias, rotor inertias and joint
    limits are the Robotics Toolbox's (``mdl_stanford.m``; the Python
    ``Stanford`` model has the same dynamics but sets ``d6 = 0`` and
    ``a3 = 0.0203``, the Puma's elbow offset; the original table has
    ``a3 = 0``). Gear ratios are unknown and taken as 1, so the armature is
    the reflected rotor inertia ``Jm`` itself. No friction is published.
    Two departures, both forced by physical consistency or silent in the
    source:

    - link 5's inertia ``(Ixx, Iyy, Izz) = (0.003, 0.0004, 0)`` breaks the
      triangle inequality; ``Izz`` is raised to 0.0026 kg m^2, the least
      value for which a rigid body has these moments.
    - the tabulated centres of mass of links 2, 3, 5 and 6 (e.g. 6.447 m
      along the boom) look ten times too large for an arm of 1.3 m reach;
      they are used as published, so the gravity torques are large.

    References
    ----------
    - Kinematics: R. P. Paul, "Modelling, trajectory calculation and
      servoing of a computer controlled arm", Stanford AIM-177, 1972,
      fig. 2.3; Dobrotin & Scheinman, "Design of a computer controlled
      manipulator for robot research", IJCAI 1973 (joint ranges).
    - Dynamics: R. P. Paul, "Robot Manipulators: Mathematics, Programming
      and Control", MIT Press, 1981, tables 6.5 and 6.6, as transcribed in
      P. Corke's Robotics Toolbox (``mdl_stanford.m``, ``models/DH/Stanford.py``).
    """
    screws, frames, home, kinds = dh_to_poe(_DH, "standard")
    links = [
        link_inertia(frames[i], _MASSES[i], _COMS[i], _INERTIAS[i], name=_JOINT_NAMES[i] + " link") for i in range(6)
    ]
    qlim = _qlim()
    return SerialRobot.from_screws(
        screws,
        home,
        kinds,
        inertias=links,
        armature=list(_ARMATURE),
        lower=qlim[:, 0],
        upper=qlim[:, 1],
        joint_names=_JOINT_NAMES,
        name="Stanford arm",
        source="Paul 1981 tables 6.5-6.6 (dynamics), Stanford AIM-177 (kinematics); Robotics Toolbox mdl_stanford",
        configurations={"qz": np.zeros(6)},
    )
