"""Limits inside the law: joint position, velocity, acceleration and torque bounds as constraints of each step.

A twist law given ``limits=`` (``"robot"`` or a :class:`Limits`) chooses, at every control step, the
joint acceleration closest to its own ``qdd*`` that keeps the limits (the theory and the proof that a
position limit cannot be crossed: the guide ``docs/guides/limits.md``):

- **task first**: the controlled rows of the tool's acceleration are equalities, ``E qdd = E qdd*``
  (``E`` the controlled rows of ``Ad(g^-1) J``, the tool-frame rows), so while the limits leave room
  the task loop is exactly the law's;
- **posture second**: among those accelerations, the closest to ``qdd*`` in the inertia metric
  ``(qdd - qdd*)' A (qdd - qdd*)`` (the null-space motion gives way);
- **the limits**, rows ``C qdd <= d``: the position limits minus a margin in the form of a discrete
  velocity damper over the control period ``h`` (:func:`position_rows`), the velocity bounds over one
  period, acceleration bounds, and the torque bounds ``tau_min <= A qdd + b <= tau_max``
  (``b = tau* - A qdd*``, the law's own torque);
- **relaxation**: when no acceleration meets the task and the limits, the task rows are made soft in
  the documented order (:data:`RELAX_ORDER`: the free roll about the tool's z axis, then the whole
  orientation, then the position) or by the user's weights, and the step says so
  (:class:`LimitsLog`).

The step first checks the law's own ``qdd*``: when it keeps every row, the law's torque is returned
unchanged (the numbers of the unconstrained law, to the bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import se3
from .._compiled import api as fast
from ..algorithms.qp import solve_qp
from ..errors import ArgumentError, ArgumentTypeError

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = [
    "DAMPER_RATE",
    "DEFAULT_PERIOD",
    "POSITION_MARGIN",
    "RELAX_GROUPS",
    "RELAX_ORDER",
    "SOFT_WEIGHT",
    "TORQUE_FRACTION",
    "VELOCITY_FRACTION",
    "BoundLimits",
    "Limits",
    "LimitsLog",
    "check_limits",
    "compiled_step",
    "row_name",
    "constrained_step",
    "inequality_rows",
    "obstacle_rows",
    "position_rows",
    "python_active_step",
]

#: ``position_margin="robot"``: the margin kept inside each joint's position limits, rad (m for a prismatic joint).
POSITION_MARGIN = 0.05
#: ``velocity="robot"``: the fraction of the robot's ``velocity_limits`` allowed.
VELOCITY_FRACTION = 0.9
#: ``torque="robot"``: the fraction of the robot's ``effort_limits`` allowed.
TORQUE_FRACTION = 0.95
#: Rate of the velocity damper, 1/s: near a limit the joint approaches it no faster than ``rate * distance``.
DAMPER_RATE = 10.0
#: The control period assumed before two calls have measured it (and no ``period`` was given), s.
DEFAULT_PERIOD = 1e-3
#: Weight of a relaxed task row against the posture (scaled by the mean of the mass matrix's diagonal and the
#: row's norm): large enough that the relaxed rows come first, small enough for a well-conditioned QP.
SOFT_WEIGHT = 1e4
#: The order in which an infeasible task is relaxed.
RELAX_ORDER = ("roll", "orientation", "position")
#: The tool-frame rows (indices into :data:`chasles.control.TASK_COMPONENTS`) each relaxation frees.
RELAX_GROUPS = {"roll": (2,), "orientation": (0, 1, 2), "position": (3, 4, 5)}


def _per_joint(value, n: int, name: str, *, allow_zero: bool = False) -> np.ndarray:
    x = np.array(value, dtype=float) if not isinstance(value, str) else None
    if x is None or x.ndim > 1 or (x.ndim == 1 and x.shape != (n,)):
        raise ArgumentError(f"{name} must be a number, {n} numbers, 'robot' or None, got {value!r}")
    x = np.broadcast_to(x, (n,)).copy()
    low_ok = x >= 0.0 if allow_zero else x > 0.0
    if np.any(np.isnan(x)) or not np.all(low_ok):
        raise ArgumentError(f"{name} must be {'>= 0' if allow_zero else '> 0'} (inf for none), got {x.tolist()}")
    return x


def _check_field(value, name: str) -> Any:
    """A field of :class:`Limits` as given: None, 'robot', or numbers (checked for shape when bound)."""
    if value is None or (isinstance(value, str) and value == "robot"):
        return value
    if isinstance(value, str):
        raise ArgumentError(f"{name} must be a number, one a joint, 'robot' or None, got {value!r}")
    try:
        x = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError(f"{name} must be a number, one a joint, 'robot' or None, got {value!r}") from None
    if x.ndim > 2 or np.any(np.isnan(x)):
        raise ArgumentError(f"{name} must be finite numbers or inf, got {value!r}")
    if name == "position_margin" and np.any(x < 0.0):
        raise ArgumentError(f"{name} must be >= 0, got {value!r}")
    if name in ("velocity", "acceleration") and np.any(x <= 0.0):
        raise ArgumentError(f"{name} must be > 0 (inf for none), got {value!r}")
    return tuple(x.ravel().tolist()) if x.ndim else float(x)


def _check_relax(relax) -> tuple:
    if isinstance(relax, str):
        relax = (relax,)
    items = tuple(relax)
    if items and all(isinstance(r, str) for r in items):
        bad = [r for r in items if r not in RELAX_GROUPS]
        if bad or len(set(items)) != len(items):
            raise ArgumentError(f"relax must name each of {RELAX_ORDER} at most once, or give 6 weights, got {relax!r}")
        return items
    try:
        w = np.array(items, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError(f"relax must be names of {RELAX_ORDER} or 6 weights, got {relax!r}") from None
    if w.shape != (6,) or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise ArgumentError(f"relax weights must be 6 finite numbers > 0, one per tool-frame row, got {relax!r}")
    return tuple(w.tolist())


@dataclass(frozen=True)
class Limits:
    """The limits a twist law keeps inside its control step (``limits=`` of every twist law).

    Each field is ``None`` (no such limit), ``"robot"`` (the robot's own, with the default margin or
    fraction), a number (every joint) or one number a joint.

    Parameters
    ----------
    position_margin : float, array_like (n,), "robot" or None
        Kept inside each joint's position limits (``lower``, ``upper``), rad or m; ``"robot"``:
        :data:`POSITION_MARGIN`. Joints without finite limits are free.
    velocity : float, array_like (n,), "robot" or None
        Largest ``|qd_i|``, rad/s or m/s; ``"robot"``: :data:`VELOCITY_FRACTION` of ``velocity_limits``.
    acceleration : float, array_like (n,) or None
        Largest ``|qdd_i|``, rad/s^2 or m/s^2.
    torque : float, array_like (n,) or (2, n), "robot" or None
        ``|tau_i| <= torque_i``, or rows ``(tau_min, tau_max)``, N m or N; ``"robot"``:
        :data:`TORQUE_FRACTION` of ``effort_limits``.
    obstacles : Plane, Sphere or sequence of them
        Obstacles the named links must keep clear of (:mod:`chasles.algorithms.obstacles`): their
        clearance rows (:func:`~chasles.algorithms.obstacles.clearance_rows`) are kept positive by the
        same velocity damper as the joint positions; default none.
    relax : sequence of str, or 6 weights
        The order in which the task is relaxed when the limits leave no acceleration that meets it:
        names of :data:`RELAX_GROUPS` (default :data:`RELAX_ORDER`), or one positive weight per
        tool-frame row (:data:`chasles.control.TASK_COMPONENTS`): all task rows soft at once, the
        heavier held the closer.
    damper_rate : float
        The velocity damper's rate ``lambda``, 1/s (default :data:`DAMPER_RATE`); ``lambda h < 2``.
    period : float, optional
        The control period ``h``, s; default: the interval between the law's last two calls
        (:data:`DEFAULT_PERIOD` before there are two).

    Raises
    ------
    ArgumentError
        For a field that is not one of the forms above (named, with its value).
    """

    position_margin: Any = None
    velocity: Any = None
    acceleration: Any = None
    torque: Any = None
    obstacles: tuple = ()
    relax: Any = RELAX_ORDER
    damper_rate: float = DAMPER_RATE
    period: float | None = None

    def __post_init__(self):
        for name in ("position_margin", "velocity", "acceleration", "torque"):
            object.__setattr__(self, name, _check_field(getattr(self, name), name))
        if self.acceleration == "robot":
            raise ArgumentError("acceleration='robot': a robot model has no acceleration limits; give numbers")
        object.__setattr__(self, "relax", _check_relax(self.relax))
        rate = se3.as_real(self.damper_rate, "damper_rate")
        if not 0.0 < rate < math.inf:
            raise ArgumentError(f"damper_rate must be a finite number > 0, 1/s, got {self.damper_rate!r}")
        object.__setattr__(self, "damper_rate", rate)
        if self.period is not None:
            h = se3.as_real(self.period, "period")
            if not 0.0 < h < 2.0 / rate:
                raise ArgumentError(f"period must be in (0, 2 / damper_rate = {2.0 / rate:g}) s, got {self.period!r}")
            object.__setattr__(self, "period", h)
        from ..algorithms.obstacles import Plane, Sphere

        if isinstance(self.obstacles, (Plane, Sphere)):
            obstacles: tuple = (self.obstacles,)
        elif isinstance(self.obstacles, (list, tuple)):
            obstacles = tuple(self.obstacles)
        else:
            raise ArgumentTypeError(
                f"obstacles must be a Plane, a Sphere or a sequence of them, got {type(self.obstacles).__name__} "
                f"{self.obstacles!r}"
            )
        for ob in obstacles:
            if not isinstance(ob, (Plane, Sphere)):
                raise ArgumentTypeError(
                    f"obstacles: an obstacle must be a chasles.algorithms.obstacles Plane or Sphere, got {ob!r}"
                )
        object.__setattr__(self, "obstacles", obstacles)

    @classmethod
    def robot(cls) -> Limits:
        """The robot's own limits: ``Limits(position_margin="robot", velocity="robot", torque="robot")``.

        Returns
        -------
        Limits
            What ``limits="robot"`` means.
        """
        return cls(position_margin="robot", velocity="robot", torque="robot")

    def bind(self, robot: SerialRobot) -> BoundLimits:
        """The limits as arrays for ``robot``.

        Parameters
        ----------
        robot : SerialRobot
            The law's model (its ``lower``, ``upper``, ``velocity_limits``, ``effort_limits``).

        Returns
        -------
        BoundLimits
            The bounds, one a joint.

        Raises
        ------
        ArgumentError
            For a field with the wrong number of joints, or a margin that leaves no room.
        """
        n = robot.n
        inf = np.full(n, np.inf)
        lower, upper = np.array(robot.lower, dtype=float), np.array(robot.upper, dtype=float)
        if self.position_margin is None:
            lo, hi = -inf, inf.copy()
        else:
            m = POSITION_MARGIN if self.position_margin == "robot" else self.position_margin
            margin = _per_joint(m, n, "position_margin", allow_zero=True)
            lo, hi = lower + margin, upper - margin
            tight = np.isfinite(lo) & np.isfinite(hi) & (lo >= hi)
            if np.any(tight):
                j = int(np.flatnonzero(tight)[0])
                raise ArgumentError(
                    f"position_margin {margin[j]:g} leaves joint {j} no room inside [{lower[j]:g}, {upper[j]:g}]"
                )
        velocity = self.velocity
        if velocity == "robot":
            vmax = VELOCITY_FRACTION * np.array(robot.velocity_limits, dtype=float)
        else:
            vmax = inf.copy() if velocity is None else _per_joint(velocity, n, "velocity")
        amax = inf.copy() if self.acceleration is None else _per_joint(self.acceleration, n, "acceleration")
        tau_lo, tau_hi = self._torque(robot)
        bound = BoundLimits(self, lo, hi, vmax, amax, tau_lo, tau_hi)
        if self.obstacles:
            from .._compiled import api as fast_api
            from ..algorithms.obstacles import clearance_labels, pack_obstacles

            bound.obstacle_table = pack_obstacles(robot, self.obstacles)  # raises naming a link unknown to robot
            bound.obstacle_labels = clearance_labels(robot, self.obstacles)
            bound.links = fast_api._packed(robot).links
        return bound

    def _torque(self, robot):
        n = robot.n
        torque = self.torque
        if torque is None:
            return np.full(n, -np.inf), np.full(n, np.inf)
        if torque == "robot":
            top = TORQUE_FRACTION * np.array(robot.effort_limits, dtype=float)
            return -top, top
        x = np.array(torque, dtype=float)
        if (x.size == 2 * n and x.ndim == 1 and n != 2) or x.shape == (2, n):
            x = x.reshape(2, n)
            if np.any(x[0] >= x[1]):
                raise ArgumentError(f"torque rows (tau_min, tau_max) need tau_min < tau_max, got {x.tolist()}")
            return x[0].copy(), x[1].copy()
        top = _per_joint(torque, n, "torque")
        return -top, top


@dataclass
class BoundLimits:
    """:class:`Limits` bound to a robot: one bound a joint (``inf`` for none).

    Attributes
    ----------
    limits : Limits
        What was given.
    lower, upper : numpy.ndarray, shape (n,)
        The position limits minus the margin, rad or m.
    velocity, acceleration : numpy.ndarray, shape (n,)
        Largest ``|qd_i|`` and ``|qdd_i|``.
    tau_min, tau_max : numpy.ndarray, shape (n,)
        Torque bounds, N m or N.
    """

    limits: Limits
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    tau_min: np.ndarray
    tau_max: np.ndarray

    def __post_init__(self):
        # the rows of the compiled check (chasles._compiled.limit_kernels.limits_hold)
        self.levels: dict = {}  # task rows -> the relaxation levels (_levels), made at the first relaxed step
        self.level_tables: dict = {}  # task rows -> the levels as the compiled step's arrays (_level_table)
        self.step_buffers: dict = {}  # row count -> the compiled active step's arrays (_step_buffers)
        self.step_plans: dict = {}  # task rows -> the arrays of the step in one compiled call (_step_plan)
        self.row_names: dict = {}  # row code -> row_name (for the log)
        self.relaxed_rows: dict = {}  # (task rows, level, name) -> the groups relaxed and their task rows (the log)
        self.obstacle_buffers: tuple | None = None  # the compiled obstacle check's arrays (_obstacles_hold)
        self.obstacle_table: np.ndarray | None = None  # pack_obstacles' table, when there are obstacles
        self.obstacle_labels: list = []  # clearance_labels: (obstacle, link, end) of each row
        self.links: np.ndarray | None = None
        self.table = np.ascontiguousarray(
            np.vstack([self.lower, self.upper, self.velocity, self.acceleration, self.tau_min, self.tau_max])
        )


def position_rows(
    q: np.ndarray, qd: np.ndarray, lower: np.ndarray, upper: np.ndarray, rate: float, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """The velocity damper's bounds on the joint acceleration held over the next period.

    With the acceleration ``a`` held over ``h``, the next sample has ``qd+ = qd + h a`` and
    ``d+ = d - h qd - h^2 a / 2`` (``d = upper - q``); the damper asks ``qd+ <= rate d+``, that is
    ``a <= (rate d - (1 + rate h) qd) / (h (1 + rate h / 2))`` (and the mirror image at ``lower``).

    Parameters
    ----------
    q, qd : numpy.ndarray, shape (n,)
        Joint coordinates and rates.
    lower, upper : numpy.ndarray, shape (n,)
        The bounds kept (limits minus margin); ``-inf``/``inf`` for none.
    rate : float
        The damper's rate, 1/s.
    h : float
        The control period, s.

    Returns
    -------
    tuple of numpy.ndarray, shape (n,)
        ``(a_min, a_max)``, rad/s^2 (``-inf``/``inf`` where there is no limit).
    """
    k = h * (1.0 + 0.5 * rate * h)
    with np.errstate(invalid="ignore"):
        a_max = np.where(np.isfinite(upper), (rate * (upper - q) - (1.0 + rate * h) * qd) / k, np.inf)
        a_min = np.where(np.isfinite(lower), (-rate * (q - lower) - (1.0 + rate * h) * qd) / k, -np.inf)
    return a_min, a_max


@dataclass
class LimitsLog:
    """What the limits did during a run (``law.limits_log``, reset with the law).

    Attributes
    ----------
    steps : int
        Steps taken.
    active_steps : int
        Steps whose acceleration the limits changed (task held).
    relaxed_steps : int
        Steps on which the task was relaxed.
    conflict_steps : int
        Steps on which the limits contradicted one another (the torque bounds were then clipped).
    first_active, first_relaxed : float
        Time of the first such step, s (``nan``: none).
    constraints : dict
        Name of each constraint that was active -> the number of steps it was.
    relaxed : dict
        Relaxed group (``"roll"``, ...) -> the largest task-acceleration residual, rad/s^2 or m/s^2.
    """

    steps: int = 0
    active_steps: int = 0
    relaxed_steps: int = 0
    conflict_steps: int = 0
    first_active: float = math.nan
    first_relaxed: float = math.nan
    constraints: dict = field(default_factory=dict)
    relaxed: dict = field(default_factory=dict)

    def message(self) -> str:
        """One sentence on what the limits did ('' when they never changed a step).

        Returns
        -------
        str
            When the limits first acted, which constraints, and how far the task was relaxed.
        """
        if not self.active_steps and not self.relaxed_steps:
            return ""
        top = sorted(self.constraints.items(), key=lambda kv: -kv[1])[:3]
        names = ", ".join(f"{k} ({v} steps)" for k, v in top)
        text = f"limits active on {self.active_steps + self.relaxed_steps} of {self.steps} steps from t = "
        text += f"{min(self.first_active, self.first_relaxed, key=lambda x: x if x == x else math.inf):.4f} s: {names}"
        if self.relaxed_steps:
            how = ", ".join(f"{g} by up to {r:.3g}" for g, r in self.relaxed.items())
            text += f"; the task was relaxed on {self.relaxed_steps} steps from t = {self.first_relaxed:.4f} s ({how})"
        if self.conflict_steps:
            text += f"; the limits contradicted one another on {self.conflict_steps} steps (torque clipped)"
        return text


def check_limits(limits: Any, robot: SerialRobot) -> BoundLimits | None:
    """The ``limits=`` option of a law: ``None``, ``"robot"`` or a :class:`Limits`, bound to ``robot``.

    Parameters
    ----------
    limits : None, "robot" or Limits
        What the law was given.
    robot : SerialRobot
        The law's model.

    Returns
    -------
    BoundLimits or None
        ``None`` for no limits.

    Raises
    ------
    ArgumentError
        For anything else.
    """
    if limits is None:
        return None
    if isinstance(limits, str) and limits == "robot":
        limits = Limits.robot()
    if not isinstance(limits, Limits):
        raise ArgumentError(f"limits must be None, 'robot' or a chasles.control.Limits, got {limits!r}")
    return limits.bind(robot)


def inequality_rows(
    bound: BoundLimits,
    robot: SerialRobot,
    q: np.ndarray,
    qd: np.ndarray,
    h: float,
    A: np.ndarray,
    tau: np.ndarray,
    qdd: np.ndarray,
    obstacles: tuple | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rows ``C qdd <= d`` of every finite limit, and their names.

    Parameters
    ----------
    bound : BoundLimits
        The limits.
    robot : SerialRobot
        The law's model (for the obstacles' rows).
    q, qd : numpy.ndarray, shape (n,)
        The state.
    h : float
        The control period, s.
    A : numpy.ndarray, shape (n, n)
        The mass matrix at ``q``.
    tau, qdd : numpy.ndarray, shape (n,)
        The law's torque and acceleration (``tau = A qdd + b``).
    obstacles : tuple, optional
        :func:`obstacle_rows` at this state, if already computed.

    Returns
    -------
    tuple
        ``C`` (m, n), ``d`` (m,) and the rows' codes (m,) (:func:`row_name`).
    """
    from .._compiled import jit_cache, limit_kernels

    n = q.shape[0]
    rate = bound.limits.damper_rate
    C0, d0, code = np.empty((8 * n, n)), np.empty(8 * n), np.empty(8 * n, dtype=np.int64)
    m = jit_cache.compiled(limit_kernels, "limit_rows")(bound.table, q, qd, A, tau, qdd, rate, h, C0, d0, code)
    if not bound.limits.obstacles:
        return C0[:m], d0[:m], code[:m]
    Co, do, co = obstacle_rows(bound, q, qd, h) if obstacles is None else obstacles
    C, d, codes = [C0[:m], Co], [d0[:m], do], [code[:m], co]
    return np.vstack(C), np.concatenate(d), np.concatenate(codes)


def obstacle_rows(bound: BoundLimits, q: np.ndarray, qd: np.ndarray, h: float) -> tuple:
    """The obstacles' rows ``C qdd <= d``: each clearance kept positive by the velocity damper.

    With the clearance ``c``, its rate ``c' = J qd`` and ``c'' = J qdd + bias``
    (:func:`~chasles.algorithms.obstacles.clearance_rows`), the approach speed ``-c'`` is a joint's
    rate toward its limit: ``-(J qdd + bias) <= (rate c + (1 + rate h) c') / (h (1 + rate h / 2))``.

    Parameters
    ----------
    bound : BoundLimits
        The limits, with obstacles.
    q, qd : numpy.ndarray, shape (n,)
        The state.
    h : float
        The control period, s.

    Returns
    -------
    tuple
        ``C`` (k, n), ``d`` (k,) and the rows' codes ``-1 - r`` (:func:`row_name`).
    """
    from .._compiled import obstacle_kernels, obstacle_layout

    n = q.shape[0]
    rate = bound.limits.damper_rate
    k = h * (1.0 + 0.5 * rate * h)
    table = bound.obstacle_table
    rows = table.shape[0]  # type: ignore[union-attr]  # set by bind with obstacles
    dist, J, bias = np.zeros(rows), np.zeros((rows, n)), np.zeros(rows)
    scratch = np.zeros((n, obstacle_layout.SCRATCH_WIDTH))
    if obstacle_kernels.clearance_rows_one(bound.links, table, q, qd, scratch, dist, J, bias):
        dist[:] = np.nan  # not finite: the step falls back to the law's acceleration (never a NaN)
    d = bias + (rate * dist + (1.0 + rate * h) * (J @ qd)) / k
    return -J, d, -1 - np.arange(rows, dtype=np.int64)


def _obstacles_hold(bound, q, qd, qdd, h):
    """Whether ``qdd`` keeps the obstacles' rows, and the rows (:func:`obstacle_rows`), in one compiled call."""
    buffers = bound.obstacle_buffers
    if buffers is None:
        from .._compiled import jit_cache, limit_kernels, obstacle_layout

        n, rows = q.shape[0], bound.obstacle_table.shape[0]
        buffers = bound.obstacle_buffers = (
            jit_cache.compiled(limit_kernels, "obstacles_hold"), np.zeros((n, obstacle_layout.SCRATCH_WIDTH)),
            np.zeros(rows), np.zeros((rows, n)), np.zeros(rows), -1 - np.arange(rows, dtype=np.int64),
        )  # fmt: skip
    kernel, scratch, dist, J, bias, codes = buffers
    C, d = np.empty_like(J), np.empty_like(dist)
    try:
        holds = kernel(
            bound.links, bound.obstacle_table, q, qd, qdd, bound.limits.damper_rate, h, scratch, dist, J, bias, C, d
        )
    except (TypeError, ValueError):  # not float64 arrays: the numpy assembly
        C, d, codes = obstacle_rows(bound, q, qd, h)
        return bool(np.all(C @ qdd <= d + 1e-9 * (1.0 + np.abs(d)))), (C, d, codes)
    return bool(holds), (C, d, codes)


def row_name(code: int, labels: list = ()) -> str:  # type: ignore[assignment]  # an empty default
    """The name of a row of :func:`inequality_rows` by its code (``"joint 2 position (upper)"``, ``"obstacle 0 ..."``).

    Parameters
    ----------
    code : int
        ``8 joint + block`` for a joint's row, ``-1 - r`` for clearance row ``r``.
    labels : list
        :func:`~chasles.algorithms.obstacles.clearance_labels` of the obstacles (for their rows).

    Returns
    -------
    str
        The name.
    """
    code = int(code)
    if code >= 0:
        return _ROW_NAMES[code % 8].format(code // 8)
    r = -1 - code
    if r < len(labels):
        k, link, end = labels[r]
        return f"obstacle {k} clearance of {link!r}" + ("" if end is None else f" (end {end})")
    return f"obstacle row {r}"


#: The names of the rows of :func:`chasles._compiled.limit_kernels.limit_rows`, by block.
_ROW_NAMES = tuple(
    f"joint {{}} {kind} ({side})"
    for kind in ("position", "velocity", "acceleration", "torque")
    for side in ("upper", "lower")
)


def _tool_rows(robot, q) -> np.ndarray:
    """``Ad(g^-1) J``: the tool-frame rows of the tool's twist, (6, n)."""
    g = fast.fk(robot, q)
    J = fast.jacobian(robot, q)
    Rt, p = g[:3, :3].T, g[:3, 3]
    w, v = Rt @ J[:3], J[3:]
    # Ad(g^-1) (omega, v) = (R' omega, R' (v - p x omega)) = (R' omega, R' v + R' (omega x p))
    W = J[:3]
    wxp = np.array([W[1] * p[2] - W[2] * p[1], W[2] * p[0] - W[0] * p[2], W[0] * p[1] - W[1] * p[0]])
    return np.vstack([w, Rt @ (v + wxp)])


def _levels(relax, rows):
    """The relaxation levels: (name, rows kept as equalities, soft rows and their weights)."""
    rows = tuple(rows)
    levels: list[tuple[str, list, tuple]] = [("", list(rows), ())]
    if all(isinstance(r, str) for r in relax):
        freed: list[int] = []
        for name in relax:
            freed += [r for r in RELAX_GROUPS[name] if r in rows and r not in freed]
            levels.append((name, [r for r in rows if r not in freed], tuple((r, 1.0) for r in freed)))
    else:
        levels.append(("weights", [], tuple((r, relax[r]) for r in rows)))
    return levels


def constrained_step(
    law: Any, t: float, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, qdd: np.ndarray, h: float
) -> np.ndarray:
    """The limited torque of one step of ``law`` (its :attr:`limits`), given its own ``tau`` and ``qdd``.

    Parameters
    ----------
    law : TaskLaw
        The law (its ``limits``, ``model``, ``task_rows`` and ``limits_log``).
    t : float
        Time, s.
    q, qd : numpy.ndarray, shape (n,)
        The state.
    tau, qdd : numpy.ndarray, shape (n,)
        The law's own torque and joint acceleration.
    h : float
        The control period, s.

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``tau`` itself when the law's step keeps every limit, else ``tau + A (qdd' - qdd)`` with
        ``qdd'`` the constrained acceleration.
    """
    log, bound = law.limits_log, law.limits
    log.steps += 1
    rate = bound.limits.damper_rate
    joints = law._limits_hold(bound.table, q, qd, qdd, tau, rate, h)
    near = None
    if bound.limits.obstacles:
        holds, near = _obstacles_hold(bound, q, qd, qdd, h)
        if joints and holds:
            return tau
    elif joints:
        return tau
    fast_step = _compiled_active_step(bound, law.model, law.task_rows, q, qd, tau, qdd, h, near)
    if fast_step is not None:
        _, active, codes, level, name, miss, out = fast_step
        _log_step(log, bound, law.task_rows, t, active, codes, level, name, lambda: miss)
        return out
    return python_active_step(law, t, q, qd, tau, qdd, h, near)


def python_active_step(
    law: Any, t: float, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, qdd: np.ndarray, h: float, near: Any = None
) -> np.ndarray:
    """The step of :func:`constrained_step` once the law's own step breaks a row, assembled in Python.

    The reference of the compiled step (:func:`chasles._compiled.limit_kernels.limited_step`), and the
    path of the steps it leaves (no feasible level: the limits contradict one another).

    Parameters
    ----------
    law : TaskLaw
        The law with limits, as for :func:`constrained_step`.
    t, q, qd : float, numpy.ndarray (n,), numpy.ndarray (n,)
        The time (s) and the state (rad, rad/s).
    tau, qdd : numpy.ndarray, shape (n,)
        The law's torque (N m) and acceleration (rad/s^2), its step breaking a limit.
    h : float
        The period, s.
    near : tuple, optional
        :func:`obstacle_rows` at this state, if already computed.

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``tau + A (qdd' - qdd)`` clipped to the torque bounds, ``qdd'`` the constrained acceleration.
    """
    log, bound, robot = law.limits_log, law.limits, law.model
    A = fast.mass_matrix(robot, q)
    C, d, codes = inequality_rows(bound, robot, q, qd, h, A, tau, qdd, near)
    T = _tool_rows(robot, q)
    found = _solve_levels(bound, A, T, law.task_rows, qdd, C, d)
    if found is None:
        res, level, name = _conflict(bound, A, T, law.task_rows, qdd, C, d, codes, log)
    else:
        res, level, name = found
    x = res.x
    if not np.all(np.isfinite(x)):  # never a NaN: the law's own acceleration, its torque clipped below
        log.conflict_steps += 1
        x = qdd
    _log_step(log, bound, law.task_rows, t, res.active, codes, level, name, lambda: T @ (x - qdd))
    out = tau + A @ (x - qdd)
    return np.clip(out, bound.tau_min, bound.tau_max)


def _log_step(log, bound, task_rows, t, active, codes, level, name, miss):
    """Record a changed step in ``log``: its active rows, and its relaxation (``miss()``: ``T (x - qdd)``)."""
    names = bound.row_names
    for i in active:
        code = codes[i]
        key = names.get(code)
        if key is None:
            key = names[code] = row_name(code, bound.obstacle_labels)
        log.constraints[key] = log.constraints.get(key, 0) + 1
    if level == 0:
        log.active_steps += 1
        log.first_active = t if math.isnan(log.first_active) else log.first_active
    else:
        log.relaxed_steps += 1
        log.first_relaxed = t if math.isnan(log.first_relaxed) else log.first_relaxed
        miss = miss().tolist()  # plain floats: a handful of them, cheaper than numpy's calls
        groups = bound.relaxed_rows.get((task_rows, level, name))
        if groups is None:
            relaxed = RELAX_GROUPS if name == "weights" else bound.limits.relax[:level]
            groups = [(g, rows) for g in relaxed if (rows := [r for r in RELAX_GROUPS[g] if r in task_rows])]
            bound.relaxed_rows[(task_rows, level, name)] = groups
        for group, rows in groups:
            size = math.sqrt(sum(miss[r] * miss[r] for r in rows))
            log.relaxed[group] = max(log.relaxed.get(group, 0.0), size)


def _level_table(bound, task_rows):
    """The relaxation levels of ``task_rows`` as the compiled step's arrays (cached on ``bound``)."""
    table = bound.level_tables.get(task_rows)
    if table is None:
        levels = bound.levels.get(task_rows)
        if levels is None:
            levels = bound.levels[task_rows] = _levels(bound.limits.relax, task_rows)
        count = len(levels)
        kept, soft = np.full((count, 6), -1, dtype=np.int64), np.full((count, 6), -1, dtype=np.int64)
        weight = np.zeros((count, 6))
        for k, (_, rows, pairs) in enumerate(levels):
            kept[k, : len(rows)] = rows
            for j, (r, w) in enumerate(pairs):
                soft[k, j], weight[k, j] = r, w
        table = bound.level_tables[task_rows] = (kept, soft, weight, [name for name, _, _ in levels])
    return table


def _step_buffers(bound, n, rows):
    """The compiled step's arrays for ``rows`` inequality rows, made once per bound and size."""
    buffers = bound.step_buffers.get(rows)
    if buffers is None:
        from .._compiled import jit_cache, limit_kernels

        kernel = jit_cache.compiled(limit_kernels, "active_step")
        buffers = bound.step_buffers[rows] = (
            kernel, np.empty((rows, n)), np.empty(rows), np.empty(rows, dtype=np.int64), np.empty(n),
            np.empty(rows, dtype=np.int64), np.empty(n), np.empty(6), np.zeros(2, dtype=np.int64), (np.zeros((0, n)), np.zeros(0)),
        )  # fmt: skip
    return buffers


def _step_plan(bound, robot, task_rows):
    """The arrays of :func:`chasles._compiled.limit_kernels.limited_step` for ``task_rows`` (made once per bound).

    ``None`` when the robot is not packed (the law then takes the step in parts).
    """
    plan = bound.step_plans.get(task_rows)
    if plan is None:
        if fast._cached(robot) is None:
            return None
        from .._compiled import jit_cache, limit_kernels, obstacle_layout

        n = robot.n
        kept, soft, weight, names = _level_table(bound, task_rows)
        table = bound.obstacle_table if bound.obstacle_table is not None else np.zeros((0, obstacle_layout.ROW_WIDTH))
        k = table.shape[0]
        m = 8 * n + k
        size, at = limit_kernels.step_buffer_size(n, k, weight.shape[0])
        buffer = np.zeros(size)  # weight, the work arrays and the answers (see limited_step)
        buffer[: weight.size] = weight.ravel()
        index = np.zeros(2 * m + 3, dtype=np.int64)
        kernel = jit_cache.compiled(limit_kernels, "limited_step")
        # one flat tuple (one unpacking a step): the kernel's constant arguments and work arrays, then what reads
        # its answers: the level names, the codes, the law's code's and the active count's places, the views
        # of the active rows' codes, the torque and the task residual
        plan = bound.step_plans[task_rows] = (
            kernel, bound.table, table, bound.limits.damper_rate, np.ascontiguousarray(np.vstack([kept, soft])),
            buffer, index, names, limit_kernels.HOLDS, limit_kernels.LAW_FAILED, 2 * m + 2, 2 * m + 1,
            index[m : 2 * m], buffer[at + n : at + 2 * n], buffer[at + 2 * n : at + 2 * n + 6],
        )  # fmt: skip
    return plan


def compiled_step(law: Any, t: float, q: np.ndarray, qd: np.ndarray, tau: np.ndarray, qdd: np.ndarray, h: float) -> Any:
    """The step of ``law`` with its limits in one compiled call: the law's, the checks, the rows, the QPs.

    :func:`chasles._compiled.limit_kernels.limited_step`; the numbers of the law's own step followed by
    :func:`constrained_step`, with the log written as it does.

    Parameters
    ----------
    law : TaskLaw
        The law with limits (its compiled arrays, ``limits``, ``model``, ``task_rows``, ``limits_log``).
    t, q, qd : float, numpy.ndarray (n,), numpy.ndarray (n,)
        The time (s) and the state (rad, rad/s).
    tau, qdd : numpy.ndarray, shape (n,)
        Written: the law's own torque (N m) and acceleration (rad/s^2).
    h : float
        The control period, s.

    Returns
    -------
    numpy.ndarray, shape (n,) or None
        The limited torque; ``None`` when the law must take the step in parts (a robot not packed, or
        arrays that are not float64), nothing having been done.
    """
    bound = law.limits
    plan = bound.step_plans.get(law.task_rows) or _step_plan(bound, law.model, law.task_rows)
    if plan is None:
        return None
    (kernel, table, obstacles, rate, levels, buffer, index, names, holds, failed, at_code, at_count, active, out,
     miss) = plan  # fmt: skip
    _, links, home, params, counts, _ = law._fast
    try:
        level = kernel(
            links, home, params, t, q, qd, tau, counts, qdd, table, obstacles, rate, h, levels, buffer, index
        )
    except (TypeError, ValueError):  # not float64 arrays: the step in parts decides
        return None
    if level == failed:
        law._compiled_failure(int(index[at_code]), t, q, qd)  # raises, saying why
    log = law.limits_log
    log.steps += 1
    if level == holds:
        return tau
    if level < 0:  # no feasible level, or a working set singular to round-off: the Python path
        return python_active_step(law, t, q, qd, tau, qdd, h)
    codes = active[: index[at_count]].tolist()  # the active rows' codes
    if level:
        _log_step(log, bound, law.task_rows, t, range(len(codes)), codes, level, names[level], miss.copy)
        return out.copy()
    # the common case, _log_step's level 0 inline (a Python call and its loop cost a tenth of the step)
    row_names, constraints = bound.row_names, log.constraints
    for code in codes:
        key = row_names.get(code)
        if key is None:
            key = row_names[code] = row_name(code, bound.obstacle_labels)
        constraints[key] = constraints.get(key, 0) + 1
    log.active_steps += 1
    if log.first_active != log.first_active:  # NaN: the first active step
        log.first_active = t
    return out.copy()


def _compiled_active_step(bound, robot, task_rows, q, qd, tau, qdd, h, near):
    """:func:`python_active_step` in one compiled call, or None when it must take the Python path.

    Returns ``(x, active rows, codes, level, level name, T (x - qdd), torque)``.
    """
    packed = fast._cached(robot)
    if packed is None or q.dtype != np.float64 or qd.dtype != np.float64:
        return None
    kept, soft, weight, names = _level_table(bound, task_rows)
    n = q.shape[0]
    count = 0 if near is None else near[1].shape[0]
    kernel, C, d, code, x, active, out, miss, info, no_rows = _step_buffers(bound, n, 8 * n + count)
    Co, do = no_rows if near is None else (np.ascontiguousarray(near[0]), near[1])
    try:
        level = kernel(
            packed.links, packed.home, bound.table, Co, do, q, qd, tau, qdd,
            bound.limits.damper_rate, h, kept, soft, weight, C, d, code, x, active, out, miss, info,
        )  # fmt: skip
    except (np.linalg.LinAlgError, TypeError, ValueError):  # the Python path decides (as it always did)
        return None
    if level < 0:
        return None
    return x.copy(), active[: info[1]], code, int(level), names[level], miss.copy(), out.copy()


def _solve_levels(bound, A, T, task_rows, qdd, C, d):
    """The first relaxation level whose problem is feasible: ``(result, level, name)``, or None."""
    scale = np.trace(A) / A.shape[0]
    levels = bound.levels.get(task_rows)
    if levels is None:
        levels = bound.levels[task_rows] = _levels(bound.limits.relax, task_rows)
    for level, (name, kept, soft) in enumerate(levels):
        E = T[kept]
        H = A.copy()
        for r, w in soft:
            H += (SOFT_WEIGHT * w * scale / max(float(T[r] @ T[r]), 1e-12)) * np.outer(T[r], T[r])
        res = solve_qp(H, -H @ qdd, E, E @ qdd, C, d)
        if res.feasible:
            return res, level, name
    return None


def _conflict(bound, A, T, task_rows, qdd, C, d, codes, log):
    """The limits contradict one another: every task row soft, the torque rows dropped (and clipped after)."""
    log.conflict_steps += 1
    keep = [i for i, c in enumerate(codes) if c < 0 or c % 8 < 6]
    H = A.copy()
    scale = np.trace(A) / A.shape[0]
    for r in task_rows:
        H += (SOFT_WEIGHT * scale / max(float(T[r] @ T[r]), 1e-12)) * np.outer(T[r], T[r])
    E = np.zeros((0, A.shape[0]))
    res = solve_qp(H, -H @ qdd, E, np.zeros(0), C[keep], d[keep])
    x = res.x
    if not res.feasible:  # only the box rows remain that cannot hold: clip into them
        x = np.clip(x, -bound.acceleration, bound.acceleration)
    active = np.array([keep[i] for i in res.active], dtype=np.int64)
    levels = len(RELAX_GROUPS) if all(isinstance(r, str) for r in bound.limits.relax) else 1
    name = "weights" if levels == 1 else bound.limits.relax[-1]
    return res._replace(x=x, active=active), len(bound.limits.relax) if levels > 1 else 1, name
