"""The compiled momentum observer's entry points: the robot packed, the kernels imported on first use (private).

:class:`chasles.estimate.MomentumObserver` (``compiled=True``, its default) calls :func:`observer_step` on
every update; :func:`coriolis_transpose_rate` is the compiled twin of
:func:`chasles.estimate.coriolis_transpose_rate` (the reference, in Python). numba and the kernels of
:mod:`chasles._compiled.observer_kernels` are imported by the first call, not by ``import chasles``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ArgumentError, NonfiniteResultError
from .api import _array, _packed, _require_dynamics

#: chasles._compiled.observer_kernels, imported (with numba) on first use.
_kernels: Any = None


def _k():
    global _kernels
    if _kernels is None:
        from . import observer_kernels

        _kernels = observer_kernels
    return _kernels


def packed_links(robot) -> np.ndarray:
    """The robot's packed links, shape ``(n, LINK_WIDTH)`` (cached on the robot); raises without inertias."""
    p = _packed(robot)
    _require_dynamics(p)
    return p.links


def coriolis_transpose_rate(robot, q, qd) -> np.ndarray:
    """``C(q, qd)^T qd`` in O(n), compiled; shape (n,), N m (N).

    Parameters
    ----------
    robot : SerialRobot
        With inertias.
    q, qd : array_like, shape (n,)
        Joint coordinates (rad or m) and rates (rad/s or m/s).

    Returns
    -------
    numpy.ndarray, shape (n,)
        As :func:`chasles.estimate.coriolis_transpose_rate`, to round-off.

    Raises
    ------
    chasles.errors.ArgumentError
        For a ``q`` or ``qd`` of the wrong shape or not finite.
    """
    links = packed_links(robot)
    n = links.shape[0]
    q, qd = _array(q, "q"), _array(qd, "qd")
    if q.shape != (n,) or qd.shape != (n,):
        raise ArgumentError(f"q and qd must have shape ({n},), got {q.shape} and {qd.shape}")
    out = np.empty(n)
    code = _k().coriolis_transpose_rate_one(links, q, qd, out)
    if code:
        raise_code(code, ("q", "qd"), (q, qd))
    return out


def observer_step(links, q, qd, tau, gravity, gain, h, friction, start, p, s, r) -> int:
    """:func:`chasles._compiled.observer_kernels.observer_step_one`: one update of ``p, s, r`` in place.

    Parameters
    ----------
    links : numpy.ndarray, shape (n, LINK_WIDTH)
        :func:`packed_links`.
    q, qd, tau : numpy.ndarray, shape (n,)
        The state (rad or m, rad/s or m/s) and the torque held since the last update (N m or N);
        C-contiguous writable float64.
    gravity : numpy.ndarray, shape (3,)
        m/s^2, base frame.
    gain : numpy.ndarray, shape (n,)
        The residual's bandwidth, 1/s.
    h : float
        The step, s (unused with ``start``).
    friction : bool
        Subtract the model's friction.
    start : bool
        Only record ``p`` and ``s`` (``r`` untouched).
    p, s, r : numpy.ndarray, shape (n,)
        The observer's momentum, the state's part of ``dp/dt`` and the residual, updated in place.

    Returns
    -------
    int
        0, or the kernel's code for :func:`raise_code` (1, 2, 3: a non-finite ``q``, ``qd``, ``tau``).
    """
    return _k().observer_step_one(links, q, qd, tau, gravity, gain, h, friction, start, p, s, r)


def raise_code(code: int, names, values, offset: int = 1) -> None:
    """Raise for a kernel's non-zero ``code``: ``offset + i`` names ``names[i]``, not finite.

    Parameters
    ----------
    code : int
        The kernel's return value.
    names : sequence of str
        The arguments the codes refer to.
    values : sequence of numpy.ndarray
        Their values.
    offset : int
        The code of the first name.

    Raises
    ------
    chasles.errors.ArgumentError
        For a non-finite argument or a wrong shape.
    chasles.errors.NonfiniteResultError
        For finite inputs whose result overflows.
    """
    if code == _k().OVERFLOW:
        described = ", ".join(f"{n} = {np.asarray(v).tolist()}" for n, v in zip(names, values, strict=True))
        raise NonfiniteResultError(f"the momentum observer's terms overflow: the inputs are too large ({described})")
    i = code - offset
    if 0 <= i < len(names):
        raise ArgumentError(f"{names[i]} must be finite, got {np.asarray(values[i]).tolist()}")
    raise ArgumentError(f"invalid input to the momentum observer's kernel: {', '.join(names)}")
