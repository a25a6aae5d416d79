"""Plants: the simulated robot that a controller drives.

A plant is anything with this protocol (see :class:`Plant`):

- ``robot``: the :class:`~chasles.SerialRobot` it simulates (the *true* robot,
  which may differ from a controller's model);
- ``reset(q, qd)``: set the state;
- ``state()``: ``(q, qd)`` copies, shapes ``(n,)``;
- ``advance(tau, duration)``: integrate with the joint torques ``tau`` held
  constant (zero-order hold) for ``duration`` seconds.

:class:`RigidBodyPlant` integrates chasles' own dynamics;
:class:`MujocoPlant` (needs the ``mujoco`` extra) is an independent engine.
:class:`BoltScene` and :class:`PlaneScene` are what a :class:`MujocoPlant`'s
tool touches (``MujocoPlant(robot, scene=...)``, :mod:`chasles.plants.scenes`).
A plant that also offers ``acceleration(q, qd, tau)`` can be simulated under
continuous control (``chasles.simulate(..., control_period=None)``).
"""

from __future__ import annotations

from .protocol import Plant
from .rigid_body import RigidBodyPlant
from .scenes import BoltScene, PlaneScene

__all__ = ["BoltScene", "MujocoPlant", "PlaneScene", "Plant", "RigidBodyPlant"]


def __getattr__(name):
    if name == "MujocoPlant":
        from .mujoco import MujocoPlant

        return MujocoPlant
    raise AttributeError(f"module 'chasles.plants' has no attribute {name!r}")
