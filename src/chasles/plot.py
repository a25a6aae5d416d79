"""Pictures of closed-loop runs: the tool path in 3D, errors and torques against time, an animation.

Every function takes ``runs``: a sequence of runs, each an object or a dict
with

- ``label`` (str): the name in legends;
- ``result`` (:class:`~chasles.simulate.SimulationResult`);
- ``robot`` (:class:`~chasles.SerialRobot`): the plant robot;
- ``path`` (:class:`~chasles.paths.ScrewPath`): the commanded motion;
- ``summary`` (dict, optional): :func:`chasles.metrics.summary` of the run.

Figures are drawn on a bare :class:`matplotlib.figure.Figure` with the Agg
canvas, so nothing needs a display and the user's pyplot state is left alone.
matplotlib is imported only when a picture is drawn. ``out_path`` may be a
file name or a binary file object (PNG is written to it).

Examples
--------
>>> import numpy as np
>>> from chasles import SerialRobot, se3
>>> from chasles.plot import arm_points
>>> robot = SerialRobot.from_screws(
...     [se3.screw([0, 0, 1], [0, 0, 0]), se3.screw([0, 0, 1], [1, 0, 0])],
...     home_pose=np.array([[1, 0, 0, 2], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]),
... )
>>> arm_points(robot, [0.0, np.pi / 2]).round(12).tolist()   # base, joint 1, joint 2, tool
[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]]
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from . import metrics
from .scenario import Run

__all__ = [
    "DPI",
    "FIGURE_SIZES",
    "Run",
    "animate",
    "arm_points",
    "as_runs",
    "commanded_positions",
    "errors_figure",
    "path_figure",
    "plot_sweep",
    "screw_axis_segment",
    "torques_figure",
]

#: Dots per inch of every PNG; pixel size = ``FIGURE_SIZES[name] * DPI``.
DPI = 100
#: Figure sizes in inches: ``path`` 1300 x 650 px, ``errors`` 1000 x 850 px, ``torques`` 1200 x 700 px.
FIGURE_SIZES = {"path": (13.0, 6.5), "errors": (10.0, 8.5), "torques": (12.0, 7.0), "animation": (6.4, 5.6)}

# Colours of the commanded curve, the screw axis and the arm.
_COMMANDED = "#222222"
_AXIS = "#8a8a8a"
_ARM = "#4d4d4d"
_LIMIT = "#c0392b"


def as_runs(runs) -> list[Run]:
    """Check ``runs`` and return them as :class:`Run` objects.

    Parameters
    ----------
    runs : sequence of object or dict
        Each with ``label``, ``result``, ``robot``, ``path`` and optionally
        ``summary`` (attributes or keys).

    Returns
    -------
    list of Run
        One per entry, in order.

    Raises
    ------
    ValueError
        If ``runs`` is empty, an entry lacks a field, or a result has no
        samples.
    """
    if isinstance(runs, (dict, Run)) or not hasattr(runs, "__iter__"):
        runs = [runs]
    out = []
    for k, run in enumerate(runs):
        values = {}
        if isinstance(run, Run):
            out.append(run)
            continue
        for name in ("label", "result", "robot", "path", "summary"):
            if isinstance(run, dict):
                value = run.get(name)
            else:
                value = getattr(run, name, None)
            if value is None and name != "summary":
                raise ValueError(f"runs[{k}] has no {name!r}; each run needs label, result, robot and path")
            values[name] = value
        result = values["result"]
        if len(np.atleast_1d(getattr(result, "t", []))) == 0:
            raise ValueError(f"runs[{k}] ({values['label']!r}) has a result with no samples")
        values["label"] = str(values["label"])
        out.append(Run(**values))
    if not out:
        raise ValueError("runs must hold at least one run")
    return out


# ------------------------------------------------------------------ geometry
def _home_joint_points(robot) -> list[np.ndarray]:
    """A point on each home joint axis, each the one nearest the previous point (base origin first)."""
    points = []
    previous = np.zeros(3)
    for s in np.asarray(robot.screws, dtype=float):
        w, v = s[:3], s[3:]
        nw = float(np.linalg.norm(w))
        if nw == 0.0:  # prismatic: the sliding link starts where the previous one ended
            point = previous
        else:
            u = w / nw
            r = np.cross(u, v / nw)  # the point of the axis nearest the origin (any pitch)
            point = r + ((previous - r) @ u) * u
        points.append(point)
        previous = point
    return points


def arm_points(robot, q) -> np.ndarray:
    """The stick figure of the arm: base origin, a point on each joint axis, tool origin.

    The point of joint ``i`` lies on its home axis (the one nearest the
    previous joint's point, so offsets along parallel axes are skipped; a
    prismatic joint reuses the previous point) and is carried by
    ``link_poses(q)[i - 1]`` (the identity for ``i = 0``).

    Parameters
    ----------
    robot : SerialRobot
        The robot to draw.
    q : array_like, shape (..., n)
        rad (m for prismatic joints).

    Returns
    -------
    numpy.ndarray, shape (..., n + 2, 3)
        m, base frame.
    """
    q = robot.check_configuration(q)
    home = np.array(_home_joint_points(robot))  # (n, 3)
    P = robot.link_poses(q)  # (..., n, 4, 4)
    carriers = np.concatenate([np.broadcast_to(np.eye(4), P.shape[:-3] + (1, 4, 4)), P[..., :-1, :, :]], axis=-3)
    joints = np.einsum("...kij,kj->...ki", carriers[..., :3, :3], home) + carriers[..., :3, 3]
    tool = robot.fk(q)[..., :3, 3]
    base = np.zeros(q.shape[:-1] + (1, 3))
    return np.concatenate([base, joints, tool[..., None, :]], axis=-2)


def commanded_positions(path, t0: float, t1: float, num: int = 400) -> np.ndarray:
    """Positions of the commanded tool origin ``g_d(t)[:3, 3]`` at ``num`` times in ``[t0, t1]``; (num, 3), m.

    Parameters
    ----------
    path : chasles.paths.ScrewPath
        The desired motion (anything with ``poses(times)``).
    t0 : float
        First time, s.
    t1 : float
        Last time, s.
    num : int
        Number of evenly spaced times, ends included.

    Returns
    -------
    numpy.ndarray, shape (num, 3)
        Desired tool origins, base frame, m.
    """
    times = np.linspace(float(t0), float(t1), int(num))
    return path.poses(times)[:, :3, 3]


def screw_axis_segment(path, points, margin: float = 0.15) -> np.ndarray:
    """The part of the path's screw axis beside ``points``: endpoints, shape (2, 3), m.

    For a rotation or helix the axis is the line along ``omega`` through
    ``omega x v / |omega|^2``; for a pure translation it is the line the tool
    origin travels. The segment spans the projections of ``points`` on the
    axis, lengthened by ``margin`` of its length (at least 5 cm) at each end.

    Parameters
    ----------
    path : chasles.paths.ScrewPath
        The desired motion: its ``screw`` (6,), spatial, and ``start_pose``.
    points : array_like, shape (k, 3)
        Points to span, base frame, m (e.g. :func:`commanded_positions`).
    margin : float
        Lengthening at each end, as a fraction of the spanned length.

    Returns
    -------
    numpy.ndarray, shape (2, 3)
        The two endpoints of the segment, base frame, m.
    """
    s = np.asarray(path.screw, dtype=float)
    w, v = s[:3], s[3:]
    nw = float(np.linalg.norm(w))
    if nw == 0.0:
        d = v / np.linalg.norm(v)
        r = np.asarray(path.start_pose, dtype=float)[:3, 3]
    else:
        d = w / nw
        r = np.cross(w, v) / nw**2
    u = (np.asarray(points, dtype=float).reshape(-1, 3) - r) @ d
    lo, hi = float(u.min()), float(u.max())
    pad = max(margin * (hi - lo), 0.05)
    return np.array([r + (lo - pad) * d, r + (hi + pad) * d])


def _time_span(runs, path) -> tuple[float, float]:
    spans = [(r.result.t[0], r.result.t[-1]) for r in runs if r.path is path]
    return float(min(a for a, _ in spans)), float(max(b for _, b in spans))


def _unique_paths(runs) -> list:
    seen = []
    for r in runs:
        if not any(r.path is p for p in seen):
            seen.append(r.path)
    return seen


def _describe_path(path) -> str:
    kind = getattr(path, "kind", "path")
    p = dict(getattr(path, "params", None) or {})
    if kind == "helix":
        return f"helix, pitch {p.get('pitch', path.pitch):.4g} m/rad, {p.get('rate', np.nan):.3g} rad/s"
    if kind == "circle":
        return f"circle, {p.get('rate', np.nan):.3g} rad/s"
    if kind == "line":
        return f"line, {abs(p.get('speed', np.nan)):.3g} m/s"
    if kind == "pose_to_pose":
        return f"pose to pose, {p.get('duration', np.nan):.3g} s, {p.get('timing', '')} timing"
    return str(kind).replace("_", " ")


def _stop_note(run) -> str:
    """The legend's mark of a run whose verdict is not "ok": the status, and where the engine stopped it."""
    result = run.result
    status = run.status if isinstance(run, Run) else getattr(result, "status", "ok")
    if status == "ok":
        return ""
    if getattr(result, "status", "ok") != "ok":
        return f" [{status}: stopped at t = {result.t[-1]:.3f} s]"
    return f" [{status}]"


def _colours(k: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(k)]


# ------------------------------------------------------------------ figures
def _figure(name: str):
    from matplotlib.figure import Figure

    return Figure(figsize=FIGURE_SIZES[name], dpi=DPI)


def _save(fig, out_path):
    """Save ``fig`` as PNG at :data:`DPI` to a file name or a binary file object; return what was given."""
    target = out_path
    if isinstance(out_path, (str, os.PathLike)):
        target = Path(out_path)
        target.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(target, format="png", dpi=DPI, facecolor="white")
    return target


def _equal_limits(ax, points, pad: float = 0.05) -> None:
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * max(float(np.max(hi - lo)), 1e-3) * (1.0 + pad)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))


def _label_3d(ax, title: str) -> None:
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title, fontsize=11)
    ax.view_init(elev=24, azim=-58)


def _draw_reference(ax, runs, with_labels: bool = True) -> list[np.ndarray]:
    """Commanded curves and screw axes of every path; returns the points drawn."""
    drawn = []
    for k, path in enumerate(_unique_paths(runs)):
        t0, t1 = _time_span(runs, path)
        curve = commanded_positions(path, t0, t1)
        axis = screw_axis_segment(path, curve)
        first = with_labels and k == 0
        ax.plot(*curve.T, color=_COMMANDED, ls="--", lw=1.4, label="commanded" if first else None, zorder=3)
        ax.plot(*axis.T, color=_AXIS, ls="-.", lw=1.2, label="screw axis" if first else None)
        drawn += [curve, axis]
    return drawn


def _draw_tool_paths(ax, runs, colours) -> list[np.ndarray]:
    drawn = []
    for run, colour in zip(runs, colours, strict=True):
        p = run.result.poses[:, :3, 3]
        ax.plot(*p.T, color=colour, lw=2.0, label=run.label + _stop_note(run), zorder=4)
        ax.scatter(*p[0], color=colour, s=18, marker="o", depthshade=False)
        ax.scatter(*p[-1], color=colour, s=26, marker="X", depthshade=False)
        drawn.append(p)
    return drawn


def _snapshot_indices(m: int, instants: int) -> np.ndarray:
    return np.unique(np.linspace(0, m - 1, max(int(instants), 1)).round().astype(int))


def path_figure(runs, out_path, instants: int = 4):
    """Write ``path.png``: the tool path of each run against the commanded curve and its screw axis.

    Left: the whole scene with the arm (of the first run) drawn at
    ``instants`` times, darker as time goes on; right: a close-up of the
    paths. Both panels have equal scales on x, y and z. Each run starts at a
    dot and ends at a cross.

    Parameters
    ----------
    runs : sequence of run
        See the module docstring.
    out_path : str, os.PathLike or binary file
        Where the PNG goes (:data:`FIGURE_SIZES` ``["path"]`` at :data:`DPI`).
    instants : int
        How many arm poses to draw.

    Returns
    -------
    pathlib.Path or the file object given
    """
    runs = as_runs(runs)
    colours = _colours(len(runs))
    fig = _figure("path")
    whole = fig.add_subplot(1, 2, 1, projection="3d")
    close = fig.add_subplot(1, 2, 2, projection="3d")

    first = runs[0]
    idx = _snapshot_indices(len(first.result.t), instants)
    sticks = arm_points(first.robot, first.result.q[idx])
    shades = np.linspace(0.35, 1.0, len(idx))
    times = ", ".join(f"{first.result.t[i]:.2f}" for i in idx)
    for k, (stick, shade) in enumerate(zip(sticks, shades, strict=True)):
        label = f"arm at t = {times} s" if k == len(idx) - 1 else None
        whole.plot(*stick.T, color=_ARM, alpha=float(shade), lw=2.4, marker="o", ms=3.5, label=label, zorder=2)
    drawn = _draw_reference(whole, runs) + _draw_tool_paths(whole, runs, colours) + [sticks.reshape(-1, 3)]
    _equal_limits(whole, np.concatenate(drawn))
    _label_3d(whole, "Arm and tool path")

    near = _draw_reference(close, runs, with_labels=False)
    near_tool = _draw_tool_paths(close, runs, colours)
    curves = np.concatenate([near[i] for i in range(0, len(near), 2)] + near_tool)
    _equal_limits(close, curves, pad=0.15)
    _label_3d(close, "Close-up of the tool path")

    handles, labels = whole.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 3), fontsize=9, frameon=False)
    described = "; ".join(_describe_path(p) for p in _unique_paths(runs))
    fig.suptitle(f"Tool path: {described}", fontsize=13)
    fig.subplots_adjust(left=0.01, right=0.97, bottom=0.13, top=0.9, wspace=0.08)
    return _save(fig, out_path)


def _positive_or_nan(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return np.where(x > 0, x, np.nan)


def _log_limits(values, decades: float = 6.0) -> tuple[float, float]:
    """Log-axis limits for ``values`` (> 0), spanning at most ``decades`` below the peak.

    A run that starts exactly on the path has a first error near round-off;
    it must not stretch the axis over fifteen decades.
    """
    top = float(np.max(values))
    bottom = max(float(np.min(values)), top * 10.0**-decades)
    bottom = min(bottom, top / 10.0)
    return 10 ** np.floor(np.log10(bottom)), 10 ** np.ceil(np.log10(top) + 0.05)


def errors_figure(runs, out_path):
    """Write ``errors.png``: twist, position and orientation error against time, log scale.

    Twist error ``|V - V_d|`` (Euclidean norm of the 6-vector, rad/s and m/s
    mixed), position error of the tool origin in mm and orientation error in
    degrees (:mod:`chasles.metrics`), one line per run. Zero errors (log
    scale) are left out, and each axis spans at most six decades below its
    peak; a run that stopped early ends with a cross.

    Parameters
    ----------
    runs : sequence of run
        The runs to draw, as accepted by :func:`as_runs`.
    out_path : str, os.PathLike or binary file
        :data:`FIGURE_SIZES` ``["errors"]`` at :data:`DPI`.

    Returns
    -------
    pathlib.Path or the file object given
    """
    runs = as_runs(runs)
    colours = _colours(len(runs))
    fig = _figure("errors")
    axes = fig.subplots(3, 1, sharex=True)
    rows = [
        ("Twist error", r"$|V - V_d|$ (rad/s, m/s)", lambda r: metrics.twist_error(r.result, r.path)),
        ("Position error", "tool origin (mm)", lambda r: metrics.position_error(r.result, r.path)),
        ("Orientation error", "rotation angle (deg)", lambda r: metrics.orientation_error(r.result, r.path)),
    ]
    for ax, (title, ylabel, value) in zip(axes, rows, strict=True):
        values = []
        for run, colour in zip(runs, colours, strict=True):
            y = _positive_or_nan(value(run))
            t = run.result.t
            ax.plot(t, y, color=colour, lw=1.6, label=run.label + _stop_note(run))
            if run.result.status != "ok" and len(y) and np.isfinite(y[-1]):
                ax.plot(t[-1], y[-1], color=colour, marker="X", ms=8)
            values.append(y[np.isfinite(y)])
        values = np.concatenate(values)
        if len(values):
            ax.set_yscale("log")
            ax.set_ylim(*_log_limits(values))
        else:
            ax.text(0.5, 0.5, "zero throughout", transform=ax.transAxes, ha="center", va="center", color="0.4")
        ax.set_title(title, fontsize=11, loc="left")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="major", alpha=0.35)
        ax.grid(True, which="minor", alpha=0.12)
    axes[-1].set_xlabel("time (s)")
    axes[0].legend(loc="best", fontsize=9, framealpha=0.85)
    fig.suptitle("Tracking errors against the commanded screw motion", fontsize=13)
    fig.tight_layout()
    return _save(fig, out_path)


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return int(np.ceil(n / cols)), cols


def torques_figure(runs, out_path, limits=None):
    """Write ``torques.png``: each joint's torque against time, one panel per joint, one line per run.

    Parameters
    ----------
    runs : sequence of run
        The runs to draw, as accepted by :func:`as_runs`.
    out_path : str, os.PathLike or binary file
        :data:`FIGURE_SIZES` ``["torques"]`` at :data:`DPI`.
    limits : array_like, shape (n,), optional
        Torque limits, N m (N for prismatic joints), drawn as dashed lines at
        ``+-limit`` where finite. Default: the first run's
        ``robot.effort_limits``.

    Returns
    -------
    pathlib.Path or the file object given
    """
    runs = as_runs(runs)
    robot = runs[0].robot
    n = robot.n
    for run in runs:
        if run.result.tau.shape[1] != n:
            raise ValueError(f"every run must have {n} joints; {run.label!r} has {run.result.tau.shape[1]}")
    lim = np.asarray(robot.effort_limits if limits is None else limits, dtype=float)
    if lim.ndim == 0:
        lim = np.full(n, float(lim))
    if lim.shape != (n,):
        raise ValueError(f"limits must hold {n} values (one per joint), got shape {lim.shape}")
    colours = _colours(len(runs))
    fig = _figure("torques")
    rows, cols = _grid(n)
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, squeeze=False)).ravel()
    for j in range(n):
        ax = axes[j]
        for run, colour in zip(runs, colours, strict=True):
            ax.plot(run.result.t, run.result.tau[:, j], color=colour, lw=1.3, label=run.label)
        if np.isfinite(lim[j]) and lim[j] > 0:
            for sign in (1.0, -1.0):
                ax.axhline(sign * lim[j], color=_LIMIT, ls="--", lw=1.3)
        unit = "N" if robot.joint_types[j] == "prismatic" else "N m"
        ax.set_title(f"joint {j + 1} ({robot.joint_names[j]})", fontsize=10)
        ax.set_ylabel(f"torque ({unit})" if unit == "N m" else f"force ({unit})")
        ax.grid(True, alpha=0.35)
        if j >= n - cols:
            ax.set_xlabel("time (s)")
    for k, ax in enumerate(axes[n:], start=n):
        ax.set_visible(False)
        axes[k - cols].xaxis.set_tick_params(labelbottom=True)  # the panel above is now the lowest
    handles, labels = axes[0].get_legend_handles_labels()
    if np.any(np.isfinite(lim) & (lim > 0)):
        from matplotlib.lines import Line2D

        handles.append(Line2D([], [], color=_LIMIT, ls="--", lw=1.3))
        labels.append("torque limit")
    fig.legend(handles, labels, loc="lower center", ncol=min(len(labels), 4), fontsize=9, frameon=False)
    fig.suptitle("Joint torques", fontsize=13)
    fig.tight_layout(rect=(0, 0.06, 1, 0.97))
    return _save(fig, out_path)


def animate(run, out_path, fps: int = 25, frames: int = 60, dpi: int = 80):
    """Write an animation of the arm following the path: GIF (Pillow) or MP4 (needs ffmpeg).

    The arm, the trail of its tool and the commanded curve with its screw
    axis; ``frames`` frames evenly spread over the run, played at ``fps``
    (default 60 frames at 25 fps: 2.4 s).

    Parameters
    ----------
    run : run
        One run (see the module docstring), or a sequence whose first is drawn.
    out_path : str or os.PathLike
        Ends in ``.gif`` or ``.mp4``.
    fps : int
        Frames per second, positive.
    frames : int
        Number of frames, at least 2 (fewer if the run has fewer samples).
    dpi : int
        Resolution: the frame is ``FIGURE_SIZES["animation"] * dpi`` pixels.

    Returns
    -------
    pathlib.Path
    """
    from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter

    run = as_runs(run)[0]
    out = Path(out_path)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"out_path must end in .gif or .mp4, got {str(out_path)!r}")
    if int(fps) <= 0:
        raise ValueError(f"fps must be a positive integer, got {fps!r}")
    if int(frames) < 2:
        raise ValueError(f"frames must be at least 2, got {frames!r}")
    if suffix == ".mp4" and not FFMpegWriter.isAvailable():
        raise ValueError("writing .mp4 needs ffmpeg on the PATH; write a .gif instead")
    result = run.result
    idx = _snapshot_indices(len(result.t), int(frames))
    sticks = arm_points(run.robot, result.q[idx])
    tool = result.poses[:, :3, 3]

    from matplotlib.figure import Figure

    fig = Figure(figsize=FIGURE_SIZES["animation"], dpi=int(dpi))
    ax = fig.add_subplot(projection="3d")
    drawn = _draw_reference(ax, [run])
    _equal_limits(ax, np.concatenate(drawn + [sticks.reshape(-1, 3), tool]))
    _label_3d(ax, f"{run.label}: {_describe_path(run.path)}")
    (arm,) = ax.plot([], [], [], color=_ARM, lw=2.6, marker="o", ms=4, label="arm")
    (trail,) = ax.plot([], [], [], color=_colours(1)[0], lw=2.0, label="tool")
    clock = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    fig.subplots_adjust(left=0.0, right=0.95, bottom=0.03, top=0.93)

    def draw(k):
        stick = sticks[k]
        arm.set_data_3d(stick[:, 0], stick[:, 1], stick[:, 2])
        upto = tool[: idx[k] + 1]
        trail.set_data_3d(upto[:, 0], upto[:, 1], upto[:, 2])
        clock.set_text(f"t = {result.t[idx[k]]:.2f} s")
        return arm, trail, clock

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = PillowWriter(fps=int(fps)) if suffix == ".gif" else FFMpegWriter(fps=int(fps))
    anim.save(str(out), writer=writer, dpi=int(dpi))
    return out


# ------------------------------------------------------------------ sweeps
def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(text)).strip("_")


def plot_sweep(rows, out_dir, metric: str = "position_rms_mm") -> list[Path]:
    """Error against payload per controller: one PNG per robot, parameter set (and engine).

    One panel per control rate; one line per controller through the median of
    ``metric`` over the other swept keys (payload position, friction, noise,
    torque limits, seeds) of the runs whose verdict is ``ok``; the others
    are drawn as crosses, runs that raised are left out. Needs matplotlib.

    Parameters
    ----------
    rows : list of dict
        A sweep table (:func:`run_sweep`, :func:`read_table`).
    out_dir : str or pathlib.Path
        Directory the PNG files are written to (created if missing).
    metric : str
        One of :data:`METRICS`; default the position RMS, mm (log scale).

    Returns
    -------
    list of pathlib.Path
        The PNG files written.
    """
    from matplotlib.figure import Figure

    from .sweep import METRICS

    if metric not in METRICS:
        raise ValueError(f"metric must be one of {METRICS}, got {metric!r}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    engines = sorted({r["engine"] for r in rows})
    groups = {}
    for r in rows:
        groups.setdefault((r["robot"], r["parameters"], r["engine"]), []).append(r)
    written = []
    for (robot, params, engine), group in sorted(groups.items()):
        rates = sorted({r["control_rate"] for r in group})
        controllers = list(dict.fromkeys(r["controller"] for r in group))
        fig = Figure(figsize=(4.2 * len(rates) + 1.8, 4.0), layout="constrained")
        axes = fig.subplots(1, len(rates), squeeze=False, sharey=True)[0]
        colours = [f"C{i % 10}" for i in range(len(controllers))]
        # Laws that give the same numbers overlap: tell them apart by marker and dash too.
        markers = ["o", "s", "^", "D", "v", "P", "*", "h"]
        dashes = ["-", "--", "-.", ":"]
        for ax, rate in zip(axes, rates, strict=True):
            for i, (ctrl, colour) in enumerate(zip(controllers, colours, strict=True)):
                mine = [r for r in group if r["controller"] == ctrl and r["control_rate"] == rate]
                masses = sorted({r["payload_mass"] for r in mine})
                good, bad = [], []
                for m in masses:
                    at = [r for r in mine if r["payload_mass"] == m and np.isfinite(r[metric])]
                    ok = [r[metric] for r in at if r["status"] == "ok"]
                    if ok:
                        good.append((m, float(np.median(ok))))
                    bad += [(m, r[metric]) for r in at if r["status"] != "ok"]
                if good:
                    style = dict(marker=markers[i % len(markers)], linestyle=dashes[i % len(dashes)])
                    ax.plot(*zip(*good, strict=True), color=colour, label=ctrl, ms=5, mfc="none", **style)
                if bad:  # labelled here when the law has no finished run to draw a line through
                    label = "_nolegend_" if good else f"{ctrl} (verdict not ok)"
                    ax.plot(*zip(*bad, strict=True), "x", color=colour, ms=8, mew=2, label=label)
            ax.set_yscale("log")
            ax.set_xlabel("payload mass, kg (unknown to the model)")
            ax.set_title(f"{rate:g} Hz")
            ax.grid(True, which="both", alpha=0.3)
        axes[0].set_ylabel(metric.replace("_", " "))
        handles, labels = axes[0].get_legend_handles_labels()
        for ax in axes[1:]:
            for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                if lab not in labels:
                    handles.append(h)
                    labels.append(lab)
        fig.legend(handles, labels, loc="outside right center", fontsize="small")
        plant = "model's own parameters" if params == "model" else f"{params} plant"
        fig.suptitle(f"{robot}: {plant}" + (f", {engine}" if len(engines) > 1 else "") + " (x: verdict not ok)")
        name = "_".join(_slug(x) for x in (robot, params) + ((engine,) if len(engines) > 1 else ())) + ".png"
        fig.savefig(out_dir / name, dpi=110)
        written.append(out_dir / name)
    return written
