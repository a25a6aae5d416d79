"""What the robot looks like: triangle meshes attached to its links, placed at any configuration.

A robot loaded from a URDF file (:func:`chasles.urdf.load_urdf`) gets the
meshes of its ``<visual>`` elements (STL, DAE, OBJ and whatever else
`trimesh <https://trimesh.org>`_ reads; DAE needs ``pycollada``), and the
boxes, cylinders and spheres it names. Mesh file names are resolved so:

- ``package://NAME/rest``: ``package_map[NAME]/rest`` when given, else
  ``DIR/NAME/rest`` for each ``DIR`` of the ``ROS_PACKAGE_PATH`` environment
  variable, else the nearest folder above the URDF file that is called
  ``NAME`` (or holds a folder ``NAME``);
- relative names against the URDF file's folder;
- ``file:///abs`` and absolute names only when asked for: ``allow_absolute=True``
  (:func:`load_urdf_meshes`, :func:`robot_meshes`) or the environment variable
  ``CHASLES_ALLOW_ABSOLUTE_MESHES=1`` (for the command line); otherwise refused.

Only mesh files are read: a name must end as a mesh does (:data:`MESH_SUFFIXES`),
and a ``package://`` name must stay inside its package (no ``..`` out of it,
symbolic links followed). A refused name degrades its link to solids like a
missing file, with the warning naming the file as the URDF writes it and why,
never the content of a file.

Each mesh is decimated (quadric decimation, ``fast-simplification``) so that
the whole robot has at most ``budget`` triangles, shared among the meshes in
proportion to their size (:data:`TRIANGLE_BUDGET` by default).

Robots without meshes (the built-in models, a URDF with no ``<visual>``)
get link solids made from the kinematics: a cylinder along each joint axis
and a rod from each joint to the next (a box along a prismatic joint). A
mesh that cannot be found or read, or trimesh missing, degrades the links
concerned to those solids, with one :class:`UserWarning` naming the files.

Placement: a part of link ``i`` is stored in the base frame at ``q = 0``;
at ``q`` it is carried by ``robot.link_poses(q)[i]`` (the base part, ``i =
-1``, stays put). Vertices are in m.

Examples
--------
>>> import numpy as np
>>> from chasles import models
>>> from chasles.meshes import link_solids
>>> robot = models.by_name("puma560")
>>> parts = link_solids(robot)
>>> placed = parts.placed(robot, np.zeros(6))
>>> len(placed) == len(parts.parts) and all(v.shape[1] == 3 for v, _, _ in placed)
True
"""

from __future__ import annotations

import math
import os
import re
import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .._docstrings import fill
from ..errors import ArgumentError, ArgumentTypeError, URDFError

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = [
    "MESH_SUFFIXES",
    "TRIANGLE_BUDGET",
    "MeshPart",
    "RobotMeshes",
    "home_joint_points",
    "link_solids",
    "link_transforms",
    "load_urdf_meshes",
    "resolve_mesh_path",
    "robot_meshes",
]

#: Default largest number of triangles of a whole robot's meshes.
TRIANGLE_BUDGET = 12000
#: Smallest number of triangles a decimated mesh keeps.
_MIN_TRIANGLES = 60
_GREY = (0.62, 0.64, 0.67, 1.0)
_SOLID = (0.55, 0.6, 0.68, 1.0)


@dataclass(frozen=True)
class MeshPart:
    """One triangle mesh rigidly attached to a link.

    Attributes
    ----------
    link : int
        ``-1`` for the fixed base, ``i`` for the link moved by joint ``i``.
    name : str
        What the part is (URDF link name and file, or ``"solid ..."``).
    vertices : numpy.ndarray, shape (v, 3)
        In the base frame at ``q = 0``, m.
    faces : numpy.ndarray, shape (f, 3)
        Vertex indices of each triangle (int).
    rgba : tuple of 4 float
        Colour, each in ``[0, 1]``.
    """

    link: int
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    rgba: tuple


@dataclass(frozen=True)
class RobotMeshes:
    """The parts a robot is drawn with.

    Attributes
    ----------
    parts : tuple of MeshPart
        Every part.
    kind : str
        ``"urdf"`` (meshes of the URDF), ``"solids"`` (from the kinematics)
        or ``"mixed"`` (some meshes missing, replaced by solids).
    """

    parts: tuple
    kind: str

    @property
    def triangles(self) -> int:
        """Number of triangles of all parts together."""
        return int(sum(len(p.faces) for p in self.parts))

    def placed(self, robot: SerialRobot, q: ArrayLike) -> list[tuple[np.ndarray, np.ndarray, tuple]]:
        """Every part at configuration ``q``.

        Parameters
        ----------
        robot : SerialRobot
            The robot the parts belong to (its ``link_poses``).
        q : array_like, shape (n,)
            Joint coordinates, rad or m.

        Returns
        -------
        list of (vertices, faces, rgba)
            ``vertices`` (v, 3) in the base frame, m; ``faces`` (f, 3).
        """
        P = link_transforms(robot, q)
        out = []
        for part in self.parts:
            g = P[part.link + 1]
            out.append((part.vertices @ g[:3, :3].T + g[:3, 3], part.faces, part.rgba))
        return out


def link_transforms(robot: SerialRobot, q: ArrayLike) -> np.ndarray:
    """Rigid motions of the base and of each link from their home placement.

    Parameters
    ----------
    robot : SerialRobot
        The robot.
    q : array_like, shape (..., n)
        Joint coordinates, rad or m.

    Returns
    -------
    numpy.ndarray, shape (..., n + 1, 4, 4)
        The identity (the base) followed by ``robot.link_poses(q)``.
    """
    P = robot.link_poses(q)
    eye = np.broadcast_to(np.eye(4), P.shape[:-3] + (1, 4, 4))
    return np.concatenate([eye, P], axis=-3)


# ------------------------------------------------------------------ solids
def _cylinder(p0, p1, radius: float, sections: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Closed cylinder from ``p0`` to ``p1``: vertices (2 sections + 2, 3), faces (4 sections, 3)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    u = d / np.linalg.norm(d)
    a = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(u, a)
    phi = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    ring = radius * (np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b)
    V = np.concatenate([p0 + ring, p1 + ring, [p0, p1]])
    k = np.arange(sections)
    k1 = (k + 1) % sections
    c0, c1 = 2 * sections, 2 * sections + 1
    F = np.concatenate(
        [
            np.stack([k, k1, sections + k1], 1),
            np.stack([k, sections + k1, sections + k], 1),
            np.stack([np.full(sections, c0), k1, k], 1),
            np.stack([np.full(sections, c1), sections + k, sections + k1], 1),
        ]
    )
    return V, F


def _box(g, size) -> tuple[np.ndarray, np.ndarray]:
    """Box of ``size`` (3,) centred on the frame ``g`` (4, 4): vertices (8, 3), faces (12, 3)."""
    corners = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]) * size
    # each side a quad (a, b, c, d), counter-clockwise seen from outside, cut into (a, b, c) and (a, c, d)
    quads = ((0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3))
    F = np.array([tri for a, b, c, d in quads for tri in ((a, b, c), (a, c, d))])
    g = np.asarray(g, float)
    return corners @ g[:3, :3].T + g[:3, 3], F


def _sphere(g, radius: float, rings: int = 8, sections: int = 16) -> tuple[np.ndarray, np.ndarray]:
    theta = np.linspace(0, np.pi, rings + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    ring = np.stack(
        [
            np.outer(np.sin(theta), np.cos(phi)),
            np.outer(np.sin(theta), np.sin(phi)),
            np.outer(np.cos(theta), np.ones(sections)),
        ],
        -1,
    ).reshape(-1, 3)
    V = np.concatenate([[[0, 0, 1.0]], ring, [[0, 0, -1.0]]]) * radius
    F = []
    for s in range(sections):
        s1 = (s + 1) % sections
        F.append([0, 1 + s, 1 + s1])
        for r in range(rings - 2):
            a, b = 1 + r * sections, 1 + (r + 1) * sections
            F += [[a + s, b + s, b + s1], [a + s, b + s1, a + s1]]
        last = 1 + (rings - 2) * sections
        F.append([len(V) - 1, last + s1, last + s])
    g = np.asarray(g, float)
    return V @ g[:3, :3].T + g[:3, 3], np.array(F)


@fill
def home_joint_points(robot: SerialRobot) -> np.ndarray:
    """A point on each home joint axis, each the one nearest the previous point (base origin first).

    %(params_robot)s

    Returns
    -------
    numpy.ndarray, shape (n, 3)
        m, base frame; a prismatic joint repeats the previous point.
    """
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
    return np.array(points).reshape(-1, 3)


def _solid_size(robot) -> float:
    pts = np.concatenate([[np.zeros(3)], home_joint_points(robot), [robot.home_pose[:3, 3]]])
    reach = float(np.sum(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    return float(np.clip(0.035 * reach, 0.008, 0.06))


def _solids_of(robot, links, radius: float) -> list[MeshPart]:
    """Solids of the given links (-1: the base) from the kinematics at ``q = 0``."""
    pts = home_joint_points(robot)
    ends = np.concatenate([pts[1:], [robot.home_pose[:3, 3]]])
    out = []
    links = set(links)
    if -1 in links:
        s0 = robot.screws[0]
        up = s0[:3] / np.linalg.norm(s0[:3]) if np.linalg.norm(s0[:3]) > 0 else np.array([0, 0, 1.0])
        V, F = _cylinder(-1.5 * radius * up, np.zeros(3), 2.0 * radius, 24)
        out.append(MeshPart(-1, "solid base", V, F, _SOLID))
    for i in range(robot.n):
        w, v = robot.screws[i, :3], robot.screws[i, 3:]
        if i - 1 in links and np.linalg.norm(w) > 0:  # the joint housing rides on the link before
            u = w / np.linalg.norm(w)
            V, F = _cylinder(pts[i] - 1.3 * radius * u, pts[i] + 1.3 * radius * u, 1.25 * radius, 20)
            out.append(MeshPart(i - 1, f"solid joint {i + 1}", V, F, _SOLID))
        if i not in links:
            continue
        start = pts[i]
        if np.linalg.norm(w) == 0:  # prismatic: a box along the slide
            u = v / np.linalg.norm(v)
            g = np.eye(4)
            a = np.cross(u, [1.0, 0, 0] if abs(u[0]) < 0.9 else [0, 1.0, 0])
            a /= np.linalg.norm(a)
            g[:3, :3] = np.stack([a, np.cross(u, a), u], 1)
            g[:3, 3] = start + 2 * radius * u
            V, F = _box(g, [1.6 * radius, 1.6 * radius, 4 * radius])
            out.append(MeshPart(i, f"solid slide {i + 1}", V, F, _SOLID))
        if np.linalg.norm(ends[i] - start) > 1e-6:
            V, F = _cylinder(start, ends[i], 0.8 * radius)
            out.append(MeshPart(i, f"solid link {i + 1}", V, F, _SOLID))
    if robot.n - 1 in links:  # a flange under the tool frame
        M = robot.home_pose
        V, F = _cylinder(M[:3, 3] - 0.7 * radius * M[:3, 2], M[:3, 3], 1.1 * radius, 20)
        out.append(MeshPart(robot.n - 1, "solid flange", V, F, _SOLID))
    return out


def link_solids(robot: SerialRobot, radius: float | None = None) -> RobotMeshes:
    """Simple solids for a robot without meshes: cylinders along the joint axes, rods between the joints.

    Parameters
    ----------
    robot : SerialRobot
        The robot.
    radius : float, optional
        Rod radius, m. Default: 3.5 % of the length of the home stick figure,
        clipped to [8 mm, 60 mm].

    Returns
    -------
    RobotMeshes
        ``kind == "solids"``.
    """
    r = _solid_size(robot) if radius is None else float(radius)
    if not (r > 0 and math.isfinite(r)):
        raise ArgumentError(f"radius must be a positive length in m, got {radius!r}")
    return RobotMeshes(tuple(_solids_of(robot, range(-1, robot.n), r)), "solids")


# ------------------------------------------------------------------ meshes
#: The file name endings of the meshes a URDF may name (what trimesh reads).
MESH_SUFFIXES = (".stl", ".dae", ".obj", ".ply", ".off", ".glb", ".gltf", ".3mf", ".step", ".stp")


def _absolute_allowed(allow_absolute) -> bool:
    if allow_absolute is not None:
        return bool(allow_absolute)
    return os.environ.get("CHASLES_ALLOW_ABSOLUTE_MESHES", "").strip().lower() in ("1", "true", "yes")


def _inside(path: Path, root: Path, filename: str) -> Path:
    """``path`` if it (its links followed) is inside ``root``; else a URDFError naming ``filename``."""
    real, top = Path(os.path.realpath(path)), Path(os.path.realpath(root))
    if real != top and top not in real.parents:
        raise URDFError(f"mesh {filename!r}: leaves its package folder {top} (refused)")
    return path


def resolve_mesh_path(
    filename: str,
    urdf_path: str | os.PathLike[str],
    package_map: dict[str, Any] | None = None,
    *,
    allow_absolute: bool | None = None,
) -> Path:
    """The file a URDF mesh name refers to (see the module docstring for the rules).

    Parameters
    ----------
    filename : str
        As written in ``<mesh filename=...>``.
    urdf_path : str or os.PathLike
        The URDF file, whose folder relative names are resolved against.
    package_map : dict, optional
        ``{package name: folder}`` for ``package://`` names.
    allow_absolute : bool, optional
        Accept ``file://`` and absolute names; default the environment
        variable ``CHASLES_ALLOW_ABSOLUTE_MESHES`` (``1``), else refused.

    Returns
    -------
    pathlib.Path
        The resolved path (it may not exist when nothing matched: then the
        path under the URDF's folder).

    Raises
    ------
    chasles.errors.URDFError
        If the name does not end as a mesh file does, is absolute (without
        ``allow_absolute``) or leaves its package.
    """
    if not isinstance(filename, str):
        raise ArgumentTypeError(f"filename must be a str, got {type(filename).__name__}")
    _check_package_map(package_map)
    if not filename.lower().endswith(MESH_SUFFIXES):
        raise URDFError(f"mesh {filename!r}: not a mesh file name (expected one ending {', '.join(MESH_SUFFIXES)})")
    urdf_dir = Path(os.fspath(urdf_path)).resolve().parent
    m = re.match(r"package://([^/]+)/(.*)", filename)
    if m is None:
        p = Path(filename[len("file://") :] if filename.startswith("file://") else filename)
        if (p.is_absolute() or filename.startswith("file://")) and not _absolute_allowed(allow_absolute):
            raise URDFError(
                f"mesh {filename!r}: an absolute mesh path (refused: pass allow_absolute=True or set "
                "CHASLES_ALLOW_ABSOLUTE_MESHES=1 to read it)"
            )
        return p if p.is_absolute() else urdf_dir / p
    name, rest = m.groups()
    if name in (".", "..") or Path(rest).is_absolute() or ".." in Path(rest).parts:
        raise URDFError(f"mesh {filename!r}: '..' or an absolute path out of the package {name!r} (refused)")
    if package_map and name in package_map:
        root = Path(os.fspath(package_map[name]))
        return _inside(root / rest, root, filename)
    for d in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        if (Path(d) / name / rest).exists():
            return _inside(Path(d) / name / rest, Path(d) / name, filename)
    for up in (urdf_dir, *urdf_dir.parents):
        if up.name == name and (up / rest).exists():
            return _inside(up / rest, up, filename)
        if (up / name / rest).exists():
            return _inside(up / name / rest, up / name, filename)
    return urdf_dir / rest


def _check_package_map(package_map) -> None:
    from collections.abc import Mapping

    if package_map is not None and not isinstance(package_map, Mapping):
        raise ArgumentTypeError(
            f"package_map must be a dict of package name -> folder, got {type(package_map).__name__}"
        )


def _read_mesh(path: Path):
    """One trimesh of the whole file, scene transforms applied, duplicate vertices merged."""
    import trimesh

    loaded: Any = trimesh.load(str(path), force="scene")  # a Scene: to_geometry, or dump in older trimesh
    mesh = loaded.to_geometry() if hasattr(loaded, "to_geometry") else loaded.dump(concatenate=True)
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ArgumentError(f"{path} holds no triangles")
    colour = None
    try:
        c = np.asarray(mesh.visual.main_color, dtype=float) / 255.0  # type: ignore[union-attr]  # caught below
        if c.shape == (4,) and not np.allclose(c[:3], 1.0):
            colour = tuple(c)
    except (AttributeError, ValueError):  # a texture without a main colour
        pass
    mesh.merge_vertices()
    return mesh, colour


def _cluster(V, F, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertex clustering: vertices snapped to a grid of ``cell`` (m) merged, collapsed triangles dropped."""
    keys = np.floor(V / cell).astype(np.int64)
    _, first, label = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    label = label.reshape(-1)
    sums = np.zeros((len(first), 3))
    np.add.at(sums, label, V)
    centres = sums / np.bincount(label, minlength=len(first))[:, None]
    G = label[F]
    keep = (G[:, 0] != G[:, 1]) & (G[:, 1] != G[:, 2]) & (G[:, 0] != G[:, 2])
    G = np.unique(np.sort(G[keep], axis=1), axis=0, return_index=True)[1]
    faces = label[F][keep][np.sort(G)]
    used, faces = np.unique(faces, return_inverse=True)
    return centres[used], faces.reshape(-1, 3)


def _decimate(V, F, target: int) -> tuple[np.ndarray, np.ndarray]:
    """The mesh with at most ``target`` triangles (unchanged when already below).

    Quadric decimation first (``fast-simplification``, through trimesh);
    CAD meshes with many open seams stall above the target, so what is
    still too large is then vertex-clustered on the coarsest grid that
    keeps at most ``target`` triangles.
    """
    if len(F) <= target:
        return V, F
    try:
        import trimesh

        simple = trimesh.Trimesh(V, F, process=False).simplify_quadric_decimation(face_count=int(target))
        if len(simple.faces) > 0:
            V, F = np.asarray(simple.vertices, dtype=float), np.asarray(simple.faces, dtype=np.int64)
    except ImportError:  # fast-simplification missing: clustering alone
        pass
    if len(F) <= target:
        return V, F
    size = float(np.max(np.ptp(V, axis=0)))
    lo, hi = size * 1e-5, size  # a cell of the whole size leaves nothing; one of 1e-5 keeps everything
    best = None
    for _ in range(24):
        mid = math.sqrt(lo * hi)
        Vc, Fc = _cluster(V, F, mid)
        if len(Fc) <= target:
            hi, best = mid, (Vc, Fc)
        else:
            lo = mid
    return best if best is not None and len(best[1]) > 0 else (V, F)


def _shares(counts, decimated, budget: int) -> list[int]:
    """Triangles each mesh may keep so that all together keep to ``budget``.

    Shares are in proportion to the meshes' sizes, at least
    ``_MIN_TRIANGLES`` (or the whole mesh if smaller); primitives (not
    ``decimated``) keep theirs and come off the budget first. Only when
    every mesh is at its floor can the total exceed ``budget``.
    """
    counts = np.asarray(counts, dtype=float)
    free = np.asarray(decimated, dtype=bool)
    room = budget - counts[~free].sum()
    if counts[free].sum() <= room:
        return [int(c) for c in counts]
    floor = np.minimum(counts, _MIN_TRIANGLES)
    share = np.where(free, np.maximum(floor, np.floor(room * counts / counts[free].sum())), counts)
    share = np.minimum(share, counts)
    excess = share[free].sum() - room
    above = free & (share > floor)
    if excess > 0 and above.any():
        slack = (share - floor)[above]
        share[above] = floor[above] + np.floor(slack * max(0.0, 1.0 - excess / slack.sum()))
    return [int(x) for x in share]


def load_urdf_meshes(
    path: str | os.PathLike[str],
    base_link: str | None = None,
    tip_link: str | None = None,
    *,
    package_map: dict[str, Any] | None = None,
    budget: int | None = TRIANGLE_BUDGET,
    robot: SerialRobot | None = None,
    allow_absolute: bool | None = None,
) -> RobotMeshes:
    """The visual meshes of a URDF file on the chain of :func:`chasles.urdf.load_urdf`.

    Parameters
    ----------
    path : str or os.PathLike
        The URDF file.
    base_link, tip_link : str, optional
        The chain, as in :func:`chasles.urdf.load_urdf`.
    package_map : dict, optional
        ``{package name: folder}`` for ``package://`` mesh names.
    budget : int or None
        Largest number of triangles of all meshes together (each mesh gets
        a share in proportion to its triangles, at least 60, so a robot of
        many small meshes may keep more); ``None`` keeps the meshes as they
        are.
    robot : SerialRobot, optional
        The robot loaded from the file, for the solids that replace missing
        meshes (default: loaded here without dynamics).
    allow_absolute : bool, optional
        Read ``file://`` and absolute mesh names (default: the environment
        variable ``CHASLES_ALLOW_ABSOLUTE_MESHES``, else they are refused and
        their links drawn as solids).

    Returns
    -------
    RobotMeshes
        ``kind`` ``"urdf"``, ``"mixed"`` when the visuals of some links could
        not be read and those links are drawn as solids, ``"solids"`` when
        none could be read or the file has no visuals. Links without a
        ``<visual>`` are not drawn when others have one.

    Warns
    -----
    UserWarning
        Once, naming the mesh files that could not be found or read.
    """
    from .urdf import load_urdf, visual_elements

    if budget is not None and (isinstance(budget, bool) or not isinstance(budget, (int, np.integer)) or budget < 1):
        raise ArgumentError(f"budget must be a positive number of triangles or None, got {budget!r}")
    _check_package_map(package_map)
    elements = visual_elements(path, base_link, tip_link)
    if robot is None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            robot = load_urdf(path, base_link, tip_link, dynamics=False)
    loaded, missing = _read_visuals(elements, path, package_map, allow_absolute)
    counts = [len(m[1]) if isinstance(m, tuple) else len(m.faces) for _, m, _ in loaded]
    decimated = [not isinstance(m, tuple) for _, m, _ in loaded]
    targets = counts if budget is None else _shares(counts, decimated, int(budget))
    parts = [_placed_part(e, mesh, rgba, target) for (e, mesh, rgba), target in zip(loaded, targets, strict=True)]
    if missing:
        warnings.warn(
            f"{path}: {len(missing)} mesh(es) could not be read and are drawn as simple solids: "
            + ", ".join(m.split(" (", 1)[0].rsplit("/", 1)[-1] for m in missing)
            + f" (the first: {missing[0]}; pass package_map= or set ROS_PACKAGE_PATH)",
            UserWarning,
            stacklevel=2,
        )
    covered = {p.link for p in parts}
    failed = {e.link for e in elements} - covered  # links that had visuals, none of which could be read
    # Links that had visuals, none readable, get solids; a file with no visual at all gets solids throughout.
    bare = [k for k in range(-1, robot.n) if k in failed or not covered]
    if not bare:
        return RobotMeshes(tuple(parts), "urdf")
    parts += _solids_of(robot, bare, _solid_size(robot))
    return RobotMeshes(tuple(parts), "solids" if len(covered) == 0 else "mixed")


def _read_visuals(elements: list, urdf_path, package_map, allow_absolute=None) -> tuple[list, list]:
    """The visuals that can be read, as ``(element, mesh, rgba)``, and the mesh files that cannot, described.

    A mesh is a ``trimesh.Trimesh`` (scaled and decimated later); a box, cylinder or sphere is its
    ``(vertices, faces)`` already.
    """
    try:
        import trimesh
    except ImportError:
        trimesh = None  # type: ignore[assignment]  # the optional dependency is missing
    loaded, missing = [], []
    for e in elements:
        if e.geometry != "mesh":
            loaded.append((e, _primitive(e), e.rgba or _GREY))
            continue
        try:
            file = resolve_mesh_path(e.filename, urdf_path, package_map, allow_absolute=allow_absolute)
        except URDFError as exc:  # a name that is not a mesh's, absolute or out of its package: never read
            missing.append(f"{e.filename} ({str(exc).split(': ', 1)[-1]})")
            continue
        if trimesh is None:
            missing.append(f"{e.filename} (trimesh is not installed: pip install 'chasles[plot]')")
            continue
        try:
            mesh, colour = _read_mesh(file)
        except Exception as exc:  # a missing or unreadable file degrades to solids
            missing.append(
                f"{e.filename} ({type(exc).__name__}: {exc})" if file.exists() else f"{e.filename} (not found: {file})"
            )
            continue
        loaded.append((e, mesh, e.rgba or colour or _GREY))
    return loaded, missing


def _primitive(e) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices, faces)`` of a box, cylinder (24 sides, along z, centred) or sphere visual, in its own frame."""
    if e.geometry == "box":
        return _box(np.eye(4), e.size)
    if e.geometry == "cylinder":
        return _cylinder([0, 0, -e.size[2] / 2], [0, 0, e.size[2] / 2], e.size[0], 24)
    return _sphere(np.eye(4), e.size[0])


def _placed_part(e, mesh, rgba, target: int) -> MeshPart:
    """The part of one visual at home, base frame: a mesh scaled and decimated to ``target`` triangles."""
    if isinstance(mesh, tuple):
        V, F = mesh
    else:
        V = np.asarray(mesh.vertices, dtype=float) * e.scale
        F = np.asarray(mesh.faces, dtype=np.int64)
        V, F = _decimate(V, F, target)
    V = V @ e.home[:3, :3].T + e.home[:3, 3]
    return MeshPart(e.link, f"{e.link_name}: {e.filename or e.geometry}", V, F, tuple(float(c) for c in rgba))


_URDF_SOURCE = re.compile(r"^URDF (?P<path>.*), base_link '(?P<base>[^']*)', tip_link '(?P<tip>[^']*)'$")


@lru_cache(maxsize=16)
def _cached_urdf_meshes(
    path: str, base: str, tip: str, package_items: tuple, budget, mtime: float, allow_absolute: bool
) -> RobotMeshes:
    return load_urdf_meshes(
        path, base, tip, package_map=dict(package_items) or None, budget=budget, allow_absolute=allow_absolute
    )


def robot_meshes(
    robot: SerialRobot,
    *,
    package_map: dict[str, Any] | None = None,
    budget: int | None = TRIANGLE_BUDGET,
    allow_absolute: bool | None = None,
) -> RobotMeshes:
    """The parts to draw ``robot`` with: its URDF meshes when it came from a URDF file, else link solids.

    A robot made by :func:`chasles.urdf.load_urdf` names its file and chain
    in ``robot.source``; the meshes are read once per file, chain and budget
    and cached.

    Parameters
    ----------
    robot : SerialRobot
        The robot.
    package_map : dict, optional
        ``{package name: folder}`` for ``package://`` mesh names.
    budget : int or None
        Triangle budget of the meshes (:func:`load_urdf_meshes`).
    allow_absolute : bool, optional
        Read ``file://`` and absolute mesh names (:func:`resolve_mesh_path`).

    Returns
    -------
    RobotMeshes
    """
    _check_package_map(package_map)
    m = _URDF_SOURCE.match(str(getattr(robot, "source", "")))
    if m is not None and Path(m["path"]).is_file():
        items = tuple(sorted((str(k), os.fspath(v)) for k, v in (package_map or {}).items()))
        mtime = Path(m["path"]).stat().st_mtime
        meshes = _cached_urdf_meshes(
            m["path"], m["base"], m["tip"], items, budget, mtime, _absolute_allowed(allow_absolute)
        )
        if all(p.link < robot.n for p in meshes.parts):
            return meshes
    return link_solids(robot)
