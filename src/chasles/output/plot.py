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

The robot is drawn with its URDF meshes, or solids made from its kinematics
(:mod:`chasles.meshes`), the tool frame as triads (x red, y green, z blue),
the commanded path dashed and on top with its start, end and screw axis
(with its pitch); lines that would hide one another are called out.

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
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._docstrings import fill
from ..errors import ArgumentError, ArgumentTypeError, MissingExtraError
from ..scenario.spec import Run
from ..sim import metrics

if TYPE_CHECKING:
    from chasles.model.meshes import RobotMeshes
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath

__all__ = [
    "ANIMATION_BUDGET",
    "DPI",
    "FIGURE_SIZES",
    "PICTURE_BUDGET",
    "TRIAD_COLOURS",
    "Run",
    "animate",
    "arm_points",
    "as_runs",
    "commanded_positions",
    "errors_figure",
    "frame_times",
    "gif_durations",
    "identical_to",
    "path_figure",
    "plot_sweep",
    "screw_axis_segment",
    "torques_figure",
    "triad_segments",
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


def as_runs(runs: Sequence[Any] | dict[str, Any]) -> list[Run]:
    """Check ``runs`` and return them as :class:`Run` objects.

    Parameters
    ----------
    runs : sequence of object or dict
        Each with ``label``, ``result``, ``robot``, ``path`` and optionally
        ``summary`` and ``obstacles`` (attributes or keys).

    Returns
    -------
    list of Run
        One per entry, in order.

    Raises
    ------
    chasles.errors.ArgumentError
        If ``runs`` is empty, an entry lacks a field, or a result has no
        samples.
    """
    if isinstance(runs, (dict, Run)) or not hasattr(runs, "__iter__"):
        runs = [runs]
    out = []
    for k, run in enumerate(runs):
        values: dict[str, Any] = {}
        if isinstance(run, Run):
            out.append(run)
            continue
        for name in ("label", "result", "robot", "path", "summary", "obstacles"):
            if isinstance(run, dict):
                value = run.get(name)
            else:
                value = getattr(run, name, None)
            if name == "obstacles":
                value = tuple(value or ())
            if value is None and name != "summary":
                raise ArgumentError(f"runs[{k}] has no {name!r}; each run needs label, result, robot and path")
            values[name] = value
        result = values["result"]
        if len(np.atleast_1d(getattr(result, "t", []))) == 0:
            raise ArgumentError(f"runs[{k}] ({values['label']!r}) has a result with no samples")
        values["label"] = str(values["label"])
        out.append(Run(**values))
    if not out:
        raise ArgumentError("runs must hold at least one run")
    return out


# ------------------------------------------------------------------ geometry
def _home_joint_points(robot) -> np.ndarray:
    """A point on each home joint axis, each the one nearest the previous point (base origin first)."""
    from ..model.meshes import home_joint_points

    return home_joint_points(robot)


def arm_points(robot: SerialRobot, q: ArrayLike) -> np.ndarray:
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


def commanded_positions(path: ScrewPath, t0: float, t1: float, num: int = 400) -> np.ndarray:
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


def screw_axis_segment(path: ScrewPath, points: ArrayLike, margin: float = 0.15) -> np.ndarray:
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
    seen: list = []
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


# tab10 with its blue, green and red last: those are the tool frame's z, y and x axes.
_RUN_ORDER = (1, 4, 9, 5, 6, 8, 7, 0, 2, 3)


def _colours(k: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(_RUN_ORDER[i % 10]) for i in range(k)]


# ------------------------------------------------------------------ figures
def _figure(name: str):
    from matplotlib.figure import Figure

    return Figure(figsize=FIGURE_SIZES[name], dpi=DPI)


def _runs_figure(runs, name: str):
    """``runs`` through :func:`as_runs`, a colour per run and the empty figure ``name``."""
    runs = as_runs(runs)
    return runs, _colours(len(runs)), _figure(name)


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


def _pitch_label(path) -> str:
    s = np.asarray(path.screw, dtype=float)
    nw = float(np.linalg.norm(s[:3]))
    if nw == 0.0:
        return "screw axis (pure translation)"
    pitch = float(s[:3] @ s[3:]) / nw**2
    return f"screw axis, pitch {pitch:.3g} m/rad" if abs(pitch) > 1e-12 else "screw axis, pitch 0 (rotation)"


def _triad_length(points) -> float:
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    return 0.07 * max(float(np.max(np.ptp(pts, axis=0))), 0.05)


def triad_segments(poses: ArrayLike, length: float) -> np.ndarray:
    """The three axes of each frame as line segments: shape (3, k, 2, 3), axis x, y, z first, m.

    Parameters
    ----------
    poses : array_like, shape (k, 4, 4)
        Frames in the base frame.
    length : float
        Length of each drawn axis, m.

    Returns
    -------
    numpy.ndarray, shape (3, k, 2, 3)
        ``[a, i]``: the origin of frame ``i`` and the tip of its axis ``a``.
    """
    g = np.asarray(poses, dtype=float).reshape(-1, 4, 4)
    origin = g[:, :3, 3]
    out = np.empty((3, len(g), 2, 3))
    for a in range(3):
        out[a, :, 0] = origin
        out[a, :, 1] = origin + length * g[:, :3, a]
    return out


#: Colours of the tool frame's x, y and z axes.
TRIAD_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")


def _triad_indices(m: int, every) -> np.ndarray:
    """Samples that get a tool-frame triad: every ``every`` samples (default: eight along the run), last included."""
    step = max(1, (m - 1) // 8) if every is None else int(every)
    if step < 1:
        raise ArgumentError(f"triad_every must be a positive number of samples, got {every!r}")
    return np.unique(np.r_[np.arange(0, m, step), m - 1])


def _draw_triads(ax, poses, length, alpha=1.0, lw=1.3, label=None):
    for a, seg in enumerate(triad_segments(poses, length)):
        for k, (p0, p1) in enumerate(seg):
            ax.plot(
                *np.stack([p0, p1]).T, color=TRIAD_COLOURS[a], lw=lw, alpha=alpha, label=label if a == k == 0 else None
            )


def _commanded(runs):
    """(path, times, poses) of each commanded path, at 400 times over its runs' span."""
    out = []
    for path in _unique_paths(runs):
        t0, t1 = _time_span(runs, path)
        times = np.linspace(t0, t1, 400)
        out.append((path, times, path.poses(times)))
    return out


def _draw_reference(ax, runs, with_labels: bool = True, triad_every=None, length=None) -> list[np.ndarray]:
    """Commanded curves (dashed, drawn after everything else), screw axes, start/end marks and triads."""
    drawn = []
    for k, (path, _, poses) in enumerate(_commanded(runs)):
        curve = poses[:, :3, 3]
        first = with_labels and k == 0
        if getattr(path, "screw", None) is not None:  # a sequence of screws has no one axis to draw
            axis = screw_axis_segment(path, curve)
            label = _pitch_label(path) if with_labels else None
            ax.plot(*axis.T, color=_AXIS, ls="-.", lw=1.2, label=label, zorder=5)
        L = _triad_length(curve) if length is None else length
        if triad_every is not False:
            run = next(r for r in runs if r.path is path)
            idx = _triad_indices(len(run.result.t), triad_every)
            _draw_triads(ax, path.poses(run.result.t[idx]), L, alpha=0.45, lw=1.0)
        ax.plot(*curve.T, color="white", lw=3.4, zorder=8)  # a halo keeps the dashes readable over the runs
        ax.plot(*curve.T, color=_COMMANDED, ls=(0, (5, 3)), lw=1.8, label="commanded" if first else None, zorder=9)
        ax.scatter(*curve[0], color=_COMMANDED, s=34, marker="o", zorder=10, label="start" if first else None)
        ax.scatter(*curve[-1], color=_COMMANDED, s=40, marker="s", zorder=10, label="end" if first else None)
        drawn += [curve, axis] if getattr(path, "screw", None) is not None else [curve]
    return drawn


def _draw_tool_paths(ax, runs, colours, clip=None, triad_every=None, length=None, notes=None) -> list[np.ndarray]:
    drawn = []
    for run, colour in zip(runs, colours, strict=True):
        p = run.result.poses[:, :3, 3].copy()
        if clip is not None:  # points outside the box are not drawn
            lo, hi = clip
            p[np.any((p < lo) | (p > hi), axis=1)] = np.nan
        note = "" if notes is None else notes.get(run.label, "")
        ax.plot(*p.T, color=colour, lw=2.0, label=run.label + _stop_note(run) + note, zorder=6)
        if np.all(np.isfinite(p[0])):
            ax.scatter(*p[0], color=colour, s=18, marker="o", depthshade=False, zorder=7)
        if np.all(np.isfinite(p[-1])):
            ax.scatter(*p[-1], color=colour, s=26, marker="X", depthshade=False, zorder=7)
        if triad_every is not False and length is not None:
            idx = _triad_indices(len(p), triad_every)
            idx = idx[np.all(np.isfinite(p[idx]), axis=1)]
            _draw_triads(ax, run.result.poses[idx], length, alpha=0.95, lw=1.4)
        drawn.append(run.result.poses[:, :3, 3])
    return drawn


def _snapshot_indices(m: int, instants: int) -> np.ndarray:
    return np.unique(np.linspace(0, m - 1, max(int(instants), 1)).round().astype(int))


#: Triangle budget of the robot's meshes in ``path.png`` and in the animation.
PICTURE_BUDGET = 6000
ANIMATION_BUDGET = 2500


#: The mesh warnings already given (a missing mesh is reported once, not once per picture).
_WARNED: set = set()


def _robot_parts(robot, meshes, budget):
    """The parts to draw ``robot`` with (``meshes``: None for automatic, False for none, or a RobotMeshes)."""
    from ..model import meshes as meshes_module

    if meshes is False:
        return None
    if meshes is None:
        import warnings

        with warnings.catch_warnings(record=True) as caught:  # each picture loads them: warn once per process
            warnings.simplefilter("always")
            parts = meshes_module.robot_meshes(robot, budget=budget)
        for w in caught:
            if (w.category, str(w.message)) not in _WARNED:
                _WARNED.add((w.category, str(w.message)))
                warnings.warn(str(w.message), w.category, stacklevel=3)
        return parts
    if not isinstance(meshes, meshes_module.RobotMeshes):
        raise ArgumentTypeError(
            f"meshes must be None, False or a chasles.meshes.RobotMeshes, got {type(meshes).__name__}"
        )
    return meshes


def _shaded_triangles(parts, robot, q, light, alpha: float):
    """Triangles (f, 3, 3) of the robot at ``q`` and their shaded RGBA face colours (f, 4)."""
    tris, cols = [], []
    for V, F, rgba in parts.placed(robot, q):
        tri = V[F]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-300
        shade = 0.4 + 0.6 * np.abs(n @ light)
        c = np.clip(np.asarray(rgba[:3])[None, :] * shade[:, None], 0.0, 1.0)
        tris.append(tri)
        cols.append(np.c_[c, np.full(len(c), alpha * float(rgba[3]))])
    return np.concatenate(tris), np.concatenate(cols)


def _camera_light(elev: float = 24.0, azim: float = -58.0) -> np.ndarray:
    e, a = np.radians(elev + 20.0), np.radians(azim + 25.0)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _draw_robot(ax, parts, robot, q, alpha: float = 1.0, label=None):
    """The robot's meshes at ``q`` as one Poly3DCollection (depth-sorted within); returns its vertices."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tris, cols = _shaded_triangles(parts, robot, q, _camera_light(), alpha)
    coll = Poly3DCollection(tris, facecolors=cols, edgecolors="none", linewidths=0.0, label=label, zorder=1)
    ax.add_collection3d(coll)
    return tris.reshape(-1, 3)


def _near_and_far(runs, commanded) -> tuple[tuple[np.ndarray, np.ndarray], dict]:
    """The close-up box around the commanded paths and the runs that left it (label -> note)."""
    ref = np.concatenate([poses[:, :3, 3] for _, _, poses in commanded])
    lo, hi = ref.min(axis=0), ref.max(axis=0)
    pad = 0.35 * max(float(np.max(hi - lo)), 0.02)
    box = (lo - pad, hi + pad)
    notes = {}
    for run in runs:
        p = run.result.poses[:, :3, 3]
        if not np.all((p >= box[0]) & (p <= box[1])):
            peak = float(np.nanmax(metrics.position_error(run.result, run.path)))
            notes[run.label] = f" \u2014 diverged (peak {peak:.0f} mm), clipped in the close-up"
    # Tool paths closer than about a line width in the close-up are drawn on top of each other: say so.
    near = [r for r in runs if r.label not in notes]
    span = float(np.max(box[1] - box[0]))
    for k, run in enumerate(near):
        p = run.result.poses[:, :3, 3]
        for other in near[:k]:
            if other.label in notes or not np.array_equal(other.result.t, run.result.t):
                continue
            gap = np.linalg.norm(p - other.result.poses[:, :3, 3], axis=1)
            if np.all(gap <= 0.004 * span):
                notes[run.label] = f" \u2014 {'identical to' if np.all(gap == 0) else 'on top of'} {other.label}"
                break
    return box, notes


def path_figure(
    runs: Sequence[Any],
    out_path: Any,
    instants: int = 2,
    *,
    meshes: bool | RobotMeshes | None = None,
    triad_every: int | bool | None = None,
) -> Any:
    """Write ``path.png``: the robot, the tool path of each run, the commanded screw motion.

    Left: the whole scene with the robot of the first run (its URDF meshes,
    or link solids; :mod:`chasles.meshes`) drawn at ``instants`` times, the
    first faint and the last solid. Right: a close-up framed on the
    commanded path and the runs that stayed near it; runs that left it are
    clipped there and labelled as diverged. In both, the commanded path is
    drawn last, dashed over a white halo, with its start (circle) and end
    (square) and its screw axis (dash-dot, the pitch in the legend); each
    run starts at a dot and ends at a cross; tool-frame triads (x red, y
    green, z blue) every ``triad_every`` samples along the executed paths
    (solid) and the commanded path (faint). Equal scales on x, y and z; the
    legend is below the panels.

    Parameters
    ----------
    runs : sequence of run
        See the module docstring.
    out_path : str, os.PathLike or binary file
        Where the PNG goes (:data:`FIGURE_SIZES` ``["path"]`` at :data:`DPI`).
    instants : int
        How many robot poses to draw (at least 1).
    meshes : None, False or chasles.meshes.RobotMeshes
        ``None``: the robot's URDF meshes or link solids
        (:func:`chasles.meshes.robot_meshes`, :data:`PICTURE_BUDGET`
        triangles); ``False``: the stick figure of :func:`arm_points`.
    triad_every : int, False or None
        Samples between two tool-frame triads (default: eight along each
        run); ``False`` draws none.

    Returns
    -------
    pathlib.Path or the file object given
    """
    runs, colours, fig = _runs_figure(runs, "path")
    whole = fig.add_subplot(1, 2, 1, projection="3d")
    close = fig.add_subplot(1, 2, 2, projection="3d")
    for ax in (whole, close):
        ax.computed_zorder = False  # draw in the order given: robot, runs, then the commanded path on top

    robot_pts = _draw_snapshots(whole, runs[0], meshes, instants)
    commanded = _commanded(runs)
    _, notes = _near_and_far(runs, commanded)
    tool_pts = np.concatenate([r.result.poses[:, :3, 3] for r in runs])
    length = _triad_length(np.concatenate([poses[:, :3, 3] for _, _, poses in commanded]))
    drawn = _draw_tool_paths(whole, runs, colours, triad_every=triad_every, length=length, notes=notes)
    drawn += _draw_reference(whole, runs, triad_every=False)
    _draw_obstacles(whole, runs[0], np.concatenate([*drawn, *robot_pts, tool_pts]))
    _label_3d(whole, "Robot and tool path")

    near = [r.result.poses[:, :3, 3] for r in runs if "diverged" not in notes.get(r.label, "")]
    ref = [poses[:, :3, 3] for _, _, poses in commanded]
    frame = np.concatenate(ref + near)
    _equal_limits(close, frame, pad=0.15)
    lims = np.array([close.get_xlim(), close.get_ylim(), close.get_zlim()])
    _draw_tool_paths(close, runs, colours, clip=(lims[:, 0], lims[:, 1]), triad_every=triad_every, length=length)
    _draw_reference(close, runs, with_labels=False, triad_every=triad_every, length=length)
    _label_3d(close, "Close-up: commanded path and the runs near it")

    _path_legend_and_title(fig, whole, runs)
    return _save(fig, out_path)


def _draw_obstacles(ax, run, scene: np.ndarray) -> None:
    """The run's obstacles (:mod:`chasles.output.obstacle_plot`) and the panel's equal limits around the scene."""
    from .obstacle_plot import draw_obstacles, obstacle_points

    obstacles = tuple(getattr(run, "obstacles", ()) or ())
    _equal_limits(ax, np.concatenate([scene, obstacle_points(obstacles)]))
    if obstacles:
        draw_obstacles(ax, obstacles, scene, (run.summary or {}).get("min_clearance_m"))


def _draw_snapshots(ax, run, meshes, instants: int) -> list[np.ndarray]:
    """The run's robot at ``instants`` times, the first faint and the last solid; the points drawn."""
    idx = _snapshot_indices(len(run.result.t), instants)
    parts = _robot_parts(run.robot, meshes, PICTURE_BUDGET)
    times = ", ".join(f"{run.result.t[i]:.2f}" for i in idx)
    robot_pts = []
    for k, i in enumerate(idx):
        last = k == len(idx) - 1
        label = f"robot at t = {times} s" if last else None
        if parts is None:
            stick = arm_points(run.robot, run.result.q[i])
            shade = 0.35 + 0.65 * (k + 1) / len(idx)
            ax.plot(*stick.T, color=_ARM, alpha=shade, lw=2.4, marker="o", ms=3.5, label=label, zorder=2)
            robot_pts.append(stick)
        else:
            robot_pts.append(_draw_robot(ax, parts, run.robot, run.result.q[i], 1.0 if last else 0.22, label))
    return robot_pts


def _path_legend_and_title(fig, ax, runs) -> None:
    """The legend of ``path.png`` below the panels (with the tool-frame colours) and its title."""
    from matplotlib.lines import Line2D

    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], color=c, lw=1.6) for c in TRIAD_COLOURS]
    labels += ["tool x", "tool y", "tool z"]
    bottom = _figure_legend(fig, handles, labels, "path", 4, 8.5, 0.06, 0.035)
    # one entry per distinct description: each run may hold its own copy of the same motion
    described = "; ".join(dict.fromkeys(_describe_path(p) for p in _unique_paths(runs)))
    fig.suptitle(textwrap.shorten(f"Tool path: {described}", 150, placeholder=" ..."), fontsize=13)
    fig.subplots_adjust(left=0.01, right=0.97, bottom=bottom, top=0.9, wspace=0.08)


#: Labels longer than this many characters are wrapped onto more lines in a figure legend.
_LEGEND_WRAP = 60
#: The most of a figure's height a legend below the plots takes; beyond it the legend overlaps them.
_LEGEND_MOST = 0.45


def _figure_legend(fig, handles, labels, figure: str, most: int, fontsize: float, base: float, per_row: float):
    """A legend under the plots, one entry per distinct label, long labels wrapped; the height it takes.

    Columns fit the figure's width (about 15 characters per inch at 9 pt), at
    most ``most``. Returns the fraction of the figure's height to keep free
    below the plots: ``base + per_row * rows``, at most :data:`_LEGEND_MOST`.
    """
    unique: dict = {}
    for handle, label in zip(handles, labels, strict=True):
        unique.setdefault(str(label), handle)  # the same line drawn for every run (a shared path) is one entry
    labels, handles = list(unique), list(unique.values())
    chars = 15.0 * FIGURE_SIZES[figure][0]
    widest = min(max((len(lab) for lab in labels), default=1), _LEGEND_WRAP) + 6
    ncol = int(max(1, min(len(labels), most, chars // widest)))
    width = max(20, int(chars // ncol) - 6)
    labels = [textwrap.fill(lab, width) for lab in labels]
    lines = sum(lab.count("\n") + 1 for lab in labels)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=fontsize, frameon=False)
    return min(base + per_row * int(np.ceil(lines / ncol)), _LEGEND_MOST)


def identical_to(series: Any, labels: Sequence[str], rtol: float = 0.0, atol: float = 0.0) -> dict:
    """Which lines would be drawn on top of an earlier one: ``{label: (earlier label, exactly)}``.

    Parameters
    ----------
    series : sequence of (t, y)
        Sample times (m,) and values (m,) of each line.
    labels : sequence of str
        The name of each line.
    rtol : float
        Relative tolerance per sample (for log axes).
    atol : float
        Absolute tolerance, in the units of ``y`` (for linear axes: a small
        fraction of the axis span).

    Returns
    -------
    dict
        Each later line whose times equal an earlier line's and whose values
        agree with it within ``atol + rtol * |y|`` at every sample (NaN
        matching NaN), mapped to ``(the first such earlier label, whether
        the values are exactly equal)``.
    """
    out = {}
    for k, (tk, yk) in enumerate(series):
        for j in range(k):
            tj, yj = series[j]
            if labels[j] in out or len(tj) != len(tk) or not np.array_equal(tj, tk):
                continue
            if np.allclose(yk, yj, rtol=rtol, atol=atol, equal_nan=True):
                out[labels[k]] = (labels[j], bool(np.array_equal(yk, yj, equal_nan=True)))
                break
    return out


def _identical_note(ax, same: dict, most: int = 4) -> None:
    """Say inside the panel which lines are drawn over others (dashed): "B identical to A"."""
    lines = [f"{a} {'identical to' if exact else 'on top of'} {b}" for a, (b, exact) in same.items()]
    if len(lines) > most:
        lines = [*lines[: most - 1], f"... and {len(lines) - most + 1} more"]
    text = ax.text(
        0.01,
        0.96,
        "\n".join(lines),
        transform=ax.transAxes,
        fontsize=7,
        color="0.2",
        va="top",
        zorder=20,
        bbox={"facecolor": "white", "edgecolor": "0.8", "alpha": 0.9, "pad": 2},
    )
    text.set_in_layout(False)


def _same_line(same: dict, width: int = 56) -> str:
    """One short line of :func:`identical_to`'s pairs: ``"dashed: B = A, C ~ A"`` (``=`` identical, ``~`` on top)."""
    parts = [f"{a} {'=' if exact else '~'} {b}" for a, (b, exact) in same.items()]
    text = "dashed: " + ", ".join(parts)
    return text if len(text) <= width else text[: width - 1].rstrip(", ") + "\u2026"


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


@fill
def errors_figure(runs: Sequence[Any], out_path: Any) -> Any:
    """Write ``errors.png``: twist, position and orientation error against time, log scale.

    Twist error ``|V - V_d|`` (Euclidean norm of the 6-vector, rad/s and m/s
    mixed), position error of the tool origin in mm and orientation error in
    degrees (:mod:`chasles.metrics`), one line per run. Zero errors (log
    scale) are left out, and each axis spans at most six decades below its
    peak; a run that stopped early ends with a cross.

    %(params_runs)s
    out_path : str, os.PathLike or binary file
        :data:`FIGURE_SIZES` ``["errors"]`` at :data:`DPI`.

    Returns
    -------
    pathlib.Path or the file object given
    """
    runs, colours, fig = _runs_figure(runs, "errors")
    axes = fig.subplots(3, 1, sharex=True)
    rows = [
        ("Twist error", r"$|V - V_d|$ (rad/s, m/s)", lambda r: metrics.twist_error(r.result, r.path)),
        ("Position error", "tool origin (mm)", lambda r: metrics.position_error(r.result, r.path)),
        ("Orientation error", "rotation angle (deg)", lambda r: metrics.orientation_error(r.result, r.path)),
    ]
    for ax, (title, ylabel, value) in zip(axes, rows, strict=True):
        values: Any = []  # the finite values of each run, then all of them in one array
        series: list = []
        for run in runs:
            series.append((run.result.t, _positive_or_nan(value(run))))
        same = identical_to(series, [r.label for r in runs], rtol=0.02)  # 2 % is invisible on a log axis
        for run, colour, (t, y) in zip(runs, colours, series, strict=True):
            dashed = run.label in same  # drawn dashed over the line it coincides with
            ax.plot(t, y, color=colour, lw=1.6, ls=(0, (4, 3)) if dashed else "-", label=run.label + _stop_note(run))
            if run.result.status != "ok" and len(y) and np.isfinite(y[-1]):
                ax.plot(t[-1], y[-1], color=colour, marker="X", ms=8)
            values.append(y[np.isfinite(y)])
        if same:
            _identical_note(ax, same)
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
    handles, labels = axes[0].get_legend_handles_labels()
    bottom = _figure_legend(fig, handles, labels, "errors", 3, 9, 0.025, 0.03)
    fig.suptitle("Tracking errors against the commanded screw motion", fontsize=13)
    fig.tight_layout(rect=(0, bottom, 1, 0.97))
    return _save(fig, out_path)


def _grid(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return int(np.ceil(n / cols)), cols


@fill
def torques_figure(runs: Sequence[Any], out_path: Any, limits: ArrayLike | None = None) -> Any:
    """Write ``torques.png``: each joint's torque against time, one panel per joint, one line per run.

    %(params_runs)s
    out_path : str, os.PathLike or binary file
        :data:`FIGURE_SIZES` ``["torques"]`` at :data:`DPI`.
    limits : array_like, shape (n,), optional
        Torque limits, N m (N for prismatic joints), drawn as dashed lines at
        ``+-limit`` where finite. Default: the first run's
        ``robot.effort_limits``.

    Returns
    -------
    pathlib.Path or the file object given

    Raises
    ------
    chasles.errors.ArgumentError
        If the runs have different numbers of joints or ``limits`` does not
        hold one value per joint.
    """
    runs = as_runs(runs)
    robot = runs[0].robot
    n = robot.n
    for run in runs:
        if run.result.tau.shape[1] != n:
            raise ArgumentError(f"every run must have {n} joints; {run.label!r} has {run.result.tau.shape[1]}")
    lim = np.asarray(robot.effort_limits if limits is None else limits, dtype=float)
    if lim.ndim == 0:
        lim = np.full(n, float(lim))
    if lim.shape != (n,):
        raise ArgumentError(f"limits must hold {n} values (one per joint), got shape {lim.shape}")
    colours = _colours(len(runs))
    fig = _figure("torques")
    rows, cols = _grid(n)
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, squeeze=False)).ravel()
    for j in range(n):
        ax = axes[j]
        series = [(run.result.t, run.result.tau[:, j]) for run in runs]
        values = np.concatenate([y for _, y in series] + [[-lim[j], lim[j]] if np.isfinite(lim[j]) else []])
        values = values[np.isfinite(values)]  # a run stopped by a failure ends on a sample with no torque (NaN)
        span = float(np.ptp(values)) if values.size else 0.0
        same = identical_to(series, [r.label for r in runs], atol=0.004 * span)  # closer is one line on screen
        for run, colour in zip(runs, colours, strict=True):
            ls = (0, (4, 3)) if run.label in same else "-"
            ax.plot(run.result.t, run.result.tau[:, j], color=colour, lw=1.3, ls=ls, label=run.label)
        if np.isfinite(lim[j]) and lim[j] > 0:
            for sign in (1.0, -1.0):
                ax.axhline(sign * lim[j], color=_LIMIT, ls="--", lw=1.3)
        unit = "N" if robot.joint_types[j] == "prismatic" else "N m"
        # which lines lie on others: under the title, not over the curves (and inside the figure)
        note = f"\n{_same_line(same)}" if same else ""
        ax.set_title(f"joint {j + 1} ({robot.joint_names[j]}){note}", fontsize=10 if not note else 9)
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
    bottom = _figure_legend(fig, handles, labels, "torques", 4, 9, 0.02, 0.035)
    fig.suptitle("Joint torques", fontsize=13)
    fig.tight_layout(rect=(0, bottom, 1, 0.97))
    return _save(fig, out_path)


def _select_runs(runs, select) -> list[Run]:
    """The runs named by ``select``: None (all), a label, an index, or a sequence of those."""
    if select is None:
        return runs
    items = [select] if isinstance(select, (str, int, np.integer)) else list(select)
    out = []
    labels = [r.label for r in runs]
    for item in items:
        if isinstance(item, (int, np.integer)) and not isinstance(item, bool):
            if not -len(runs) <= int(item) < len(runs):
                raise ArgumentError(f"run index {item} is out of range: there are {len(runs)} runs")
            out.append(runs[int(item)])
        elif isinstance(item, str) and item in labels:
            out.append(runs[labels.index(item)])
        else:
            raise ArgumentError(f"no run {item!r}; the runs are {labels}")
    return out


def frame_times(t0: float, t1: float, fps: float, speed: float = 1.0) -> np.ndarray:
    """Run times shown by the frames of an animation: one every ``speed / fps`` seconds from ``t0``.

    Parameters
    ----------
    t0, t1 : float
        First and last run time, s.
    fps : float
        Frames per second of the animation, > 0.
    speed : float
        Run seconds per second of animation (1: real time).

    Returns
    -------
    numpy.ndarray, shape (frames,)
        ``t0 + k * speed / fps`` for ``k = 0 ... floor((t1 - t0) fps /
        speed)`` (at least two), the last replaced by ``t1``: the frames
        last ``(t1 - t0) / speed`` plus less than one frame.
    """
    step = float(speed) / float(fps)
    times = t0 + step * np.arange(max(int(np.floor((t1 - t0) / step + 1e-9)) + 1, 2))
    times[-1] = t1  # the last frame shows the end (less than a frame early)
    return times


def gif_durations(frames: int, fps: float) -> list[int]:
    """Per-frame GIF durations in ms (multiples of 10: GIF counts centiseconds) whose sums keep to ``k / fps``.

    Parameters
    ----------
    frames : int
        Number of frames.
    fps : float
        Frames per second.

    Returns
    -------
    list of int
        ``frames`` durations, ms; the first ``k`` add up to ``k / fps`` s
        rounded to the centisecond.
    """
    ends = np.round(100.0 * np.arange(frames + 1) / float(fps)).astype(int)
    return [int(10 * d) for d in np.maximum(np.diff(ends), 1)]


def animate(
    runs: Any,
    out_path: str | os.PathLike[str],
    fps: int = 25,
    frames: int | None = None,
    dpi: int = 80,
    *,
    speed: float = 1.0,
    select: str | int | Sequence[Any] | None = None,
    layout: str = "side",
    size: Any = None,
    meshes: bool | RobotMeshes | None = None,
    triads: bool = True,
) -> os.PathLike[str]:
    """Write an animation of the robot following the path: GIF (Pillow) or MP4 (needs ffmpeg).

    Each frame shows the robot (its URDF meshes or link solids,
    :data:`ANIMATION_BUDGET` triangles), the commanded path (dashed) with
    its screw axis, the tool's trail so far and the tool frame (x red, y
    green, z blue). By default the animation plays in real time: frame
    ``k`` shows the runs at ``t0 + k * speed / fps`` (:func:`frame_times`),
    so it lasts the runs' duration divided by ``speed``. GIF frame
    durations are whole centiseconds chosen so that the clock never drifts
    (:func:`gif_durations`). A run that stopped early stays at its last
    sample.

    Parameters
    ----------
    runs : run or sequence of run
        See the module docstring.
    out_path : str or os.PathLike
        Ends in ``.gif`` or ``.mp4``.
    fps : int
        Frames per second, positive.
    frames : int, optional
        A fixed number of frames (at least 2) spread evenly over the run,
        instead of real time at ``speed``.
    dpi : int
        Dots per inch; the frame is ``FIGURE_SIZES["animation"] * dpi``
        pixels per panel unless ``size`` is given.
    speed : float
        Run seconds per second of animation (2: twice as fast), positive.
    select : None, str, int or sequence
        Which runs: ``None`` for all, or labels / indices.
    layout : str
        ``"side"``: one panel per run, side by side; ``"overlay"``: all in
        one panel (robots translucent in their run's colour).
    size : (int, int), optional
        Width and height of the whole frame in pixels.
    meshes : None, False or chasles.meshes.RobotMeshes
        ``None``: URDF meshes or link solids; ``False``: stick figures.
    triads : bool
        Draw the moving tool frame.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    chasles.errors.ArgumentError
        On a bad option (suffix, ``fps``, ``frames``, ``speed``, ``size``,
        ``layout``) or a run ``select`` does not name, before any drawing.
    chasles.errors.MissingExtraError
        For an ``.mp4`` without ffmpeg on the PATH.
    """
    runs = _select_runs(as_runs(runs), select)
    out = _check_animation(out_path, fps, frames, speed, size, layout)
    t0 = min(float(r.result.t[0]) for r in runs)
    t1 = max(float(r.result.t[-1]) for r in runs)
    times = np.linspace(t0, t1, int(frames)) if frames is not None else frame_times(t0, t1, fps, speed)
    pace = f"  ({speed:g}x)" if frames is None and speed != 1 else ""
    fig, draw = _animation_figure(runs, layout, size, dpi, meshes, triads, times, pace)
    out.parent.mkdir(parents=True, exist_ok=True)
    write = _write_mp4 if out.suffix.lower() == ".mp4" else _write_gif
    write(fig, draw, len(times), out, fps, dpi)
    return out


def _check_animation(out_path, fps, frames, speed, size, layout) -> Path:
    """The options of :func:`animate`, refused with their values; the output path."""
    from matplotlib.animation import FFMpegWriter

    out = Path(out_path)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ArgumentError(f"out_path must end in .gif or .mp4, got {str(out_path)!r}")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps <= 0:
        raise ArgumentError(f"fps must be a positive integer, got {fps!r}")
    if frames is not None and int(frames) < 2:
        raise ArgumentError(f"frames must be at least 2, got {frames!r}")
    if not (isinstance(speed, (int, float, np.floating)) and np.isfinite(speed) and speed > 0):
        raise ArgumentError(f"speed must be a positive number (run seconds per second), got {speed!r}")
    if size is not None and not (
        len(size) == 2 and all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 16 for v in size)
    ):
        raise ArgumentError(f"size must be (width, height) in pixels, each an integer >= 16, got {size!r}")
    if layout not in ("side", "overlay"):
        raise ArgumentError(f"layout must be 'side' or 'overlay', got {layout!r}")
    if suffix == ".mp4" and not FFMpegWriter.isAvailable():
        raise MissingExtraError("writing .mp4 needs ffmpeg on the PATH; write a .gif instead")
    return out


def _animation_figure(runs, layout: str, size, dpi, meshes, triads, times, pace: str):
    """The animation's figure (one panel per run, or one for all, and a clock) and ``draw(k)``, which shows frame ``k``.

    Each panel is an :class:`_AnimatedPanel`; the clock reads ``times[k]`` followed by ``pace``.
    """
    from matplotlib.figure import Figure

    colours = _colours(len(runs))
    panels = [[r] for r in runs] if layout == "side" else [runs]
    cols = min(len(panels), 3)
    rows = int(np.ceil(len(panels) / cols))
    w, h = FIGURE_SIZES["animation"]
    figsize = (w * cols, h * rows) if size is None else (size[0] / dpi, size[1] / dpi)
    fig = Figure(figsize=figsize, dpi=int(dpi))
    drawers = []
    for k, group in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        ax.computed_zorder = False
        group_colours = [colours[runs.index(r)] for r in group]
        drawers.append(_AnimatedPanel(ax, group, group_colours, meshes, triads, overlay=layout == "overlay"))
    clock = fig.text(0.01, 0.985, "", fontsize=10, va="top")
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.92, wspace=0.02)

    def draw(k):
        for d in drawers:
            d.update(times[k])
        clock.set_text(f"t = {times[k]:.2f} s" + pace)

    return fig, draw


def _write_mp4(fig, draw, frames: int, out: Path, fps, dpi) -> None:
    from matplotlib.animation import FFMpegWriter

    writer = FFMpegWriter(fps=int(fps))
    with writer.saving(fig, str(out), int(dpi)):
        for k in range(frames):
            draw(k)
            writer.grab_frame()


def _write_gif(fig, draw, frames: int, out: Path, fps, dpi) -> None:
    """The frames as a GIF (Pillow; 255 colours, no dithering), durations from :func:`gif_durations`."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    canvas = FigureCanvasAgg(fig)
    images = []
    for k in range(frames):
        draw(k)
        canvas.draw()
        images.append(
            Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3]).quantize(colors=255, dither=Image.Dither.NONE)
        )
    images[0].save(
        out, save_all=True, append_images=images[1:], duration=gif_durations(len(images), fps), loop=0, optimize=False
    )


# ------------------------------------------------------------------ sweeps
def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", str(text)).strip("_")


def plot_sweep(
    rows: list[dict[str, Any]], out_dir: str | os.PathLike[str], metric: str = "position_rms_mm"
) -> list[Path]:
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

    from ..scenario.sweep import METRICS

    if metric not in METRICS:
        raise ArgumentError(f"metric must be one of {METRICS}, got {metric!r}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    engines = sorted({r["engine"] for r in rows})
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["robot"], r["parameters"], r["engine"]), []).append(r)
    written = []
    for (robot, params, engine), group in sorted(groups.items()):
        rates = sorted({r["control_rate"] for r in group})
        controllers = list(dict.fromkeys(r["controller"] for r in group))
        fig = Figure(figsize=(4.2 * len(rates) + 1.8, 4.0), layout="constrained")
        axes = fig.subplots(1, len(rates), squeeze=False, sharey=True)[0]
        for ax, rate in zip(axes, rates, strict=True):
            for i, ctrl in enumerate(controllers):
                mine = [r for r in group if r["controller"] == ctrl and r["control_rate"] == rate]
                _sweep_line(ax, mine, metric, ctrl, i)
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


# Laws that give the same numbers overlap: tell them apart by marker and dash too.
_SWEEP_MARKERS = ("o", "s", "^", "D", "v", "P", "*", "h")
_SWEEP_DASHES = ("-", "--", "-.", ":")


def _sweep_line(ax, rows, metric: str, ctrl: str, i: int) -> None:
    """Controller ``i``'s line through the median ``metric`` of its ok runs at each payload; crosses for the others."""
    colour = f"C{i % 10}"
    good, bad = [], []
    for m in sorted({r["payload_mass"] for r in rows}):
        at = [r for r in rows if r["payload_mass"] == m and np.isfinite(r[metric])]
        ok = [r[metric] for r in at if r["status"] == "ok"]
        if ok:
            good.append((m, float(np.median(ok))))
        bad += [(m, r[metric]) for r in at if r["status"] != "ok"]
    if good:
        style = dict(marker=_SWEEP_MARKERS[i % len(_SWEEP_MARKERS)], linestyle=_SWEEP_DASHES[i % len(_SWEEP_DASHES)])
        ax.plot(*zip(*good, strict=True), color=colour, label=ctrl, ms=5, mfc="none", **style)
    if bad:  # labelled here when the law has no finished run to draw a line through
        label = "_nolegend_" if good else f"{ctrl} (verdict not ok)"
        ax.plot(*zip(*bad, strict=True), "x", color=colour, ms=8, mew=2, label=label)


class _AnimatedPanel:
    """One 3D panel of :func:`animate`: reference drawn once, robot, trail and tool frame updated per frame."""

    def __init__(self, ax, runs, colours, meshes, triads, overlay):
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        self.ax, self.runs, self.colours = ax, runs, colours
        self.parts = [_robot_parts(r.robot, meshes, ANIMATION_BUDGET) for r in runs]
        drawn = _draw_reference(ax, runs, with_labels=False, triad_every=False)
        pts = [r.result.poses[:, :3, 3] for r in runs]
        for r, parts in zip(runs, self.parts, strict=True):
            for i in _snapshot_indices(len(r.result.t), 5):
                if parts is None:
                    pts.append(arm_points(r.robot, r.result.q[i]))
                else:
                    pts += [V for V, _, _ in parts.placed(r.robot, r.result.q[i])]
        _equal_limits(ax, np.concatenate([*drawn, *pts]))
        title = runs[0].label if len(runs) == 1 else ", ".join(r.label for r in runs)
        _label_3d(ax, title if len(runs) > 1 else f"{title}: {_describe_path(runs[0].path)}")
        self.length = _triad_length(np.concatenate(drawn[::2]))
        self.overlay = overlay
        self.robots, self.trails, self.frames = [], [], []
        for r, parts, colour in zip(runs, self.parts, colours, strict=True):
            if parts is None:
                (arm,) = ax.plot([], [], [], color=_ARM, lw=2.6, marker="o", ms=4, zorder=2)
                self.robots.append(arm)
            else:
                coll = Poly3DCollection(np.zeros((0, 3, 3)), edgecolors="none", linewidths=0.0, zorder=1)
                ax.add_collection3d(coll)
                self.robots.append(coll)
            (trail,) = ax.plot([], [], [], color=colour, lw=2.0, label=f"{r.label} (tool)", zorder=6)
            self.trails.append(trail)
            axes = [ax.plot([], [], [], color=c, lw=2.0, zorder=11)[0] for c in TRIAD_COLOURS] if triads else []
            self.frames.append(axes)
        from matplotlib.lines import Line2D

        handles = [*self.trails, Line2D([], [], color=_COMMANDED, ls=(0, (5, 3)), lw=1.8)]
        ax.legend(handles, [*(t.get_label() for t in self.trails), "commanded"], loc="upper right", fontsize=7)

    def update(self, t):
        for r, parts, colour, robot, trail, axes in zip(
            self.runs, self.parts, self.colours, self.robots, self.trails, self.frames, strict=True
        ):
            i = int(np.clip(np.searchsorted(r.result.t, t, side="right") - 1, 0, len(r.result.t) - 1))
            q = r.result.q[i]
            if parts is None:
                stick = arm_points(r.robot, q)
                robot.set_data_3d(stick[:, 0], stick[:, 1], stick[:, 2])
            else:
                tris, cols = _shaded_triangles(parts, r.robot, q, _camera_light(), 0.55 if self.overlay else 1.0)
                if self.overlay and len(self.runs) > 1:  # tint each run's robot with its colour
                    cols[:, :3] = (
                        0.5 * cols[:, :3]
                        + 0.5 * np.asarray(colour[:3])[None, :] * cols[:, :3].mean(1, keepdims=True) * 1.6
                    )
                    cols[:, :3] = np.clip(cols[:, :3], 0.0, 1.0)
                robot.set_verts(tris)
                robot.set_facecolor(cols)
            upto = r.result.poses[: i + 1, :3, 3]
            trail.set_data_3d(upto[:, 0], upto[:, 1], upto[:, 2])
            for a, line in enumerate(axes):
                g = r.result.poses[i]
                seg = np.stack([g[:3, 3], g[:3, 3] + 1.6 * self.length * g[:3, a]])
                line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
