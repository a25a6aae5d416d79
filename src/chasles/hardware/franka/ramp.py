"""A path re-timed to start from rest: :func:`ramp_in`.

A constant-twist path (a helix) started at speed from rest asks for a torque
step that the arm's torque-rate limit refuses; re-timed, the same geometric
motion starts with zero desired velocity and acceleration.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import ArgumentError, ArgumentTypeError

__all__ = ["ramp_in"]


@dataclass(frozen=True, eq=False)
class _RampedPath:
    """``path`` re-timed so that it starts at rest: ``g_d(t) = path.pose(s(t))``."""

    path: Any
    ramp: float

    def _timing(self, t):
        # s' rises from 0 to 1 over the ramp by a quintic smooth step, so the
        # desired acceleration (and the torque) starts at zero and is C^1.
        T = self.ramp
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        if t >= T:
            return t - 0.5 * T, 1.0, 0.0
        x = t / T
        speed = 10 * x**3 - 15 * x**4 + 6 * x**5
        dspeed = (30 * x**2 - 60 * x**3 + 30 * x**4) / T
        s = T * (2.5 * x**4 - 3 * x**5 + x**6)
        return s, speed, dspeed

    @property
    def duration(self) -> float:
        return float(getattr(self.path, "duration", np.inf)) + 0.5 * self.ramp

    @property
    def is_constant_twist(self) -> bool:
        return False

    def __getattr__(self, name):
        # screw, start_pose, kind, pitch, params: the geometric motion is the
        # original's (metrics read them)
        if name in ("path", "ramp"):
            raise AttributeError(name)
        return getattr(self.path, name)

    def progress(self, t):
        s, ds, dds = self._timing(float(t))
        sig, dsig, ddsig = self.path.progress(s)
        return sig, dsig * ds, ddsig * ds * ds + dsig * dds

    def pose(self, t):
        return self.path.pose(self._timing(float(t))[0])

    def poses(self, times):
        return np.array([self.pose(t) for t in np.atleast_1d(times)])

    def twist(self, t):
        s, ds, _ = self._timing(float(t))
        return ds * self.path.twist(s)

    def twist_rate(self, t):
        s, ds, dds = self._timing(float(t))
        # d/dt (s' V(s)) = s'' V(s) + s'^2 dV/ds(s)
        return dds * self.path.twist(s) + ds * ds * self.path.twist_rate(s)


def ramp_in(path: Any, ramp: float) -> Any:
    """``path`` re-timed to start at rest and reach its own speed after ``ramp`` seconds.

    ``g_d(t) = path.pose(s(t))`` with ``s'(t)`` rising from 0 to 1 by a
    quintic smooth step over ``[0, ramp]`` and ``s(t) = t - ramp / 2`` after
    it: the same geometric motion, the desired acceleration continuous from
    rest. A helix started at speed from rest asks for a torque step the arm's
    torque-rate limit (1000 N m/s) refuses.

    Parameters
    ----------
    path : object
        ``pose(t)``, ``twist(t)``, ``twist_rate(t)`` (a
        :class:`~chasles.paths.ScrewPath`).
    ramp : float
        Duration of the ramp, s, positive.

    Returns
    -------
    object
        A path with ``pose``, ``twist``, ``twist_rate``, ``duration`` (the
        original's plus ``ramp / 2``) and ``start_pose``.

    Raises
    ------
    ArgumentError
        If ``ramp`` is not a positive duration.
    ArgumentTypeError
        If ``path`` lacks ``pose``, ``twist`` or ``twist_rate``.
    """
    ramp = float(ramp)
    if not np.isfinite(ramp) or ramp <= 0:
        raise ArgumentError(f"ramp must be a positive duration in s, got {ramp!r}")
    for attr in ("pose", "twist", "twist_rate"):
        if not callable(getattr(path, attr, None)):
            raise ArgumentTypeError(f"path must have pose(t), twist(t) and twist_rate(t); {path!r} has no {attr}")
    return _RampedPath(path, ramp)
