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
A plant that also offers ``acceleration(q, qd, tau)`` can be simulated under
continuous control (``chasles.simulate(..., control_period=None)``).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .rigid_body import RigidBodyPlant

__all__ = ["MujocoPlant", "Plant", "RigidBodyPlant"]


@runtime_checkable
class Plant(Protocol):
    """The protocol every plant follows."""

    robot: object

    def reset(self, q, qd) -> None:
        """Set the joint positions and velocities; the simulated time restarts at zero.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions, rad or m.
        qd : array_like, shape (n,)
            Joint velocities, rad/s or m/s.
        """
        ...

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)``, copies, shapes ``(n,)``: rad (m) and rad/s (m/s)."""
        ...

    def advance(self, tau, duration: float) -> None:
        """Simulate ``duration`` s with ``tau`` held constant (zero-order hold).

        Parameters
        ----------
        tau : array_like, shape (n,)
            Joint torques, N m (N for prismatic joints).
        duration : float
            Time to advance by, s, positive.
        """
        ...


def __getattr__(name):
    if name == "MujocoPlant":
        from .mujoco import MujocoPlant

        return MujocoPlant
    raise AttributeError(f"module 'chasles.plants' has no attribute {name!r}")
