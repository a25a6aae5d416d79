"""One self-contained HTML page for a payload identification: the estimate, the excitation, the fit.

The page (``report.html`` of ``chasles identify``) shows, with no network needed to view it:

- the estimate: mass, centre of mass and inertia about it (tool frame) with their standard
  deviations, whether the inertia was identified, the condition number, the residual RMS per joint
  and the three arguments of the Franka's ``setLoad``, each number as ``payload.json`` has it;
- the excitation against its limits (positions, velocities, torques scaled so that a limit is +-1);
- the fit: the torque the model without the payload leaves, against the payload's predicted
  torque, and the residuals (:func:`chasles.output.identify_plot.identification_figure`);
- the scenario, verbatim.

The figures are embedded PNGs; the ``payload.json`` record is kept as JSON in
``<script type="application/json" id="chasles-payload">`` so that tools (and tests) can read it back.
"""

from __future__ import annotations

import base64
import html
import io
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ArgumentTypeError
from .export import _output_file
from .report import _CSS, _json_for_script

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.sim.closed_loop import SimulationResult
    from chasles.sim.identify.fourier import Excitation

__all__ = ["write_identification_html"]


def _number(x, digits: int = 6) -> str:
    """``x`` as the page prints it (``payload.json``'s value, rounded to ``digits`` significant digits)."""
    return "n/a" if x is None else f"{float(x):.{digits}g}"


def _png(draw) -> str:
    buf = io.BytesIO()
    draw(buf)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _estimate_table(record: dict) -> str:
    """The estimate's rows: quantity, value, standard deviation, unit."""
    rows = [("mass", _number(record["mass"]), _number(record["mass_std"]), "kg")]
    for axis, c, s in zip("xyz", record["com"], record["com_std"], strict=True):
        rows.append((f"centre of mass {axis}", _number(c), _number(s), "m"))
    if record["inertia_identified"] and record.get("inertia") is not None:
        for i, name in enumerate("xyz"):
            for k in range(i, 3):
                row = f"inertia I{name}{'xyz'[k]} (about the com)"
                rows.append((row, _number(record["inertia"][i][k]), _number(record["inertia_std"][i][k]), "kg m^2"))
    else:
        rows.append(("inertia about the com", "not identified (the motion did not excite it)", "", ""))
    rows.append(("condition number (scaled regressor)", _number(record["condition_number"], 4), "", ""))
    for j, r in enumerate(record["residual_rms"]):
        rows.append((f"residual RMS, joint {j + 1}", _number(r, 4), "", "N m"))
    body = "\n".join(
        f"<tr><th>{html.escape(a)}</th><td>{html.escape(b)}</td><td>{html.escape(c)}</td><td>{html.escape(d)}</td></tr>"
        for a, b, c, d in rows
    )
    return (
        '<table id="chasles-estimate"><thead><tr><th>quantity</th><th>estimate</th><th>standard deviation</th>'
        f"<th>unit</th></tr></thead><tbody>\n{body}\n</tbody></table>"
    )


def _set_load_note(record: dict) -> str:
    """The note under the table: where the standard deviations come from, and the Franka's ``setLoad``."""
    load = record.get("franka_set_load", {})

    def listed(key):
        return html.escape(json.dumps([float(_number(x)) for x in load.get(key, [])]))

    return (
        '<p class="note">Standard deviations from the fit\'s residuals (correlated in time within blocks). The '
        "inertia is reported only where the motion excited it (condition number and relative standard deviation "
        f"small enough). Franka <code>setLoad</code>: mass {html.escape(_number(load.get('mass')))} kg, F_x_Cload "
        f"{listed('F_x_Cload')} m, load_inertia (column-major) {listed('load_inertia')} kg m^2.</p>"
    )


def _head(title: str, version: str) -> str:
    """The page's doctype, head (its styles those of the run report) and the opening ``<body>``."""
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
        f'<meta name="generator" content="chasles {html.escape(version)}">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<style>{_CSS}</style></head>\n<body>"
    )


def write_identification_html(
    out_path: str | os.PathLike[str], record: dict, excitation: Excitation, result: SimulationResult, fit: dict,
    robot: SerialRobot, limits: dict, scenario_text: str, title: str,
) -> Path:  # fmt: skip
    """Write the identification's page.

    Parameters
    ----------
    out_path : str or os.PathLike
        The HTML file; its folder is created.
    record : dict
        The ``payload.json`` record (:func:`chasles.identify.to_record`).
    excitation : chasles.identify.Excitation
        The motion designed.
    result : SimulationResult
        The run (``t`` s; ``q``, ``qd``, ``tau`` (m, n)).
    fit : dict
        :func:`chasles.identify.torque_fit` of the run.
    robot : SerialRobot
        The model (its joint position limits).
    limits : dict
        ``velocity`` and ``torque`` (shape (n,), rad/s and N m) the excitation was designed within.
    scenario_text : str
        The scenario, shown verbatim.
    title : str
        Page title and heading.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    chasles.errors.ArgumentTypeError
        If ``record`` is not a dict or ``scenario_text`` or ``title`` not a str.
    """
    from .._version import __version__
    from .identify_plot import excitation_limits_figure, identification_figure

    if not isinstance(record, dict):
        raise ArgumentTypeError(f"record must be the payload.json dict, got {type(record).__name__}")
    if not isinstance(scenario_text, str) or not isinstance(title, str):
        raise ArgumentTypeError("scenario_text and title must be str")
    esc = html.escape
    limits_png = _png(lambda f: excitation_limits_figure(result, robot, limits, f))
    fit_png = _png(lambda f: identification_figure(excitation, result, fit, f))
    page = f"""{_head(title, __version__)}
<h1>{esc(title)}</h1>
<p class="meta">payload of {esc(str(record.get("robot", "")))} in its {esc(str(record.get("frame", "tool")))} frame
&middot; {esc(str(record.get("method", "")))} estimate, low-pass {esc(_number(record.get("bandwidth"), 4))} Hz
&middot; excitation: {excitation.harmonics} harmonics, {excitation.periods} x {excitation.period:g} s
&middot; chasles {esc(__version__)}</p>

<h2 id="estimate">Estimate</h2>
{_estimate_table(record)}
{_set_load_note(record)}

<h2 id="excitation">Excitation against the limits</h2>
<figure id="figure-limits"><img alt="limits.png" src="data:image/png;base64,{limits_png}">
<figcaption>Joint positions, velocities and torques of the run, each scaled so that its limits are +-1.</figcaption>
</figure>

<h2 id="fit">Fit and residuals</h2>
<figure id="figure-fit"><img alt="identify.png" src="data:image/png;base64,{fit_png}">
<figcaption>The motion (solid) against the reference (dotted); the torque the model without the payload leaves
(measured - model) against the payload fit's; the residuals of the rows the fit used.</figcaption></figure>

<h2 id="scenario">Scenario</h2>
<pre id="chasles-scenario">{esc(scenario_text)}</pre>

<script type="application/json" id="chasles-payload">{_json_for_script(json.dumps(record, allow_nan=False))}</script>
</body>
</html>
"""
    out = _output_file(out_path)
    out.write_text(page, encoding="utf-8")
    return out
