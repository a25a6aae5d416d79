"""The null space of a task: what the joints a task leaves free do.

When the controlled rows ``J_t`` (k x n) leave ``n - k > 0`` joint
directions free, the commanded joint acceleration is
``qdd* = J# (r - Jdot-terms) + N qdd0`` with ``N = I - J# J_t``; ``qdd0`` is
the secondary task. :class:`Posture` is the default one.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._docstrings import fill
from ..errors import ArgumentError
from . import gains
from ._checks import check_gain

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = ["Posture", "check_null_space"]


class Posture:
    """The default null-space task: a damped spring toward a rest posture, plus an optional joint-limit push.

    ``qdd0 = kp (q_rest - q) - kd qd + push(q)``, with ``push_i`` zero inside
    the middle of joint ``i``'s range and rising linearly,
    ``limit_gain * depth``, over the outer ``limit_margin`` fraction of it
    toward either limit (joints without finite limits get none).

    The self-motion it produces is ``N qdd0``: the projection removes every
    component that would move the tool, so the posture spring acts only in
    the ``n - k`` free directions. With the defaults (``kp = 25 1/s^2``,
    ``kd = 10 1/s``: a critically damped 5 rad/s = 0.8 Hz mode), the
    self-motion settles without overshoot in about 1 s and does not drift
    (``kd > 0`` damps it, ``kp > 0`` pins it), while staying slow beside
    task gains of 10-20 rad/s.

    Parameters
    ----------
    q_rest : array_like, shape (n,), optional
        The posture held, rad or m. ``None``: the configuration at the first
        ``torque`` call after each ``reset`` (the start of a run).
    kp : float
        Stiffness, 1/s^2, non-negative (default
        :data:`chasles.control.gains.POSTURE_KP`).
    kd : float
        Damping, 1/s, non-negative (default
        :data:`chasles.control.gains.POSTURE_KD`).
    limit_gain : float
        Joint-limit push, 1/s^2 (0: none).
    limit_margin : float
        Fraction of each joint's range, at either end, in which the push
        acts; in (0, 0.5].
    """

    def __init__(
        self,
        q_rest: ArrayLike | None = None,
        kp: float = gains.POSTURE_KP,
        kd: float = gains.POSTURE_KD,
        limit_gain: float = 0.0,
        limit_margin: float = 0.1,
    ) -> None:
        self.q_rest0 = None if q_rest is None else np.array(q_rest, dtype=float)
        if self.q_rest0 is not None and not np.all(np.isfinite(self.q_rest0)):
            raise ArgumentError(f"q_rest must be finite, got {self.q_rest0.tolist()}")
        self.kp, self.kd = check_gain(kp, "posture kp"), check_gain(kd, "posture kd")
        self.limit_gain = check_gain(limit_gain, "posture limit_gain")
        margin = se3.as_real(limit_margin, "limit_margin")
        if not 0.0 < margin <= 0.5:
            raise ArgumentError(f"limit_margin must be a fraction in (0, 0.5], got {limit_margin!r}")
        self.limit_margin = margin
        self.q_rest = None if self.q_rest0 is None else self.q_rest0.copy()
        self._lo: np.ndarray | None = None
        self._hi: np.ndarray | None = None
        self._span: np.ndarray | None = None

    @fill
    def bind(self, robot: SerialRobot) -> Posture:
        """Check against the robot and keep its joint limits.

        %(params_controller_model)s

        Returns
        -------
        Posture
            ``self``.
        """
        if self.q_rest0 is not None and self.q_rest0.shape != (robot.n,):
            raise ArgumentError(f"q_rest must have shape ({robot.n},), got {self.q_rest0.shape}")
        finite = np.isfinite(robot.lower) & np.isfinite(robot.upper)
        span = np.where(finite, robot.upper - robot.lower, 0.0)
        self._lo = np.where(finite, robot.lower + self.limit_margin * span, -np.inf)
        self._hi = np.where(finite, robot.upper - self.limit_margin * span, np.inf)
        return self

    def reset(self) -> None:
        """Forget a rest posture taken from a measured ``q``."""
        self.q_rest = None if self.q_rest0 is None else self.q_rest0.copy()

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The null-space acceleration ``qdd0``, shape (n,), rad/s^2.

        Parameters
        ----------
        t : float
            Time, s (unused).
        q, qd : numpy.ndarray, shape (n,)
            Measured joint coordinates and rates.

        Returns
        -------
        numpy.ndarray, shape (n,)
            ``kp (q_rest - q) - kd qd + push(q)``.
        """
        if self.q_rest is None:
            self.q_rest = np.array(q, dtype=float)
        qdd0 = self.kp * (self.q_rest - q) - self.kd * qd
        if self.limit_gain:
            qdd0 = qdd0 + self.limit_gain * (np.maximum(self._lo - q, 0.0) - np.maximum(q - self._hi, 0.0))
        return qdd0


def check_null_space(null_space: str | Posture | Callable[..., Any] | None, robot: SerialRobot) -> Callable | None:
    """The null-space task as a callable ``qdd0(t, q, qd)``, or ``None`` for zero.

    Parameters
    ----------
    null_space : "posture", "none", None, Posture or callable
        ``"posture"``: a default :class:`Posture`; ``"none"`` or ``None``:
        ``qdd0 = 0``; a callable ``qdd0(t, q, qd) -> (n,)``, rad/s^2.
    robot : SerialRobot
        The controller's model.

    Returns
    -------
    callable or None
        The task.
    """
    if null_space is None or (isinstance(null_space, str) and null_space == "none"):
        return None
    if isinstance(null_space, str):
        if null_space != "posture":
            raise ArgumentError(
                f"null_space must be 'posture', 'none' or a callable qdd0(t, q, qd), got {null_space!r}"
            )
        return Posture().bind(robot)
    if isinstance(null_space, Posture):
        return null_space.bind(robot)
    if callable(null_space):
        return null_space
    raise ArgumentError(f"null_space must be 'posture', 'none' or a callable qdd0(t, q, qd), got {null_space!r}")
