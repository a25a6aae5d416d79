"""Read and write serial robots as URDF files.

:func:`load_urdf` turns the serial chain of a URDF tree, from a base link to a
tip link, into a :class:`~chasles.robot.SerialRobot`; :func:`to_urdf` writes a
robot back out so that other tools (Pinocchio, MuJoCo, the Robotics Toolbox)
can load it.

The file is parsed with the standard library's :mod:`xml.etree.ElementTree`:
a URDF is a small XML document with no includes (xacro must be expanded
first), and the URDF parser packages pull in trimesh or lxml for the meshes
that chasles does not use.

Conventions of the import (see ``docs/architecture.md``):

- the base frame is the frame of ``base_link``; joint screws are spatial,
  ``(omega, v)``, at ``q = 0``: a revolute axis ``w`` through ``r`` gives
  ``(w, r x w)``, a prismatic one ``(0, w)``;
- the home pose ``M`` is the pose of ``tip_link`` at ``q = 0``;
- URDF ``rpy`` are fixed-axis roll, pitch, yaw: ``R = Rz(y) Ry(p) Rx(r)``;
- links joined by fixed joints are one rigid body; movable joints that are not
  on the path from base to tip (a gripper's fingers beyond the tip, a second
  arm) are locked at zero with a :class:`UserWarning` naming them, and their
  links count in the link they hang from;
- ``<dynamics damping friction>`` become ``robot.viscous`` and
  ``robot.coulomb``; meshes, collision and transmission elements are ignored.

Examples
--------
>>> import os, tempfile
>>> import numpy as np
>>> from chasles import SerialRobot, SpatialInertia, se3
>>> from chasles.urdf import load_urdf, to_urdf
>>> link = SpatialInertia.from_mass_com_inertia(1.0, [0.1, 0, 0.3], np.eye(3) * 1e-3)
>>> home = np.eye(4)
>>> home[:3, 3] = [0.5, 0.0, 0.3]
>>> arm = SerialRobot.from_screws(
...     [se3.screw([0, 0, 1], [0, 0, 0]), se3.screw([0, 1, 0], [0, 0, 0.3])], home, inertias=[link, link]
... )
>>> path = os.path.join(tempfile.mkdtemp(), "arm.urdf")
>>> _ = to_urdf(arm, path)
>>> back = load_urdf(path)  # the only leaf, "tool", is the tip
>>> bool(np.allclose(back.screws, arm.screws) and np.allclose(back.home_pose, home))
True
"""

from __future__ import annotations

import math
import os
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from ..errors import ArgumentError, ArgumentTypeError, URDFError
from .inertia import SpatialInertia
from .robot import SerialRobot

__all__ = [
    "load_urdf",
    "rotation_to_rpy",
    "rpy_to_rotation",
    "to_urdf",
    "visual_elements",
    "VisualElement",
]

#: URDF joint types and how chasles treats them.
_MOVABLE = ("revolute", "continuous", "prismatic")
_UNSUPPORTED = ("floating", "planar")
_JOINT_TYPES = ("fixed", *_MOVABLE, *_UNSUPPORTED)

# URDF has no infinity and urdfdom (Pinocchio's parser) rejects "inf", so
# to_urdf writes this for an unlimited value and load_urdf reads any number at
# least this large as unlimited.
_URDF_INF = 1e300


# --------------------------------------------------------------- rotations
def rpy_to_rotation(rpy: ArrayLike) -> np.ndarray:
    """Rotation matrix of URDF roll, pitch, yaw: ``Rz(yaw) Ry(pitch) Rx(roll)``.

    Parameters
    ----------
    rpy : array_like, shape (3,)
        Fixed-axis roll, pitch, yaw, rad.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
    """
    r, p, y = (float(a) for a in se3.check_finite(rpy, "rpy", shape=(3,)))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_to_rpy(R: ArrayLike) -> np.ndarray:
    """URDF roll, pitch, yaw of a rotation matrix, inverse of :func:`rpy_to_rotation`.

    Parameters
    ----------
    R : array_like, shape (3, 3)
        A rotation matrix.

    Returns
    -------
    numpy.ndarray, shape (3,)
        ``(roll, pitch, yaw)``, rad, pitch in ``[-pi/2, pi/2]``. At gimbal lock
        (pitch ``+-pi/2``) roll is chosen so that the angles still reproduce
        ``R`` to round-off.
    """
    R = se3.check_finite(R, "R", shape=(3, 3))
    # Roll from the last row; then Rz(y) Ry(p) = R Rx(r)', whose entries give
    # yaw and pitch to full precision even near gimbal lock.
    roll = math.atan2(R[2, 1], R[2, 2]) if math.hypot(R[2, 1], R[2, 2]) > 1e-300 else 0.0
    cr, sr = math.cos(roll), math.sin(roll)
    Rx_T = np.array([[1.0, 0.0, 0.0], [0.0, cr, sr], [0.0, -sr, cr]])
    G = R @ Rx_T  # = [[cy cp, -sy, cy sp], [sy cp, cy, sy sp], [-sp, 0, cp]]
    yaw = math.atan2(-G[0, 1], G[1, 1])
    pitch = math.atan2(-G[2, 0], G[2, 2])
    return np.array([roll, pitch, yaw])


def _pose(xyz, rpy) -> np.ndarray:
    g = np.eye(4)
    g[:3, :3] = rpy_to_rotation(rpy)
    g[:3, 3] = xyz
    return g


# ----------------------------------------------------------------- parsing
@dataclass
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray  # (4, 4), child frame in parent frame at q = 0
    axis: np.ndarray  # (3,), unit, in the child (joint) frame
    lower: float
    upper: float
    velocity: float
    effort: float
    damping: float
    friction: float
    mimic: str | None


def _file_path(path) -> str:
    """``os.fspath(path)``, or an ArgumentTypeError naming what ``path`` is."""
    try:
        return os.fspath(path)
    except TypeError:
        raise ArgumentTypeError(f"path must be a str or os.PathLike (a URDF file), got {path!r}") from None


class _Reader:
    """Parses one URDF file; every error names the file."""

    def __init__(self, path: Path):
        self.path = path

    def in_file(self, message: str) -> str:
        """``message`` prefixed with the file's path, for a :class:`URDFError`."""
        return f"{self.path}: {message}"

    def floats(self, elem, attr: str, n: int, default, where: str) -> np.ndarray:
        text = elem.get(attr) if elem is not None else None
        if text is None:
            return np.array(default, dtype=float)
        try:
            values = np.array([float(t) for t in text.split()])
        except ValueError:
            raise URDFError(self.in_file(f"{where}: {attr}={text!r} is not {n} numbers")) from None
        if values.shape != (n,) or not np.all(np.isfinite(values)):
            raise URDFError(self.in_file(f"{where}: {attr}={text!r} must be {n} finite numbers"))
        return values

    def number(self, elem, attr: str, default: float, where: str) -> float:
        text = elem.get(attr) if elem is not None else None
        if text is None:
            return default
        try:
            value = float(text)
        except ValueError:
            raise URDFError(self.in_file(f"{where}: {attr}={text!r} is not a number")) from None
        if math.isnan(value):
            raise URDFError(self.in_file(f"{where}: {attr}={text!r} is not a number"))
        return value

    def origin(self, elem, where: str) -> np.ndarray:
        o = elem.find("origin")
        return _pose(
            self.floats(o, "xyz", 3, [0.0, 0.0, 0.0], f"{where} <origin>"),
            self.floats(o, "rpy", 3, [0.0, 0.0, 0.0], f"{where} <origin>"),
        )

    def read(self) -> ET.Element:
        if not self.path.is_file():
            raise URDFError(self.in_file("no such file"))
        try:
            root = ET.parse(self.path).getroot()
        except ET.ParseError as exc:
            raise URDFError(self.in_file(f"not an XML file ({exc})")) from None
        if root.tag != "robot":
            raise URDFError(self.in_file(f"not a URDF file: the root element is <{root.tag}>, expected <robot>"))
        return root

    def joint(self, elem) -> _Joint:
        name = elem.get("name")
        if not name:
            raise URDFError(self.in_file("a <joint> has no name"))
        where = f"joint {name!r}"
        kind = elem.get("type")
        if kind not in _JOINT_TYPES:
            raise URDFError(self.in_file(f"{where} has type {kind!r}; expected one of {_JOINT_TYPES}"))
        ends = []
        for tag in ("parent", "child"):
            e = elem.find(tag)
            if e is None or not e.get("link"):
                raise URDFError(self.in_file(f"{where} has no <{tag} link=...>"))
            ends.append(e.get("link"))
        axis = self.floats(elem.find("axis"), "xyz", 3, [1.0, 0.0, 0.0], f"{where} <axis>")
        norm = float(np.linalg.norm(axis))
        if kind in _MOVABLE and norm < 1e-12:
            raise URDFError(self.in_file(f"{where} has a zero axis {axis.tolist()}"))
        limit = elem.find("limit")
        lower, upper = -np.inf, np.inf
        if kind in ("revolute", "prismatic") and limit is not None:
            if limit.get("lower") is not None or limit.get("upper") is not None:
                # URDF: a missing bound is 0 when the other one is given.
                lower = _unlimited(self.number(limit, "lower", 0.0, f"{where} <limit>"))
                upper = _unlimited(self.number(limit, "upper", 0.0, f"{where} <limit>"))
            if lower > upper:
                raise URDFError(self.in_file(f"{where} has lower limit {lower} above its upper limit {upper}"))
            if lower == upper:
                raise URDFError(
                    self.in_file(
                        f"{where} has lower limit = upper limit = {lower}: it cannot move; declare it fixed, "
                        "or omit both bounds for an unlimited joint"
                    )
                )
        rates = []
        for attr in ("velocity", "effort"):
            value = _unlimited(self.number(limit, attr, np.inf, f"{where} <limit>"))
            if value < 0:
                raise URDFError(self.in_file(f"{where} has a negative {attr} limit {value}"))
            rates.append(np.inf if value == 0 else value)  # 0 is how many exporters write "unknown"
        dyn = elem.find("dynamics")
        damping = self.number(dyn, "damping", 0.0, f"{where} <dynamics>")
        friction = self.number(dyn, "friction", 0.0, f"{where} <dynamics>")
        if not (0 <= damping < math.inf and 0 <= friction < math.inf):
            raise URDFError(
                self.in_file(
                    f"{where} <dynamics> must have finite, non-negative damping and friction, got {damping} and {friction}"
                )
            )
        mimic = elem.find("mimic")
        return _Joint(
            name=name,
            kind=kind,
            parent=ends[0],
            child=ends[1],
            origin=self.origin(elem, where),
            axis=axis / norm if norm > 0 else axis,
            lower=lower,
            upper=upper,
            velocity=rates[0],
            effort=rates[1],
            damping=damping,
            friction=friction,
            mimic=None if mimic is None else (mimic.get("joint") or "?"),
        )

    def inertia(self, elem, name: str) -> SpatialInertia | None:
        """Spatial inertia of a link in its own frame; ``None`` when massless."""
        inertial = elem.find("inertial")
        if inertial is None:
            return None
        where = f"link {name!r} <inertial>"
        mass = self.number(inertial.find("mass"), "value", math.nan, where)
        if math.isnan(mass):
            raise URDFError(self.in_file(f"{where} has no <mass value=...>"))
        tensor = inertial.find("inertia")
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        xx, xy, xz, yy, yz, zz = (self.number(tensor, k, 0.0, f"{where} <inertia>") for k in keys)
        I = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        if not np.all(np.isfinite(I)) or not math.isfinite(mass):
            raise URDFError(self.in_file(f"{where} must be finite, got mass {mass} and inertia {I.tolist()}"))
        if mass < 0:
            raise URDFError(self.in_file(f"{where} has negative mass {mass}"))
        if mass == 0:
            if np.any(I != 0):
                raise URDFError(self.in_file(f"{where} has mass 0 but a non-zero inertia {I.tolist()}"))
            return None
        g = self.origin(inertial, where)
        R = g[:3, :3]
        try:
            return SpatialInertia.from_mass_com_inertia(mass, g[:3, 3], R @ I @ R.T, name=f"link {name!r}")
        except ValueError as exc:
            raise URDFError(self.in_file(str(exc))) from None


def _unlimited(value: float) -> float:
    return math.copysign(math.inf, value) if abs(value) >= _URDF_INF else value


@dataclass
class _Tree:
    links: dict  # name -> <link> element
    joints: dict  # name -> _Joint
    parent_joint: dict  # child link -> _Joint
    children: dict  # link -> list of _Joint, in file order
    root: str
    name: str


def _read_tree(reader: _Reader) -> _Tree:
    root_elem = reader.read()
    links: dict = {}
    for e in root_elem.findall("link"):
        name = e.get("name")
        if not name:
            raise URDFError(reader.in_file("a <link> has no name"))
        if name in links:
            raise URDFError(reader.in_file(f"link {name!r} is defined twice"))
        links[name] = e
    if not links:
        raise URDFError(reader.in_file("has no <link>"))
    joints: dict = {}
    parent_joint: dict = {}
    children: dict = {name: [] for name in links}
    for e in root_elem.findall("joint"):
        j = reader.joint(e)
        if j.name in joints:
            raise URDFError(reader.in_file(f"joint {j.name!r} is defined twice"))
        for end in (j.parent, j.child):
            if end not in links:
                raise URDFError(reader.in_file(f"joint {j.name!r} refers to link {end!r}, which does not exist"))
        if j.child in parent_joint:
            raise URDFError(
                reader.in_file(
                    f"link {j.child!r} is the child of two joints, {parent_joint[j.child].name!r} and {j.name!r}"
                )
            )
        joints[j.name] = j
        parent_joint[j.child] = j
        children[j.parent].append(j)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        raise URDFError(
            reader.in_file(f"must have exactly one root link (a link that is no joint's child), found {roots}")
        )
    reached = set(_subtree(roots[0], children))
    if len(reached) != len(links):
        raise URDFError(
            reader.in_file(f"links {sorted(set(links) - reached)} are not connected to the root {roots[0]!r}")
        )
    return _Tree(links, joints, parent_joint, children, roots[0], root_elem.get("name") or "robot")


def _subtree(link: str, children: dict) -> list:
    """Links below ``link`` (itself first), depth first, in file order."""
    out, stack = [], [link]
    while stack:
        name = stack.pop()
        out.append(name)
        stack.extend(j.child for j in reversed(children[name]))
    return out


# ------------------------------------------------------------------- import
def load_urdf(
    path: str | os.PathLike[str], base_link: str | None = None, tip_link: str | None = None, *, dynamics: bool = True
) -> SerialRobot:
    """Load the serial chain of a URDF file from ``base_link`` to ``tip_link``.

    Parameters
    ----------
    path : str or os.PathLike
        A URDF file (plain XML; expand xacro first).
    base_link : str, optional
        The link whose frame is the base frame. Default: the root link.
    tip_link : str, optional
        The link whose frame is the tool frame; its pose at ``q = 0`` is the
        home pose ``M``. Default: the only leaf below ``base_link`` (an error
        if the tree below it branches).
    dynamics : bool
        Read the ``<inertial>`` elements into link inertias. With ``False``
        the robot is kinematic (``robot.inertias is None``) and the inertials
        are not read at all.

    Returns
    -------
    SerialRobot
        One joint per revolute, continuous or prismatic joint on the path from
        ``base_link`` to ``tip_link``, in that order, named as in the file.
        Continuous joints are revolute joints without position limits.
        Joint limits, ``<dynamics damping>`` (``robot.viscous``, N m s/rad)
        and ``<dynamics friction>`` (``robot.coulomb``, N m) per joint; the
        armature is zero (URDF has no element for it). The spatial inertia of
        link ``i`` (base frame, ``q = 0``) sums every link rigidly attached to
        the child of joint ``i``, including everything beyond ``tip_link``.

    Raises
    ------
    chasles.errors.URDFError
        A :class:`ValueError` whose message names the file and the link or
        joint: the file does not exist or is not URDF XML; the tree below
        ``base_link`` branches and no ``tip_link`` is given; ``base_link`` or
        ``tip_link`` does not exist, or the tip is not below the base; a joint
        on the chain is a mimic, floating or planar joint; a moving link has
        no mass while ``dynamics=True``; a value is malformed.

    Warns
    -----
    UserWarning
        Naming the movable joints off the base-to-tip path, which are locked
        at zero (their links count as rigidly attached to the link they hang
        from, e.g. a gripper's fingers in the last link).

    Notes
    -----
    Position limits: both ``lower`` and ``upper`` missing means unlimited
    (urdfdom reads 0 and 0); one missing is 0, as the URDF specification
    says. A ``velocity`` or ``effort`` limit of 0 or missing is read as
    unknown (``inf``), and any magnitude of at least ``1e300`` as infinite
    (:func:`to_urdf` writes unlimited values so).
    """
    reader = _Reader(Path(_file_path(path)))
    tree = _read_tree(reader)
    base, tip, below = _base_and_tip(reader, tree, base_link, tip_link)
    movable = _movable_chain(reader, tree, base, tip)
    index = {j.name: i for i, j in enumerate(movable)}
    frame, owner, off_chain = _home_frames(tree, base, below, index)
    _lock_off_chain(reader, off_chain, index, base, tip)
    inertias = _link_bodies(reader, tree, below, owner, frame, movable) if dynamics else None
    return _chain_robot(reader, tree.name, movable, _joint_screws(movable, frame), frame[tip], inertias, base, tip)


def _lock_off_chain(reader: _Reader, off_chain: list, index: dict, base: str, tip: str) -> None:
    """Refuse an off-chain joint that mimics a chain joint; warn (at the caller of :func:`load_urdf`) of the others."""
    for j in off_chain:
        if j.mimic in index:
            raise URDFError(
                reader.in_file(
                    f"joint {j.name!r} mimics joint {j.mimic!r} of the chain; coupled joints are not supported"
                )
            )
    if off_chain:
        names = [j.name for j in off_chain]
        shown = f"{names[:3]}" + (f" and {len(names) - 3} more" if len(names) > 3 else "")
        warnings.warn(
            f"{Path(reader.path).name}: joints {shown} off the chain {base!r} -> {tip!r} are locked at zero",
            UserWarning,
            stacklevel=3,
        )


def _chain_robot(reader: _Reader, name: str, movable: list, screws, home, inertias, base: str, tip: str):
    """The :class:`SerialRobot` of the chain; its refusals (a ValueError) become a URDFError naming the file."""
    try:
        return SerialRobot.from_screws(
            screws,
            home,
            joint_types=["prismatic" if j.kind == "prismatic" else "revolute" for j in movable],
            inertias=inertias,
            viscous=[j.damping for j in movable],
            coulomb=[j.friction for j in movable],
            lower=[j.lower for j in movable],
            upper=[j.upper for j in movable],
            velocity_limits=[j.velocity for j in movable],
            effort_limits=[j.effort for j in movable],
            joint_names=[j.name for j in movable],
            name=name,
            source=f"URDF {reader.path}, base_link {base!r}, tip_link {tip!r}",
        )
    except URDFError:
        raise
    except ValueError as exc:
        raise URDFError(reader.in_file(str(exc))) from None


def _base_and_tip(reader: _Reader, tree: _Tree, base_link, tip_link) -> tuple[str, str, list]:
    """The base and tip links of :func:`load_urdf` (defaults: the root, the only leaf) and the links below the base."""
    for key, link in (("base_link", base_link), ("tip_link", tip_link)):
        if link is not None and not isinstance(link, str):
            raise ArgumentTypeError(f"{key} must be a link name (str) or None, got {link!r}")
    base = tree.root if base_link is None else base_link
    if base not in tree.links:
        raise URDFError(reader.in_file(f"base_link {base!r} does not exist; links are {sorted(tree.links)}"))
    below = _subtree(base, tree.children)
    if tip_link is None:
        leaves = [name for name in below if not tree.children[name]]
        if len(leaves) != 1 or leaves[0] == base:
            raise URDFError(
                reader.in_file(
                    f"the tree below base_link {base!r} is not a chain (leaf links {leaves}); "
                    "say which link is the tool with tip_link="
                )
            )
        return base, leaves[0], below
    if tip_link not in tree.links:
        raise URDFError(reader.in_file(f"tip_link {tip_link!r} does not exist; links are {sorted(tree.links)}"))
    if tip_link not in below:
        raise URDFError(reader.in_file(f"tip_link {tip_link!r} is not below base_link {base!r}"))
    return base, tip_link, below


def _movable_chain(reader: _Reader, tree: _Tree, base: str, tip: str) -> list:
    """The movable joints from ``base`` to ``tip``, in that order; refuses planar, floating and mimic joints."""
    chain = []
    link = tip
    while link != base:
        j = tree.parent_joint[link]
        chain.append(j)
        link = j.parent
    chain.reverse()
    movable = [j for j in chain if j.kind != "fixed"]
    for j in movable:
        if j.kind in _UNSUPPORTED:
            raise URDFError(
                reader.in_file(
                    f"joint {j.name!r} on the chain from {base!r} to {tip!r} is {j.kind}; chasles needs 1-dof joints"
                )
            )
        if j.mimic is not None:
            raise URDFError(
                reader.in_file(
                    f"joint {j.name!r} on the chain from {base!r} to {tip!r} mimics joint {j.mimic!r}; "
                    "coupled joints are not supported"
                )
            )
    if not movable:
        raise URDFError(reader.in_file(f"there is no movable joint between base_link {base!r} and tip_link {tip!r}"))
    return movable


def _home_frames(tree: _Tree, base: str, below: list, index: dict) -> tuple[dict, dict, list]:
    """Home frame of every link below ``base`` (base frame, ``q = 0``) and the chain joint that carries it.

    Parameters: ``below`` the links below ``base`` (:func:`_subtree`), ``index`` the chain's joint
    names -> joint index. Returns ``(frame, owner, off_chain)``: link name -> (4, 4) pose; link name
    -> index of the joint that moves it (-1: the fixed base); the movable joints off the chain, in
    file order (they are locked at zero).
    """
    frame = {base: np.eye(4)}
    owner = {base: -1}  # -1: the fixed base
    off_chain = []
    for name in below:
        for j in tree.children[name]:
            frame[j.child] = frame[name] @ j.origin
            if j.name in index:
                owner[j.child] = index[j.name]
                continue
            owner[j.child] = owner[name]
            if j.kind != "fixed":
                off_chain.append(j)
    return frame, owner, off_chain


def _joint_screws(movable: list, frame: dict) -> np.ndarray:
    """Home screws ``(omega, v)``, base frame, of the chain's joints, shape (n, 6)."""
    screws = np.zeros((len(movable), 6))
    for i, j in enumerate(movable):
        g = frame[j.child]
        w = g[:3, :3] @ j.axis
        if j.kind == "prismatic":
            screws[i, 3:] = w
        else:
            screws[i, :3] = w
            screws[i, 3:] = np.cross(g[:3, 3], w)
    return screws


def _link_bodies(reader: _Reader, tree: _Tree, below: list, owner: dict, frame: dict, movable: list) -> list:
    """Per chain joint, the spatial inertia (base frame, ``q = 0``) of every link it moves rigidly."""
    bodies: list = [None] * len(movable)
    for name in below:
        k = owner[name]
        if k < 0:
            continue
        N = reader.inertia(tree.links[name], name)
        if N is None:
            continue
        N = N.transformed(frame[name])
        bodies[k] = N if bodies[k] is None else bodies[k] + N
    for j, body in zip(movable, bodies, strict=True):
        if body is None:
            raise URDFError(
                reader.in_file(
                    f"link {j.child!r}, moved by joint {j.name!r}, has no mass: neither it nor the links rigidly "
                    "attached to it have an <inertial> with a positive mass; pass dynamics=False for kinematics only"
                )
            )
    return bodies


# ------------------------------------------------------------------- export
def _fmt(*values) -> str:
    """Numbers as URDF text: shortest round-trip decimals, infinity as +-1e300."""
    out = []
    for x in values:
        x = float(x)
        if math.isinf(x):
            x = math.copysign(_URDF_INF, x)
        out.append(repr(x + 0.0))  # + 0.0 turns -0.0 into 0.0
    return " ".join(out)


def to_urdf(robot: SerialRobot, path: str | os.PathLike[str] | None = None) -> str:
    """Write a robot as a URDF document.

    Parameters
    ----------
    robot : SerialRobot
        With revolute and prismatic joints only.
    path : str or os.PathLike, optional
        Also write the document to this file.

    Returns
    -------
    str
        The URDF text. Links ``base_link``, ``link1`` ... ``linkN`` and
        ``tool``; joints named as ``robot.joint_names``. At ``q = 0`` the
        frame of link ``i`` is the base frame translated to a point on joint
        ``i``'s axis (for a prismatic joint, the point of the link before),
        so each joint origin is a pure translation and its axis is the
        screw's ``omega`` (``v`` for a prismatic joint). The tool frame is a
        fixed joint to ``tool`` with the home pose ``M``. Inertials carry the
        full rotational inertia about the centre of mass in the link frame;
        ``<dynamics>`` the viscous (damping) and Coulomb (friction)
        coefficients; ``<limit>`` the joint limits. A revolute joint with no
        position limits is written ``continuous``; other infinite limits as
        ``1e300`` (URDF has no infinity).

    Raises
    ------
    ValueError
        If the robot has a helical joint, which URDF cannot describe.

    Notes
    -----
    URDF has no element for the armature (reflected rotor inertia): it is
    written as an XML comment in each joint only. With Pinocchio, set it after
    loading: ``model.armature[:] = robot.armature`` (one entry per velocity
    coordinate, in joint order); with MuJoCo, ``model.dof_armature``.

    A ``<mujoco><compiler fusestatic="false"/></mujoco>`` element keeps the
    ``tool`` body in MuJoCo. MuJoCo rejects a link whose principal moments
    lie exactly on the triangle inequality's boundary (a thin rod or disc;
    e.g. link 4 of the Stanford arm), because round-off puts them a hair
    outside; its ``balanceinertia`` option would load it but replaces the
    moments by their mean, so it is not set here.
    """
    if not isinstance(robot, SerialRobot):
        raise ArgumentTypeError(f"robot must be a chasles.SerialRobot, got {type(robot).__name__}")
    helical = [name for name, kind in zip(robot.joint_names, robot.joint_types, strict=True) if kind == "helical"]
    if helical:
        raise ArgumentError(f"{robot.name!r} has helical joints {helical}; URDF cannot describe a helical joint")
    points = _link_origins(robot)
    link_names = ["base_link"] + [f"link{i + 1}" for i in range(robot.n)]
    root = ET.Element("robot", name=robot.name)
    ET.SubElement(root, "link", name="base_link")
    for i in range(robot.n):
        _write_joint(root, robot, i, points, link_names)
        link = ET.SubElement(root, "link", name=link_names[i + 1])
        if robot.inertias is not None:
            _write_inertial(link, robot.inertias[i], points[i + 1])
    _write_tool(root, robot, points[-1], link_names[-1])
    ET.indent(root)
    text = '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
    if path is not None:
        Path(_file_path(path)).write_text(text)
    return text


def _link_origins(robot: SerialRobot) -> np.ndarray:
    """Origins of the URDF link frames at home, base frame, shape (n + 1, 3): ``points[i + 1]`` is link ``i + 1``'s.

    A revolute joint's link starts at the foot of its axis (``omega x v``); a prismatic joint's at the
    point of the link before.
    """
    points = np.zeros((robot.n + 1, 3))
    for i, (s, kind) in enumerate(zip(robot.screws, robot.joint_types, strict=True)):
        points[i + 1] = points[i] if kind == "prismatic" else np.cross(s[:3], s[3:])  # foot of the axis
    return points


def _write_joint(root, robot: SerialRobot, i: int, points: np.ndarray, link_names: list) -> None:
    """The ``<joint>`` of joint ``i``: type, armature comment, links, origin, axis, limits, dynamics."""
    kind = robot.joint_types[i]
    lower, upper = robot.lower[i], robot.upper[i]
    unlimited = math.isinf(lower) and math.isinf(upper)
    urdf_kind = "prismatic" if kind == "prismatic" else ("continuous" if unlimited else "revolute")
    joint = ET.SubElement(root, "joint", name=robot.joint_names[i], type=urdf_kind)
    joint.append(ET.Comment(f" armature {_fmt(robot.armature[i])} (no URDF element; pinocchio: model.armature) "))
    ET.SubElement(joint, "parent", link=link_names[i])
    ET.SubElement(joint, "child", link=link_names[i + 1])
    ET.SubElement(joint, "origin", xyz=_fmt(*(points[i + 1] - points[i])), rpy="0.0 0.0 0.0")
    axis = robot.screws[i, 3:] if kind == "prismatic" else robot.screws[i, :3]
    ET.SubElement(joint, "axis", xyz=_fmt(*axis))
    limit = {"effort": _fmt(robot.effort_limits[i]), "velocity": _fmt(robot.velocity_limits[i])}
    if urdf_kind != "continuous":
        limit = {"lower": _fmt(lower), "upper": _fmt(upper), **limit}
    ET.SubElement(joint, "limit", limit)
    ET.SubElement(joint, "dynamics", damping=_fmt(robot.viscous[i]), friction=_fmt(robot.coulomb[i]))


def _write_inertial(link, inertia: np.ndarray, origin: np.ndarray) -> None:
    """The ``<inertial>`` of a link whose frame is the base frame translated to ``origin`` (m)."""
    # The body in the link frame, whose pose in the base frame is a translation to origin.
    N = SpatialInertia(inertia).transformed(se3.inverse(_pose(origin, [0.0, 0.0, 0.0])))
    I = N.rotational_inertia
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_fmt(*N.com), rpy="0.0 0.0 0.0")
    ET.SubElement(inertial, "mass", value=_fmt(N.mass))
    ET.SubElement(
        inertial,
        "inertia",
        ixx=_fmt(I[0, 0]),
        ixy=_fmt(I[0, 1]),
        ixz=_fmt(I[0, 2]),
        iyy=_fmt(I[1, 1]),
        iyz=_fmt(I[1, 2]),
        izz=_fmt(I[2, 2]),
    )


def _write_tool(root, robot: SerialRobot, last_origin: np.ndarray, last_link: str) -> None:
    """The fixed joint to the ``tool`` link (the home pose ``M``), the link, and the ``<mujoco>`` compiler element."""
    tool = np.array(robot.home_pose)  # M in the frame of the last link: a translation away
    tool[:3, 3] -= last_origin
    tool_joint = "tool_joint"
    while tool_joint in robot.joint_names:
        tool_joint = "_" + tool_joint
    joint = ET.SubElement(root, "joint", name=tool_joint, type="fixed")
    ET.SubElement(joint, "parent", link=last_link)
    ET.SubElement(joint, "child", link="tool")
    ET.SubElement(joint, "origin", xyz=_fmt(*tool[:3, 3]), rpy=_fmt(*rotation_to_rpy(tool[:3, :3])))
    ET.SubElement(root, "link", name="tool")
    # For MuJoCo's URDF importer (urdfdom ignores the element): keep the
    # massless tool body instead of fusing it away.
    mujoco = ET.SubElement(root, "mujoco")
    ET.SubElement(mujoco, "compiler", fusestatic="false", discardvisual="false")


# ------------------------------------------------------------ visual elements
@dataclass(frozen=True)
class VisualElement:
    """One ``<visual>`` of a URDF link, placed on the chain of :func:`load_urdf`.

    Attributes
    ----------
    link_name : str
        The URDF link the visual belongs to.
    link : int
        Index of the chasles link that carries it: ``-1`` for the fixed base,
        ``i`` for the link moved by joint ``i`` (links joined by fixed or
        locked joints count in the link they hang from, as in :func:`load_urdf`).
    home : numpy.ndarray, shape (4, 4)
        Pose of the visual's frame in the base frame at ``q = 0`` (m).
    geometry : str
        ``"mesh"``, ``"box"``, ``"cylinder"`` or ``"sphere"``.
    filename : str or None
        The mesh file name as written in the URDF (``package://...``,
        relative or absolute).
    scale : numpy.ndarray, shape (3,)
        Mesh scale factors.
    size : numpy.ndarray, shape (3,)
        Box size (m), or ``(radius, radius, length)`` of a cylinder, or
        ``(radius, radius, radius)`` of a sphere.
    rgba : tuple of 4 float or None
        The ``<material>`` colour, if the file gives one.
    """

    link_name: str
    link: int
    home: np.ndarray
    geometry: str
    filename: str | None
    scale: np.ndarray
    size: np.ndarray
    rgba: tuple | None


def visual_elements(
    path: str | os.PathLike[str], base_link: str | None = None, tip_link: str | None = None
) -> list[VisualElement]:
    """The ``<visual>`` elements of the links below ``base_link``, attached to the chain of :func:`load_urdf`.

    Parameters
    ----------
    path : str or os.PathLike
        A URDF file.
    base_link, tip_link : str, optional
        As in :func:`load_urdf` (the same chain, the same defaults).

    Returns
    -------
    list of VisualElement
        In file order of the links below ``base_link``; a visual whose
        geometry is none of mesh, box, cylinder, sphere is left out.

    Raises
    ------
    chasles.errors.URDFError
        As :func:`load_urdf`, and on a malformed ``<visual>``.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the locked joints were reported when the robot was loaded
        robot = load_urdf(path, base_link, tip_link, dynamics=False)
    reader = _Reader(Path(_file_path(path)))
    tree = _read_tree(reader)
    base = tree.root if base_link is None else base_link
    index = {name: i for i, name in enumerate(robot.joint_names)}
    below = _subtree(base, tree.children)
    frame, owner, _ = _home_frames(tree, base, below, index)
    colours = {}
    for m in reader.read().findall("material"):
        c = m.find("color")
        if m.get("name") and c is not None:
            colours[m.get("name")] = tuple(reader.floats(c, "rgba", 4, [0.6] * 4, f"material {m.get('name')!r}"))
    out = []
    for name in below:
        for k, vis in enumerate(tree.links[name].findall("visual")):
            where = f"link {name!r} <visual> {k}"
            geom = vis.find("geometry")
            shape = next((e for e in (geom if geom is not None else []) if e.tag in _VISUAL_SHAPES), None)
            if shape is None:
                continue
            scale, size, filename = np.ones(3), np.zeros(3), None
            if shape.tag == "mesh":
                filename = shape.get("filename")
                if not filename:
                    raise URDFError(reader.in_file(f"{where}: <mesh> has no filename"))
                scale = reader.floats(shape, "scale", 3, [1.0, 1.0, 1.0], f"{where} <mesh>")
            elif shape.tag == "box":
                size = reader.floats(shape, "size", 3, [0.0, 0.0, 0.0], f"{where} <box>")
            else:
                r = reader.number(shape, "radius", 0.0, f"{where} <{shape.tag}>")
                length = reader.number(shape, "length", 2 * r, f"{where} <{shape.tag}>")
                size = np.array([r, r, length if shape.tag == "cylinder" else r])
            rgba = None
            mat = vis.find("material")
            if mat is not None:
                c = mat.find("color")
                rgba = tuple(reader.floats(c, "rgba", 4, [0.6] * 4, where)) if c is not None else None
                rgba = rgba or colours.get(mat.get("name"))
            out.append(
                VisualElement(
                    name, owner[name], frame[name] @ reader.origin(vis, where), shape.tag, filename, scale, size, rgba
                )
            )
    return out


_VISUAL_SHAPES = ("mesh", "box", "cylinder", "sphere")
