"""The robot model: an immutable :class:`SerialRobot` and what describes it.

- :mod:`.robot`: :class:`SerialRobot` (joint screws, home pose, inertias, limits,
  friction) and its kinematics;
- :mod:`.inertia`: :class:`SpatialInertia` and the 10 inertial parameters;
- :mod:`.urdf`: URDF in and out; :mod:`.meshes`: the links' meshes;
- :mod:`.library`: the built-in robots (``chasles.models``).
"""

from __future__ import annotations

from .inertia import SpatialInertia
from .robot import SerialRobot

__all__ = ["SerialRobot", "SpatialInertia"]
