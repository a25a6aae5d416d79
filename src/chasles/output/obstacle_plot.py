"""The obstacles of a run in the path figure: a square patch of each plane, a shaded ball for each sphere.

:func:`chasles.plot.path_figure` calls :func:`draw_obstacles` on its whole-scene panel. A plane is infinite:
its patch is the square of the plane centred on the foot of the scene's centre, as wide as the scene, with
its normal (the allowed side) drawn as an arrow from the patch's centre; a sphere is drawn whole and widens
the scene. The legend names each obstacle as ``obstacle[k]`` with its smallest clearance over the run when
the run's summary has it (``min_clearance_m``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["OBSTACLE_COLOUR", "draw_obstacles", "legend_label", "obstacle_points", "obstacle_shapes"]

#: Face colour of the obstacles (a muted sage green, apart from the runs' colours).
OBSTACLE_COLOUR = "#7f9f7f"


def obstacle_points(obstacles: Sequence[Any]) -> np.ndarray:
    """Points the scene must hold for the spheres to be whole: each sphere's bounding-box corners.

    Parameters
    ----------
    obstacles : sequence of Plane or Sphere
        The run's obstacles (planes add no point: they are drawn the scene's size).

    Returns
    -------
    numpy.ndarray, shape (k, 3)
        m, base frame.
    """
    corners = [
        ob.center + ob.radius * np.array([sx, sy, sz])
        for ob in obstacles
        if ob.kind == "sphere"
        for sx in (-1, 1)
        for sy in (-1, 1)
        for sz in (-1, 1)
    ]
    return np.array(corners).reshape(-1, 3)


def _plane_square(point: np.ndarray, normal: np.ndarray, centre: np.ndarray, half: float) -> np.ndarray:
    """Corners (4, 3) of the square of the plane centred on the foot of ``centre``, half-side ``half``."""
    foot = centre - np.dot(centre - point, normal) * normal
    helper = np.eye(3)[int(np.argmin(np.abs(normal)))]
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)
    return np.array([foot + half * (a * u + b * w) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])


def obstacle_shapes(obstacles: Sequence[Any], scene: np.ndarray) -> list[np.ndarray]:
    """The points that draw each obstacle: a plane's square, a sphere's grid.

    Parameters
    ----------
    obstacles : sequence of Plane or Sphere
        The run's obstacles.
    scene : numpy.ndarray, shape (m, 3)
        The points drawn with them, m: a plane's square is centred on the foot of their centre and as
        wide as they span.

    Returns
    -------
    list of numpy.ndarray
        Per obstacle, m: a plane's square corners (4, 3), in order around it; a sphere's grid (12, 24, 3)
        (polar angle by azimuth).
    """
    pts = np.asarray(scene, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = (pts.min(axis=0), pts.max(axis=0)) if len(pts) else (-np.ones(3), np.ones(3))
    centre, half = 0.5 * (lo + hi), 0.5 * max(float(np.max(hi - lo)), 1e-3)
    out = []
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    ball = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    for ob in obstacles:
        if ob.kind == "plane":
            out.append(_plane_square(ob.point, ob.normal, centre, half))
        else:
            out.append(ob.center + ob.radius * ball)
    return out


def legend_label(k: int, obstacle: Any, clearance: Sequence | None) -> str:
    """``"obstacle[k]: plane"``, with the smallest clearance (mm) when ``clearance[k]`` is known.

    Parameters
    ----------
    k : int
        The obstacle's index in the scenario.
    obstacle : Plane or Sphere
        The obstacle.
    clearance : sequence of float or None
        The run's ``min_clearance_m`` (m), or None.

    Returns
    -------
    str
    """
    label = f"obstacle[{k}]: {obstacle.kind}"
    if clearance is not None and k < len(clearance) and clearance[k] is not None:
        label += f", smallest clearance {1e3 * clearance[k]:.3g} mm"
    return label


def draw_obstacles(
    ax: Any, obstacles: Sequence[Any], scene: np.ndarray, clearance: Sequence | None = None
) -> list[np.ndarray]:
    """Draw each obstacle on a 3-D axes (translucent), a plane with its normal as an arrow.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D
        The panel.
    obstacles : sequence of Plane or Sphere
        The run's obstacles.
    scene : numpy.ndarray, shape (m, 3)
        The points drawn on the panel, m (see :func:`obstacle_shapes`).
    clearance : sequence of float, optional
        The smallest clearance of each obstacle over the run, m, for the legend (``None`` entries are
        left out).

    Returns
    -------
    list of numpy.ndarray
        :func:`obstacle_shapes`: the points drawn for each obstacle, m.
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    shapes = obstacle_shapes(obstacles, scene)
    for k, (ob, pts) in enumerate(zip(obstacles, shapes, strict=True)):
        label = legend_label(k, ob, clearance)
        if ob.kind == "plane":
            patch = Poly3DCollection([pts], alpha=0.25, facecolor=OBSTACLE_COLOUR, edgecolor=OBSTACLE_COLOUR)
            patch.set_label(label)
            ax.add_collection3d(patch)
            side = float(np.linalg.norm(pts[1] - pts[0]))
            ax.quiver(*pts.mean(axis=0), *(0.125 * side * ob.normal), color=OBSTACLE_COLOUR, lw=1.2)
        else:
            x, y, z = np.moveaxis(pts, -1, 0)
            ax.plot_surface(x, y, z, color=OBSTACLE_COLOUR, alpha=0.35, linewidth=0, label=label)
    return shapes
