"""The geodesic laws of Selig & Ovseevitch, derived from their closed loops.

Each law commands a rate of change of the tool's spatial twist ``V = J qd``;
:class:`~chasles.control.base.TwistLaw` turns it into torque through the
model's inverse dynamics, so with a perfect model the closed loop is exactly:

======================================  =============================================
law                                     closed loop
======================================  =============================================
:class:`GeodesicController`             ``dV/dt = 0``
:class:`StabilizedGeodesicController`   ``dV/dt = gain (twist - V)``
:class:`AcceleratingGeodesicController` ``dV/dt = a twist + gain (a t twist - V)``
======================================  =============================================

Notes
-----
The paper's printed torques have misprints; these laws follow the closed-loop
equations instead. In the accelerating law the paper prints
``A S(gamma (1 - lambda t) s_d - lambda V)``; the closed loop it states,
``dV/dt = gamma s_d + lambda (gamma t s_d - V)``, needs ``(1 + lambda t)``. In
the law with friction it prints ``A_il`` for ``A^i_l``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from ..errors import ArgumentError
from ._checks import check_gain
from .base import TwistLaw

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = ["AcceleratingGeodesicController", "GeodesicController", "StabilizedGeodesicController"]

_ZERO = np.zeros(6)  # writable: the compiled kernels take only writable arrays (they never write it)


def _affine_law(law, r0, r1, gain, b0=_ZERO, b1=_ZERO):
    """Pack ``dV*/dt = r0 + t r1 - gain V + [b0 + t b1, V]`` for the compiled step; nothing changes per call."""
    from .._compiled import law_kernels as lk

    law[lk.KIND] = lk.AFFINE
    law[lk.R0 : lk.R0 + 6] = r0
    law[lk.R1 : lk.R1 + 6] = r1
    law[lk.GAIN] = gain
    law[lk.B0 : lk.B0 + 6] = b0
    law[lk.B1 : lk.B1 + 6] = b1


def _check_twist(twist) -> np.ndarray:
    s = se3.check_screw(twist, "twist")
    if s.shape != (6,):
        raise ArgumentError(f"twist must have shape (6,), got {s.shape}")
    return s.astype(float).copy()


class GeodesicController(TwistLaw):
    """Closed loop ``dV/dt = 0``: the tool keeps its initial spatial twist.

    The paper's first law: ``A (qdd + Gamma[qd, qd]) = 0``, the geodesic
    equations. The tool moves along ``exp(t V(0)) g(0)``, a line, circle or
    helix fixed by the initial conditions. It is only marginally stable (the
    paper's section 3): deviations along the screws that commute with
    ``V`` drift. On a redundant arm the claim is about the tool: with
    ``null_space="none"`` the tool still moves on ``exp(t V(0)) g(0)``, and a
    posture task changes only the self-motion.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, any number of joints, with inertias.
    **options
        ``gravity``, ``friction``, ``method``, ``singularity``, ``threshold``,
        ``damping``, ``task``, ``inverse``, ``null_space``, ``q_rest`` of
        :class:`~chasles.control.base.TwistLaw` (arms that are not six-joint).

    Examples
    --------
    >>> import numpy as np
    >>> from chasles import models, dynamics
    >>> from chasles.control import GeodesicController
    >>> robot = models.puma560()
    >>> ctrl = GeodesicController(robot)
    >>> q, qd = robot.configurations["qn"], np.full(6, 0.1)
    >>> qdd = dynamics.forward_dynamics(robot, q, qd, ctrl.torque(0.0, q, qd))
    >>> dV = robot.jacobian(q) @ qdd + robot.jacobian_rate(q, qd) @ qd
    >>> bool(np.abs(dV).max() < 1e-9)
    True
    """

    def twist_rate(self, t: float, g: np.ndarray | None, V: np.ndarray) -> np.ndarray:
        return np.zeros(6)

    def affine_twist_rate(self, t: float) -> Any:
        return _ZERO, 0.0

    def compiled_law(self, law: np.ndarray) -> Callable[..., Any] | None:
        return _affine_law(law, _ZERO, _ZERO, 0.0)


class StabilizedGeodesicController(TwistLaw):
    """Closed loop ``dV/dt = gain (twist - V)``: the twist error decays as ``exp(-gain t)``.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, any number of joints, with inertias.
    twist : array_like, shape (6,)
        Commanded spatial twist ``s_d``, ``(omega, v)``, rad/s and m/s.
    gain : float
        ``lambda``, 1/s, positive.
    **options
        ``gravity``, ``friction``, ``method``, ``singularity``, ``threshold``,
        ``damping``, ``task``, ``inverse``, ``null_space``, ``q_rest`` of
        :class:`~chasles.control.base.TwistLaw` (arms that are not six-joint).

    Notes
    -----
    Only the twist is fed back: after a disturbance the tool settles on a
    screw motion parallel to the commanded one, not on it. Use
    :class:`~chasles.control.ScrewTrackingController` to track the pose too.

    With a reduced ``task`` (arms of fewer than six joints, ``"position"``,
    ...) the law controls rows of the tool-frame twist ``V_b = Ad(g^-1) V``,
    and the commanded twist seen from the tool, ``Ad(g^-1) s_d``, turns as
    the free directions move the tool. The law then commands
    ``dV/dt = gain (s_d - V) + [s_d, V]``, so that the controlled rows of the
    tool-frame error ``Ad(g^-1) (V - s_d)`` decay exactly as
    ``exp(-gain t)`` (``d/dt Ad(g^-1) x = Ad(g^-1) (dx/dt - [V, x])``). The
    bracket vanishes on the full task's closed loop ``V = s_d``; the full
    task keeps ``dV/dt = gain (s_d - V)``. Without it, a free rotation of
    1 rad/s lags the tool point by ``|omega| |v| / gain``.
    """

    def __init__(self, model: SerialRobot, twist: ArrayLike, gain: float, **options: Any) -> None:
        super().__init__(model, **options)
        self.twist = _check_twist(twist)
        self.gain = check_gain(gain, "gain", allow_zero=False)

    def twist_rate(self, t: float, g: np.ndarray | None, V: np.ndarray) -> np.ndarray:
        dV = self.gain * (self.twist - V)
        if not self._full:  # the commanded twist as the tool sees it turns at [s_d, V] (see Notes)
            dV = dV + se3.bracket(self.twist, V)
        return dV

    def affine_twist_rate(self, t: float) -> Any:
        return (self.gain * self.twist, self.gain) if self._full else None

    def compiled_law(self, law: np.ndarray) -> Callable[..., Any] | None:
        bracket = _ZERO if self._full else self.twist
        return _affine_law(law, self.gain * self.twist, _ZERO, self.gain, bracket)


class AcceleratingGeodesicController(TwistLaw):
    """Closed loop ``dV/dt = a twist + gain (a t twist - V)``: from rest, ``V = a t twist``.

    The tool speeds up uniformly along the screw:
    ``g(t) = exp(a t^2 / 2 twist) g(0)``; deviations from ``V = a t twist``
    decay as ``exp(-gain t)``. A reduced ``task`` adds ``[a t s_d, V]``, as
    in :class:`StabilizedGeodesicController`: the controlled rows of
    ``Ad(g^-1) (V - a t s_d)`` decay as ``exp(-gain t)``.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, any number of joints, with inertias.
    twist : array_like, shape (6,)
        The screw ``s_d``, spatial.
    acceleration : float
        ``gamma``, 1/s^2: ``V`` grows by ``gamma s_d`` per second.
    gain : float
        ``lambda``, 1/s, positive.
    **options
        ``gravity``, ``friction``, ``method``, ``singularity``, ``threshold``,
        ``damping``, ``task``, ``inverse``, ``null_space``, ``q_rest`` of
        :class:`~chasles.control.base.TwistLaw` (arms that are not six-joint).
    """

    def __init__(self, model: SerialRobot, twist: ArrayLike, acceleration: float, gain: float, **options: Any) -> None:
        super().__init__(model, **options)
        self.twist = _check_twist(twist)
        a = se3.as_real(acceleration, "acceleration")
        if not np.isfinite(a):
            raise ArgumentError(f"acceleration must be finite, got {acceleration!r}")
        self.acceleration = a
        self.gain = check_gain(gain, "gain", allow_zero=False)

    def twist_rate(self, t: float, g: np.ndarray | None, V: np.ndarray) -> np.ndarray:
        a, lam = self.acceleration, self.gain
        dV = a * self.twist + lam * (a * t * self.twist - V)
        if not self._full:  # as in the stabilised law, for the target a t s_d
            dV = dV + se3.bracket(a * t * self.twist, V)
        return dV

    def affine_twist_rate(self, t: float) -> Any:
        a, lam = self.acceleration, self.gain
        return ((a * (1.0 + lam * t)) * self.twist, lam) if self._full else None

    def compiled_law(self, law: np.ndarray) -> Callable[..., Any] | None:
        a, lam = self.acceleration, self.gain
        bracket = _ZERO if self._full else a * self.twist
        return _affine_law(law, a * self.twist, (a * lam) * self.twist, lam, _ZERO, bracket)
