"""The figure of a payload identification: the excitation, the fit and its residuals."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .plot import _LIMIT, _figure, _save

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.sim.closed_loop import SimulationResult
    from chasles.sim.identify.fourier import Excitation

__all__ = ["excitation_limits_figure", "identification_figure"]


def identification_figure(excitation: Excitation, result: SimulationResult, fit: dict, out_path: Any) -> Any:
    """Three panels: the joint motion, the explained torque of the two most loaded joints, the residuals.

    Parameters
    ----------
    excitation : chasles.identify.Excitation
        The motion designed.
    result : SimulationResult
        The run (its ``q`` drawn against the reference).
    fit : dict
        :func:`chasles.identify.torque_fit` of the run.
    out_path : str or pathlib.Path or file object
        Where the PNG goes.

    Returns
    -------
    pathlib.Path or file object
        ``out_path``.
    """
    fig = _figure("errors")
    ax_q, ax_tau, ax_res = fig.subplots(3, 1, sharex=True)
    q_ref = excitation.state(result.t)[0]
    for j in range(result.q.shape[1]):
        (line,) = ax_q.plot(result.t, result.q[:, j] - excitation.q0[j], lw=1.0, label=f"joint {j + 1}")
        ax_q.plot(result.t, q_ref[:, j] - excitation.q0[j], lw=0.6, ls=":", color=line.get_color())
    ax_q.set_ylabel("q - q0 (rad)")
    ax_q.set_title(
        f"excitation: {excitation.harmonics} harmonics, {excitation.periods} x {excitation.period:g} s, "
        f"condition number {excitation.condition_number:.3g}"
    )
    ax_q.legend(fontsize=6, ncol=4, loc="upper right")
    t, measured, fitted, used = fit["t"], fit["measured"], fit["fitted"], fit["used"]
    loaded = np.argsort(np.abs(measured).max(0))[-2:]
    for j in loaded:
        (line,) = ax_tau.plot(t, measured[:, j], lw=1.0, label=f"joint {j + 1}: measured - model")
        ax_tau.plot(t, fitted[:, j], lw=0.8, ls="--", color=line.get_color(), label=f"joint {j + 1}: payload fit")
    ax_tau.set_ylabel("torque (N m)")
    ax_tau.legend(fontsize=6, loc="upper right")
    residual = np.where(used, measured - fitted, np.nan)
    for j in range(residual.shape[1]):
        ax_res.plot(t, residual[:, j], lw=0.6, label=f"joint {j + 1}")
    ax_res.set_ylabel("residual (N m)")
    ax_res.set_xlabel("t (s)")
    ax_res.set_title("residuals of the rows used (gaps: a joint near rest)", fontsize=8)
    fig.tight_layout()
    return _save(fig, out_path)


def _normalised(x, lower, upper):
    """``x`` (m, n) mapped so that ``lower`` is -1 and ``upper`` +1, per joint; NaN where a bound is infinite."""
    lower, upper = np.broadcast_to(lower, x.shape[1:]), np.broadcast_to(upper, x.shape[1:])
    finite = np.isfinite(lower) & np.isfinite(upper) & (upper > lower)
    with np.errstate(all="ignore"):
        out = (2.0 * x - (upper + lower)) / (upper - lower)
    return np.where(finite, out, np.nan)


def excitation_limits_figure(result: SimulationResult, robot: SerialRobot, limits: dict, out_path: Any) -> Any:
    """The run's joint positions, velocities and torques, each against its limits (scaled so that they are +-1).

    Parameters
    ----------
    result : SimulationResult
        The run: ``t`` (m,) s, ``q``, ``qd``, ``tau`` (m, n).
    robot : SerialRobot
        Its position limits (``lower``, ``upper``, rad).
    limits : dict
        ``velocity`` and ``torque``, shape (n,), rad/s and N m: the limits the
        excitation was designed within (a missing or infinite one is not drawn).
    out_path : str or pathlib.Path or file object
        The PNG's file (a name or a binary file object).

    Returns
    -------
    pathlib.Path or file object
        The same ``out_path``, written.
    """
    fig = _figure("errors")
    axes = fig.subplots(3, 1, sharex=True)
    n = result.q.shape[1]
    inf = np.full(n, np.inf)
    velocity = np.asarray(limits.get("velocity", inf), dtype=float)
    torque = np.asarray(limits.get("torque", inf), dtype=float)
    rows = (
        ("position", result.q, robot.lower, robot.upper),
        ("velocity", result.qd, -velocity, velocity),
        ("torque", result.tau, -torque, torque),
    )
    for ax, (name, x, lo, hi) in zip(axes, rows, strict=True):
        scaled = _normalised(np.asarray(x, dtype=float), lo, hi)
        for j in range(n):
            peak = np.nanmax(np.abs(scaled[:, j])) if np.any(np.isfinite(scaled[:, j])) else np.nan
            ax.plot(result.t, scaled[:, j], lw=0.8, label=f"joint {j + 1} (peak {peak:.2f})")
        for bound in (-1.0, 1.0):
            ax.axhline(bound, color=_LIMIT, lw=1.0, ls="--")
        ax.set_ylim(-1.15, 1.15)
        ax.set_ylabel(f"{name} / limit")
        ax.legend(fontsize=6, ncol=4, loc="lower right")
    axes[0].set_title("the excitation against the limits (+-1: a limit; the position's range mapped to [-1, 1])")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    return _save(fig, out_path)
