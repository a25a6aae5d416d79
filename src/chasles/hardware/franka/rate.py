"""The torque-rate limit of the command, and the clean stop that ramps it to zero.

A Franka arm refuses a commanded torque that changes faster than its limit
(1000 N m/s). The command is limited to :data:`~.limits.RATE_MARGIN` of it:
the arm judges its own cycle, and a command at the limit itself is a
violation. The same limit ramps the torque in at the start and out at the end
(:meth:`RateLimiter.ramp_to_zero`, whose last command carries
``motion_finished``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .limits import CYCLE, RATE_MARGIN

__all__ = ["RateLimiter"]


class RateLimiter:
    """Limits each step of the command to ``RATE_MARGIN * torque_rate * CYCLE``.

    Parameters
    ----------
    torque_rate : float
        The arm's limit, N m/s.
    n : int
        The number of joints.

    Attributes
    ----------
    step : float
        Largest change of the command per cycle, N m.
    sent : numpy.ndarray, shape (n,)
        The last command written to the arm (zero before the first), N m.
    """

    def __init__(self, torque_rate: float, n: int) -> None:
        self.step = RATE_MARGIN * torque_rate * CYCLE
        self.sent = np.zeros(n)

    def limit(self, wanted: np.ndarray) -> tuple[np.ndarray, float]:
        """The command nearest ``wanted`` one step from the last, and how far it lags ``wanted``.

        Parameters
        ----------
        wanted : numpy.ndarray, shape (n,)
            N m.

        Returns
        -------
        sent : numpy.ndarray, shape (n,)
            N m.
        lag : float
            ``max |wanted - sent|``, N m.
        """
        sent = self.sent + np.clip(wanted - self.sent, -self.step, self.step)
        return sent, float(np.max(np.abs(wanted - sent)))

    def written(self, sent: np.ndarray) -> None:
        """Record that ``sent`` was written to the arm.

        Parameters
        ----------
        sent : numpy.ndarray, shape (n,)
            N m.
        """
        self.sent = sent

    def ramp_to_zero(self, arm: Any) -> None:
        """Ramp the command from the last one written to zero, then end the motion with a zero command.

        Parameters
        ----------
        arm : object
            The connection (:mod:`.arm`): ``read_once``, ``command``, ``write``.
        """
        sent = np.array(self.sent, dtype=float)
        for _ in range(int(np.ceil(np.max(np.abs(sent), initial=0.0) / self.step))):
            arm.read_once()
            sent = sent - np.clip(sent, -self.step, self.step)
            arm.write(arm.command(sent))
        arm.read_once()
        arm.write(arm.command(np.zeros_like(sent)), finished=True)
