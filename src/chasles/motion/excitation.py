"""Exciting references: motions that keep the tool's dynamics changing, for identification.

A constant-twist helix holds the direction of gravity in the tool frame, the angular velocity and the
acceleration almost constant, so an estimator driven along it sees too little to tell a payload's mass
from its centre of mass. :class:`RockingPath` rocks the tool about two screws at two incommensurate
frequencies instead.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import caps, se3
from .._compiled import api as fast
from ..errors import ArgumentError
from .paths import _check_time, _Path

__all__ = ["RockingPath"]


class RockingPath(_Path):
    """A persistently exciting reference for identification: ``exp(x1 s1) exp(x2 s2) g0``.

    ``x_i(t) = amplitude_i sin(2 pi frequency_i t)``: the tool rocks about two
    screws (e.g. two horizontal axes through the tool point) at two
    incommensurate frequencies, so that the direction of gravity in the tool
    frame, the angular velocity and the acceleration all keep changing, which
    a constant-twist helix does not do. Same interface as
    :class:`chasles.paths.ScrewPath` (``pose``, ``twist``, ``twist_rate``,
    ``poses``).

    Parameters
    ----------
    start_pose : array_like, shape (4, 4)
        ``g0``, the pose at ``t = 0``.
    screw1, screw2 : array_like, shape (6,)
        ``s1``, ``s2``, spatial screws ``(omega, v)`` at ``g0``.
    amplitude : (float, float)
        rad (m for a translation screw).
    frequency : (float, float)
        Hz.
    """

    def __init__(
        self,
        start_pose: ArrayLike,
        screw1: ArrayLike,
        screw2: ArrayLike,
        amplitude: Any = (0.5, 0.5),
        frequency: Any = (0.3, 0.47),
    ) -> None:
        self.start_pose = se3.check_pose(start_pose, "start_pose").copy()
        self.screws = np.stack([se3.check_screw(screw1, "screw1"), se3.check_screw(screw2, "screw2")])
        if self.screws.shape != (2, 6):
            raise ArgumentError(f"screw1 and screw2 must have shape (6,), got {self.screws.shape}")
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.omega = 2.0 * np.pi * np.asarray(frequency, dtype=float)
        if self.amplitude.shape != (2,) or self.omega.shape != (2,) or not np.all(np.isfinite(self.amplitude)):
            raise ArgumentError(
                f"amplitude and frequency must be two finite numbers each, got {amplitude!r}, {frequency!r}"
            )
        if np.any(self.omega <= 0) or not np.all(np.isfinite(self.omega)):
            raise ArgumentError(f"frequency must be two positive numbers (Hz), got {frequency!r}")
        # Bounded as a program's turn and a path's rate (caps): beyond, a w^2 in twist_rate overflows.
        se3.check_finite(amplitude, "amplitude", bound=caps.PATH_MAX_ANGLE)
        se3.check_finite(frequency, "frequency", bound=caps.PATH_MAX_RATE)

    def _x(self, t):
        a, w = self.amplitude, self.omega
        sn, co = np.sin(w * t), np.cos(w * t)
        return a * sn, a * w * co, -a * w * w * sn

    def pose(self, t: float) -> np.ndarray:
        x, _, _ = self._x(_check_time(t))
        return fast.exp(x[0] * self.screws[0]) @ fast.exp(x[1] * self.screws[1]) @ self.start_pose

    def poses(self, times: ArrayLike) -> np.ndarray:
        return np.array([self.pose(t) for t in np.asarray(times, dtype=float)])

    def twist(self, t: float) -> np.ndarray:
        x, xd, _ = self._x(_check_time(t))
        return xd[0] * self.screws[0] + xd[1] * (se3._Ad(fast.exp(x[0] * self.screws[0])) @ self.screws[1])

    def twist_rate(self, t: float) -> np.ndarray:
        x, xd, xdd = self._x(_check_time(t))
        s1, s2 = self.screws
        moved = se3._Ad(fast.exp(x[0] * s1)) @ s2  # d/dt moved = xd1 [s1, moved]
        return xdd[0] * s1 + xdd[1] * moved + xd[1] * xd[0] * se3.bracket(s1, moved)
