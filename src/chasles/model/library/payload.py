"""A rigid payload held by the tool, added to the last link."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ... import caps
from ...errors import ArgumentError
from ..inertia import SpatialInertia
from ..robot import SerialRobot

__all__ = ["with_payload"]


def with_payload(
    robot: SerialRobot, mass: Any, com: ArrayLike | None = None, inertia: ArrayLike | None = None
) -> SerialRobot:
    """The robot carrying a rigid payload fixed to its tool.

    Parameters
    ----------
    robot : SerialRobot
        With link inertias.
    mass : float or payload
        Payload mass, kg, finite and >= 0 (0 returns an equal robot); or an
        object with ``mass``, ``com`` and ``inertia`` attributes, such as
        ``chasles.identify.load("payload.json")``, with ``com`` and
        ``inertia`` not given.
    com : array_like, shape (3,)
        Payload centre of mass in the TOOL frame, m (required with a mass).
    inertia : array_like, shape (3, 3), optional
        Rotational inertia about the payload's centre of mass, in tool-frame
        axes, kg m^2. Default zero (a point mass).

    Returns
    -------
    SerialRobot
        A copy whose last link also carries the payload, named
        ``"<name> + <mass> kg payload"``; kinematics, friction and limits
        unchanged.

    Raises
    ------
    ValueError
        If the robot has no inertias, the mass is negative or not finite, the
        centre of mass is not three finite numbers, or the inertia is not a
        symmetric positive semi-definite 3x3 matrix obeying the triangle
        inequality.

    Examples
    --------
    >>> from chasles.models import puma560, with_payload
    >>> loaded = with_payload(puma560(), 2.0, [0.0, 0.0, 0.1])
    >>> loaded.name
    'Puma 560 + 2 kg payload'
    """
    if hasattr(mass, "mass") and hasattr(mass, "com"):
        if com is not None or inertia is not None:
            raise ArgumentError("with a payload object, com and inertia come from it: give neither")
        mass, com, inertia = mass.mass, mass.com, getattr(mass, "inertia", None)
    if com is None:
        raise ArgumentError("with_payload needs com (m, tool frame) with a mass, or a payload object")
    if not robot.has_dynamics:
        raise ArgumentError(f"{robot.name!r} has no link inertias to add a payload to; build it with inertias=")
    try:
        m = float(mass)
    except (TypeError, ValueError):
        raise ArgumentError(f"payload mass must be a number in kg, got {mass!r}") from None
    if not 0 <= m <= caps.ARRAY_MAX_MAGNITUDE:  # a finite 1e308 kg overflowed the inertia's m c^2 to inf
        raise ArgumentError(
            f"payload mass must be finite and >= 0 kg, at most {caps.ARRAY_MAX_MAGNITUDE:g}, got {mass!r}"
        )
    try:
        c = np.asarray(com, dtype=float)
    except (TypeError, ValueError):
        c = np.full(1, np.nan)  # refused below, naming com
    if c.shape != (3,) or not np.all(np.abs(c) <= caps.ARRAY_MAX_MAGNITUDE):
        raise ArgumentError(f"payload com must be 3 finite numbers (m, tool frame), got {np.asarray(com).tolist()!r}")
    if m == 0.0:
        if inertia is not None and np.any(np.asarray(inertia, dtype=float) != 0):
            raise ArgumentError("a payload of mass 0 cannot have a non-zero rotational inertia")
        return robot.replace()
    body = SpatialInertia.from_mass_com_inertia(m, c, inertia, name="payload")
    in_base = body.transformed(robot.home_pose).matrix  # tool frame -> base frame at q = 0
    inertias = np.array(robot.inertias)
    inertias[-1] = inertias[-1] + in_base
    return robot.replace(inertias=inertias, name=f"{robot.name} + {m:g} kg payload")
