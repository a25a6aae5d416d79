"""The fastest timing of a screw path under the arm's joint velocity, acceleration and torque limits.

:func:`time_optimal` keeps the geometry of a :class:`~chasles.paths.ScrewPath`,
``g(sigma) = exp(sigma S) g0``, and finds the timing ``sigma(t)`` that takes the least time (TOPP-RA:
Pham & Pham, "A New Approach to Time-Optimal Path Parameterization based on Reachability Analysis",
IEEE T-RO 2018). No inverse kinematics: the joint path solves the geodesic ODE ``J(q) q' = S`` from the
start configuration (``' = d/dsigma``), and along it::

    qd  = q' sigma_dot
    qdd = q' sigma_ddot + q'' sigma_dot^2
    tau = a(sigma) sigma_ddot + b(sigma) sigma_dot^2 + c(sigma)

with ``a = M q'``, ``b = M q'' + C(q, q') q'`` and ``c`` the gravity torque, all three from Newton-Euler.
Each limit is linear in ``u = sigma_ddot`` and ``x = sigma_dot^2``, and the reachability analysis
(``chasles._compiled.reachability``) solves the resulting two-variable linear programs exactly.

Between grid points
-------------------
Each grid interval has a constant ``sigma_ddot``, and its limits, less 1e-5 of them, are imposed at
both its ends with that acceleration (TOPP-RA's first-order interpolation). Between them the joint path curves, so the
timing is then checked at 5 instants of every interval, equally spaced in time: the joint velocity,
acceleration and the Newton-Euler torque there. Where a limit is exceeded by more than 0.1 % the
interval is split (into parts expected to exceed it by at most 0.025 %, the excess falling with the
square of the spacing; at most 16) and the timing solved again (at most 4 rounds); where one is
exceeded by less (more than 1e-9), the limits of that interval's two grid points are tightened by
the excess (at most 8 rounds); a round checks again only the intervals whose timing changed.
``peaks`` holds what the final check found: at most 1 when the check passed, and not proven beyond
the instants checked. The result's ``knots`` are the refined grid.

All of it is compiled (:mod:`chasles._compiled.timing_kernels`): the joint path is integrated once
by adaptive Dormand-Prince 5(4) steps (at most 1/64 of the path, tolerances 1e-9 relative and 1e-10
absolute); ``q`` at a grid point is the quintic Hermite interpolant of its step's ends (``q, q', q''``),
and ``q'``, ``q''``, the smallest singular value of ``J`` and the coefficients ``a, b, c`` are
computed there; inside a grid interval the check takes ``q, q', q''`` from the quintic Hermite
interpolant of the grid's (within ``O(h^4)`` of the ODE's rates) and Newton-Euler's torque at it.

Friction
--------
By default friction is not counted: the torque limits bound the rigid-body torque
``M qdd + C qd + g`` (toppra's and Pinocchio's convention). With ``friction=True`` they bound that
plus the robot's friction, as a law that compensates it commands: Coulomb friction
``coulomb sign(qd)`` is ``coulomb sign(q')`` while the path moves forward (its smooth ``tanh`` form is
bounded by 0 and that), and viscous friction ``mu q' sigma_dot`` is not linear in ``x = sigma_dot^2``,
so it enters by the tangent bound ``sqrt(x) <= (x + x_r) / (2 sqrt(x_r))``, true for every ``x >= 0``,
about the rates ``x_r`` of a first solve without it (a second solve then has a timing that is
conservative for the viscous term, exact where ``x = x_r``).

Joint position limits
---------------------
They are not part of the timing (as in toppra): the planned joint path is ``joint_knots`` of the
result, and ``robot.within_limits(path.joint_knots)`` says whether it stays inside them.

In closed loop
--------------
The limits hold along the planned joint path at the planned timing. A feedback law adds its correction torques, and a redundant arm whose law keeps a
posture in the null space follows another joint path than the least-norm one planned here: leave
a margin with ``scale``, or time the path along the joint path the law took (``joint_path``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import api as fast
from ..algorithms import dynamics
from ..caps import JOINT_MAX_COORDINATE, TIME_OPTIMAL_REFINE_ROUNDS, TIME_OPTIMAL_REPAIR_ROUNDS
from ..errors import ArgumentError, ArgumentTypeError, InfeasibleTimingError, SingularConfigurationError
from .paths import ScrewPath
from .program_timing import _is_program, _tabulated_progress

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = ["TimeOptimalPath", "time_optimal"]

#: Grid points of :func:`time_optimal` by default.
_DEFAULT_GRID = 500
#: Instants checked per grid interval (equally spaced in time, both ends included).
_CHECK_SAMPLES = 4
#: The limits are first imposed at the grid points less this fraction: it absorbs the curvature of the
#: joint path between grid points on most paths, so that the check passes at the first solve.
_MARGIN = 1e-5
#: Excess over a limit that the check lets pass (rounding), and the excess that halves an interval.
_CHECK_TOL = 1e-9
_REFINE_EXCESS = 1e-3
#: An interval split for exceeding a limit is split into parts expected to exceed it by at most this
#: (the excess falls with the square of the spacing), and into at most _MAX_PARTS.
_SPLIT_EXCESS = 2.5e-4
_MAX_PARTS = 16
#: A new point of a split interval has its limits tightened at once by this multiple of the excess the
#: split is expected to leave (so that the next check passes, without a round to tighten them).
_SPLIT_SAFETY = 2.0
#: The joint path's integrator takes steps of at most 1/_STEP_COUNT of the path, and at most _MAX_STEPS.
_STEP_COUNT = 64
_MAX_STEPS = 20_000
#: Smallest singular value of ``J`` along the joint path below which the path is refused as singular.
_SINGULAR_FLOOR = 1e-6


@dataclass(frozen=True, eq=False)
class TimeOptimalPath(ScrewPath):
    """A :class:`~chasles.paths.ScrewPath` with the tabulated timing of :func:`time_optimal`.

    The same ``pose``, ``twist``, ``twist_rate``, ``poses`` and ``progress`` as every screw path;
    ``timing == "time-optimal"``. Between grid points ``sigma`` has a constant second derivative.
    A law evaluates it in Python each step (the compiled step knows only the closed-form timings).

    Attributes
    ----------
    start_pose, screw, kind, acceleration : see :class:`~chasles.paths.ScrewPath`
        The geometry of the path that was timed (its ``kind`` too).
    timing : str
        ``"time-optimal"``.
    duration : float
        The length of the timed motion, s.
    params : dict
        The source path's parameters, with its ``source_timing`` and the number of grid points.
    knots : numpy.ndarray, shape (N+1,)
        The grid of ``sigma``, from 0 to its end value.
    knot_times : numpy.ndarray, shape (N+1,)
        The time at each grid point, s (``knot_times[-1] == duration``).
    knot_rates : numpy.ndarray, shape (N+1,)
        ``dsigma/dt`` at each grid point, 1/s for a rest-to-rest path (sigma from 0 to 1).
    interval_accelerations : numpy.ndarray, shape (N,)
        ``d2sigma/dt2`` on each interval.
    joint_knots : numpy.ndarray, shape (N+1, n)
        The planned joint path at the grid points, rad or m.
    peaks : dict
        The largest ratio to its limit of each limited quantity (``"velocity"``, ``"acceleration"``,
        ``"torque"``) over the instants checked; 1.0 is on the limit.
    binding : tuple of str, length N
        On each interval, the limit nearest to its bound at the instants checked: its kind and joint
        (from 1), e.g. ``"torque 2"``.
    """

    knots: np.ndarray = field(default_factory=lambda: np.zeros(2))
    knot_times: np.ndarray = field(default_factory=lambda: np.zeros(2))
    knot_rates: np.ndarray = field(default_factory=lambda: np.zeros(2))
    interval_accelerations: np.ndarray = field(default_factory=lambda: np.zeros(1))
    joint_knots: np.ndarray = field(default_factory=lambda: np.zeros((2, 1)))
    peaks: dict = field(default_factory=dict)
    binding: tuple = ()

    def progress(self, t: float) -> tuple[float, float, float]:
        """``(sigma, dsigma/dt, d2sigma/dt2)`` at time ``t``.

        Parameters
        ----------
        t : float
            Time, s (finite; before 0 and from ``duration`` on the path rests at its end points).

        Returns
        -------
        sigma : float
            Parameter along the screw.
        dsigma : float
            ``dsigma/dt``, 1/s.
        ddsigma : float
            ``d2sigma/dt2``, 1/s^2.
        """
        return _tabulated_progress(self, t)


# ------------------------------------------------------------------------------- the joint path
class _JointPath:
    """``q(sigma)`` of ``J(q) q' = S`` from ``q0`` (``q' = J^+ S``, the least-norm rates for more than 6 joints)."""

    def __init__(self, robot, S, q0, span):
        from scipy.integrate import solve_ivp

        self.robot, self.S = robot, np.asarray(S, float)
        sol = solve_ivp(
            lambda _s, q: self.rates(q),
            (0.0, span),
            q0,
            method="DOP853",
            rtol=1e-9,
            atol=1e-10,
            dense_output=True,
        )
        if sol.status != 0:
            q = sol.y[:, -1]
            raise SingularConfigurationError(
                f"the joint path of J(q) q' = S stops at sigma = {sol.t[-1]:.6g} of {span:.6g} "
                f"(q = {np.round(q, 6).tolist()}): the Jacobian becomes singular",
                sigma_min=float(np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1]),
                q=q,
            )
        self._sol = sol.sol

    def rates(self, q):
        if q.ndim == 1:  # one configuration (the integrator's calls): the compiled kernel
            out = fast.geodesic_rates(self.robot, q, self.S)
            if out is None:
                raise SingularConfigurationError(
                    f"the joint path of J(q) q' = S meets a singular Jacobian (q = {np.round(q, 6).tolist()})", 0.0
                )
            return out
        J = self.robot.jacobian(q)
        S = np.broadcast_to(self.S, J.shape[:-1])[..., None]
        try:
            if self.robot.n == 6:
                return np.linalg.solve(J, S)[..., 0]
            return (np.swapaxes(J, -1, -2) @ np.linalg.solve(J @ np.swapaxes(J, -1, -2), S))[..., 0]
        except np.linalg.LinAlgError:
            raise SingularConfigurationError(
                f"the joint path of J(q) q' = S meets a singular Jacobian (q = {np.round(q, 6).tolist()})", 0.0
            ) from None

    def at(self, s):
        """``q, q', q''`` at the parameters ``s``, shapes (m, n); ``q''`` is ``d/dsigma`` of ``q' = J^+ S``."""
        q = self._sol(np.asarray(s, float)).T
        robot = self.robot
        J = robot.jacobian(q)
        qp = self.rates(q)
        # dJ/dsigma column i: [V_<i, s_i], V_<i the twist of the joints before i (robot.jacobian_rate, from J).
        cols = np.swapaxes(J * qp[..., None, :], -1, -2)  # (m, n, 6)
        before = np.cumsum(cols, axis=-2) - cols
        dJ = np.swapaxes(se3._bracket(before, np.swapaxes(J, -1, -2)), -1, -2)
        Jt, dJt = np.swapaxes(J, -1, -2), np.swapaxes(dJ, -1, -2)
        if robot.n == 6:
            qpp = -np.linalg.solve(J, (dJ @ qp[..., None]))[..., 0]
        else:  # d(J^T (J J^T)^-1 S) along q'
            W = J @ Jt
            y = np.linalg.solve(W, np.broadcast_to(self.S, J.shape[:-1])[..., None])
            dy = np.linalg.solve(W, dJ @ (Jt @ y) + J @ (dJt @ y))
            qpp = (dJt @ y - Jt @ dy)[..., 0]
        return q, qp, qpp


# ----------------------------------------------------------------------------------- the limits
def _per_joint(value, robot, name, default):
    """``"robot"`` -> the robot's own limit, ``None`` -> none (inf), else a positive (n,) array (a scalar broadcasts)."""
    if value is None:
        return np.full(robot.n, np.inf)
    if isinstance(value, str):
        if value != "robot" or default is None:
            raise ArgumentError(f"{name} must be 'robot', None or {robot.n} positive limits, got {value!r}")
        return np.asarray(default, float)
    a = np.broadcast_to(se3.as_real_array(value, name), (robot.n,)) if np.ndim(value) == 0 else None
    a = se3.as_real_array(value, name) if a is None else a
    if a.shape != (robot.n,) or np.any(np.isnan(a)) or np.any(a <= 0):
        raise ArgumentError(
            f"{name} must be {robot.n} positive limits (inf for none), got {np.asarray(value).tolist()}"
        )
    return np.array(a, float)


def _limits(robot, velocity, acceleration, torque, scale, friction=False):
    k = se3.as_real(scale, "scale")
    if not (np.isfinite(k) and k > 0):
        raise ArgumentError(f"scale must be positive and finite, got {scale!r}")
    lim = {
        "velocity": k * _per_joint(velocity, robot, "velocity", robot.velocity_limits),
        "acceleration": k * _per_joint(acceleration, robot, "acceleration", None),
        "torque": k * _per_joint(torque, robot, "torque", robot.effort_limits),
        "friction": friction,
    }
    if np.all(np.isinf(lim["velocity"])) and np.all(np.isinf(lim["torque"])) and np.all(np.isinf(lim["acceleration"])):
        raise ArgumentError(f"no finite velocity, acceleration or torque limit bounds the speed of {robot.name!r}")
    if np.any(np.isfinite(lim["torque"])) and not robot.has_dynamics:
        raise ArgumentError(f"{robot.name!r} has no link inertias: a torque limit needs them (torque=None)")
    return lim


def _coefficients(robot, q, qp, qpp, gravity):
    """``a = M q'``, ``b = M q'' + C(q, q') q'``, ``c`` the gravity torque; each (m, n), N m."""
    zero = np.zeros_like(q)
    none = np.zeros(3)
    a = dynamics.inverse_dynamics(robot, q, zero, qp, gravity=none, friction=False)
    b = dynamics.inverse_dynamics(robot, q, qp, qpp, gravity=none, friction=False)
    c = dynamics.inverse_dynamics(robot, q, zero, zero, gravity=gravity, friction=False)
    return a, b, c


def _torque_rows(robot, qp, coef, friction, x_ref=None):
    """``(g, f_hi, f_lo, c_hi, c_lo)``: ``g u + f_hi x + c_hi`` bounds the torque from above, ``... f_lo, c_lo`` below.

    Without friction both are ``a u + b x + c``. With it, Coulomb friction ``coulomb sign(q')`` (for
    ``sigma_dot > 0``; its smooth ``tanh`` lies between 0 and that) enters ``c``, and viscous friction
    ``mu q' sigma_dot = mu q' sqrt(x)`` its tangent bound ``sqrt(x) <= (x + x_ref) / (2 sqrt(x_ref))``
    on the side it pushes (0 on the other), which holds for every ``x >= 0``.
    """
    a, b, c = coef
    if not friction:
        return a, b, b, c, c
    coul = robot.coulomb * np.sign(qp)
    smooth = robot.coulomb_velocity > 0
    c_hi = c + np.where(smooth, np.maximum(coul, 0.0), coul)
    c_lo = c + np.where(smooth, np.minimum(coul, 0.0), coul)
    if x_ref is None or not np.any(robot.viscous):
        return a, b, b, c_hi, c_lo
    k = robot.viscous * qp
    r = np.sqrt(np.maximum(x_ref, 1e-12 * max(float(np.max(x_ref)), 1e-300)))[:, None]
    up, down = np.maximum(k, 0.0), np.minimum(k, 0.0)
    return a, b + up / (2 * r), b + down / (2 * r), c_hi + up * r / 2, c_lo + down * r / 2


def _constraints(lim, qp, qpp, torque, shrink):
    """Rows ``g u + f x <= h`` of every stage, arrays (N+1, m); ``shrink`` (N+1,) scales each stage's limits.

    ``torque`` is :func:`_torque_rows` (or None: no torque limit).
    """
    v = lim["velocity"]
    with np.errstate(divide="ignore"):
        xv = np.min(np.where(np.isfinite(v), (shrink[:, None] * v / np.abs(qp)) ** 2, np.inf), axis=1)
    G, F, H = [np.zeros((len(xv), 1))], [np.ones((len(xv), 1))], [xv[:, None]]
    rows = [] if not np.any(np.isfinite(lim["acceleration"])) else [(qp, qpp, qpp, 0.0, 0.0, lim["acceleration"])]
    if torque is not None:
        rows.append((*torque, lim["torque"]))
    for g, f_hi, f_lo, c_hi, c_lo, bound in rows:  # columns (N+1, k) each, stacked side by side
        keep: np.ndarray | slice = np.flatnonzero(np.isfinite(bound))
        if len(keep) == len(bound):  # type: ignore[arg-type]  # an index array here
            keep = slice(None)
        top = shrink[:, None] * bound[keep]
        g = g[:, keep]
        G += [g, -g]
        F += [f_hi[:, keep], -f_lo[:, keep]]
        H += [
            top - (c_hi if np.isscalar(c_hi) else c_hi[:, keep]),  # type: ignore[index]  # an array when not a scalar
            top + (c_lo if np.isscalar(c_lo) else c_lo[:, keep]),  # type: ignore[index]
        ]
    return [np.ascontiguousarray(np.concatenate(cols, axis=1)) for cols in (G, F, H)]


# ------------------------------------------------------------------------------- the algorithm
def _reach(s, G, F, H, x_start, x_end):
    """Backward controllable sets, then the greedy forward pass: ``x`` (N+1,) and ``u`` (N,).

    ``x_start`` or ``x_end`` None: the largest the limits allow there (a program's ends, where the tool
    rests whatever ``dsigma/dt``).
    """
    from .._compiled import reachability as ra

    N = len(s) - 1
    lower, upper = np.empty(N + 1), np.empty(N + 1)
    if x_end is None:
        lo, hi = ra.project(G[N], F[N], H[N], G.shape[1], 0.0, np.inf)
        x_end = max(hi, 0.0) if lo <= hi else 0.0
    status, i = ra.controllable_sets(G, F, H, s, x_end, lower, upper)
    if status != ra.OK:
        raise InfeasibleTimingError(
            f"no timing meets the limits from sigma = {s[i]:.6g} on (the set of reachable rates there is empty; "
            "raise the limits or start and end at rest)",
            sigma=float(s[i]),
        )
    if x_start is None:
        x_start = upper[0]
    if not lower[0] <= x_start <= upper[0]:
        raise InfeasibleTimingError(
            f"start_rate^2 = {x_start:.6g} is outside the rates [{lower[0]:.6g}, {upper[0]:.6g}] from which "
            "the end is reachable within the limits",
            sigma=0.0,
        )
    x, u = np.empty(N + 1), np.empty(N)
    status, i = ra.greedy_rates(G, F, H, s, lower, upper, x_start, x, u)
    if status != ra.OK:
        raise InfeasibleTimingError(f"the path's acceleration is unbounded at sigma = {s[i]:.6g}", sigma=float(s[i]))
    return x, u


def _knot_times(s, x):
    r = np.sqrt(x)
    pair = r[:-1] + r[1:]
    if np.any(pair <= 0):
        i = int(np.argmax(pair <= 0))
        raise InfeasibleTimingError(
            f"the limits stop the path at sigma = {s[i]:.6g}..{s[i + 1]:.6g} (the largest rate is 0 there: "
            "a singular point of the path or a limit that cannot be met at rest)",
            sigma=float(s[i]),
        )
    return r, np.concatenate([[0.0], np.cumsum(2.0 * np.diff(s) / pair)])


def _check(robot, s, states, lim, x, u, gravity, samples, last=None):
    """The largest ratio to its limit on each interval (N,), per kind, which binds each interval (N,), and a memo.

    At ``samples + 1`` instants an interval, equally spaced in time (compiled:
    :func:`chasles._compiled.timing_kernels.check_timing`). ``last``, the memo of a check on the same
    grid, spares the intervals whose rates and acceleration are unchanged (their result is the same).
    """
    from .._compiled import timing_kernels as tk

    r, t = _knot_times(s, x)
    q, qp, qpp, coef = states
    has_torque = coef is not None
    a, b, c = coef if has_torque else (q, q, q)
    n, N = robot.n, len(u)
    if last is not None and len(last[0]) == len(x):
        px, pu, worst, code, peak = (v.copy() for v in last)
        todo = (x[:-1] != px[:-1]) | (x[1:] != px[1:]) | (u != pu)
    else:
        worst, code, peak = np.empty(N), np.empty(N, np.int64), np.empty((N, 3))
        todo = np.ones(N, bool)
    inv = [1.0 / lim[k] for k in ("velocity", "acceleration", "torque")]
    tk.check_timing(
        fast._packed(robot).links, s, q, qp, qpp, a, b, c, r, t, u, *inv,
        np.asarray(gravity, float), bool(lim["friction"]), has_torque, samples, todo, worst, code, peak,
    )  # fmt: skip
    kinds = ("velocity", "acceleration", "torque")
    top = peak.max(axis=0)
    peaks = {k: float(top[j]) for j, k in enumerate(kinds) if np.any(np.isfinite(lim[k]))}
    names = [f"{kinds[w // n]} {w % n + 1}" for w in range(3 * n)]
    binding = tuple(names[w] for w in code)
    return worst, peaks, binding, (x.copy(), u.copy(), worst, code, peak)


def _grid(grid, span):
    if grid is None:
        return np.linspace(0.0, span, _DEFAULT_GRID)
    if isinstance(grid, (int, np.integer)) and not isinstance(grid, bool):
        if not 3 <= grid <= 100_000:
            raise ArgumentError(f"grid must be 3..100000 points, got {grid!r}")
        return np.linspace(0.0, span, int(grid))
    s = se3.as_real_array(grid, "grid")
    if s.ndim != 1 or len(s) < 3 or s[0] != 0.0 or not np.isclose(s[-1], span) or np.any(np.diff(s) <= 0):
        raise ArgumentError(
            f"grid must rise strictly from 0 to {span:.6g} (sigma) in 3 or more points, got {s.tolist()}"
        )
    return s


def _span(path, span):
    if np.isfinite(path.duration):  # rest-to-rest: sigma from 0 to 1 (a time-optimal path: to its last knot)
        end = float(path.knots[-1]) if isinstance(path, TimeOptimalPath) else 1.0
        if span is not None:
            raise ArgumentError(
                f"span is fixed to {end:.6g} for a {path.timing} path (it runs sigma from 0 to it), got {span!r}"
            )
        return end
    if span is None:
        raise ArgumentError(f"a {path.kind} runs forever: give span, the end value of sigma (s at its own rate)")
    out = se3.as_real(span, "span")
    if not (np.isfinite(out) and out > 0):
        raise ArgumentError(f"span must be positive and finite, got {span!r}")
    return out


def _check_start(robot, path, q0, joints_free=False):
    q0 = robot.check_configuration(q0, "q0", bound=JOINT_MAX_COORDINATE)
    if q0.shape != (robot.n,):
        raise ArgumentError(f"q0 must have shape ({robot.n},), got {q0.shape}")
    if robot.n < 6 and not joints_free:
        raise ArgumentError(
            f"{robot.name!r} has {robot.n} joints: the joint path J(q) q' = S needs 6 or more; time the path along "
            "the joint path a law takes (chasles.time_optimal_closed_loop, or joint_path=)"
        )
    gap = np.max(np.abs(robot.fk(q0) - (path.start_pose if isinstance(path, ScrewPath) else path.pose(0.0))))
    if gap > 1e-6:
        raise ArgumentError(
            f"the tool at q0 = {np.round(q0, 6).tolist()} is not at the path's start pose (largest entry apart: {gap:.3g})"
        )
    return q0


def _inputs(
    path,
    robot,
    q0,
    velocity,
    acceleration,
    torque,
    scale,
    start_rate,
    end_rate,
    gravity,
    friction,
    *,
    joints_free=False,
):
    """The checked ``q0``, limits, gravity and squared end rates of :func:`time_optimal` (``joints_free``: any ``n``)."""
    if not isinstance(path, ScrewPath) and not _is_program(path):
        raise ArgumentTypeError(
            f"path must be a chasles.paths.ScrewPath or a timed program (SequencePath), got {type(path).__name__}"
        )
    q0 = _check_start(robot, path, q0, joints_free)
    if not isinstance(friction, bool | np.bool_):
        raise ArgumentTypeError(f"friction must be True or False, got {friction!r}")
    x_ends = []  # the arguments first, then the limits they meet (a limit's error would hide a bad rate)
    for name, rate in (("start_rate", start_rate), ("end_rate", end_rate)):
        r = se3.as_real(rate, name)
        if not (np.isfinite(r) and r >= 0):
            raise ArgumentError(f"{name} must be a finite dsigma/dt >= 0, 1/s, got {rate!r}")
        x_ends.append(r * r)
    g = np.asarray(gravity, float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise ArgumentError(f"gravity must be a finite (3,) vector, m/s^2, got {np.asarray(gravity).tolist()}")
    lim = _limits(robot, velocity, acceleration, torque, scale, bool(friction))
    return q0, lim, g, x_ends


def _joint_steps(robot, S, q0, end):
    """The steps of the joint path's integrator from ``q0`` to ``sigma = end``: rows ``sigma, q, q', q''``.

    Compiled (:func:`chasles._compiled.timing_kernels.integrate`); a singular Jacobian on the way
    raises :class:`~chasles.errors.SingularConfigurationError`.
    """
    from .._compiled import timing_kernels as tk

    _announce(tk)  # before the first kernel call compiles them
    n = robot.n
    steps = np.empty((_MAX_STEPS, 1 + 3 * n))
    q0 = np.ascontiguousarray(q0, float)
    status, rows = tk.integrate(fast._packed(robot).links, S, q0, end, end / _STEP_COUNT, steps)
    if status != tk.OK:
        at = steps[max(rows - 1, 0)]
        q = at[1 : 1 + n]
        why = "the Jacobian becomes singular" + (
            "" if status == tk.SINGULAR else " (the integrator's steps shrink to nothing)"
        )
        raise SingularConfigurationError(
            f"the joint path of J(q) q' = S stops at sigma = {at[0]:.6g} of {end:.6g} "
            f"(q = {np.round(q, 6).tolist()}): {why}",
            sigma_min=float(np.linalg.svd(robot.jacobian(q), compute_uv=False)[-1]),
            q=q,
        )
    return steps[:rows]


def _states(robot, S, steps, s, gravity, torque):
    """``[q, q', q'', a, b, c]`` (each (m, n); ``a, b, c`` None without ``torque``) at the parameters ``s``.

    ``q`` interpolates the integrator's ``steps``; the rest is computed at it (compiled:
    :func:`chasles._compiled.timing_kernels.grid_states`).
    """
    from .._compiled import timing_kernels as tk

    m, n = len(s), robot.n
    q, qp, qpp, sv = np.empty((m, n)), np.empty((m, n)), np.empty((m, n)), np.empty(m)
    tk.interpolate(steps, len(steps), s, q)
    a, b, c = (np.empty((m, n)) for _ in range(3)) if torque else (q, q, q)
    links = fast._packed(robot).links
    status, i = tk.grid_states(links, S, q, np.asarray(gravity, float), torque, _SINGULAR_FLOOR, qp, qpp, sv, a, b, c)
    if status != tk.OK or np.min(sv) < _SINGULAR_FLOOR:
        i = i if status != tk.OK else int(np.argmin(sv))
        raise SingularConfigurationError(
            f"the joint path is singular at sigma = {s[i]:.6g}: smallest singular value {sv[i]:.3g}", sv[i], q[i]
        )
    return [q, qp, qpp, *((a, b, c) if torque else (None,) * 3)]


def _capped(rows, x_cap):
    """The rows of :func:`_constraints` with ``sigma_dot^2 <= x_cap`` added to the velocity row (column 0)."""
    if np.isfinite(x_cap):
        rows[2][:, 0] = np.minimum(rows[2][:, 0], x_cap)
    return rows


def _splits(s, wide, worst):
    """The points that split each interval ``wide`` into ``k`` equal parts, ``k`` from its excess ``worst - 1``.

    Also the excess each part is expected to have, ``(worst - 1) / k^2`` times :data:`_SPLIT_SAFETY`
    (the excess falls with the square of the spacing): one per interval of ``wide`` and one per new point.
    """
    k = np.clip(np.ceil(np.sqrt((worst - 1.0) / _SPLIT_EXCESS)), 2, _MAX_PARTS).astype(int)
    part = _SPLIT_SAFETY * (worst - 1.0) / k**2
    new = [s[i] + (s[i + 1] - s[i]) * np.arange(1, m) / m for i, m in zip(wide, k, strict=True)]
    return np.concatenate(new), part, np.repeat(part, k - 1)


def _refined(s, states, new, more):
    """The grid ``s`` with the points ``new`` and their ``more`` states merged in, in order, and ``order``.

    ``order[j]`` is the index in ``concatenate([s, new])`` of the refined grid's point ``j``.
    """
    order = np.argsort(np.concatenate([s, new]), kind="stable")
    out = [None if x is None else np.concatenate([x, y])[order] for x, y in zip(states, more, strict=True)]
    return np.concatenate([s, new])[order], out, order


def _carried(memo, order, old_count):
    """The check's memo of the grid before a refinement, carried to the refined grid (``order``: :func:`_refined`).

    An interval of the refined grid between two old points that were neighbours is an old interval,
    unsplit: its rates and acceleration are the memo's, so an unchanged timing there is not checked
    again; the others (the parts of a split interval) get a NaN acceleration, which never compares equal.
    """
    px, pu, worst, code, peak = memo
    a, b = order[:-1], order[1:]
    kept = (b < old_count) & (b == a + 1)
    old = np.where(kept, a, 0)
    x = np.where(order < old_count, px[np.minimum(order, old_count - 1)], np.nan)
    u = np.where(kept, pu[old], np.nan)
    return x, u, worst[old], code[old], peak[old]


_COLD_CHECKED: list[bool] = []


def _announce(tk):
    """One line on stderr before the timing's kernels compile (checked once a process; about 20 s on 2 cores)."""
    if _COLD_CHECKED:
        return
    from .._compiled import jit_cache

    _COLD_CHECKED.append(True)
    jit_cache.announce_if_cold(tk.grid_states.py_func, "the time-optimal timing's kernels", 20, whole_module=True)


def _solve(robot, S, q0, s, lim, g, x_ends):
    """Joint path, reachability, check, refinement and tightening: ``s``, ``q`` (N+1, n), ``x``, ``u`` (N,), peaks."""
    S = np.asarray(S, float)
    torque_on = bool(np.any(np.isfinite(lim["torque"])))
    steps = _joint_steps(robot, S, q0, s[-1])
    return _solve_on(robot, lambda at: _states(robot, S, steps, at, g, torque_on), s, lim, g, x_ends)


def _solve_on(robot, states_at, s, lim, g, x_ends, x_cap=np.inf):
    """:func:`_solve` on any joint path: ``states_at(s)`` gives ``[q, q', q'', a, b, c]`` at the parameters ``s``.

    ``x_cap`` bounds ``sigma_dot^2`` at every stage as well (a program's feeds: 1).
    """
    from .._compiled import timing_kernels as tk

    _announce(tk)
    torque_on = bool(np.any(np.isfinite(lim["torque"])))
    states = states_at(s)
    shrink = np.full(len(s), 1.0 - _MARGIN)
    memo = None
    for round_ in range(TIME_OPTIMAL_REFINE_ROUNDS + TIME_OPTIMAL_REPAIR_ROUNDS + 1):
        q, qp, qpp = states[:3]
        coef = states[3:] if torque_on else None
        fr = lim["friction"] and coef is not None
        torque = None if coef is None else _torque_rows(robot, qp, coef, fr)
        x, u = _reach(s, *_capped(_constraints(lim, qp, qpp, torque, shrink), x_cap), *x_ends)
        if fr and np.any(robot.viscous):  # again, viscous friction bounded about the rates just found
            torque = _torque_rows(robot, qp, coef, fr, x_ref=x)
            x, u = _reach(s, *_capped(_constraints(lim, qp, qpp, torque, shrink), x_cap), *x_ends)
        worst, peaks, binding, memo = _check(robot, s, (q, qp, qpp, coef), lim, x, u, g, _CHECK_SAMPLES, memo)
        over = np.flatnonzero(worst > 1.0 + _CHECK_TOL)
        if len(over) == 0:
            break
        wide = np.flatnonzero(worst > 1.0 + _REFINE_EXCESS)
        refine = round_ < TIME_OPTIMAL_REFINE_ROUNDS and len(wide)
        tight = np.setdiff1d(over, wide) if refine else over  # tighten where the excess is small
        div = np.ones(len(s))
        div[tight] *= worst[tight]
        div[tight + 1] *= worst[tight]
        if refine:  # split the intervals where it is not: the excess falls with the square of the spacing
            new, part, excess = _splits(s, wide, worst[wide])
            div[wide] *= 1.0 + part  # and tighten the parts at once by the excess they are expected to keep
            div[wide + 1] *= 1.0 + part
        shrink = shrink / div
        if refine:
            more = [*states_at(new), (1.0 - _MARGIN) / (1.0 + excess)]
            s, merged, order = _refined(s, [*states, shrink], new, more)
            states, shrink, memo = merged[:-1], merged[-1], _carried(memo, order, len(order) - len(new))
    q.setflags(write=False)
    return s, q, x, u, peaks, binding


def _time_on_joint_path(path, robot, q0, joint_path, args, grid, span):
    """:func:`time_optimal` of a screw path along a given joint path ``(sigma, q)``."""
    from scipy.interpolate import CubicSpline

    if not isinstance(path, ScrewPath):
        raise ArgumentTypeError(f"joint_path is for a chasles.paths.ScrewPath, got {type(path).__name__}")
    try:
        sig, qs = (np.asarray(a, float) for a in joint_path)
    except (TypeError, ValueError):
        raise ArgumentError(f"joint_path must be (sigma, q) arrays, got {type(joint_path).__name__}") from None
    end = _span(path, span)
    ok = sig.ndim == 1 and qs.shape == (len(sig), robot.n) and len(sig) >= 4 and np.all(np.isfinite(qs))
    if not (ok and np.all(np.diff(sig) > 0) and sig[0] == 0.0 and np.isclose(sig[-1], end)):
        raise ArgumentError(
            f"joint_path must be sigma (m,) rising strictly from 0 to {end:.6g} and q (m, {robot.n}) finite, "
            f"m >= 4; got shapes {sig.shape} and {qs.shape}"
        )
    q0 = robot.check_configuration(q0, "q0")
    if np.max(np.abs(qs[0] - q0)) > 1e-9:
        raise ArgumentError(
            f"joint_path starts at {np.round(qs[0], 6).tolist()}, not at q0 = {np.round(q0, 6).tolist()}"
        )
    _, lim, g, x_ends = _inputs(path, robot, q0, *args, joints_free=True)
    spline = CubicSpline(sig, qs, axis=0)
    torque_on = bool(np.any(np.isfinite(lim["torque"])))

    def states_at(at):
        at = np.minimum(at, sig[-1])
        q, qp, qpp = spline(at), spline(at, 1), spline(at, 2)
        coef = _coefficients(robot, q, qp, qpp, g) if torque_on else (None,) * 3
        return [None if v is None else np.ascontiguousarray(v) for v in (q, qp, qpp, *coef)]

    return _timed(path, *_solve_on(robot, states_at, _grid(grid, end), lim, g, x_ends))


def _time_program(path, robot, q0, lim, g, x_ends, grid, span):
    """:func:`time_optimal` of a program (:mod:`chasles.motion.program_timing`), from rest to rest."""
    from . import program_timing as pt

    if span is not None:
        raise ArgumentError(f"span is the program's own duration ({path.duration:.6g} s) for a program, got {span!r}")
    if x_ends != [0.0, 0.0]:
        raise ArgumentError("a program is timed from rest to rest: start_rate and end_rate must be 0")
    if grid is not None and not (isinstance(grid, (int, np.integer)) and 3 <= grid <= 100_000):
        raise ArgumentError(f"grid must be 3..100000 points for a program, got {grid!r}")
    s = pt._program_grid(path, grid)
    joint = pt._ProgramJointPath(robot, path, q0, pt._breakpoints(path))
    torque_on = bool(np.any(np.isfinite(lim["torque"])))

    def states_at(at):
        q, qp, qpp = joint.at(at)
        coef = _coefficients(robot, q, qp, qpp, g) if torque_on else (None,) * 3
        return [np.ascontiguousarray(v) if v is not None else None for v in (q, qp, qpp, *coef)]

    s, q, x, u, peaks, binding = _solve_on(robot, states_at, s, lim, g, [None, None], x_cap=1.0)
    rates, times = _knot_times(s, x)
    return pt.RetimedProgram(path, s, times, rates, u, q, peaks, binding)


# ---------------------------------------------------------------------------------- the function
def time_optimal(
    path: ScrewPath,
    robot: SerialRobot,
    q0: ArrayLike,
    *,
    velocity: str | ArrayLike | float | None = "robot",
    acceleration: str | ArrayLike | float | None = None,
    torque: str | ArrayLike | float | None = "robot",
    scale: float = 1.0,
    grid: int | ArrayLike | None = None,
    start_rate: float = 0.0,
    end_rate: float = 0.0,
    span: float | None = None,
    gravity: ArrayLike = se3.GRAVITY,
    friction: bool = False,
    joint_path: tuple[ArrayLike, ArrayLike] | None = None,
) -> TimeOptimalPath:
    """The fastest timing of a screw path under joint velocity, acceleration and torque limits.

    The geometry stays (``exp(sigma(t) S) g0``, the path's own screw and start pose); the timing
    ``sigma(t)`` takes the least time (TOPP-RA). The method: :mod:`chasles.motion.optimal_timing`.

    Parameters
    ----------
    path : chasles.paths.ScrewPath or SequencePath
        A line, circle, helix, screw or pose-to-pose motion (``sigma`` from 0 to 1 for a rest-to-rest one),
        or a program (a :class:`~chasles.paths.SequencePath`, G-code): re-timed no faster than its feeds
        (:mod:`chasles.motion.program_timing`; from rest to rest, no ``span``, ``grid`` a count).
    robot : SerialRobot
        The arm, 6 or more joints, with link inertias when a torque is limited.
    q0 : array_like, shape (n,)
        The joint start: the tool at ``q0`` must be at ``path.start_pose``.
    velocity, acceleration, torque : "robot", array_like of shape (n,), float or None
        Symmetric joint limits, rad/s, rad/s^2, N m (m/s, m/s^2, N): ``"robot"`` its ``velocity_limits``
        or ``effort_limits``; ``None`` (or ``inf`` entries) free.
    scale : float
        Multiplies every limit (``0.9`` keeps 10 % in reserve for the feedback).
    grid : int or array_like, optional
        The number of grid points (500), or the values of ``sigma``, rising from 0 to the end.
    start_rate, end_rate : float
        ``dsigma/dt`` at the start and at the end, 1/s (0: from and to rest).
    span : float, optional
        The end of ``sigma`` of an endless path, s at its own rate (a helix turn: ``2 pi / rate``).
    gravity : array_like, shape (3,)
        Gravity in the base frame, m/s^2.
    friction : bool
        Count the robot's friction in the torque (False: the rigid-body torque, as toppra and Pinocchio).
    joint_path : tuple of array_like, optional
        ``(sigma, q)``, shapes (m,) and (m, n): the joint path to time instead of ``J(q) q' = S``'s, e.g.
        the one a closed loop took (its law's own inverse, posture or reduced task; any number of
        joints). ``sigma`` rises strictly from 0 to the end of the path; ``q[0]`` is ``q0``; a cubic
        spline through the points gives ``q, q', q''``. Screw paths only.

    Returns
    -------
    TimeOptimalPath or RetimedProgram
        The timed path (a program: a :class:`~chasles.paths.RetimedProgram`), with its grid, rates,
        planned joint path and the peaks reached.

    Raises
    ------
    ArgumentError
        For an input out of range (limits not positive, a ``q0`` whose tool is not at the start).
    SingularConfigurationError
        If the joint path meets a singular Jacobian.
    InfeasibleTimingError
        If no timing meets the limits (gravity alone exceeds a torque limit, an unreachable end).
    """
    args = (velocity, acceleration, torque, scale, start_rate, end_rate, gravity, friction)
    if joint_path is not None:
        return _time_on_joint_path(path, robot, q0, joint_path, args, grid, span)
    q0, lim, g, x_ends = _inputs(path, robot, q0, *args)
    if not isinstance(path, ScrewPath):
        return _time_program(path, robot, q0, lim, g, x_ends, grid, span)
    s = _grid(grid, _span(path, span))
    return _timed(path, *_solve(robot, path.screw, q0, s, lim, g, x_ends))


def _timed(path, s, q, x, u, peaks, binding):
    """The :class:`TimeOptimalPath` of ``path`` with the timing :func:`_solve` found."""
    rates, times = _knot_times(s, x)
    params = dict(path.params or {}, timing="time-optimal", source_timing=path.timing, grid=len(s))
    return TimeOptimalPath(
        path.start_pose,
        path.screw,
        path.kind,
        timing="time-optimal",
        duration=float(times[-1]),
        params=params,
        knots=s,
        knot_times=times,
        knot_rates=rates,
        interval_accelerations=u,
        joint_knots=q,
        peaks=peaks,
        binding=binding,
    )
