"""The figure of a run in a contact scene: the measured contact force and torque against time."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..sim.contact_metrics import contact_torques
from .plot import _colours, _figure, _save, as_runs

__all__ = ["wrench_figure"]


def wrench_figure(runs: Sequence[Any], out_path: Any) -> Any:
    """Write ``wrench.png``: the contact force (N) and its torque about the tool point (N m), base axes.

    One panel each; a colour per run, a line style per axis (x solid, y dashed, z dotted). Runs without a
    measured wrench (``result.wrench`` None) are left out.

    Parameters
    ----------
    runs : sequence
        Runs as :func:`chasles.plot.as_runs` takes them (``label``, ``result``).
    out_path : str, os.PathLike or binary file
        Where the PNG goes.

    Returns
    -------
    pathlib.Path or the file object given
    """
    runs = [r for r in as_runs(runs) if getattr(r.result, "wrench", None) is not None]
    fig = _figure("errors")
    ax_f, ax_m = fig.subplots(2, 1, sharex=True)
    styles = ("-", "--", ":")
    for run, colour in zip(runs, _colours(len(runs)), strict=True):
        w = np.asarray(run.result.wrench, dtype=float)
        torque = contact_torques(w, np.asarray(run.result.poses, dtype=float))
        for k, (axis, ls) in enumerate(zip("xyz", styles, strict=True)):
            label = f"{run.label}: {axis}"
            ax_f.plot(run.result.t, w[:, 3 + k], color=colour, ls=ls, lw=1.3, label=label)
            ax_m.plot(run.result.t, torque[:, k], color=colour, ls=ls, lw=1.3, label=label)
    ax_f.set_title("Contact force on the tool", fontsize=11, loc="left")
    ax_f.set_ylabel("force (N)")
    ax_m.set_title("Contact torque about the tool point", fontsize=11, loc="left")
    ax_m.set_ylabel("torque (N m)")
    ax_m.set_xlabel("time (s)")
    for ax in (ax_f, ax_m):
        ax.grid(True, alpha=0.35)
    if runs:
        ax_f.legend(fontsize=8, ncol=3, loc="best")
    fig.suptitle("The wrench the scene applies on the tool (base frame)", fontsize=13)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return _save(fig, out_path)
