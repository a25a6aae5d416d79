"""The figure of a payload identification: the excitation, the fit and its residuals."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .plot import _figure, _save

if TYPE_CHECKING:
    from chasles.sim.closed_loop import SimulationResult
    from chasles.sim.identify.fourier import Excitation

__all__ = ["identification_figure"]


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
