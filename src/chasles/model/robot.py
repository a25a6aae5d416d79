"""Serial robots described by the product of exponentials.

A :class:`SerialRobot` is its home joint screws ``s_i(0)`` (spatial, in the
base frame, at ``q = 0``), the home pose ``M`` of the tool frame, and, for the
dynamics, one spatial inertia per link (in the base frame at ``q = 0``) plus
per-joint armature and friction. It is immutable: change it with
:meth:`SerialRobot.replace`, which returns a new, checked robot.

Kinematics (all spatial, base frame)::

    fk(q)             = e^{q1 s1} ... e^{qn sn} M
    s_i(q)            = Ad(e^{q1 s1} ... e^{q(i-1) s(i-1)}) s_i(0)
    J(q)              = [s_1(q) | ... | s_n(q)]          (6, n)
    V                 = J(q) qd = dg/dt g^-1
    d/dt s_i          = sum_{j<i} qd_j [s_j, s_i]

The kinematic methods accept stacks of configurations ``q`` of shape
``(..., n)``.

Examples
--------
>>> import numpy as np
>>> from chasles import SerialRobot, se3
>>> robot = SerialRobot.from_screws(
...     [se3.screw([0, 0, 1], [0, 0, 0]), se3.screw([0, 0, 1], [1, 0, 0])],
...     home_pose=np.array([[1, 0, 0, 2], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]),
... )
>>> robot.fk([0.0, np.pi / 2])[:3, 3].round(12).tolist()
[1.0, 1.0, 0.0]
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._docstrings import fill
from ..errors import ArgumentError, ArgumentTypeError
from .inertia import SpatialInertia, check_inertia_matrix

__all__ = ["JOINT_TYPES", "METHODS", "SerialRobot", "check_method"]

#: The joint types a serial robot may have.
JOINT_TYPES = ("revolute", "prismatic", "helical")

#: How :meth:`SerialRobot.fk`, :meth:`SerialRobot.jacobian` and the dynamics
#: compute: ``"compiled"`` (the default: the numba kernels of
#: :mod:`chasles.fast`) or ``"numpy"`` (the readable reference they are
#: tested against).
METHODS = ("compiled", "numpy")


def check_method(method: str) -> str:
    """Return ``method`` if it is one of :data:`METHODS`, else raise.

    Parameters
    ----------
    method : str
        ``"compiled"`` or ``"numpy"``.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        If ``method`` is not one of :data:`METHODS`.
    """
    if not isinstance(method, str) or method not in METHODS:
        raise ArgumentError(f"method must be one of {METHODS}, got {method!r}")
    return method


# Tolerance on |omega| = 1 (revolute, helical), |v| = 1 (prismatic) and on
# the zero pitch of a revolute joint.
_UNIT_TOL = 1e-9


def _readonly(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _per_joint(values, n: int, name: str, default: float) -> np.ndarray:
    if values is None:
        return _readonly(np.full(n, default))
    a = se3.as_real_array(values, name)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ArgumentError(f"{name} must have shape ({n},), one value per joint, got shape {a.shape}")
    if np.any(np.isnan(a)):
        raise ArgumentError(f"{name} must not contain NaN, got {a.tolist()}")
    return _readonly(a)


def _check_per_joint(robot, key: str, rule: str) -> None:
    """Check one per-joint attribute against ``rule``; the message names the joint and value."""
    a = getattr(robot, key)
    if rule == "finite >= 0":
        bad = ~(np.isfinite(a) & (a >= 0))
        expected = "finite and non-negative"
    else:  # "> 0": a limit, inf meaning none
        bad = ~(a > 0)
        expected = "positive (inf for no limit)"
    if np.any(bad):
        j = int(np.flatnonzero(bad)[0])
        raise ArgumentError(
            f"{key} must be {expected}; joint {j} ({robot.joint_names[j]!r}) has {float(a[j])!r} in {a.tolist()}"
        )


def _check_names(names, n: int) -> tuple:
    try:
        names = tuple(names)
    except TypeError:
        raise ArgumentTypeError(f"joint_names must be a sequence of {n} strings, got {names!r}") from None
    if len(names) != n:
        raise ArgumentError(f"joint_names must name {n} joints, got {len(names)}: {names}")
    for i, name in enumerate(names):
        if not isinstance(name, str) or not name:
            raise ArgumentTypeError(f"joint_names[{i}] must be a non-empty string, got {name!r}")
    seen: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in seen:
            raise ArgumentError(f"joint_names must be unique: {name!r} names joints {seen[name]} and {i}")
        seen[name] = i
    return names


def _as_tuple(joint_types, n: int) -> tuple:
    """``joint_types`` as a tuple, or an ArgumentTypeError if it is not a sequence (a string is not)."""
    if isinstance(joint_types, str) or not hasattr(joint_types, "__iter__"):
        raise ArgumentTypeError(f"joint_types must be a sequence of {n} joint types {JOINT_TYPES}, got {joint_types!r}")
    return tuple(joint_types)


def _infer_joint_type(s: np.ndarray) -> str:
    w, v = s[:3], s[3:]
    if np.linalg.norm(w) == 0.0:
        return "prismatic"
    return "revolute" if abs(float(w @ v)) <= _UNIT_TOL else "helical"


def _check_joint(i: int, name: str, s: np.ndarray, kind: str) -> None:
    w, v = s[:3], s[3:]
    nw = float(np.linalg.norm(w))
    label = f"joint {i} ({name!r})"
    if kind == "prismatic":
        if nw != 0.0:
            raise ArgumentError(f"{label} is prismatic, so its screw must have omega = 0, got {s.tolist()}")
        if abs(np.linalg.norm(v) - 1.0) > _UNIT_TOL:
            raise ArgumentError(
                f"{label} is prismatic, so its direction v must be a unit vector; "
                f"|v| = {np.linalg.norm(v):.12g} in {s.tolist()}"
            )
        return
    if abs(nw - 1.0) > _UNIT_TOL:
        raise ArgumentError(
            f"{label} is {kind}, so its axis omega must be a unit vector; |omega| = {nw:.12g} in {s.tolist()}"
        )
    if kind == "revolute" and abs(float(w @ v)) > _UNIT_TOL:
        raise ArgumentError(
            f"{label} is revolute, so its screw must have pitch 0 (omega . v = 0); "
            f"got omega . v = {float(w @ v):.3g} in {s.tolist()}; declare it 'helical' if that is meant"
        )


def _merged_links(inertias: list, fixed: dict) -> list:
    """The 6x6 inertias of the links that still move: a fixed joint's link is added to the last kept link.

    Before any kept link, a fixed link rides on the base: it no longer moves and is dropped.
    """
    merged = []
    for i, N in enumerate(inertias):
        if i not in fixed:
            merged.append(N)
        elif merged:  # rigidly on the last kept link; before any, on the base: it no longer moves
            merged[-1] = merged[-1] + N
    return [N.matrix for N in merged]


#: The default of the fields ``SerialRobot.__post_init__`` fills in: None, typed Any so that each field
#: carries the type it has after construction.
_FILLED_IN: Any = None


def _rebuild(fields: dict) -> SerialRobot:
    return SerialRobot(**fields)


@dataclass(frozen=True, eq=False)
class SerialRobot:
    """An immutable serial robot: joint screws, home pose, inertias, limits.

    Build with :meth:`from_screws`, a model function of :mod:`chasles.models`
    or :func:`chasles.load_urdf`.

    Attributes
    ----------
    screws : numpy.ndarray, shape (n, 6)
        Home joint screws ``s_i(0)``, ``(omega, v)``, base frame, base to tip.
    home_pose : numpy.ndarray, shape (4, 4)
        Tool pose ``M`` at ``q = 0``.
    joint_types : tuple of str
        ``"revolute"``, ``"prismatic"`` or ``"helical"`` per joint.
    inertias : numpy.ndarray, shape (n, 6, 6), or None
        Spatial inertia of each link (the body moved by joint ``i`` and by no
        later joint), base frame, at ``q = 0``. ``None`` for a kinematic model.
    armature : numpy.ndarray, shape (n,)
        Reflected rotor inertia ``G^2 Jm`` added to the diagonal of the mass
        matrix, kg m^2 (kg for prismatic joints).
    viscous : numpy.ndarray, shape (n,)
        Viscous friction ``mu_i``, N m s/rad (N s/m).
    coulomb : numpy.ndarray, shape (n,)
        Coulomb friction magnitude, N m (N).
    coulomb_velocity : numpy.ndarray, shape (n,)
        Regularisation of the Coulomb friction, rad/s (m/s): the friction is
        ``coulomb tanh(qd / coulomb_velocity)``; 0 (the default) is the ideal
        ``coulomb sign(qd)``. A discontinuous friction cannot be cancelled by a
        sampled law nor integrated by an explicit integrator without its
        result depending on the step; a small regularisation (as physics
        engines use) keeps both honest.
    lower, upper : numpy.ndarray, shape (n,)
        Joint limits, rad or m; ``-inf``/``inf`` when unlimited.
    velocity_limits, effort_limits : numpy.ndarray, shape (n,)
        rad/s (m/s) and N m (N); ``inf`` when unknown.
    joint_names : tuple of str
    name : str
    source : str
        Where the parameters come from.
    configurations : Mapping[str, numpy.ndarray]
        Named configurations, e.g. ``"qz"``, ``"qr"``.
    """

    # The types are those after construction: __post_init__ checks each argument (array_like, or None for
    # the defaults it fills in) and stores the array.
    screws: np.ndarray
    home_pose: np.ndarray
    joint_types: tuple[str, ...]
    inertias: np.ndarray | None = None
    armature: np.ndarray = _FILLED_IN
    viscous: np.ndarray = _FILLED_IN
    coulomb: np.ndarray = _FILLED_IN
    coulomb_velocity: np.ndarray = _FILLED_IN
    lower: np.ndarray = _FILLED_IN
    upper: np.ndarray = _FILLED_IN
    velocity_limits: np.ndarray = _FILLED_IN
    effort_limits: np.ndarray = _FILLED_IN
    joint_names: tuple[str, ...] = _FILLED_IN
    name: str = "robot"
    source: str = ""
    configurations: Mapping = field(default_factory=dict)

    # ----------------------------------------------------------- construction
    def __post_init__(self):
        S = se3.check_screw(self.screws, "screws")
        if S.ndim != 2 or S.shape[0] < 1:
            raise ArgumentError(f"screws must have shape (n, 6) with n >= 1, got shape {S.shape}")
        n = S.shape[0]
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("screws", _readonly(S))
        set_("home_pose", _readonly(se3.check_pose(self.home_pose, "home_pose")))
        if not isinstance(self.name, str):
            raise ArgumentTypeError(f"name must be a string, got {self.name!r}")
        if not isinstance(self.source, str):
            raise ArgumentTypeError(f"source must be a string, got {self.source!r}")
        if isinstance(self.joint_names, str):
            raise ArgumentTypeError(
                f"joint_names must be a sequence of {n} strings, got the string {self.joint_names!r}"
            )
        names = tuple(f"joint{i + 1}" for i in range(n)) if self.joint_names is None else self.joint_names
        names = _check_names(names, n)
        set_("joint_names", names)
        kinds = tuple(_infer_joint_type(s) for s in S) if self.joint_types is None else _as_tuple(self.joint_types, n)
        if len(kinds) != n:
            raise ArgumentError(f"joint_types must have {n} entries, got {len(kinds)}: {kinds}")
        for i, (s, kind) in enumerate(zip(S, kinds, strict=True)):
            if kind not in JOINT_TYPES:
                raise ArgumentError(f"joint {i} ({names[i]!r}) has type {kind!r}; expected one of {JOINT_TYPES}")
            _check_joint(i, names[i], s, kind)
        set_("joint_types", kinds)
        if self.inertias is not None:
            if (
                isinstance(self.inertias, str)
                or not hasattr(self.inertias, "__len__")
                or getattr(self.inertias, "ndim", 1) == 0
            ):
                raise ArgumentTypeError(f"inertias must be a sequence of {n} spatial inertias, got {self.inertias!r}")
            items = list(self.inertias)
            if len(items) != n:
                raise ArgumentError(f"inertias must have one entry per link ({n}), got {len(items)}")
            mats = [
                x.matrix
                if isinstance(x, SpatialInertia)
                else check_inertia_matrix(x, f"link {i} ({names[i]!r}) in inertias")
                for i, x in enumerate(items)
            ]
            set_("inertias", _readonly(np.stack(mats)))
        set_("armature", _per_joint(self.armature, n, "armature", 0.0))
        set_("viscous", _per_joint(self.viscous, n, "viscous", 0.0))
        set_("coulomb", _per_joint(self.coulomb, n, "coulomb", 0.0))
        set_("coulomb_velocity", _per_joint(self.coulomb_velocity, n, "coulomb_velocity", 0.0))
        # An infinite friction or armature would make every torque NaN.
        for key in ("armature", "viscous", "coulomb", "coulomb_velocity"):
            _check_per_joint(self, key, "finite >= 0")
        set_("lower", _per_joint(self.lower, n, "lower", -np.inf))
        set_("upper", _per_joint(self.upper, n, "upper", np.inf))
        inverted = ~(self.lower < self.upper) | (self.lower == np.inf) | (self.upper == -np.inf)
        if np.any(inverted):
            j = int(np.flatnonzero(inverted)[0])
            raise ArgumentError(
                f"joint {j} ({names[j]!r}) has limits [{float(self.lower[j])!r}, {float(self.upper[j])!r}]: "
                f"lower limits must be below upper (-inf/inf for none); lower {self.lower.tolist()}, upper {self.upper.tolist()}"
            )
        set_("velocity_limits", _per_joint(self.velocity_limits, n, "velocity_limits", np.inf))
        set_("effort_limits", _per_joint(self.effort_limits, n, "effort_limits", np.inf))
        for key in ("velocity_limits", "effort_limits"):
            _check_per_joint(self, key, "> 0")
        if not isinstance(self.configurations, Mapping):
            raise ArgumentTypeError(
                f"configurations must be a mapping of name -> (n,) configuration, got {self.configurations!r}"
            )
        confs = {}
        for key, value in dict(self.configurations).items():
            confs[str(key)] = _readonly(self.check_configuration(value, f"configurations[{key!r}]"))
        set_("configurations", MappingProxyType(confs))

    @classmethod
    def from_screws(
        cls,
        screws: ArrayLike,
        home_pose: ArrayLike,
        joint_types: Sequence[str] | None = None,
        inertias: Any = None,
        **kwargs: Any,
    ) -> SerialRobot:
        """Build a robot from its home joint screws.

        Parameters
        ----------
        screws : array_like, shape (n, 6)
            Home joint screws ``s_i(0)`` in ``(omega, v)`` order, base frame,
            base to tip. Revolute and helical screws need a unit ``omega``,
            prismatic ones ``omega = 0`` and a unit ``v``.
        home_pose : array_like, shape (4, 4)
            Tool pose ``M`` at ``q = 0``.
        joint_types : sequence of str, optional
            ``"revolute"``, ``"prismatic"`` or ``"helical"`` per joint; inferred
            from the screws (pitch 0, omega 0, other) when omitted.
        inertias : sequence of SpatialInertia or array_like (n, 6, 6), optional
            Per link, in the base frame at ``q = 0``.
        **kwargs
            Any other attribute of :class:`SerialRobot` (``armature``,
            ``viscous``, ``coulomb``, ``coulomb_velocity``, ``lower``, ``upper``,
            ``velocity_limits``, ``effort_limits``, ``joint_names``, ``name``,
            ``source``, ``configurations``).

        Returns
        -------
        SerialRobot

        Raises
        ------
        ValueError
            On a wrong shape, a non-finite value, a screw that does not match
            its joint type, or an inconsistent inertia; the message names the
            joint or link.
        """
        # __post_init__ checks and converts each array_like (and fills in the defaults)
        return cls(screws=screws, home_pose=home_pose, joint_types=joint_types, inertias=inertias, **kwargs)  # type: ignore[arg-type]

    def __reduce__(self):
        # A MappingProxyType does not pickle: rebuild from plain fields (for
        # process pools and Dask workers).
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        fields["configurations"] = dict(self.configurations)
        return (_rebuild, (fields,))

    def replace(self, **changes: Any) -> SerialRobot:
        """A copy with some attributes changed, checked like a new robot.

        Parameters
        ----------
        **changes
            New values of attributes, by name (see the class's Attributes),
            e.g. ``viscous=np.zeros(n)``.

        Returns
        -------
        SerialRobot
            The new robot; ``self`` is unchanged.

        Raises
        ------
        ValueError
            If a new value fails the checks of the constructor.
        """
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------- properties
    @property
    def n(self) -> int:
        """Number of joints."""
        return self.screws.shape[0]

    @property
    def has_dynamics(self) -> bool:
        """Whether the robot carries link inertias."""
        return self.inertias is not None

    def __repr__(self) -> str:
        kinds = "".join(k[0].upper() for k in self.joint_types)
        return f"SerialRobot(name={self.name!r}, n={self.n}, joints={kinds})"

    # ------------------------------------------------------------- validation
    @fill
    def check_configuration(self, q: ArrayLike, name: str = "q", bound: float | None = None) -> np.ndarray:
        """Return ``q`` as a float array of shape ``(..., n)`` or raise ``ValueError``.

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint coordinates (or rates, torques: any per-joint array), rad or m.
        %(name)s
        bound : float, optional
            Largest ``|q_i|`` accepted (e.g. :data:`chasles.caps.JOINT_MAX_COORDINATE` for a joint
            coordinate an algorithm iterates from: beyond, ``fk`` overflows).

        Returns
        -------
        numpy.ndarray, shape (..., n)
            ``q`` as float64 (``q`` itself when it already is).

        Raises
        ------
        TypeError
            If ``q`` is complex or boolean.
        ValueError
            If the last axis is not of length ``n`` or a value is not finite.
        """
        a = se3.as_real_array(q, name)
        if a.ndim == 0 or a.shape[-1] != self.n:
            raise ArgumentError(
                f"{name} must have shape (..., {self.n}) for this {self.n}-joint robot, got shape {a.shape}"
            )
        if not np.all(np.isfinite(a)):
            raise ArgumentError(f"{name} must be finite, got {a.tolist()}")
        if bound is not None and not np.all(np.abs(a) <= bound):
            raise ArgumentError(f"{name} must be within +-{bound:g} (rad or m), got {a.tolist()}")
        return a

    def _check_pair(self, q: ArrayLike, qd: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``q`` and ``qd`` checked and broadcast over their leading axes (an error names both)."""
        q = self.check_configuration(q)
        qd = self.check_configuration(qd, "qd")
        try:
            shape = np.broadcast_shapes(q.shape, qd.shape)
        except ValueError:
            raise ArgumentError(f"q and qd must broadcast, got shapes {q.shape} and {qd.shape}") from None
        return np.broadcast_to(q, shape), np.broadcast_to(qd, shape)

    @fill
    def within_limits(self, q: ArrayLike) -> np.ndarray:
        """Whether each configuration lies within the joint limits; shape (...).

        %(params_q)s

        Returns
        -------
        numpy.ndarray of bool, shape (...)
            True where ``lower <= q <= upper`` for every joint (limits included).
        """
        q = self.check_configuration(q)
        return np.all((q >= self.lower) & (q <= self.upper), axis=-1)

    # ------------------------------------------------------------- kinematics
    @fill
    def link_poses(self, q: ArrayLike) -> np.ndarray:
        """Products of exponentials ``e^{q1 s1} ... e^{qi si}`` for each link ``i``.

        %(params_q)s

        Returns
        -------
        numpy.ndarray, shape (..., n, 4, 4)
            The rigid motion of link ``i`` from its home placement.
        """
        q = self.check_configuration(q)
        with np.errstate(all="ignore"):  # an overflow is reported below, naming q
            steps = se3._exp(q[..., :, None] * self.screws)  # (..., n, 4, 4)
        if not np.all(np.isfinite(steps)):
            raise ArgumentError(f"q is too large: the joint motions overflow, got q = {q.tolist()}")
        out = np.empty_like(steps)
        P = steps[..., 0, :, :]
        out[..., 0, :, :] = P
        for i in range(1, self.n):
            P = P @ steps[..., i, :, :]
            out[..., i, :, :] = P
        return out

    @fill
    def fk(self, q: ArrayLike, method: str = "compiled") -> np.ndarray:
        """Tool pose ``e^{q1 s1} ... e^{qn sn} M``; shape (..., n) -> (..., 4, 4).

        %(params_q)s
        method : str
            ``"compiled"`` (default, :func:`chasles.fast.fk`) or ``"numpy"``
            (the reference, from :meth:`link_poses`); see :data:`METHODS`.

        Returns
        -------
        numpy.ndarray, shape (..., 4, 4)
            Pose of the tool frame in the base frame, translation in m.
        """
        if check_method(method) == "compiled":
            from .._compiled import api as fast  # numba is imported on first use, not with chasles

            return fast.fk(self, q)
        check_method(method)
        return self.link_poses(q)[..., -1, :, :] @ self.home_pose

    @fill
    def jacobian(self, q: ArrayLike, method: str = "compiled") -> np.ndarray:
        """The spatial Jacobian: the current joint screws ``s_i(q)`` as columns.

        %(params_q)s
        method : str
            ``"compiled"`` (default, :func:`chasles.fast.jacobian`) or
            ``"numpy"`` (the reference, :meth:`joint_screws`); see :data:`METHODS`.

        Returns
        -------
        numpy.ndarray, shape (..., 6, n)
            Column ``i`` is the screw ``s_i(q)``, ``(omega, v)``, base frame.
        """
        if check_method(method) == "compiled":
            from .._compiled import api as fast

            return fast.jacobian(self, q)
        check_method(method)
        return self.joint_screws(q)

    @fill
    def joint_screws(self, q: ArrayLike) -> np.ndarray:
        """Current joint screws ``s_i(q)`` as columns: ``jacobian(q, method="numpy")``.

        %(params_q)s

        Returns
        -------
        numpy.ndarray, shape (..., 6, n)
            Column ``i`` is the screw ``s_i(q)``, ``(omega, v)``, base frame.
        """
        q = self.check_configuration(q)
        P = self.link_poses(q)
        cols = np.empty(q.shape[:-1] + (self.n, 6))
        cols[..., 0, :] = self.screws[0]
        if self.n > 1:
            A = se3._Ad(P[..., :-1, :, :])  # (..., n-1, 6, 6)
            cols[..., 1:, :] = np.einsum("...ij,...j->...i", A, self.screws[1:])
        return np.swapaxes(cols, -1, -2)

    @fill
    def tool_twist(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Spatial twist of the tool ``V = J(q) qd = dg/dt g^-1``; shape (..., 6).

        %(params_q)s
        qd : array_like, shape (..., n)
            Joint rates, rad/s or m/s.

        Returns
        -------
        numpy.ndarray, shape (..., 6)
            ``(omega, v)`` in the base frame, rad/s and m/s.
        """
        q, qd = self._check_pair(q, qd)
        return np.einsum("...ij,...j->...i", self.joint_screws(q), qd)

    def jacobian_rate(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Time derivative of the spatial Jacobian, ``d/dt s_i = [V_{i-1}, s_i]``.

        Parameters
        ----------
        q, qd : array_like, shape (..., n)
            Joint coordinates (rad or m) and rates (rad/s or m/s).

        Returns
        -------
        numpy.ndarray, shape (..., 6, n)
            Column ``i`` is ``sum_{j<i} qd_j [s_j, s_i]``; ``V_{i-1}`` is the
            twist of link ``i - 1``.
        """
        q, qd = self._check_pair(q, qd)
        J = np.swapaxes(self.joint_screws(q), -1, -2)  # (..., n, 6)
        V_before = np.cumsum(J * qd[..., :, None], axis=-2) - J * qd[..., :, None]
        return np.swapaxes(se3._bracket(V_before, J), -1, -2)

    @fill
    def smallest_singular_value(self, q: ArrayLike) -> np.ndarray:
        """Smallest singular value of ``J(q)`` (0 for a rank-deficient one); shape (...).

        %(params_q)s

        Returns
        -------
        numpy.ndarray, shape (...)
            ``sigma_min`` of the ``6 x n`` spatial Jacobian (the smallest of its
            ``min(6, n)`` singular values), in its mixed units: the angular and
            linear rows are not scaled.
        """
        return np.linalg.svd(self.joint_screws(q), compute_uv=False)[..., -1]

    # ------------------------------------------------- inertial parameters
    def inertial_parameters(self, armature: bool = False, friction: bool = False) -> np.ndarray:
        """The dynamic parameters ``theta`` that the regressor multiplies.

        Parameters
        ----------
        armature : bool
            Append the ``n`` armatures.
        friction : bool
            Append the ``n`` viscous then the ``n`` Coulomb coefficients.

        Returns
        -------
        numpy.ndarray, shape (10 n [+ n] [+ 2 n],)
            Per link ``(m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``: kg,
            kg m, kg m^2, in the link's frame (the base frame at ``q = 0``, in
            which :attr:`inertias` are given), rotational inertia about that
            frame's origin; the layout of :func:`chasles.dynamics.regressor`.

        Raises
        ------
        ValueError
            If the robot has no inertias.
        """
        if self.inertias is None:
            raise ArgumentError(f"{self.name!r} has no link inertias, so no inertial parameters")
        from .inertia import parameters_from_inertia

        parts = [parameters_from_inertia(self.inertias).reshape(-1)]
        if armature:
            parts.append(np.array(self.armature))
        if friction:
            parts += [np.array(self.viscous), np.array(self.coulomb)]
        return np.concatenate(parts)

    # ---------------------------------------------------------------- locking
    def locked(self, values: Mapping) -> SerialRobot:
        """The smaller robot with some joints fixed at given values: links merged, dynamics exact.

        Locking joint ``j`` at ``theta`` turns ``e^{theta s_j}`` into a constant
        factor of the product of exponentials. Moved to the right past the
        later joints, ``e^{theta s_j} e^{q_k s_k} = e^{q_k s_k'} e^{theta s_j}``
        with ``s_k' = Ad(e^{theta s_j}) s_k``, so the later home screws become
        ``s_k'``, the home pose ``e^{theta s_j} M``, and the later links'
        inertias (given at ``q = 0``) are moved by ``e^{theta s_j}``
        (``Ad(E)^-T N Ad(E)^-1``). The locked joint's own link, moved the same
        way, is added to the link it now hangs from rigidly (to none if that
        is the base: it no longer moves). Locked joints lose their armature,
        friction and limits. The kinematics and the dynamics of the remaining
        joints are those of the full robot with the locked coordinates held
        at their values (and their rates zero).

        Parameters
        ----------
        values : Mapping[str or int, float]
            Joint name (or 0-based index) -> locked value, rad or m. Each
            value must lie within that joint's limits.

        Returns
        -------
        SerialRobot
            ``n - len(values)`` joints (at least one), named as before; named
            configurations keep the coordinates of the joints that remain.

        Raises
        ------
        ValueError
            On an unknown joint, a joint given twice, a non-finite or
            out-of-limit value, or every joint locked.
        """
        fixed = self._locked_values(values)
        screws, home, inertias = self._moved_past(fixed)
        keep = [i for i in range(self.n) if i not in fixed]
        merged = None if inertias is None else _merged_links(inertias, fixed)
        per_joint = {
            key: np.asarray(getattr(self, key))[keep]
            for key in ("armature", "viscous", "coulomb", "coulomb_velocity", "lower", "upper")
            + ("velocity_limits", "effort_limits")
        }
        label = ", ".join(f"{self.joint_names[j]}={fixed[j]:g}" for j in sorted(fixed))
        return SerialRobot(
            screws=screws[keep],
            home_pose=home,
            joint_types=tuple(self.joint_types[i] for i in keep),
            inertias=merged,  # type: ignore[arg-type]  # a list of (6, 6) arrays, stacked by __post_init__
            joint_names=tuple(self.joint_names[i] for i in keep),
            name=f"{self.name} ({label} locked)",
            source=self.source,
            configurations={k: np.asarray(v)[keep] for k, v in self.configurations.items()},
            **per_joint,
        )

    def _locked_values(self, values) -> dict[int, float]:
        """Joint index -> value of the joints :meth:`locked` fixes, checked (the message names the joint)."""
        if not isinstance(values, Mapping):
            raise ArgumentError(f"locked() takes a mapping of joint name or index -> value, got {values!r}")
        fixed: dict[int, float] = {}
        for key, value in values.items():
            i = self._joint_index(key)
            if i in fixed:
                raise ArgumentError(f"joint {self.joint_names[i]!r} is locked twice")
            x = se3.as_float(value, f"the locked value of joint {self.joint_names[i]!r}")
            if not np.isfinite(x) or not (self.lower[i] <= x <= self.upper[i]):
                raise ArgumentError(
                    f"joint {self.joint_names[i]!r} must be locked at a finite value within its limits "
                    f"[{self.lower[i]}, {self.upper[i]}], got {value!r}"
                )
            fixed[i] = x
        if len(fixed) == self.n:
            raise ArgumentError(f"locking all {self.n} joints of {self.name!r} leaves no robot; keep at least one free")
        return fixed

    def _joint_index(self, key) -> int:
        """The 0-based index of a joint given by name or index."""
        if isinstance(key, str):
            if key not in self.joint_names:
                raise ArgumentError(f"no joint {key!r} in {self.name!r}; its joints are {self.joint_names}")
            return self.joint_names.index(key)
        if isinstance(key, int | np.integer) and not isinstance(key, bool) and 0 <= key < self.n:
            return int(key)
        raise ArgumentError(f"a locked joint is a name of {self.joint_names} or an index 0-{self.n - 1}, got {key!r}")

    def _moved_past(self, fixed: dict[int, float]) -> tuple:
        """Home screws, home pose and link inertias with each fixed factor ``e^{theta s_j}`` moved to the right.

        Returns ``(screws (n, 6), home_pose (4, 4), inertias)``: the later screws become
        ``Ad(e^{theta s_j}) s_k``, the home pose ``e^{theta s_j} M``, and link ``j`` and the later
        links' inertias are moved by ``e^{theta s_j}``; ``inertias`` is a list of
        :class:`SpatialInertia`, or None for a kinematic model.
        """
        screws = np.array(self.screws)
        home = np.array(self.home_pose)
        inertias = None if self.inertias is None else [SpatialInertia(N) for N in self.inertias]
        for j in sorted(fixed):
            E = se3.exp(fixed[j] * screws[j])
            Ad = se3.Ad(E)
            screws[j + 1 :] = screws[j + 1 :] @ Ad.T
            home = E @ home
            if inertias is not None:
                for k in range(j, self.n):
                    inertias[k] = inertias[k].transformed(E)
        return screws, home, inertias
