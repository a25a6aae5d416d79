"""The fastest timing of a program (:class:`~chasles.paths.SequencePath`, G-code) under the arm's joint limits.

:func:`chasles.paths.time_optimal` given a program re-times it: the program's own time ``sigma`` (its
timing at its feeds, ramps, blends and stops) becomes the path parameter, and the new timing
``sigma(t)`` is the fastest that keeps

- the joint velocity, acceleration and torque limits, as for a screw path (the same reachability
  analysis and check between grid points, :mod:`chasles.motion.optimal_timing`);
- ``dsigma/dt <= 1``: the tool never moves faster than the program moves it, so every feed stays
  an upper bound on the tool's speed (and the program's own ramps and blends bound it where they
  are slower);

from rest to rest: the program's tool rests at its ends whatever ``dsigma/dt``, so the timing starts
and ends at the largest ``dsigma/dt`` (at most 1) the limits allow there; where no limit binds the
re-timed program is the program itself. The geometry is the program's, blends included: the new path's pose at ``t`` is
the program's at ``sigma(t)``. A stop stays a stop: where the program's tool halts (its twist is
zero) the re-timed tool's twist ``V(sigma) dsigma/dt`` is zero too.

The joint path solves ``J(q) q' = V(sigma)`` from ``q0`` (the program's twist; the least-norm rates
beyond six joints) by scipy's DOP853 between the program's breakpoints (segment ends, blend edges),
with ``q'' = J^+ (V' - Jdot q')`` (its least-norm form beyond six). Only the program's public methods
are used (``pose``, ``twist``, ``twist_rate``, ``duration``, and ``spans``, ``blends`` where present).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import api as fast
from ..errors import SingularConfigurationError
from .paths import _check_time, _Path

if TYPE_CHECKING:
    from .programs import SequencePath

__all__ = ["RetimedProgram"]

#: Grid points of a program's timing by default (the program's breakpoints are added).
_DEFAULT_GRID = 500


class RetimedProgram(_Path):
    """A program on the fastest timing its feeds and the arm's joint limits allow (see :mod:`.program_timing`).

    ``pose(t)`` is the program's pose at ``sigma(t)``, ``twist(t) = V(sigma) dsigma/dt`` and
    ``twist_rate(t) = V'(sigma) dsigma/dt^2 + V(sigma) d2sigma/dt2``, ``sigma`` the program's own time.
    :func:`chasles.paths.time_optimal` builds it.

    Parameters
    ----------
    source : SequencePath
        The program.
    knots, knot_times, knot_rates : numpy.ndarray, shape (N+1,)
        The grid of ``sigma`` (s), the time at each grid point (s) and ``dsigma/dt`` there.
    interval_accelerations : numpy.ndarray, shape (N,)
        ``d2sigma/dt2`` on each interval, 1/s.
    joint_knots : numpy.ndarray, shape (N+1, n)
        The planned joint path at the grid points, rad or m.
    peaks : dict
        The largest ratio to its limit of each limited quantity.
    binding : tuple of str
        The limit nearest to its bound on each interval.

    Attributes
    ----------
    source : SequencePath
        The program re-timed.
    timing : str
        ``"time-optimal"``.
    duration : float
        The re-timed program's length, s.
    knots : numpy.ndarray, shape (N+1,)
        The grid of ``sigma`` (the program's time, s), its breakpoints included.
    knot_times, knot_rates : numpy.ndarray, shape (N+1,)
        The time at each grid point (s) and ``dsigma/dt`` there (at most 1).
    interval_accelerations : numpy.ndarray, shape (N,)
        ``d2sigma/dt2`` on each interval, 1/s.
    joint_knots : numpy.ndarray, shape (N+1, n)
        The planned joint path at the grid points, rad or m.
    peaks : dict
        The largest ratio to its limit of each limited quantity over the instants checked.
    binding : tuple of str, length N
        On each interval, the limit nearest to its bound (e.g. ``"velocity 6"``).
    start_pose, end_pose, task, tool_axis, stops, kind, meta : see :class:`~chasles.paths.SequencePath`
        The program's own.
    """

    is_constant_twist = False
    timing = "time-optimal"

    def __init__(
        self,
        source: SequencePath,
        knots: np.ndarray,
        knot_times: np.ndarray,
        knot_rates: np.ndarray,
        interval_accelerations: np.ndarray,
        joint_knots: np.ndarray,
        peaks: dict[str, float],
        binding: tuple[str, ...],
    ) -> None:
        self.source = source
        self.knots, self.knot_times, self.knot_rates = knots, knot_times, knot_rates
        self.interval_accelerations, self.joint_knots = interval_accelerations, joint_knots
        self.peaks, self.binding = peaks, binding
        self.duration = float(knot_times[-1])
        self.start_pose, self.end_pose = source.pose(0.0), source.pose(source.duration)
        self.kind = getattr(source, "kind", "sequence")
        self.task = getattr(source, "task", "pose")
        self.tool_axis = getattr(source, "tool_axis", np.array([0.0, 0.0, 1.0]))
        self.stops = list(getattr(source, "stops", []))
        self.meta = dict(getattr(source, "meta", {}) or {})
        self.params = dict(getattr(source, "params", {}) or {}, timing="time-optimal", grid=len(knots))

    def __repr__(self):
        return f"RetimedProgram({self.source!r} in {self.duration:.4g} s)"

    def time_of(self, sigma: ArrayLike) -> np.ndarray:
        """The re-timed time at which the program's own time ``sigma`` is reached, s; the shape of ``sigma``.

        The inverse of ``progress(t)[0]`` (``sigma`` clipped to the program's span); where the timing
        rests (a stop), the first instant.

        Parameters
        ----------
        sigma : array_like
            The program's times, s.

        Returns
        -------
        numpy.ndarray
            Times on the re-timed program, s.
        """
        sig = np.clip(np.asarray(sigma, dtype=float), 0.0, float(self.knots[-1]))
        k = self.knots
        i = np.clip(np.searchsorted(k, sig, side="right") - 1, 0, len(k) - 2)
        d, v, u = sig - k[i], self.knot_rates[i], self.interval_accelerations[i]
        root = np.sqrt(np.maximum(v * v + 2.0 * u * d, 0.0))  # sigma = k_i + v tau + u tau^2 / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(d > 0.0, 2.0 * d / (v + root), 0.0)
        return np.minimum(self.knot_times[i] + tau, self.duration)

    @property
    def spans(self) -> np.ndarray:
        """The segments' re-timed time spans ``(t0, t1)``, shape (n, 2), s."""
        return self.time_of(self.source.spans)

    @property
    def segments(self) -> Sequence:
        """The program's segments (:class:`~chasles.paths.SegmentSpan`) with their re-timed ``t0, t1``, s (read-only)."""
        return _RetimedSegments(self)

    @property
    def blends(self) -> list[tuple[int, float, float]]:
        """``(join, t, half_width)`` of each blend, re-timed: the join's time and the larger half of its window, s."""
        out = []
        for j, tj, h in self.source.blends:
            a, m, b = self.time_of([tj - h, tj, tj + h])
            out.append((int(j), float(m), float(max(m - a, b - m))))
        return out

    def blend_deviations(self, samples: int = 65) -> list[dict]:
        """The blends' largest deviations from the programmed corners: the program's, with re-timed ``t``, ``half_width``.

        Parameters
        ----------
        samples : int
            How many points of each blend window the program samples (3 or more).

        Returns
        -------
        list of dict
            :meth:`~chasles.paths.SequencePath.blend_deviations` of the program (the same geometry, m and
            rad), its ``t`` and ``half_width`` replaced by those of :attr:`blends`, s.
        """
        out = self.source.blend_deviations(samples)
        for d, (_, tj, h) in zip(out, self.blends, strict=True):
            d.update(t=tj, half_width=h)
        return out

    def programmed_pose(self, t: float) -> np.ndarray:
        """The segments' own pose (no blend) at the re-timed ``t``: the program's ``programmed_pose(sigma(t))``.

        Parameters
        ----------
        t : float
            Re-timed time, s.

        Returns
        -------
        numpy.ndarray, shape (4, 4)
            Base frame, m.
        """
        return self.source.programmed_pose(self.progress(t)[0])

    def segment_index(self, t: float) -> int:
        """Which segment holds the re-timed instant ``t``: the program's at ``sigma(t)`` (0 before, the last after).

        Parameters
        ----------
        t : float
            An instant of the re-timed program, s.

        Returns
        -------
        int
            The segment's index.
        """
        return int(self.source.segment_index(self.progress(t)[0]))

    def progress(self, t: float) -> tuple[float, float, float]:
        """``(sigma, dsigma/dt, d2sigma/dt2)`` at time ``t``: the program's time and its rates.

        Parameters
        ----------
        t : float
            Time, s (finite; before 0 and from ``duration`` on the program rests at its ends).

        Returns
        -------
        sigma : float
            The program's time, s.
        dsigma : float
            ``dsigma/dt`` (1 at the program's own pace).
        ddsigma : float
            ``d2sigma/dt2``, 1/s.
        """
        return _tabulated_progress(self, t)

    def axis_distances(self, times: ArrayLike, points: ArrayLike) -> np.ndarray:
        """Distance of each point from the axis of the program's segment active at its time, m; shape (m,).

        Parameters
        ----------
        times : array_like, shape (m,)
            Times on the re-timed program, s.
        points : array_like, shape (m, 3)
            Tool positions, m, base frame.

        Returns
        -------
        numpy.ndarray, shape (m,)
            m (the program's ``axis_distances`` at the program times ``sigma(t)``).
        """
        sigma = [self.progress(t)[0] for t in np.atleast_1d(np.asarray(times, dtype=float))]
        return self.source.axis_distances(sigma, points)

    def pose(self, t: float) -> np.ndarray:
        return self.source.pose(self.progress(t)[0])

    def poses(self, times: ArrayLike) -> np.ndarray:
        sigma = [self.progress(t)[0] for t in np.atleast_1d(np.asarray(times, dtype=float))]
        return self.source.poses(np.asarray(sigma))

    def twist(self, t: float) -> np.ndarray:
        s, ds, _ = self.progress(t)
        return self.source.twist(s) * ds

    def twist_rate(self, t: float) -> np.ndarray:
        s, ds, dds = self.progress(t)
        return self.source.twist_rate(s) * ds * ds + self.source.twist(s) * dds


class _RetimedSegments(Sequence):
    """The segments of a :class:`RetimedProgram`: the program's, made on access with their re-timed ``t0, t1``."""

    def __init__(self, path):
        self._path = path
        self._spans = path.spans

    def __len__(self):
        return len(self._spans)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return tuple(self[i] for i in range(*k.indices(len(self))))
        seg = self._path.source.segments[k]
        t0, t1 = self._spans[seg.index]
        return dataclasses.replace(seg, t0=float(t0), t1=float(t1))


def _tabulated_progress(path, t):
    """``(sigma, dsigma/dt, d2sigma/dt2)`` at ``t`` of a timing tabulated on a grid (constant ``d2sigma/dt2`` between).

    ``path`` has ``knots``, ``knot_times``, ``knot_rates``, ``interval_accelerations`` and ``duration``;
    before ``t = 0`` it rests at ``sigma = 0``, from ``duration`` on at its last knot.
    """
    t = _check_time(t)
    if t < 0.0:
        return 0.0, 0.0, 0.0
    if t >= path.duration:
        return float(path.knots[-1]), 0.0, 0.0
    knots = path.knots
    i = min(int(np.searchsorted(path.knot_times, t, side="right")) - 1, len(knots) - 2)
    tau = t - path.knot_times[i]
    u = float(path.interval_accelerations[i])
    v = float(path.knot_rates[i])
    return min(float(knots[i] + v * tau + 0.5 * u * tau * tau), float(knots[i + 1])), v + u * tau, u


def _is_program(path) -> bool:
    """Whether ``path`` is a timed program :func:`time_optimal_program` can re-time (not a screw path)."""
    return all(callable(getattr(path, k, None)) for k in ("pose", "twist", "twist_rate")) and np.isfinite(
        getattr(path, "duration", np.inf)
    )


def _breakpoints(path) -> np.ndarray:
    """The program's times where its twist rate may jump: segment ends and blend edges, s."""
    out = [0.0, float(path.duration)]
    spans = getattr(path, "spans", None)
    if spans is not None:
        out += list(np.ravel(np.asarray(spans, float)))
    for blend in getattr(path, "blends", None) or []:
        _, tj, h = blend
        out += [tj - h, tj + h]
    b = np.unique(np.clip(np.asarray(out, float), 0.0, float(path.duration)))
    return b[np.concatenate([[True], np.diff(b) > 1e-9 * max(path.duration, 1.0)])]


def _program_grid(path, grid) -> np.ndarray:
    """``grid`` (a count, default 500) points over the program's time, its breakpoints merged in."""
    D = float(path.duration)
    count = _DEFAULT_GRID if grid is None else int(grid)
    s = np.union1d(np.linspace(0.0, D, count), _breakpoints(path))
    keep = np.concatenate([[True], np.diff(s) > 1e-9 * max(D, 1.0)])
    s = s[keep]
    s[-1] = D
    return s


class _ProgramJointPath:
    """``q(sigma)`` of ``J(q) q' = V(sigma)`` from ``q0``, ``V`` the program's twist at its own time ``sigma``."""

    def __init__(self, robot, path, q0, breaks):
        from scipy.integrate import solve_ivp

        self.robot, self.path = robot, path
        self._pieces = []
        q = np.asarray(q0, float)
        for a, b in itertools.pairwise(breaks):
            sol = solve_ivp(
                lambda s, y: self._rates(y, path.twist(s)), (a, b), q, method="DOP853", rtol=1e-9, atol=1e-10,
                dense_output=True,
            )  # fmt: skip
            if sol.status != 0:
                raise SingularConfigurationError(
                    f"the program's joint path stops at its time {sol.t[-1]:.6g} s of {path.duration:.6g} s "
                    f"(q = {np.round(sol.y[:, -1], 6).tolist()}): the Jacobian becomes singular",
                    sigma_min=float(np.linalg.svd(robot.jacobian(sol.y[:, -1]), compute_uv=False)[-1]),
                    q=sol.y[:, -1],
                )
            self._pieces.append(sol.sol)
            q = sol.y[:, -1]
        self._ends = np.asarray(breaks[1:-1], float)

    def _rates(self, q, V):
        out = fast.geodesic_rates(self.robot, q, np.ascontiguousarray(V, float))
        if out is None:
            raise SingularConfigurationError(
                f"the program's joint path meets a singular Jacobian (q = {np.round(q, 6).tolist()})", 0.0
            )
        return out

    def at(self, s):
        """``q, q', q''`` (m, n) at the program times ``s`` (m,): ``q' = J^+ V``, ``q'' = d/dsigma`` of it."""
        s = np.asarray(s, float)
        piece = np.searchsorted(self._ends, s, side="right")
        q = np.empty((len(s), self.robot.n))
        for k in np.unique(piece):
            q[piece == k] = self._pieces[k](s[piece == k]).T
        V = np.array([self.path.twist(x) for x in s])
        dV = np.array([self.path.twist_rate(x) for x in s])
        J = self.robot.jacobian(q)
        Jt = np.swapaxes(J, -1, -2)
        W = J @ Jt
        y = np.linalg.solve(W, V[..., None])
        qp = (Jt @ y)[..., 0]
        # dJ/dsigma column i: [V_<i, s_i], V_<i the twist of the joints before i at rates q'.
        cols = np.swapaxes(J * qp[..., None, :], -1, -2)
        before = np.cumsum(cols, axis=-2) - cols
        dJ = np.swapaxes(se3._bracket(before, Jt), -1, -2)
        dJt = np.swapaxes(dJ, -1, -2)
        # W y = V: dy = W^-1 (V' - dJ q' - J dJ^T y); q'' = dJ^T y + J^T dy
        dy = np.linalg.solve(W, dV[..., None] - dJ @ qp[..., None] - J @ (dJt @ y))
        qpp = (dJt @ y + Jt @ dy)[..., 0]
        return q, qp, qpp
