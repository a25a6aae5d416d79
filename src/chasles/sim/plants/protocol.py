"""The plant protocol (:class:`Plant`), which every plant follows and documents once."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..._docstrings import fill
from ...errors import ArgumentError

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = [
    "checked_state",
    "Plant",
]


@runtime_checkable
class Plant(Protocol):
    """The protocol every plant follows.

    A plant's own ``reset``, ``state`` and ``advance`` inherit the
    documentation written here (an override without a docstring shows it).
    """

    robot: SerialRobot

    @fill
    def reset(self, q: ArrayLike, qd: ArrayLike) -> None:
        """Set the joint positions and velocities; the simulated time restarts at zero.

        %(params_plant_state)s

        Raises
        ------
        chasles.errors.ArgumentError
            If a shape is not ``(n,)`` or a value is not finite, or if the
            plant cannot integrate from that state (see the plant's class).
        """
        ...

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)``, copies, shapes ``(n,)``: rad (m) and rad/s (m/s)."""
        ...

    def advance(self, tau: ArrayLike, duration: float) -> None:
        """Simulate ``duration`` s with ``tau`` held constant (zero-order hold).

        Parameters
        ----------
        tau : array_like, shape (n,)
            Joint torques, N m (N for prismatic joints).
        duration : float
            Time to advance by, s, positive.

        Raises
        ------
        chasles.errors.ArgumentError
            On a wrong shape of ``tau``, a ``duration`` that is not positive,
            or one the plant cannot take (see the plant's class).
        RuntimeError
            If the plant's integrator fails or its state diverges
            (:func:`chasles.simulate` ends the run with ``integrator_failed``).
        """
        ...


def checked_state(robot: SerialRobot, q: ArrayLike, qd: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``(q, qd)`` as float arrays of shape ``(n,)``, finite (the check of every plant's ``reset``).

    Parameters
    ----------
    robot : SerialRobot
        The plant's robot (``n`` joints).
    q, qd : array_like, shape (n,)
        Joint positions (rad or m) and velocities (rad/s or m/s).

    Returns
    -------
    q, qd : numpy.ndarray, shape (n,)
    """
    q = robot.check_configuration(q)
    qd = robot.check_configuration(qd, "qd")
    if q.shape != (robot.n,) or qd.shape != (robot.n,):
        raise ArgumentError(f"q and qd must have shape ({robot.n},), got {q.shape} and {qd.shape}")
    return q, qd
