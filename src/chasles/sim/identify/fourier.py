"""An optimised excitation: a finite Fourier series in every joint (Swevers et al., IEEE T-RA 1997).

``q_j(t) = q0_j + sum_k a_jk sin(k w t) + b_jk (cos(k w t) - 1)``, ``w = 2 pi / period``: periodic,
at ``q0`` at every whole period, and at rest there when ``sum_k k a_jk = 0`` and
``sum_k k^2 b_jk = 0`` (zero velocity and acceleration). Those two linear conditions are kept by
optimising in their null space; the coefficients minimise the condition number of the payload
regressor (:func:`chasles.dynamics.payload_regressor`) stacked over one period, under the position,
velocity, acceleration and torque limits, by SLSQP (``scipy.optimize.minimize``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ... import se3
from ...algorithms import dynamics
from ...errors import ArgumentError, ArgumentTypeError
from ...model.robot import SerialRobot

__all__ = ["Excitation", "excitation"]

#: Grid points per harmonic over one period where the optimiser evaluates the limits and the regressor.
_GRID_PER_HARMONIC = 16
#: Points per period of the final check of the limits (the optimiser's grid is coarse).
_CHECK_POINTS = 2000


@dataclass(frozen=True)
class Excitation:
    """A periodic joint trajectory that starts and ends at rest at ``q0``.

    Attributes
    ----------
    q0 : numpy.ndarray, shape (n,)
        Rest configuration, rad (m).
    period : float
        s.
    periods : int
        Whole periods in :attr:`duration`.
    sine, cosine : numpy.ndarray, shape (n, harmonics)
        ``a_jk`` and ``b_jk``, rad (m).
    condition_number : float
        Of the payload regressor (10 columns) stacked over one period on the
        optimiser's grid.
    limits : dict
        The bounds it was designed inside (``lower``, ``upper`` rad;
        ``velocity`` rad/s, ``acceleration`` rad/s^2, ``torque`` N m, after
        the margins), each shape (n,).
    peaks : dict
        The largest ``|qd|``, ``|qdd|``, ``|tau|`` (model torque, no payload)
        and the range of ``q`` reached, checked on a fine grid.
    """

    q0: np.ndarray
    period: float
    periods: int
    sine: np.ndarray
    cosine: np.ndarray
    condition_number: float
    limits: dict
    peaks: dict

    @property
    def duration(self) -> float:
        """``periods * period``, s."""
        return self.periods * self.period

    @property
    def harmonics(self) -> int:
        """Number of harmonics per joint."""
        return self.sine.shape[1]

    def state(self, t: float | ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint positions, velocities and accelerations at ``t``.

        Parameters
        ----------
        t : float or array_like, shape (m,)
            s; before 0 and after :attr:`duration` the arm is at rest at ``q0``.

        Returns
        -------
        q, qd, qdd : numpy.ndarray, shape (n,) or (m, n)
            rad, rad/s, rad/s^2 (m, m/s, m/s^2 for prismatic joints).
        """
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ArgumentError(f"t must be finite seconds, got {t.tolist()!r}")
        if t.ndim == 0:  # one instant (a control law's, every cycle): the sums as products, no masks
            return self._state_at(float(t))
        inside = (t >= 0.0) & (t <= self.duration)
        q, qd, qdd = _series(self.q0, self.sine, self.cosine, 2 * np.pi / self.period, np.where(inside, t, 0.0))
        rest = ~inside[..., None]
        return np.where(rest, self.q0, q), np.where(rest, 0.0, qd), np.where(rest, 0.0, qdd)

    def _state_at(self, t: float):
        """:meth:`state` at one instant ``t`` (s), shapes (n,)."""
        n = self.q0.shape[0]
        if not 0.0 <= t <= self.duration:
            return self.q0.copy(), np.zeros(n), np.zeros(n)
        k = np.arange(1, self.sine.shape[1] + 1) * (2 * np.pi / self.period)
        s, c = np.sin(k * t), np.cos(k * t)
        a, b = self.sine, self.cosine
        return a @ s + b @ (c - 1.0) + self.q0, (a * k) @ c - (b * k) @ s, -((a * k**2) @ s + (b * k**2) @ c)

    def times(self, rate: float = 1000.0) -> np.ndarray:
        """Sample instants over :attr:`duration` at ``rate`` Hz, shape (m,), s.

        Parameters
        ----------
        rate : float
            Hz, positive.

        Returns
        -------
        numpy.ndarray, shape (m,)
            ``0, 1/rate, ..., duration``, s.
        """
        rate = se3.as_real(rate, "rate")
        if not (np.isfinite(rate) and rate > 0):
            raise ArgumentError(f"rate must be a positive number of Hz, got {rate!r}")
        return np.linspace(0.0, self.duration, round(self.duration * rate) + 1)


def _series(q0, a, b, w, t):
    """``q, qd, qdd`` of the series at times ``t`` (any shape): shapes ``t.shape + (n,)``."""
    k = np.arange(1, a.shape[1] + 1) * w
    phase = np.asarray(t)[..., None, None] * k  # (..., 1, H)
    s, c = np.sin(phase), np.cos(phase)
    q = q0 + np.sum(a * s + b * (c - 1.0), axis=-1)
    qd = np.sum(k * (a * c - b * s), axis=-1)
    qdd = np.sum(-(k**2) * (a * s + b * c), axis=-1)
    return q, qd, qdd


def _null_space(weights: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the vectors orthogonal to ``weights``, shape (H, H - 1)."""
    _, _, vt = np.linalg.svd(weights[None, :])
    return vt[1:].T


def _bound(value, name: str, n: int, robot_value, positive: bool = True) -> np.ndarray:
    v = robot_value if value is None else se3.as_real_array(value, name)
    v = np.broadcast_to(np.asarray(v, dtype=float), (n,)).copy() if np.ndim(v) == 0 else np.asarray(v, float)
    if v.shape != (n,) or not np.all(np.isfinite(v)) or (positive and np.any(v <= 0)):
        raise ArgumentError(
            f"{name} must be {'positive ' if positive else ''}finite, a number or one per joint ({n}), "
            f"got {np.asarray(v).tolist()!r}; give it in limits= where the robot has none"
        )
    return v


def _limits(robot: SerialRobot, q0, limits, margin: float, position_margin: float, amplitude: float) -> dict:
    """The bounds the excitation must stay inside, margins applied."""
    if isinstance(limits, str):
        if limits != "robot":
            raise ArgumentError(f'limits must be "robot" or a mapping of bounds, got {limits!r}')
        limits = {}
    if not isinstance(limits, dict):
        raise ArgumentTypeError(f'limits must be "robot" or a dict, got {type(limits).__name__}')
    unknown = set(limits) - {"lower", "upper", "velocity", "acceleration", "torque"}
    if unknown:
        raise ArgumentError(f"unknown limits {sorted(unknown)}; expected lower, upper, velocity, acceleration, torque")
    n = robot.n
    lower = _bound(limits.get("lower"), "lower", n, robot.lower, positive=False)
    upper = _bound(limits.get("upper"), "upper", n, robot.upper, positive=False)
    lo = np.maximum(lower + position_margin, q0 - amplitude)
    hi = np.minimum(upper - position_margin, q0 + amplitude)
    if np.any(q0 < lo) or np.any(q0 > hi):
        raise ArgumentError(
            f"q0 = {q0.tolist()} must lie at least position_margin = {position_margin} rad inside the "
            f"joint limits [{lower.tolist()}, {upper.tolist()}]"
        )
    keep = 1.0 - margin
    return {
        "lower": lo,
        "upper": hi,
        "velocity": keep * _bound(limits.get("velocity"), "velocity limits", n, robot.velocity_limits),
        "acceleration": keep * _bound(limits.get("acceleration"), "acceleration limits", n, np.inf),
        "torque": keep * _bound(limits.get("torque"), "torque limits", n, robot.effort_limits),
    }


class _Problem:
    """The optimisation: free coefficients ``z`` -> series, the objective and the constraint margins."""

    def __init__(self, robot, q0, period, harmonics, limits, gravity):
        self.robot, self.q0, self.limits, self.gravity = robot, q0, limits, gravity
        self.n, self.H = robot.n, harmonics
        k = np.arange(1, harmonics + 1, dtype=float)
        self.Na, self.Nb = _null_space(k), _null_space(k**2)
        self.w = 2 * np.pi / period
        self.t = np.arange(_GRID_PER_HARMONIC * harmonics) * period / (_GRID_PER_HARMONIC * harmonics)
        self.size = 2 * self.n * (harmonics - 1)

    def coefficients(self, z):
        za, zb = z.reshape(2, self.n, self.H - 1)
        return za @ self.Na.T, zb @ self.Nb.T

    def states(self, z, t=None):
        a, b = self.coefficients(z)
        return _series(self.q0, a, b, self.w, self.t if t is None else t)

    def condition(self, z) -> float:
        q, qd, qdd = self.states(z)
        Y = dynamics.payload_regressor(self.robot, q, qd, qdd, self.gravity).reshape(-1, 10)
        s = np.linalg.svd(Y, compute_uv=False)
        return float(s[0] / s[-1]) if s[-1] > 0 else np.inf

    def objective(self, z) -> float:
        return float(np.log(min(self.condition(z), 1e12)))

    def margins(self, z, t=None) -> np.ndarray:
        """Relative slack of every bound, shape (5 n,): all >= 0 means inside."""
        q, qd, qdd = self.states(z, t)
        tau = dynamics.inverse_dynamics(self.robot, q, qd, qdd, gravity=self.gravity)
        L = self.limits
        span = np.maximum(L["upper"] - L["lower"], 1e-9)
        return np.concatenate(
            [
                (L["upper"] - q.max(0)) / span,
                (q.min(0) - L["lower"]) / span,
                1.0 - np.abs(qd).max(0) / L["velocity"],
                1.0 - np.abs(qdd).max(0) / L["acceleration"],
                1.0 - np.abs(tau).max(0) / L["torque"],
            ]
        )

    def peaks(self, z, t) -> dict:
        q, qd, qdd = self.states(z, t)
        tau = dynamics.inverse_dynamics(self.robot, q, qd, qdd, gravity=self.gravity)
        return {
            "q_min": q.min(0),
            "q_max": q.max(0),
            "velocity": np.abs(qd).max(0),
            "acceleration": np.abs(qdd).max(0),
            "torque": np.abs(tau).max(0),
        }


def _feasible_start(problem: _Problem, rng) -> np.ndarray:
    """Random coefficients, shrunk until every bound holds with room to spare."""
    z = rng.standard_normal(problem.size) * 0.1
    for _ in range(200):
        if np.all(problem.margins(z) > 0.3):
            return z
        z = 0.8 * z
    raise ArgumentError("no excitation fits inside the limits at q0: move q0 away from the limits or widen them")


def _scale_to_limits(problem: _Problem, z, t) -> np.ndarray:
    """The largest multiple of ``z`` inside the limits on the fine grid ``t`` (bisection on the factor).

    The condition number hardly depends on the motion's size, the noise's share of the torque does:
    the optimised shape is enlarged until its first bound is reached.
    """
    inside = lambda s: bool(np.all(problem.margins(s * z, t) >= 0))  # noqa: E731
    lo, hi = 0.0, 1.0
    while inside(hi) and hi < 1e3:
        lo, hi = hi, 2.0 * hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if inside(mid) else (lo, mid)
    if lo == 0.0:
        raise ArgumentError("the optimised excitation cannot be brought inside the limits")  # pragma: no cover
    return lo * z


def _check_options(robot, q0, duration, harmonics, periods, margin, position_margin, amplitude, iterations):
    if not isinstance(robot, SerialRobot):
        raise ArgumentTypeError(f"robot must be a SerialRobot, got {type(robot).__name__}")
    if not robot.has_dynamics:
        raise ArgumentError(f"{robot.name!r} has no link inertias: the excitation needs its dynamics")
    q0 = robot.check_configuration(q0, "q0")
    if q0.shape != (robot.n,):
        raise ArgumentError(f"q0 must have shape ({robot.n},), got {q0.shape}")
    duration = se3.as_real(duration, "duration")
    if not (np.isfinite(duration) and duration > 0):
        raise ArgumentError(f"duration must be a positive number of seconds, got {duration!r}")
    for value, name in ((harmonics, "harmonics"), (periods, "periods")):
        if (
            isinstance(value, bool)
            or not isinstance(value, int | np.integer)
            or value < (2 if name == "harmonics" else 1)
        ):
            raise ArgumentError(f"{name} must be an integer >= {2 if name == 'harmonics' else 1}, got {value!r}")
    if not (0 <= margin < 1):
        raise ArgumentError(f"margin must be a fraction in [0, 1) of each limit, got {margin!r}")
    if not (np.isfinite(position_margin) and position_margin >= 0):
        raise ArgumentError(f"position_margin must be >= 0 rad, got {position_margin!r}")
    if not (np.isfinite(amplitude) and amplitude > 0):
        raise ArgumentError(f"amplitude must be a positive angle in rad, got {amplitude!r}")
    if isinstance(iterations, bool) or not isinstance(iterations, int | np.integer) or iterations < 0:
        raise ArgumentError(f"iterations must be an integer >= 0, got {iterations!r}")
    return q0, float(duration)


def excitation(
    robot: SerialRobot,
    q0: ArrayLike,
    *,
    duration: float,
    harmonics: int = 5,
    periods: int = 1,
    limits: str | dict[str, Any] = "robot",
    margin: float = 0.2,
    position_margin: float = 0.1,
    amplitude: float = 1.0,
    gravity: ArrayLike = dynamics.GRAVITY,
    iterations: int = 60,
    rng: int | np.random.Generator = 0,
) -> Excitation:
    """The finite Fourier series excitation that minimises the payload regressor's condition number.

    Parameters
    ----------
    robot : SerialRobot
        The model (with inertias) whose torques are kept inside the limits.
    q0 : array_like, shape (n,)
        Where the motion starts and ends, at rest, rad (m).
    duration : float
        s; ``periods`` whole periods.
    harmonics : int
        Harmonics per joint, >= 2 (two coefficients per joint go to the
        conditions of rest at ``q0``). The highest frequency is
        ``harmonics * periods / duration`` Hz.
    periods : int
        Repetitions of the period in ``duration`` (averaging the noise).
    limits : "robot" or dict
        ``"robot"``: the robot's ``lower``, ``upper``, ``velocity_limits`` and
        ``effort_limits``. A dict may override any of ``lower``, ``upper``,
        ``velocity``, ``acceleration``, ``torque`` (a number or one per joint);
        ``acceleration`` is needed to bound it (the models carry none), and
        an infinite velocity or torque limit must be given here.
    margin : float
        Fraction of every velocity, acceleration and torque limit kept free
        (0.2: 80 % of each is used).
    position_margin : float
        rad (m) kept inside each joint's position limits.
    amplitude : float
        Largest excursion of a joint from ``q0``, rad (m).
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    iterations : int
        SLSQP iterations, >= 0 (0: the random start, enlarged to the limits).
    rng : int or numpy.random.Generator
        The random start of the optimiser.

    Returns
    -------
    Excitation
        Its ``condition_number`` is the optimised one; its ``peaks`` are
        checked inside ``limits`` on a grid of 2000 points per period.

    Raises
    ------
    chasles.errors.ArgumentError
        On a bad option, a ``q0`` outside the limits (with their margin), or
        a limit that is infinite and not given in ``limits``.
    """
    q0, duration = _check_options(
        robot, q0, duration, harmonics, periods, margin, position_margin, amplitude, iterations
    )
    gravity = dynamics._check_gravity(gravity)
    bounds = _limits(robot, q0, limits, float(margin), float(position_margin), float(amplitude))
    return _design(_Problem(robot, q0, duration / periods, int(harmonics), bounds, gravity), periods, iterations, rng)


def _design(problem: _Problem, periods: int, iterations: int, rng) -> Excitation:
    """SLSQP from a random feasible start, then the motion enlarged to the limits on a fine grid."""
    from scipy.optimize import minimize

    z0 = _feasible_start(problem, np.random.default_rng(rng))
    z = z0
    if iterations > 0:
        found = minimize(
            problem.objective,
            z0,
            method="SLSQP",
            constraints=[{"type": "ineq", "fun": problem.margins}],
            options={"maxiter": int(iterations), "ftol": 1e-6},
        )
        z = found.x if np.all(np.isfinite(found.x)) else z0  # slightly outside is scaled back in below
    period = 2 * np.pi / problem.w
    fine = np.linspace(0.0, period, _CHECK_POINTS, endpoint=False)
    z = _scale_to_limits(problem, z, fine)
    a, b = problem.coefficients(z)
    return Excitation(
        q0=problem.q0,
        period=period,
        periods=int(periods),
        sine=a,
        cosine=b,
        condition_number=problem.condition(z),
        limits=problem.limits,
        peaks=problem.peaks(z, fine),
    )
