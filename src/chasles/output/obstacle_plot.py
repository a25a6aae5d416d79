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

__all__ = ["OBSTACLE_COLOUR", "draw_obstacles", "obstacle_points"]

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


def draw_obstacles(
    ax: Any, obstacles: Sequence[Any], scene: np.ndarray, clearance: Sequence | None = None
) -> list[np.ndarray]:
    """Draw each obstacle on a 3-D axes.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.axes3d.Axes3D
        The panel.
    obstacles : sequence of Plane or Sphere
        The run's obstacles.
    scene : numpy.ndarray, shape (m, 3)
        The points drawn on the panel, m: a plane's patch is centred on them and as wide as they span.
    clearance : sequence of float, optional
        The smallest clearance of each obstacle over the run, m, for the legend (``None`` entries are
        left out).

    Returns
    -------
    list of numpy.ndarray
        The points drawn for each obstacle, m: a plane's square (4, 3), a sphere's grid (288, 3).
    """
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    pts = np.asarray(scene, dtype=float).reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = (pts.min(axis=0), pts.max(axis=0)) if len(pts) else (-np.ones(3), np.ones(3))
    centre, half = 0.5 * (lo + hi), 0.5 * max(float(np.max(hi - lo)), 1e-3)
    drawn = []
    for k, ob in enumerate(obstacles):
        label = f"obstacle[{k}]: {ob.kind}"
        if clearance is not None and k < len(clearance) and clearance[k] is not None:
            label += f", smallest clearance {1e3 * clearance[k]:.3g} mm"
        if ob.kind == "plane":
            square = _plane_square(ob.point, ob.normal, centre, half)
            patch = Poly3DCollection([square], alpha=0.25, facecolor=OBSTACLE_COLOUR, edgecolor=OBSTACLE_COLOUR)
            patch.set_label(label)
            ax.add_collection3d(patch)
            foot = square.mean(axis=0)
            ax.quiver(*foot, *(0.25 * half * ob.normal), color=OBSTACLE_COLOUR, lw=1.2)
            drawn.append(square)
            continue
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
        x = ob.center[0] + ob.radius * np.cos(u) * np.sin(v)
        y = ob.center[1] + ob.radius * np.sin(u) * np.sin(v)
        z = ob.center[2] + ob.radius * np.cos(v)
        ax.plot_surface(x, y, z, color=OBSTACLE_COLOUR, alpha=0.35, linewidth=0, label=label)
        drawn.append(np.stack([x, y, z], axis=-1).reshape(-1, 3))
    return drawn
