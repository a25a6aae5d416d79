"""One self-contained HTML page for a set of runs: metrics, pictures, an interactive 3D path, the scenario.

The page needs no network when it is viewed: the three PNGs of
:mod:`chasles.plot` are embedded as base64 ``data:`` URIs, the interactive
3D view is drawn by plotly.js, whose bundle is inlined (about 4.8 MB), and
the styles are inline. The plot data is kept once, as the JSON of a plotly
figure in ``<script type="application/json" id="chasles-path3d-data">``, and
the metrics as JSON in ``<script type="application/json"
id="chasles-metrics">``, so other tools (and tests) can read them back.
The robot is drawn with its meshes (:mod:`chasles.meshes`) as ``mesh3d``
traces; a run menu, a time slider and a Play button move it and its tool
frame along any run whose robot moves like the first, from the link motions
in ``<script type="application/json" id="chasles-motion">``
(:func:`robot_motion`). The metrics table shades the best value of a row
only among the runs that are ok (:func:`run_is_ok`) and scrolls sideways in
its own box with a sticky first column.

When the page has drawn the 3D view it sets ``data-plot-status="ok"`` on
``<body>`` (``"error: ..."`` if drawing failed), and it counts script errors
(uncaught exceptions, rejected promises, ``console.error``) in
``data-js-errors`` on ``<html>``: a headless browser's ``--dump-dom`` shows
both.

``runs`` are as in :mod:`chasles.plot`: objects or dicts with ``label``,
``result``, ``robot``, ``path`` and, optionally, ``summary``
(:func:`chasles.metrics.summary`, computed when missing).
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._docstrings import fill
from ..errors import ArgumentError, ArgumentTypeError
from ..sim import metrics
from . import plot
from .export import _output_file

if TYPE_CHECKING:
    from chasles.model.meshes import RobotMeshes
    from chasles.scenario.spec import Run

__all__ = ["METRIC_LABELS", "REPORT_BUDGET", "path3d_figure", "robot_motion", "run_is_ok", "write_html"]

#: ``summary`` key -> (row label, unit, whether lower is better). Keys not listed are shown as they are.
METRIC_LABELS = {
    "position_rms_mm": ("Position error, RMS", "mm", True),
    "position_peak_mm": ("Position error, peak", "mm", True),
    "orientation_rms_deg": ("Orientation error, RMS", "deg", True),
    "orientation_peak_deg": ("Orientation error, peak", "deg", True),
    "twist_rms": ("Twist error |V - V_d|, RMS", "rad/s, m/s", True),
    "twist_peak": ("Twist error |V - V_d|, peak", "rad/s, m/s", True),
    "axis_distance_rms_mm": ("Distance from the screw axis, RMS", "mm", False),
    "torque_rms": ("Torque, RMS over joints and time", "N m", True),
    "torque_peak": ("Torque, peak", "N m", True),
    "sigma_min": ("Smallest singular value of J along the run", "", False),
    "saturated_fraction": ("Samples at a torque limit", "fraction", True),
    "saturated_samples": ("Samples at a torque limit", "count", True),
    "damped_steps": ("Damped-singularity steps", "count", True),
    "velocity_ratio": ("Peak joint speed / velocity limit", "", True),
    "cost_per_step_us": ("Controller cost per control step", "\u00b5s", True),
    "final_position_mm": ("Final position error", "mm", True),
    "final_orientation_deg": ("Final orientation error", "deg", True),
    "duration": ("Duration reached", "s", False),
    "contact_force_peak_N": ("Contact force, peak", "N", True),
    "lateral_force_peak_N": ("Lateral contact force, peak", "N", True),
    "contact_torque_peak_Nm": ("Contact torque about the tool point, peak", "N m", True),
    "axial_force_rms_error_N": ("Axial force error after first contact, RMS", "N", True),
    "normal_force_rms_error_N": ("Normal force error after first contact, RMS", "N", True),
    "axial_force_mean_N": ("Axial force after first contact, mean", "N", False),
    "normal_force_mean_N": ("Normal force after first contact, mean", "N", False),
    "force_setpoint_N": ("Set force of the law (0: none)", "N", False),
    "first_contact_s": ("First contact", "s", False),
    "turns": ("Nut turns from engagement", "turns", False),
    "turns_to_seat": ("Turns the thread gives to the shoulder", "turns", False),
    "seated": ("Nut seated", "", False),
    "seated_time_s": ("Nut seated at", "s", False),
    "engaged_time_s": ("Nut engaged at", "s", False),
    "axis_offset_peak_mm": ("Nut off the true axis after engagement, peak", "mm", True),
    "axis_offset_final_mm": ("Nut off the true axis at the end", "mm", True),
    "tangential_error_rms_mm": ("Path error across the surface normal after contact, RMS", "mm", True),
    "tangential_error_peak_mm": ("Path error across the surface normal after contact, peak", "mm", True),
    "status": ("Verdict", "", False),
    "wall_time_s": ("Wall time of the run", "s", True),
}

_CSS = """
:root { --ink: #1f2328; --muted: #59636e; --line: #d0d7de; --head: #f6f8fa; --best: #e6f4ea; }
* { box-sizing: border-box; }
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; color: var(--ink);
       margin: 0 auto; max-width: 1860px; padding: 24px 28px 48px; line-height: 1.45; }
h1 { font-size: 1.7em; margin: 0 0 4px; }
h2 { font-size: 1.25em; margin: 32px 0 10px; padding-bottom: 4px; border-bottom: 1px solid var(--line); }
p.meta { color: var(--muted); margin: 0 0 8px; }
table { border-collapse: separate; border-spacing: 0; font-size: 0.92em; }
th, td { border-right: 1px solid var(--line); border-bottom: 1px solid var(--line); padding: 5px 10px; }
tr > :first-child { border-left: 1px solid var(--line); }
thead th { background: var(--head); text-align: center; border-top: 1px solid var(--line); }
#chasles-metrics-table th { max-width: 14em; white-space: normal; overflow-wrap: anywhere; vertical-align: bottom; }
#chasles-metrics-table tr > :first-child { position: sticky; left: 0; z-index: 1; background: #fff;
       min-width: 13em; box-shadow: 1px 0 0 var(--line); }
#chasles-metrics-table thead tr > :first-child { background: var(--head); z-index: 2; }
td.num { text-align: right; font-variant-numeric: tabular-nums; font-family: ui-monospace, Menlo, Consolas, monospace; }
td.unit { color: var(--muted); }
td.best { background: var(--best); font-weight: 600; }
td.bad { color: #b3261e; font-weight: 600; }
.scroll { overflow-x: auto; max-width: 100%; }
.slider { display: flex; align-items: center; gap: 12px; margin: 8px 0 0; }
.slider input { flex: 1; }
.slider output { font-family: ui-monospace, Menlo, Consolas, monospace; min-width: 16em; }
#chasles-path3d { width: 100%; height: 680px; border: 1px solid var(--line); border-radius: 6px; }
figure { margin: 18px 0; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--line); border-radius: 6px; }
figcaption { color: var(--muted); font-size: 0.9em; margin-top: 4px; }
pre { background: var(--head); border: 1px solid var(--line); border-radius: 6px; padding: 12px 14px;
      overflow-x: auto; font-size: 0.88em; }
.note { color: var(--muted); font-size: 0.9em; }
"""

# Counts script errors (uncaught exceptions, rejected promises, console.error) on <html data-js-errors>.
_WATCH = """
(function () {
  var root = document.documentElement, count = 0;
  function note(what) {
    count += 1;
    root.setAttribute("data-js-errors", String(count));
    root.setAttribute("data-js-last-error", String(what).slice(0, 300));
  }
  window.addEventListener("error", function (event) { note(event.message); });
  window.addEventListener("unhandledrejection", function (event) { note(event.reason); });
  var original = console.error;
  console.error = function () { note(Array.prototype.join.call(arguments, " ")); return original.apply(console, arguments); };
})();
"""

_BOOT = """
(function () {
  var body = document.body;
  try {
    var fig = JSON.parse(document.getElementById("chasles-path3d-data").textContent);
    var config = {responsive: true, displaylogo: false, showLink: false, showSendToCloud: false,
                  modeBarButtonsToRemove: ["sendChartToCloud"],
                  toImageButtonOptions: {filename: "chasles-path"}};
    Plotly.newPlot("chasles-path3d", fig.data, fig.layout, config).then(function () {
      body.setAttribute("data-plot-status", "ok");
    }, function (err) {
      body.setAttribute("data-plot-status", "error: " + err);
    });
  } catch (err) {
    body.setAttribute("data-plot-status", "error: " + err);
    throw err;
  }
})();
"""

_CAPTIONS = {
    "path": "Tool path of each run against the commanded motion (dashed) and its screw axis (dash-dot); "
    "left with the arm at a few instants, right a close-up. Equal scales on all axes.",
    "errors": "Twist, position and orientation error against time (log scale).",
    "torques": "Joint torques against time; dashed lines mark the torque limits where they are finite.",
}


# ----------------------------------------------------------------- helpers
def _hex(colour) -> str:
    r, g, b = (round(255 * float(c)) for c in colour[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def _thin(m: int, max_points: int) -> np.ndarray:
    """Indices of at most ``max_points`` samples out of ``m``, keeping the first and the last."""
    if m <= max_points:
        return np.arange(m)
    return np.unique(np.linspace(0, m - 1, max_points).round().astype(int))


def _coords(points, decimals: int = 6) -> dict:
    p = np.round(np.asarray(points, dtype=float), decimals)
    return {"x": p[:, 0].tolist(), "y": p[:, 1].tolist(), "z": p[:, 2].tolist()}


def _finite_or_none(x):
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, dict):
        return {str(k): _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_or_none(v) for v in x]
    return x


def _json_for_script(obj_json: str) -> str:
    """JSON text made safe inside ``<script>``: ``<`` only occurs in strings, where ``\\u003c`` means the same."""
    return obj_json.replace("<", "\\u003c")


def _format(value) -> str:
    if isinstance(value, str):
        return value
    if value is None:
        return "\u2014"
    x = float(value)
    if math.isnan(x):
        return "\u2014"
    if math.isinf(x):
        return "\u221e" if x > 0 else "\u2212\u221e"
    if x == 0.0:
        return "0"
    if abs(x) >= 1e5 or abs(x) < 1e-3:
        return f"{x:.3e}"
    return f"{x:.4g}"


def _summaries(runs) -> list[dict]:
    return [dict(r.summary) if r.summary is not None else metrics.summary(r.result, r.path) for r in runs]


def run_is_ok(run: Run, summary: dict[str, Any]) -> bool:
    """Whether a run competes for the table's best values: its verdict (or status) is ``"ok"``.

    Parameters
    ----------
    run : chasles.plot.Run
        The run.
    summary : dict
        Its metrics summary.

    Returns
    -------
    bool
    """
    return (summary.get("verdict") or summary.get("status") or getattr(run.result, "status", "ok")) == "ok"


def _metrics_table(runs, summaries) -> str:
    oks = [run_is_ok(r, s) for r, s in zip(runs, summaries, strict=True)]
    keys = []
    for s in summaries:
        keys += [k for k in s if k not in keys]
    order = [k for k in METRIC_LABELS if k in keys] + [k for k in keys if k not in METRIC_LABELS]
    head = "".join(f"<th>{html.escape(r.label)}</th>" for r in runs)
    rows = [
        "<tr><td>Controller</td><td></td>"
        + "".join(f"<td>{html.escape(str(getattr(r.result, 'controller', '')))}</td>" for r in runs)
        + "</tr>"
    ]
    for key in order:
        label, unit, lower_better = METRIC_LABELS.get(key, (key, "", False))
        values = [s.get(key) for s in summaries]
        numeric = [
            float(v) if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) else None
            for v in values
        ]
        if key == "velocity_ratio" and all(x is not None and not math.isfinite(x) for x in numeric):
            continue  # no ratio for a robot without velocity limits
        # Only runs that did what was asked compete for the best value.
        finite = [v for v, ok in zip(numeric, oks, strict=True) if ok and v is not None and math.isfinite(v)]
        best = min(finite) if lower_better and len(finite) > 1 and len(set(finite)) > 1 else None
        cells = []
        for v, x, ok in zip(values, numeric, oks, strict=True):
            if key == "status":
                cls = "" if v == "ok" else ' class="bad"'
                cells.append(f"<td{cls}>{html.escape(str(v))}</td>")
            elif x is None:
                cells.append(f"<td>{html.escape(_format(v))}</td>")
            else:
                cls = "num best" if best is not None and x == best and ok else "num"
                cells.append(f'<td class="{cls}">{html.escape(_format(x))}</td>')
        rows.append(
            f'<tr><td title="{html.escape(key)}">{html.escape(label)}</td>'
            f'<td class="unit">{html.escape(unit)}</td>{"".join(cells)}</tr>'
        )
    messages = [r.message or getattr(r.result, "message", "") for r in runs]
    if any(messages):
        rows.append(
            "<tr><td>Why the verdict is not ok</td><td></td>"
            + "".join(f"<td>{html.escape(m or '')}</td>" for m in messages)
            + "</tr>"
        )
    return (
        '<div class="scroll"><table id="chasles-metrics-table">'
        f"<thead><tr><th>Metric</th><th>Unit</th>{head}</tr></thead>"
        f"<tbody>{''.join(rows)}</tbody></table></div>"
    )


# ----------------------------------------------------------------- 3D view
def _add_triads(fig, go, poses, length, name, opacity=1.0, width=5, group=None, legend=True):
    """One Scatter3d per axis (x red, y green, z blue) of the frames ``poses``, segments split by gaps."""
    for a, seg in enumerate(plot.triad_segments(poses, length)):
        pts = np.concatenate([np.r_[s, [[np.nan] * 3]] for s in seg])
        fig.add_trace(
            go.Scatter3d(
                **_coords(pts),
                mode="lines",
                name=name,
                legendgroup=group or name,
                showlegend=legend and a == 0,
                opacity=opacity,
                line={"color": plot.TRIAD_COLOURS[a], "width": width},
                hoverinfo="skip",
                connectgaps=False,
            )
        )


#: Triangle budget of the robot's meshes in the report's 3D view.
REPORT_BUDGET = 12000


def path3d_figure(
    runs: Sequence[Any] | dict[str, Any],
    instants: int = 4,
    max_points: int = 800,
    *,
    meshes: bool | RobotMeshes | None = None,
    triad_every: int | bool | None = None,
) -> Any:
    """The interactive 3D scene of :func:`write_html` as a ``plotly.graph_objects.Figure``.

    Traces, in order: the tool path of each run (hover shows the time),
    then each commanded path (dashed, with start and end markers) and its
    screw axis (its pitch written at its upper end), the robot of the first run at its
    first sample (one ``Mesh3d`` per part, :mod:`chasles.meshes`, at most
    :data:`REPORT_BUDGET` triangles; ``meta.chasles_link`` names the link
    that carries it), tool-frame triads (x red, y green, z blue) every
    ``triad_every`` samples along each run and the commanded path, and the
    tool frame "tool now" that the page's time slider moves with the robot.
    Every curve holds at most ``max_points`` points; coordinates are
    rounded to the micrometre (meshes to 10 micrometres). Equal scales
    (``aspectmode "data"``).

    Parameters
    ----------
    runs : sequence of object or dict
        The runs to draw, as accepted by :func:`chasles.plot.as_runs`.
    instants : int
        With ``meshes=False``: number of times at which the first run's
        stick figure is drawn.
    max_points : int
        Largest number of points of one trace (the samples are thinned,
        keeping the first and the last).
    meshes : None, False or chasles.meshes.RobotMeshes
        ``None``: URDF meshes or link solids
        (:func:`chasles.meshes.robot_meshes`); ``False``: the stick figure.
    triad_every : int, False or None
        Samples between two triads (default: eight along each run).

    Returns
    -------
    plotly.graph_objects.Figure
        The 3D scene, coordinates in m.

    Raises
    ------
    ImportError
        If ``plotly`` is not installed.
    """
    import plotly.graph_objects as go

    runs = plot.as_runs(runs)
    fig = go.Figure()
    _add_tool_paths(fig, go, runs, max_points)
    _add_commanded(fig, go, runs, max_points)
    first = runs[0]
    parts = plot._robot_parts(first.robot, meshes, REPORT_BUDGET)
    if parts is None:
        _add_sticks(fig, go, first, instants)
    else:
        _add_meshes(fig, go, first, parts)
    # Tool-frame triads along each run and the commanded path, and the moving tool frame of the slider.
    length = plot._triad_length(np.concatenate([r.result.poses[:, :3, 3] for r in runs]))
    for k, run in enumerate(runs):
        idx = plot._triad_indices(len(run.result.t), triad_every)
        name = "tool frames (x red, y green, z blue)"
        _add_triads(fig, go, run.result.poses[idx], length, name, opacity=0.9, group="tool frames", legend=k == 0)
    for k, path in enumerate(plot._unique_paths(runs)):  # one legend entry for all of them
        run = next(r for r in runs if r.path is path)
        idx = plot._triad_indices(len(run.result.t), triad_every)
        poses = path.poses(run.result.t[idx])
        _add_triads(fig, go, poses, length, "commanded frame", opacity=0.35, group="commanded frame", legend=k == 0)
    _add_triads(fig, go, first.result.poses[:1], 1.6 * length, "tool now", opacity=1.0, width=8)
    _scene_layout(fig)
    return fig


def _add_tool_paths(fig, go, runs, max_points: int) -> None:
    """The tool path of each run, thinned to ``max_points``, the time shown on hover."""
    colours = [_hex(c) for c in plot._colours(len(runs))]
    for run, colour in zip(runs, colours, strict=True):
        keep = _thin(len(run.result.t), max_points)
        fig.add_trace(
            go.Scatter3d(
                **_coords(run.result.poses[keep, :3, 3]),
                customdata=np.round(run.result.t[keep], 6).tolist(),
                mode="lines",
                name=run.label + plot._stop_note(run),
                line={"color": colour, "width": 6},
                hovertemplate="t = %{customdata:.3f} s<br>x = %{x:.4f} m<br>y = %{y:.4f} m<br>z = %{z:.4f} m"
                f"<extra>{html.escape(run.label)}</extra>",
            )
        )


def _add_commanded(fig, go, runs, max_points: int) -> None:
    """Each commanded path (dashed, with start and end markers) and its screw axis, the pitch at its upper end."""
    for k, path in enumerate(plot._unique_paths(runs)):
        t0, t1 = plot._time_span(runs, path)
        curve = plot.commanded_positions(path, t0, t1, num=min(400, max_points))
        fig.add_trace(
            go.Scatter3d(
                **_coords(curve),
                mode="lines",
                name="commanded",
                legendgroup="commanded",
                showlegend=k == 0,
                line={"color": plot._COMMANDED, "width": 5, "dash": "dash"},
                hoverinfo="skip",
            )
        )
        fig.add_trace(
            go.Scatter3d(
                **_coords(curve[[0, -1]]),
                mode="markers+text",
                text=["start", "end"],
                textposition="top center",
                name="start / end",
                legendgroup="commanded",
                showlegend=False,
                marker={"size": [6, 6], "symbol": ["circle", "square"], "color": plot._COMMANDED},
                hoverinfo="skip",
            )
        )
        if getattr(path, "screw", None) is None:  # a sequence of screws has no one axis to draw
            continue
        axis = plot.screw_axis_segment(path, curve)
        fig.add_trace(
            go.Scatter3d(
                **_coords(axis),
                mode="lines+text",
                text=["", plot._pitch_label(path).replace("screw axis, ", "")],
                textposition="top center",
                textfont={"color": plot._AXIS},
                name="screw axis",
                legendgroup="axis",
                showlegend=k == 0,
                line={"color": plot._AXIS, "width": 4, "dash": "dashdot"},
                hoverinfo="skip",
            )
        )


def _add_sticks(fig, go, run, instants: int) -> None:
    """The run's stick figure at ``instants`` times, fainter the earlier."""
    idx = plot._snapshot_indices(len(run.result.t), instants)
    sticks = plot.arm_points(run.robot, run.result.q[idx])
    for k, (i, stick) in enumerate(zip(idx, sticks, strict=True)):
        shade = 0.35 + 0.65 * (k + 1) / len(idx)
        fig.add_trace(
            go.Scatter3d(
                **_coords(stick),
                mode="lines+markers",
                name=f"arm ({run.label})",
                legendgroup="arm",
                showlegend=k == 0,
                opacity=shade,
                line={"color": plot._ARM, "width": 7},
                marker={"size": 3.5, "color": plot._ARM},
                hovertemplate=f"arm at t = {run.result.t[i]:.3f} s<extra></extra>",
            )
        )


def _add_meshes(fig, go, run, parts) -> None:
    """The run's robot at its first sample, one ``Mesh3d`` per part (``meta.chasles_link``: the link carrying it)."""
    for k, (V, F, rgba) in enumerate(parts.placed(run.robot, run.result.q[0])):
        fig.add_trace(
            go.Mesh3d(
                **_coords(V, 5),
                i=F[:, 0].tolist(),
                j=F[:, 1].tolist(),
                k=F[:, 2].tolist(),
                color=_hex(rgba),
                opacity=1.0,
                flatshading=True,
                lighting={"ambient": 0.7, "diffuse": 0.6, "specular": 0.1, "roughness": 0.7},
                name=f"robot ({run.robot.name})",
                legendgroup="robot",
                showlegend=k == 0,
                hoverinfo="skip",
                meta={"chasles_link": int(parts.parts[k].link)},
            )
        )


def _scene_layout(fig) -> None:
    """Equal scales (``aspectmode "data"``), labelled axes, the camera, the legend below."""
    axis_style = {"showbackground": True, "backgroundcolor": "#f7f7f7", "gridcolor": "#dddddd"}
    fig.update_layout(
        scene={
            "xaxis": {"title": {"text": "x (m)"}, **axis_style},
            "yaxis": {"title": {"text": "y (m)"}, **axis_style},
            "zaxis": {"title": {"text": "z (m)"}, **axis_style},
            "aspectmode": "data",
            "camera": {"eye": {"x": 1.35, "y": -1.5, "z": 0.8}},
        },
        legend={"orientation": "h", "y": -0.02, "x": 0.5, "xanchor": "center"},
        margin={"l": 0, "r": 0, "t": 10, "b": 0},
        paper_bgcolor="white",
        font={"family": "Helvetica, Arial, sans-serif", "size": 13},
    )


def robot_motion(run: Any, max_frames: int = 150, reference_q: ArrayLike | None = None) -> dict:
    """What the page's time slider plays for one run: its link motions and tool frames at thinned samples.

    Parameters
    ----------
    run : run
        One run (see :mod:`chasles.plot`).
    max_frames : int
        Largest number of frames (the samples are thinned, first and last kept).
    reference_q : array_like, shape (n,), optional
        The configuration the 3D view draws the robot at (default: the
        run's first sample).

    Returns
    -------
    dict
        ``label``; ``times`` (frames,), s; ``links`` (frames, n + 1, 12):
        the rigid motion ``T = P(q(t)) P(reference_q)^-1`` of the base and of
        each link from where the 3D view draws it, as the rotation's nine
        entries row by row then the translation (m); ``tool`` (frames, 3, 2,
        3): the tool frame's axes as segments (m), for the "tool now" traces.
    """
    from ..model.meshes import link_transforms

    run = plot.as_runs(run)[0]
    keep = _thin(len(run.result.t), int(max_frames))
    P = link_transforms(run.robot, run.result.q[keep])  # (frames, n + 1, 4, 4)
    P0 = link_transforms(run.robot, run.result.q[0] if reference_q is None else reference_q)
    T = P @ np.linalg.inv(P0)[None]
    links = np.concatenate([T[..., :3, :3].reshape(T.shape[:2] + (9,)), T[..., :3, 3]], axis=-1)
    length = 1.6 * plot._triad_length(run.result.poses[:, :3, 3])
    tool = plot.triad_segments(run.result.poses[keep], length).transpose(1, 0, 2, 3)  # (frames, 3, 2, 3)
    return {
        "label": run.label,
        "times": np.round(run.result.t[keep], 6).tolist(),
        "links": np.round(links, 9).tolist(),
        "tool": np.round(tool, 6).tolist(),
    }


def _motions(runs, max_frames: int = 120) -> list[dict]:
    """The slider's motion of every run whose robot moves like the first run's (same screws and home pose)."""
    first = runs[0]
    out = []
    for r in runs:
        same = r.robot is first.robot or (
            r.robot.n == first.robot.n
            and np.array_equal(r.robot.screws, first.robot.screws)
            and np.array_equal(r.robot.home_pose, first.robot.home_pose)
        )
        if same:
            out.append(robot_motion(r, max_frames, reference_q=first.result.q[0]))
    return out


# Moves the robot's Mesh3d traces and the "tool now" triad along the chosen run (the run menu, slider and Play).
_SLIDER = """
(function () {
  var motions = JSON.parse(document.getElementById("chasles-motion").textContent), motion = motions[0];
  var choose = document.getElementById("chasles-run");
  var gd = document.getElementById("chasles-path3d");
  var slider = document.getElementById("chasles-time"), label = document.getElementById("chasles-time-label");
  var play = document.getElementById("chasles-play");
  var frames = motion.times.length, home = null, timer = null;
  slider.max = String(frames - 1);
  function show(f) {
    if (!gd.data) { return; }
    if (home === null) {
      home = gd.data.map(function (tr) { return tr.type === "mesh3d" ? {x: tr.x.slice(), y: tr.y.slice(), z: tr.z.slice()} : null; });
    }
    var xs = [], ys = [], zs = [], which = [], axis = 0;
    gd.data.forEach(function (tr, k) {
      if (tr.type === "mesh3d" && tr.meta && tr.meta.chasles_link !== undefined) {
        var T = motion.links[f][tr.meta.chasles_link + 1], h = home[k], n = h.x.length;
        var X = new Array(n), Y = new Array(n), Z = new Array(n);
        for (var i = 0; i < n; i++) {
          var x = h.x[i], y = h.y[i], z = h.z[i];
          X[i] = T[0] * x + T[1] * y + T[2] * z + T[9];
          Y[i] = T[3] * x + T[4] * y + T[5] * z + T[10];
          Z[i] = T[6] * x + T[7] * y + T[8] * z + T[11];
        }
        xs.push(X); ys.push(Y); zs.push(Z); which.push(k);
      } else if (tr.name === "tool now" && axis < 3) {
        var s = motion.tool[f][axis];
        xs.push([s[0][0], s[1][0]]); ys.push([s[0][1], s[1][1]]); zs.push([s[0][2], s[1][2]]); which.push(k);
        axis += 1;
      }
    });
    label.textContent = "t = " + motion.times[f].toFixed(3) + " s (" + motion.label + ")";
    if (which.length) { return Plotly.restyle(gd, {x: xs, y: ys, z: zs}, which); }
  }
  slider.addEventListener("input", function () { show(Number(slider.value)); });
  motions.forEach(function (m, k) {
    var option = document.createElement("option");
    option.value = String(k);
    option.textContent = m.label;
    choose.appendChild(option);
  });
  choose.hidden = motions.length < 2;
  choose.addEventListener("change", function () {
    if (timer !== null) { clearInterval(timer); timer = null; play.textContent = "Play"; }
    motion = motions[Number(choose.value)];
    frames = motion.times.length;
    slider.max = String(frames - 1);
    slider.value = "0";
    show(0);
  });
  play.addEventListener("click", function () {
    if (timer !== null) { clearInterval(timer); timer = null; play.textContent = "Play"; return; }
    var t0 = performance.now() / 1000 - motion.times[Number(slider.value)] + motion.times[0];
    if (Number(slider.value) >= frames - 1) { t0 = performance.now() / 1000; }
    play.textContent = "Pause";
    timer = setInterval(function () {
      var t = motion.times[0] + performance.now() / 1000 - t0, f = Number(slider.value);
      while (f < frames - 1 && motion.times[f + 1] <= t) { f += 1; }
      slider.value = String(f);
      show(f);
      if (f >= frames - 1) { clearInterval(timer); timer = null; play.textContent = "Play"; }
    }, 40);
  });
  label.textContent = "t = " + motion.times[0].toFixed(3) + " s (" + motion.label + ")";
  document.body.setAttribute("data-slider-frames", String(frames));
})();
"""


# ----------------------------------------------------------------- images
def _png_bytes(image) -> bytes:
    if isinstance(image, (bytes, bytearray)):
        return bytes(image)
    return Path(image).read_bytes()


def _render_images(runs, images, torque_limits) -> dict[str, bytes]:
    images = dict(images or {})
    unknown = set(images) - set(_CAPTIONS)
    if unknown:
        raise ArgumentError(f"images may have the keys {sorted(_CAPTIONS)}, got {sorted(unknown)}")
    out = {}
    for name, draw in (
        ("path", plot.path_figure),
        ("errors", plot.errors_figure),
        ("torques", lambda r, f: plot.torques_figure(r, f, limits=torque_limits)),
    ):
        if images.get(name) is not None:
            out[name] = _png_bytes(images[name])
            continue
        buf = io.BytesIO()
        draw(runs, buf)
        out[name] = buf.getvalue()
    for name, data in out.items():
        if not data.startswith(b"\x89PNG\r\n\x1a\n"):
            raise ArgumentError(f"images[{name!r}] is not a PNG")
    return out


# ----------------------------------------------------------------- the page
@fill
def write_html(
    out_path: str | os.PathLike[str],
    runs: Sequence[Any],
    scenario_text: str,
    title: str,
    images: dict[str, Any] | None = None,
    torque_limits: ArrayLike | None = None,
    *,
    meshes: bool | RobotMeshes | None = None,
    triad_every: int | bool | None = None,
) -> Path:
    """Write ``report.html``: one self-contained page for ``runs``.

    Parameters
    ----------
    out_path : str or os.PathLike
        The HTML file; its folder is created.
    runs : sequence of run
        See :mod:`chasles.plot`.
    scenario_text : str
        The scenario that produced the runs (e.g. the TOML file), shown
        verbatim in a ``<pre>``.
    title : str
        Page title and heading.
    images : dict, optional
        ``{"path": ..., "errors": ..., "torques": ...}``: PNG file names or
        bytes already drawn by :mod:`chasles.plot`; missing ones are drawn
        in memory.
    torque_limits : array_like, shape (n,), optional
        Passed to :func:`chasles.plot.torques_figure` when it draws.
    meshes : None, False or chasles.meshes.RobotMeshes
        How the robot is drawn (:func:`path3d_figure`).
    triad_every : int, False or None
        Samples between two tool-frame triads (:func:`path3d_figure`).

    %(returns_out_path)s

    Raises
    ------
    chasles.errors.ArgumentError
        On bad ``runs`` (see :func:`chasles.plot.as_runs`) or an image that
        is not a PNG.
    chasles.errors.ArgumentTypeError
        On a scenario or title that is not a ``str`` (also a ``ValueError``
        and a ``TypeError``).
    """
    if not isinstance(scenario_text, str):
        raise ArgumentTypeError(f"scenario_text must be a str, got {type(scenario_text).__name__}")
    if not isinstance(title, str):
        raise ArgumentTypeError(f"title must be a str, got {type(title).__name__}")
    runs = plot.as_runs(runs)
    summaries = _summaries(runs)
    pngs = _render_images(runs, images, torque_limits)
    fig_json = _json_for_script(path3d_figure(runs, meshes=meshes, triad_every=triad_every).to_json())
    motion_json = _json_for_script(json.dumps(_motions(runs), allow_nan=False))
    metrics_json = _json_for_script(
        json.dumps(
            [{"label": r.label, "summary": _finite_or_none(s)} for r, s in zip(runs, summaries, strict=True)],
            allow_nan=False,
        )
    )
    figures = "\n".join(
        f'<figure id="figure-{name}"><img alt="{name}.png" '
        f'src="data:image/png;base64,{base64.b64encode(data).decode("ascii")}">'
        f"<figcaption>{html.escape(_CAPTIONS[name])}</figcaption></figure>"
        for name, data in pngs.items()
    )
    page = _page(
        runs, title, _metrics_table(runs, summaries), figures, scenario_text, metrics_json, fig_json, motion_json
    )
    out = _output_file(out_path)
    out.write_text(page, encoding="utf-8")
    return out


def _page(runs, title, table, figures, scenario_text, metrics_json, fig_json, motion_json) -> str:
    """The HTML of the page: metrics table, 3D view with its slider, figures, scenario, data and scripts."""
    from plotly.offline import get_plotlyjs

    from .._version import __version__

    described = "; ".join(dict.fromkeys(plot._describe_path(p) for p in plot._unique_paths(runs)))  # each once
    robots = ", ".join(dict.fromkeys(str(getattr(r.robot, "name", "robot")) for r in runs))
    esc = html.escape
    return f"""<!DOCTYPE html>
<html lang="en" data-js-errors="0">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="chasles {esc(__version__)}">
<title>{esc(title)}</title>
<style>{_CSS}</style>
<script type="text/javascript">{_WATCH}</script>
</head>
<body data-plot-status="pending">
<h1>{esc(title)}</h1>
<p class="meta">{esc(described)} &middot; plant: {esc(robots)} &middot; {len(runs)} run{"s" if len(runs) != 1 else ""}
&middot; chasles {esc(__version__)}</p>

<h2 id="metrics">Metrics</h2>
{table}
<p class="note">Errors are measured against the commanded pose <i>g<sub>d</sub>(t)</i> and twist
<i>V<sub>d</sub>(t)</i> at each sample; the best value of each row where lower is better is shaded, among
the runs whose status is ok only.</p>

<h2 id="path3d">Tool path in 3D</h2>
<p class="note">Drag to rotate, scroll to zoom, click a legend entry to hide it; the slider and Play move the
robot and its tool frame along the chosen run in real time. (Needs WebGL; the same scene is drawn as a picture
below.)</p>
<div id="chasles-path3d"></div>
<div class="slider"><select id="chasles-run" aria-label="run"></select><button type="button" id="chasles-play">Play</button>
<input type="range" id="chasles-time" min="0" max="0" value="0" step="1" aria-label="time">
<output id="chasles-time-label">t = 0 s</output></div>

<h2 id="figures">Figures</h2>
{figures}

<h2 id="scenario">Scenario</h2>
<pre id="chasles-scenario">{esc(scenario_text)}</pre>

<script type="application/json" id="chasles-metrics">{metrics_json}</script>
<script type="application/json" id="chasles-path3d-data">{fig_json}</script>
<script type="application/json" id="chasles-motion">{motion_json}</script>
<script type="text/javascript">{get_plotlyjs()}</script>
<script type="text/javascript">{_BOOT}</script>
<script type="text/javascript">{_SLIDER}</script>
</body>
</html>
"""
