"""Denavit-Hartenberg tables turned into products of exponentials.

Published robot models come as DH tables with link inertias given in the DH
link frames. :func:`dh_to_poe` turns a table into the home joint screws
``s_i(0)`` (base frame, at ``q = 0``), the placement of every link frame at
``q = 0`` and the home pose ``M`` of the last frame; :func:`link_inertia`
moves a link's mass, centre of mass and rotational inertia from its link
frame to the base frame at ``q = 0``.

Conventions
-----------
Standard DH (Paul; Robotics Toolbox ``RevoluteDH``/``PrismaticDH``)::

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)

and joint ``i`` turns (or slides) about the ``z`` axis of frame ``i - 1``.
Modified DH (Craig; ``RevoluteMDH``; the table row of joint ``i`` holds
``alpha_{i-1}`` and ``a_{i-1}``)::

    A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)

and joint ``i`` turns about the ``z`` axis of frame ``i``. In both, the joint
variable of a revolute joint is ``theta_i = q_i + offset_i`` and that of a
prismatic joint is ``d_i = q_i + d_i(table)``, so ``q = 0`` is the table's
zero and the product of exponentials reproduces the DH chain exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ... import se3
from ...errors import ArgumentError
from ..inertia import SpatialInertia

__all__ = ["DHLink", "dh_to_poe", "inertia_tensor", "link_inertia", "modified_dh", "standard_dh"]

CONVENTIONS = ("standard", "modified")


@dataclass(frozen=True)
class DHLink:
    """One row of a DH table (lengths in m, angles in rad).

    Attributes
    ----------
    d, a, alpha : float
        Link offset, length and twist. For the modified convention ``a`` and
        ``alpha`` are ``a_{i-1}`` and ``alpha_{i-1}``, as printed in the row
        of joint ``i``.
    offset : float
        ``theta`` at ``q = 0``: the joint-angle offset of a revolute joint, or
        the fixed ``theta`` of a prismatic one.
    prismatic : bool
        The joint slides along its axis (``d`` is then the value at ``q = 0``).
    """

    d: float = 0.0
    a: float = 0.0
    alpha: float = 0.0
    offset: float = 0.0
    prismatic: bool = False


def _rot_x(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    g = np.eye(4)
    g[1:3, 1:3] = [[c, -s], [s, c]]
    return g


def _rot_z(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    g = np.eye(4)
    g[0:2, 0:2] = [[c, -s], [s, c]]
    return g


def _trans(x: float, y: float, z: float) -> np.ndarray:
    g = np.eye(4)
    g[:3, 3] = (x, y, z)
    return g


def standard_dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)``, shape (4, 4)."""
    return _rot_z(theta) @ _trans(0.0, 0.0, d) @ _trans(a, 0.0, 0.0) @ _rot_x(alpha)


def modified_dh(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """``Rx(alpha) Tx(a) Rz(theta) Tz(d)``, shape (4, 4)."""
    return _rot_x(alpha) @ _trans(a, 0.0, 0.0) @ _rot_z(theta) @ _trans(0.0, 0.0, d)


def dh_to_poe(
    links: Sequence[DHLink], convention: str = "standard", base=None, tool=None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    """Home joint screws, link frames and home pose of a DH chain.

    Parameters
    ----------
    links : sequence of DHLink
        The table, base to tip.
    convention : {"standard", "modified"}
    base : array_like, shape (4, 4), optional
        Pose of DH frame 0 in the base frame. Default identity.
    tool : array_like, shape (4, 4), optional
        Pose of the tool in the last DH frame. Default identity.

    Returns
    -------
    screws : numpy.ndarray, shape (n, 6)
        ``s_i(0)``, ``(omega, v)``, base frame.
    frames : numpy.ndarray, shape (n, 4, 4)
        Pose of DH link frame ``i`` (the frame the link's inertia is given
        in) in the base frame at ``q = 0``.
    home_pose : numpy.ndarray, shape (4, 4)
        ``frames[-1] @ tool``.
    joint_types : tuple of str

    Raises
    ------
    ValueError
        On an unknown convention or an empty table.
    """
    if convention not in CONVENTIONS:
        raise ArgumentError(f"convention must be one of {CONVENTIONS}, got {convention!r}")
    if len(links) == 0:
        raise ArgumentError("a DH table needs at least one link")
    F = np.eye(4) if base is None else se3.check_pose(base, "base").copy()
    screws, frames, kinds = [], [], []
    for link in links:
        if convention == "standard":
            axis_frame = F
            F = F @ standard_dh(link.offset, link.d, link.a, link.alpha)
        else:
            F = F @ modified_dh(link.alpha, link.a, link.offset, link.d)
            axis_frame = F
        z, origin = axis_frame[:3, 2], axis_frame[:3, 3]
        screws.append(se3.translation(z) if link.prismatic else se3.screw(z, origin))
        kinds.append("prismatic" if link.prismatic else "revolute")
        frames.append(F)
    home = F if tool is None else F @ se3.check_pose(tool, "tool")
    return np.array(screws), np.array(frames), home, tuple(kinds)


def inertia_tensor(moments) -> np.ndarray:
    """3x3 rotational inertia from ``(Ixx, Iyy, Izz, Ixy, Iyz, Ixz)``, kg m^2.

    The order is the Robotics Toolbox's ``Link.I`` six-vector.
    """
    m = np.asarray(moments, dtype=float)
    if m.shape != (6,):
        raise ArgumentError(f"inertia moments must be (Ixx, Iyy, Izz, Ixy, Iyz, Ixz), got shape {m.shape}")
    xx, yy, zz, xy, yz, xz = m
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def link_inertia(frame, mass: float, com, inertia, name: str | None = None) -> SpatialInertia:
    """A link's spatial inertia in the base frame at ``q = 0``.

    Parameters
    ----------
    frame : array_like, shape (4, 4)
        Pose of the link frame in the base frame at ``q = 0``.
    mass : float
        kg, positive.
    com : array_like, shape (3,)
        Centre of mass in the link frame, m.
    inertia : array_like, shape (3, 3) or (6,)
        Rotational inertia about the centre of mass in link-frame axes,
        kg m^2; six values are ``(Ixx, Iyy, Izz, Ixy, Iyz, Ixz)``.
    name : str, optional
        The link, for error messages.

    Returns
    -------
    SpatialInertia
    """
    inertia = np.asarray(inertia, dtype=float)
    if inertia.shape == (6,):
        inertia = inertia_tensor(inertia)
    local = SpatialInertia.from_mass_com_inertia(mass, com, inertia, name=name)
    return local.transformed(frame)
