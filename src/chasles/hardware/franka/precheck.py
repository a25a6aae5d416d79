"""Before anything moves: can the arm follow the run at all, within the drive's margins?

:func:`precheck_drive` refuses, with a :class:`~chasles.errors.PrecheckError`
naming the time, the joint and the limit (nothing is sent to the arm):

- the law's path, from the configuration at which the law starts, through
  the precheck of ``chasles run`` (:func:`chasles.scenario.precheck.precheck`:
  reach, joint position and velocity limits, the smallest singular value of
  ``J``), with the drive's margins: the position limits less
  ``SafetyLimits.position_margin``, the velocity limits times
  ``SafetyLimits.velocity_fraction``, ``SafetyLimits.sigma_min``;
- the start-up move: the hard joint limits (the arm may start inside a
  margin) and the velocity limits times ``velocity_fraction``;
- the workspace box: the path's tool positions and the start-up move's;
- the tool speed: the path's tool origin no faster than ``SafetyLimits.tool_speed``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..._compiled import api as fast
from ...errors import PrecheckError
from ...model.robot import SerialRobot
from ...scenario.precheck import precheck
from .limits import CYCLE, SafetyLimits
from .startup import JointMove

__all__ = ["precheck_drive"]

#: Samples of the start-up move.
_MOVE_SAMPLES = 200


def precheck_drive(
    model: SerialRobot,
    path: Any,
    q_start: np.ndarray,
    duration: float,
    limits: SafetyLimits,
    move: JointMove | None,
    box: np.ndarray,
) -> None:
    """Refuse a run the arm cannot do within ``limits``, before it moves.

    Parameters
    ----------
    model : SerialRobot
        The controller's model (its limits).
    path : object or None
        The law's path (``pose(t)``, ``twist(t)``); ``None``: only the move is checked.
    q_start : numpy.ndarray, shape (n,)
        Where the law starts, rad.
    duration : float
        s, of the law.
    limits : SafetyLimits
        The drive's margins.
    move : JointMove or None
        The start-up move.
    box : numpy.ndarray, shape (2, 3)
        The workspace box, m.

    Raises
    ------
    PrecheckError
        Naming the part (path or start-up move), the time, the joint or the
        tool position, and the limit.
    """
    if path is not None:
        _check_path(model, path, q_start, duration, limits)
        times = np.linspace(0.0, duration, max(2, int(duration / 0.01) + 1))
        _in_box(box, times, lambda t: path.pose(t)[:3, 3], "the path")
        if callable(getattr(path, "twist", None)):
            _tool_speed(path, times, limits.tool_speed)
    if move is not None:
        _check_move(model, move, limits)
        times = np.linspace(0.0, move.duration, _MOVE_SAMPLES)
        _in_box(box, times, lambda t: fast.fk(model, np.ascontiguousarray(move.reference(t)[0]))[:3, 3], "the move")


def _check_path(model: SerialRobot, path, q_start, duration: float, limits: SafetyLimits) -> None:
    """``chasles run``'s precheck of ``path`` from ``q_start``, on the limits less the drive's margins."""
    m = limits.position_margin
    narrowed = model.replace(
        lower=model.lower + m,
        upper=model.upper - m,
        velocity_limits=limits.velocity_fraction * model.velocity_limits,
    )
    try:
        precheck(narrowed, path, q_start, duration, CYCLE, sigma_threshold=limits.sigma_min)
    except PrecheckError as exc:
        raise PrecheckError(
            f"drive refused before moving: the {getattr(path, 'kind', '')} path from the start: {exc} "
            f"(the drive's margins: joint limits less {m:g} rad, {limits.velocity_fraction:g} of the velocity "
            "limits)"
        ) from None


def _check_move(model: SerialRobot, move: JointMove, limits: SafetyLimits) -> None:
    """The start-up move inside the hard joint limits and the velocity limits times ``velocity_fraction``."""
    vmax = limits.velocity_fraction * model.velocity_limits
    for t in np.linspace(0.0, move.duration, _MOVE_SAMPLES):
        q, qd, _ = move.reference(float(t))
        for what, bad, value, bound in (
            ("position", (q < model.lower) | (q > model.upper), q, (model.lower, model.upper)),
            ("velocity", np.abs(qd) > vmax, qd, (-vmax, vmax)),
        ):
            out = np.flatnonzero(bad)
            if out.size:
                j = int(out[0])
                raise PrecheckError(
                    f"drive refused before moving: the start-up move at t = {t:.3f} s has joint {j + 1} "
                    f"{what} {value[j]:.4g}, outside [{bound[0][j]:.4g}, {bound[1][j]:.4g}]"
                )


def _tool_speed(path, times, limit: float) -> None:
    """The path's tool origin no faster than ``limit`` (m/s) at ``times``; a refusal naming the first."""
    for t in times:
        V, p = path.twist(float(t)), path.pose(float(t))[:3, 3]
        speed = float(np.linalg.norm(V[3:] + np.cross(V[:3], p)))
        if speed > limit:
            raise PrecheckError(
                f"drive refused before moving: the path moves the tool at {speed:.4g} m/s at t = {t:.3f} s, "
                f"beyond the tool speed limit {limit:g} m/s (tool_speed)"
            )


def _in_box(box, times, position, what: str) -> None:
    """Every ``position(t)`` inside ``box``; a refusal naming the first outside."""
    for t in times:
        p = position(float(t))
        if np.any(p < box[0]) or np.any(p > box[1]):
            raise PrecheckError(
                f"drive refused before moving: {what} takes the tool to {np.round(p, 4).tolist()} m at "
                f"t = {t:.3f} s, outside the workspace box {np.round(box[0], 4).tolist()} - "
                f"{np.round(box[1], 4).tolist()}"
            )
