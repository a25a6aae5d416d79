"""The arm's own estimate of the external wrench, ``O_F_ext_hat_K``, in chasles' convention.

A Franka arm estimates, from its joint torque sensors, the wrench at its stiffness frame K (by default the
end effector frame EE; ``EE_T_K`` places it) and reports it in each ``RobotState`` as
``O_F_ext_hat_K = (force, moment about K's origin)``, base frame, N and N m, with libfranka's sign: the
wrench the robot applies to the environment is positive (the environment's on the robot is negative); it
is zero near or in a singularity. chasles' external wrench is the one the environment applies to the tool,
``(moment about the base origin, force)``, base frame (DESIGN's contact convention), so

    force  = -O_F_ext_hat_K[:3]
    moment = -O_F_ext_hat_K[3:] + p_K x force,      p_K = (O_T_EE @ EE_T_K)[:3, 3]

(the moment of the force about the base origin is that about K plus the lever arm from the origin to K).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...errors import ArgumentError
from .model_check import pose_from_column_major

__all__ = ["franka_wrench", "from_franka_wrench", "state_wrench"]


def _six(values: ArrayLike, name: str) -> np.ndarray:
    out = np.asarray(values, dtype=float)
    if out.shape != (6,):
        raise ArgumentError(f"{name} must be 6 numbers, got shape {out.shape}")
    return out


def from_franka_wrench(O_F_ext_hat_K: ArrayLike, O_T_K: ArrayLike) -> np.ndarray:
    """chasles' external wrench from the arm's ``O_F_ext_hat_K``; shape (6,).

    Parameters
    ----------
    O_F_ext_hat_K : array_like, shape (6,)
        ``(force, moment about K)`` the robot applies to the environment, base frame, N and N m.
    O_T_K : array_like, shape (4, 4)
        The stiffness frame K in the base frame (``O_T_EE @ EE_T_K``), m.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``(moment about the base origin, force)`` the environment applies to the arm, base frame, N m and N.
    """
    F = _six(O_F_ext_hat_K, "O_F_ext_hat_K")
    p = np.asarray(O_T_K, dtype=float)[:3, 3]
    force = -F[:3]
    return np.concatenate([-F[3:] + np.cross(p, force), force])


def franka_wrench(w: ArrayLike, O_T_K: ArrayLike) -> np.ndarray:
    """The inverse of :func:`from_franka_wrench`: the ``O_F_ext_hat_K`` an arm reports for the wrench ``w``.

    Parameters
    ----------
    w : array_like, shape (6,)
        ``(moment about the base origin, force)`` the environment applies to the arm, base frame, N m and N.
    O_T_K : array_like, shape (4, 4)
        The stiffness frame K in the base frame, m.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``(force, moment about K)`` the robot applies to the environment, base frame, N and N m.
    """
    w = _six(w, "w")
    p = np.asarray(O_T_K, dtype=float)[:3, 3]
    moment_K = w[:3] - np.cross(p, w[3:])
    return -np.concatenate([w[3:], moment_K])


def state_wrench(state: Any) -> np.ndarray:
    """chasles' external wrench from a ``RobotState`` (its ``O_F_ext_hat_K``, ``O_T_EE`` and ``EE_T_K``).

    Parameters
    ----------
    state : RobotState
        The arm's state (pylibfranka's, or the rehearsal arm's). A state without ``EE_T_K`` takes K = EE.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``(moment about the base origin, force)``, base frame, N m and N; NaN if the state has no
        ``O_F_ext_hat_K``.
    """
    reported = getattr(state, "O_F_ext_hat_K", None)
    if reported is None:
        return np.full(6, np.nan)
    O_T_K = pose_from_column_major(state.O_T_EE)
    EE_T_K = getattr(state, "EE_T_K", None)
    if EE_T_K is not None:
        O_T_K = O_T_K @ pose_from_column_major(EE_T_K)
    return from_franka_wrench(reported, O_T_K)
