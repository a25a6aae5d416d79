"""Obstacles for the links of a serial robot: planes and spheres, and the clearance rows of each.

What a link is, geometrically
-----------------------------
A :class:`~chasles.model.robot.SerialRobot` is joint screws and a tool pose: it has no link frames. Each
joint ``i`` is given a *joint origin* ``o_i`` on its axis, at home (``q = 0``), base frame
(:func:`joint_origins`), the points of the stick figure the path figure draws:

- ``o_i`` is the point of joint ``i``'s axis nearest ``o_{i-1}`` (the base origin before joint 0): where
  consecutive axes meet, the meeting point;
- a prismatic joint has no axis position: its origin is ``o_{i-1}`` (the base origin for joint 0);
- ``o_n`` is the tool point of the home pose ``M``.

Link ``i`` (the body moved by joint ``i`` and no later joint) is the **capsule** of the segment
``o_i -> o_{i+1}``, both points carried by link ``i`` (``P_i(q) o``, with ``P_i = e^{q_1 s_1} ...
e^{q_i s_i}``), with a radius; a segment shorter than 1e-9 m is a point. This is the robot's kinematic
skeleton: for an arm whose consecutive axes meet or whose common normals are short (the Panda, the PUMA),
it runs along the arm; an offset link is the straight line between its two joint origins, so give the
capsule a radius that covers the real link.

A link is named in ``links`` by its joint's name, by the joint's 0-based index, or ``"tool"`` (the tool
point, a point). A **point on a link** is a pair ``(link, point)``: ``point`` (3,) is where the point is
at home (``q = 0``), base frame, m; it moves with that link (``("tool", M @ p)`` for a point ``p`` of the
tool frame, e.g. a finger tip).

Clearance rows
--------------
:func:`clearance_rows` gives, for each (link geometry, obstacle) pair, rows ``d`` (m; positive on the
allowed side, the radii subtracted), ``J`` (k, n) with ``d' = J qd`` and ``dJ_qd`` (k,) with
``d'' = J qdd + dJ_qd``:

- capsule vs plane: two rows, one per endpoint (the closest point of a segment to a plane is an
  endpoint, so the smaller row is the exact clearance and both rows are smooth); a point: one row;
- capsule vs sphere: one row, the closest point of the segment to the centre (``t*`` clamped to
  ``[0, 1]``). ``d`` is continuous and once differentiable in ``q``; ``dJ_qd`` jumps where ``t*``
  reaches an end of the segment (piecewise smooth) and is undefined where the centre lies on the segment.

Rows come obstacle by obstacle, and within an obstacle link by link in the order of its ``links``;
:func:`clearance_labels` names each row.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from ..errors import ArgumentError, ArgumentTypeError, NonfiniteResultError
from ..model.robot import check_method

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = [
    "OBSTACLE_KINDS",
    "POINT_LENGTH",
    "Plane",
    "Sphere",
    "clearance_labels",
    "clearance_rows",
    "clearances",
    "joint_origins",
    "link_geometry",
    "pack_obstacles",
    "smallest_clearances",
]

#: The obstacle kinds, as written in a scenario's ``[[obstacle]] kind``.
OBSTACLE_KINDS = ("plane", "sphere")
#: Segments shorter than this (m) are points.
POINT_LENGTH = 1e-9


def _check_radius(x: Any, name: str) -> float:
    r = float(se3.check_finite(x, name, shape=()))
    if r < 0:
        raise ArgumentError(f"{name} must be >= 0 m, got {r!r}")
    return r


def _check_link(entry: Any, name: str) -> Any:
    """One entry of ``links``: a name, an index, or ``(link, point)``; returned hashable."""
    if isinstance(entry, str):
        return entry
    if isinstance(entry, int | np.integer) and not isinstance(entry, bool):
        if entry < 0:
            raise ArgumentError(f"{name} is a joint index, which must be >= 0, got {entry!r}")
        return int(entry)
    if isinstance(entry, Sequence) and len(entry) == 2:
        link = _check_link(entry[0], f"{name}[0]")
        if isinstance(link, tuple):
            raise ArgumentError(f"{name}[0] must be a joint name, index or 'tool', got {entry[0]!r}")
        point = se3.check_finite(entry[1], f"{name}[1] (the point at home, base frame, m)", shape=(3,))
        return (link, tuple(float(x) for x in point))
    raise ArgumentTypeError(
        f"{name} must be a joint name, a joint index, 'tool' or a pair (link, point (3,)), got {entry!r}"
    )


def _check_links(links: Any, owner: str) -> tuple:
    if isinstance(links, str) or not isinstance(links, Sequence) or isinstance(links, bytes):
        raise ArgumentTypeError(
            f"{owner}.links must be a list of links (joint names, indices or 'tool'), got {links!r}"
        )
    if len(links) == 0:
        raise ArgumentError(f"{owner}.links is empty: name at least one link (a joint name, an index or 'tool')")
    return tuple(_check_link(x, f"{owner}.links[{i}]") for i, x in enumerate(links))


def _readonly3(x: ArrayLike, name: str) -> np.ndarray:
    a = np.array(se3.check_finite(x, name, shape=(3,)), dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Plane:
    """A plane the links must stay on one side of: the half-space ``dot(normal, x - point) >= radius``.

    Parameters
    ----------
    point : array_like, shape (3,)
        A point of the plane, base frame, m.
    normal : array_like, shape (3,)
        Points to the side the links must stay on; normalised on construction (a zero normal is refused).
    links : sequence
        The links kept on that side: joint names, 0-based joint indices, ``"tool"``, or pairs
        ``(link, point)`` for a point on a link (see the module's notes).
    radius : float, optional
        Radius of each link's capsule (or of each point), m; default 0.

    Raises
    ------
    ArgumentError, ArgumentTypeError
        For a non-finite or badly shaped point or normal, a zero normal, a negative radius, or empty or
        malformed ``links``. A link name unknown to the robot is refused when the plane is used with it.
    """

    #: The scenario file's ``kind``.
    kind: ClassVar[str] = "plane"
    point: np.ndarray
    normal: np.ndarray
    links: tuple
    radius: float = 0.0

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("point", _readonly3(self.point, "Plane.point"))
        normal = np.array(se3.check_finite(self.normal, "Plane.normal", shape=(3,)), dtype=float)
        length = float(np.linalg.norm(normal))
        if not length > 1e-12:
            raise ArgumentError(f"Plane.normal must be a nonzero vector (it is normalised), got {normal.tolist()}")
        set_("normal", _readonly3(normal / length, "Plane.normal"))
        set_("links", _check_links(self.links, "Plane"))
        set_("radius", _check_radius(self.radius, "Plane.radius"))

    def __repr__(self) -> str:
        return f"Plane(point={self.point.tolist()}, normal={self.normal.tolist()}, links={list(self.links)}, radius={self.radius})"


@dataclass(frozen=True, eq=False)
class Sphere:
    """A ball the links must stay out of: ``|x - center| >= radius + link_radius``.

    Parameters
    ----------
    center : array_like, shape (3,)
        Centre, base frame, m.
    radius : float
        Radius of the ball, m (>= 0).
    links : sequence
        The links kept out: joint names, 0-based joint indices, ``"tool"``, or pairs ``(link, point)``
        (see the module's notes).
    link_radius : float, optional
        Radius of each link's capsule (or of each point), m; default 0.

    Raises
    ------
    ArgumentError, ArgumentTypeError
        For a non-finite or badly shaped centre, a negative radius, or empty or malformed ``links``.
    """

    #: The scenario file's ``kind``.
    kind: ClassVar[str] = "sphere"
    center: np.ndarray
    radius: float
    links: tuple
    link_radius: float = 0.0

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("center", _readonly3(self.center, "Sphere.center"))
        set_("radius", _check_radius(self.radius, "Sphere.radius"))
        set_("links", _check_links(self.links, "Sphere"))
        set_("link_radius", _check_radius(self.link_radius, "Sphere.link_radius"))

    def __repr__(self) -> str:
        return (
            f"Sphere(center={self.center.tolist()}, radius={self.radius}, links={list(self.links)}, "
            f"link_radius={self.link_radius})"
        )


# ------------------------------------------------------------------ geometry of the links
def joint_origins(robot: SerialRobot) -> np.ndarray:
    """The joint origins ``o_0, ..., o_{n-1}`` and the tool point ``o_n`` at home, base frame.

    The joint points are those of the path figure's stick figure (:func:`chasles.meshes.home_joint_points`):
    each on its joint's axis, the one nearest the previous point (the base origin before joint 0); a
    prismatic joint repeats the previous point.

    Parameters
    ----------
    robot : SerialRobot
        The robot.

    Returns
    -------
    numpy.ndarray, shape (n + 1, 3)
        m.
    """
    from ..model.meshes import home_joint_points

    return np.concatenate([home_joint_points(robot), robot.home_pose[None, :3, 3]])


def _link_index(robot: SerialRobot, link: Any, where: str) -> int:
    """0-based index of the link named by ``link`` (the tool is link ``n``)."""
    if isinstance(link, str):
        if link == "tool":
            return robot.n
        if link not in robot.joint_names:
            raise ArgumentError(
                f"{where}: no link {link!r} in {robot.name!r}; a link is one of its joints "
                f"{robot.joint_names}, an index 0-{robot.n - 1}, or 'tool'"
            )
        return robot.joint_names.index(link)
    if not 0 <= link < robot.n:
        raise ArgumentError(f"{where}: link index {link!r} is out of range for {robot.name!r} (0-{robot.n - 1})")
    return int(link)


def _obstacles(obstacles: Any) -> tuple:
    if isinstance(obstacles, Plane | Sphere):
        return (obstacles,)
    items = tuple(obstacles)
    for i, ob in enumerate(items):
        if not isinstance(ob, Plane | Sphere):
            raise ArgumentTypeError(f"obstacles[{i}] must be a Plane or a Sphere, got {ob!r}")
    return items


def link_geometry(robot: SerialRobot, obstacles: Any) -> list:
    """The geometry of every (obstacle, link) pair, bound to ``robot``, in row order.

    Parameters
    ----------
    robot : SerialRobot
        The robot the links belong to.
    obstacles : Plane, Sphere or sequence of them
        The obstacles.

    Returns
    -------
    list of tuple
        ``(obstacle index, body, a, b, label)`` per pair: ``body`` the 0-based link that carries the
        geometry (``n - 1`` for the tool), ``a`` and ``b`` (3,) the segment's ends at home, base frame, m
        (``b is None`` for a point), ``label`` the link as written.

    Raises
    ------
    ArgumentError
        For a link unknown to ``robot``.
    """
    origins = joint_origins(robot)
    out = []
    for k, ob in enumerate(_obstacles(obstacles)):
        for j, entry in enumerate(ob.links):
            where = f"obstacles[{k}].links[{j}]"
            link, point = (entry, None) if not isinstance(entry, tuple) else entry
            i = _link_index(robot, link, where)
            body = min(i, robot.n - 1)
            if point is not None:
                out.append((k, body, np.array(point), None, entry))
            elif i == robot.n:
                out.append((k, body, origins[-1].copy(), None, entry))
            else:
                a, b = origins[i], origins[i + 1]
                out.append((k, body, a.copy(), None if np.linalg.norm(b - a) < POINT_LENGTH else b.copy(), entry))
    return out


def _point_motion(x: np.ndarray, V: np.ndarray, A: np.ndarray) -> tuple:
    """Velocity and bias acceleration of a point carried by a body of spatial twist ``V``, bias rate ``A``."""
    xd = V[3:] + np.cross(V[:3], x)
    xdd = A[3:] + np.cross(A[:3], x) + np.cross(V[:3], xd)
    return xd, xdd


def _point_jacobian(x: np.ndarray, Jb: np.ndarray) -> np.ndarray:
    """(3, n) map from ``qd`` to the velocity of a point ``x`` of a body whose twist is ``Jb qd``."""
    return Jb[3:] - np.cross(x, Jb[:3].T).T


def _sphere_row(ob: Sphere, ends: list, V: np.ndarray, A: np.ndarray, Jb: np.ndarray) -> tuple:
    """``(d, J row, dJ_qd)`` of a point (one end) or a segment (two) carried by a body against a sphere."""
    x, tau_rate = ends[0], 0.0
    xd, _ = _point_motion(x, V, A)
    full = xd  # the velocity of the closest point itself (it slides along a segment)
    if len(ends) == 2:
        seg = ends[1] - ends[0]
        L2 = float(seg @ seg)
        tau = float((ob.center - ends[0]) @ seg) / L2
        if 0.0 < tau < 1.0:
            tau_rate = float(-xd @ seg + (ob.center - ends[0]) @ np.cross(V[:3], seg)) / L2
        tau = min(max(tau, 0.0), 1.0)
        x = ends[0] + tau * seg
        xd, _ = _point_motion(x, V, A)  # the velocity of the body's point at x
        full = xd + tau_rate * seg
    r = x - ob.center
    dist = float(np.linalg.norm(r))
    if dist < POINT_LENGTH:  # the centre on the link: any direction is a normal; take the base x axis
        r, dist = np.array([POINT_LENGTH, 0.0, 0.0]), POINT_LENGTH
    u = r / dist
    bias = A[3:] + np.cross(A[:3], x) + np.cross(V[:3], full)
    return (
        dist - ob.radius - ob.link_radius,
        u @ _point_jacobian(x, Jb),
        float(u @ bias + (full - u * (u @ full)) @ xd / dist),
    )


def clearance_rows(robot: SerialRobot, q: ArrayLike, qd: ArrayLike, obstacles: Any, method: str = "numpy") -> tuple:
    """Signed clearances of the named links to the obstacles, and their first and second rates.

    Parameters
    ----------
    robot : SerialRobot
        The robot.
    q, qd : array_like, shape (n,)
        Joint coordinates (rad or m) and rates (rad/s or m/s).
    obstacles : Plane, Sphere or sequence of them
        The obstacles (rows in the order of the module's notes).
    method : str, optional
        ``"numpy"`` (default, this module's reference) or ``"compiled"`` (the kernel
        :func:`chasles._compiled.obstacle_kernels.clearance_rows_one` on :func:`pack_obstacles`' table,
        which a compiled control step calls; compiled on first use).

    Returns
    -------
    d : numpy.ndarray, shape (k,)
        Clearance, m: positive on the allowed side, minus the radii.
    J : numpy.ndarray, shape (k, n)
        ``d' = J qd``, m/rad (or m/m).
    dJ_qd : numpy.ndarray, shape (k,)
        ``d'' = J qdd + dJ_qd``, m/s^2.

    Raises
    ------
    ArgumentError
        For a bad ``q`` or ``qd`` or a link unknown to ``robot``.
    """
    q, qd = robot._check_pair(q, qd)
    if q.ndim != 1:
        raise ArgumentError(f"q must have shape ({robot.n},), got shape {q.shape}")
    obstacles = _obstacles(obstacles)
    if check_method(method) == "compiled":
        return _compiled_rows(robot, q, qd, obstacles)
    pairs = link_geometry(robot, obstacles)
    P = robot.link_poses(q)  # (n, 4, 4)
    S = robot.joint_screws(q)  # (6, n)
    Sd = robot.jacobian_rate(q, qd)  # (6, n)
    n = robot.n
    d, J, b = [], [], []
    for k, body, a, e, _ in pairs:
        ob = obstacles[k]
        Jb = np.zeros((6, n))
        Jb[:, : body + 1] = S[:, : body + 1]
        V = Jb @ qd
        A = Sd[:, : body + 1] @ qd[: body + 1]
        ends = [P[body, :3, :3] @ a + P[body, :3, 3]]
        if e is not None:
            ends.append(P[body, :3, :3] @ e + P[body, :3, 3])
        if isinstance(ob, Plane):
            for x in ends:
                _, xdd = _point_motion(x, V, A)
                d.append(float(ob.normal @ (x - ob.point)) - ob.radius)
                J.append(ob.normal @ _point_jacobian(x, Jb))
                b.append(float(ob.normal @ xdd))
            continue
        row = _sphere_row(ob, ends, V, A, Jb)
        d.append(row[0])
        J.append(row[1])
        b.append(row[2])
    if not d:
        return np.zeros(0), np.zeros((0, n)), np.zeros(0)
    return np.array(d), np.array(J), np.array(b)


def _compiled_rows(robot: SerialRobot, q: np.ndarray, qd: np.ndarray, obstacles: tuple) -> tuple:
    from .._compiled import api as fast
    from .._compiled import obstacle_kernels as ok
    from .._compiled import obstacle_layout as ol

    table = pack_obstacles(robot, obstacles)
    k, n = table.shape[0], robot.n
    d, J, bias = np.zeros(k), np.zeros((k, n)), np.zeros(k)
    scratch = np.zeros((n, ol.SCRATCH_WIDTH))
    q, qd = np.ascontiguousarray(q, dtype=float), np.ascontiguousarray(qd, dtype=float)
    if ok.clearance_rows_one(fast._packed(robot).links, table, q, qd, scratch, d, J, bias):
        raise NonfiniteResultError(f"the clearance rows are not finite at q = {q.tolist()}, qd = {qd.tolist()}")
    return d, J, bias


def clearance_labels(robot: SerialRobot, obstacles: Any) -> list:
    """What each row of :func:`clearance_rows` is: ``(obstacle index, link as written, end)``.

    Parameters
    ----------
    robot : SerialRobot
        The robot.
    obstacles : Plane, Sphere or sequence of them
        The obstacles.

    Returns
    -------
    list of tuple
        One per row: ``end`` is ``0`` or ``1`` for the two ends of a capsule against a plane, ``None``
        for a point or a capsule against a sphere.
    """
    obstacles = _obstacles(obstacles)
    out = []
    for k, _, _, e, label in link_geometry(robot, obstacles):
        if isinstance(obstacles[k], Plane) and e is not None:
            out += [(k, label, 0), (k, label, 1)]
        else:
            out.append((k, label, None))
    return out


def clearances(robot: SerialRobot, q: ArrayLike, obstacles: Any) -> np.ndarray:
    """The clearances ``d`` of :func:`clearance_rows` for a stack of configurations (no rates).

    Parameters
    ----------
    robot : SerialRobot
        The robot.
    q : array_like, shape (..., n)
        Joint coordinates, rad or m (e.g. the samples of a run).
    obstacles : Plane, Sphere or sequence of them
        The obstacles.

    Returns
    -------
    numpy.ndarray, shape (..., k)
        Clearance of each row, m (positive on the allowed side, minus the radii).

    Raises
    ------
    ArgumentError
        For a bad ``q`` or a link unknown to ``robot``.
    """
    q = robot.check_configuration(q)
    obstacles = _obstacles(obstacles)
    P = robot.link_poses(q)  # (..., n, 4, 4)
    out = []
    for k, body, a, e, _ in link_geometry(robot, obstacles):
        ob = obstacles[k]
        R, p = P[..., body, :3, :3], P[..., body, :3, 3]
        ends = [R @ a + p] + ([] if e is None else [R @ e + p])
        if isinstance(ob, Plane):
            out += [(x - ob.point) @ ob.normal - ob.radius for x in ends]
            continue
        x = ends[0]
        if len(ends) == 2:
            seg = ends[1] - ends[0]
            tau = np.clip(np.sum((ob.center - ends[0]) * seg, axis=-1) / np.sum(seg * seg, axis=-1), 0.0, 1.0)
            x = ends[0] + tau[..., None] * seg
        out.append(np.linalg.norm(x - ob.center, axis=-1) - ob.radius - ob.link_radius)
    if not out:
        return np.zeros(q.shape[:-1] + (0,))
    return np.stack(out, axis=-1)


def pack_obstacles(robot: SerialRobot, obstacles: Any) -> np.ndarray:
    """The obstacle table the compiled rows read, one row per clearance row.

    Parameters
    ----------
    robot : SerialRobot
        The robot whose links the obstacles name (names are resolved here).
    obstacles : Plane, Sphere or sequence of them
        What to pack, in row order.

    Returns
    -------
    numpy.ndarray, shape (k, ROW_WIDTH)
        The layout of :mod:`chasles._compiled.obstacle_layout` (kind, carrying link, home points, the
        plane's point and normal or the sphere's centre, the radii), rows in the order of
        :func:`clearance_rows`. :func:`clearance_rows` with ``method="compiled"`` evaluates it.

    Raises
    ------
    ArgumentError
        When a link name or index is not one of ``robot``'s.
    """
    from .._compiled import obstacle_layout as ol

    obstacles = _obstacles(obstacles)
    rows = []
    for k, body, a, e, _ in link_geometry(robot, obstacles):
        ob = obstacles[k]
        if isinstance(ob, Plane):
            for x in [a] + ([] if e is None else [e]):
                row = np.zeros(ol.ROW_WIDTH)
                row[ol.KIND], row[ol.BODY], row[ol.OFFSET] = ol.PLANE_POINT, body, ob.radius
                row[ol.A : ol.A + 3], row[ol.SITE : ol.SITE + 3], row[ol.NORMAL : ol.NORMAL + 3] = (
                    x,
                    ob.point,
                    ob.normal,
                )
                rows.append(row)
            continue
        row = np.zeros(ol.ROW_WIDTH)
        row[ol.KIND] = ol.SPHERE_POINT if e is None else ol.SPHERE_SEGMENT
        row[ol.BODY], row[ol.OFFSET] = body, ob.radius + ob.link_radius
        row[ol.A : ol.A + 3], row[ol.SITE : ol.SITE + 3] = a, ob.center
        if e is not None:
            row[ol.B : ol.B + 3] = e
        rows.append(row)
    return np.array(rows).reshape(len(rows), ol.ROW_WIDTH)


def smallest_clearances(robot: SerialRobot, q: ArrayLike, obstacles: Any) -> np.ndarray:
    """The smallest clearance of each obstacle's named links over a run's samples.

    Parameters
    ----------
    robot : SerialRobot
        The robot.
    q : array_like, shape (m, n)
        The joint coordinates of the samples, rad or m; samples with a non-finite entry are skipped.
    obstacles : Plane, Sphere or sequence of them
        The obstacles.

    Returns
    -------
    numpy.ndarray, shape (len(obstacles),)
        m, per obstacle, the minimum over its rows and the samples (negative where a link crossed it;
        NaN when no sample is finite).
    """
    obstacles = _obstacles(obstacles)
    q = np.asarray(q, dtype=float).reshape(-1, robot.n)
    q = q[np.all(np.isfinite(q), axis=1)]
    out = np.full(len(obstacles), np.nan)
    if len(q) == 0 or not obstacles:
        return out
    d = clearances(robot, q, obstacles)  # (m, k)
    owner = np.array([k for k, _, _ in clearance_labels(robot, obstacles)])
    for k in range(len(obstacles)):
        out[k] = float(np.min(d[:, owner == k]))
    return out
