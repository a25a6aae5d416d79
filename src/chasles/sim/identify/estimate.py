"""The payload of a run: weighted least squares of the 10 tool-frame parameters, physically consistent.

``tau - ID_model(q, qd, qdd) [- friction_model(qd)] = Y_p(q, qd, qdd) theta [+ F(qd) phi]``, with
``Y_p`` :func:`chasles.dynamics.payload_regressor`. The accelerations come from a non-causal filter:
``q``, ``qd`` and ``tau`` all pass through the same zero-phase Butterworth low-pass (order 4,
``scipy.signal.filtfilt``, cut-off ``bandwidth`` Hz), ``qdd`` is the central difference of the
filtered ``qd``, and the rows are then taken every ``1 / (2 bandwidth)`` s so that the filtered noise
is nearly uncorrelated from row to row. Each joint's rows are weighted by the inverse of that joint's
residual standard deviation (two passes). The standard deviations of the estimate come from a
cluster-robust covariance over blocks of ``block`` s (the residuals are correlated in time), carried
to mass, centre of mass and inertia by their first-order (delta-method) Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ... import caps, se3
from ..._docstrings import fill
from ...algorithms import dynamics
from ...errors import ArgumentError, ArgumentTypeError
from ...model.robot import SerialRobot
from .consistent import consistent_least_squares, pseudo_inertia

if TYPE_CHECKING:
    from chasles.sim.closed_loop import SimulationResult

__all__ = ["FRICTION_OPTIONS", "METHODS", "PayloadEstimate", "payload", "payload_from_parameters", "torque_fit"]

#: ``friction=``: ``"model"`` subtracts the model's friction, ``"identify"`` fits viscous and Coulomb per joint.
FRICTION_OPTIONS = ("model", "identify", "none")
#: ``method=``: ``"consistent"`` keeps the pseudo-inertia PSD; ``"least_squares"`` is unconstrained.
METHODS = ("consistent", "least_squares")


@fill
@dataclass(frozen=True)
class PayloadEstimate:
    """A payload fixed to the tool, with the uncertainty of its estimate.

    %(attrs_payload)s
    mass_std, com_std, inertia_std : float, numpy.ndarray (3,), numpy.ndarray (3, 3)
        Standard deviations, same units.
    inertia_identified : bool
        Whether the motion excited the inertia (``inertia`` means something
        only then): the scaled condition number is at most ``max_condition``
        and the inertia's relative standard deviation (Frobenius norms) at
        most ``inertia_tolerance``.
    condition_number : float
        Of the weighted regressor with its columns scaled to unit norm
        (independent of units), payload columns (and friction ones if fitted).
    residual_rms : numpy.ndarray, shape (n,)
        RMS of each joint's residual torque after the fit, N m.
    parameters : numpy.ndarray, shape (10,)
        ``(m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` about the tool origin.
    covariance : numpy.ndarray, shape (10, 10)
        Of :attr:`parameters`.
    pseudo_inertia_eigenvalues : numpy.ndarray, shape (4,)
        All >= 0 for ``method="consistent"``.
    friction : dict or None
        With ``friction="identify"``: ``viscous``, ``coulomb`` (shape (n,),
        N m s/rad, N m) and their ``viscous_std``, ``coulomb_std``.
    details : dict
        ``method``, ``friction``, ``bandwidth`` Hz, ``still`` rad/s,
        ``rows``, ``constraint_active``, ``robot``, ``frame``.
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray
    mass_std: float
    com_std: np.ndarray
    inertia_std: np.ndarray
    inertia_identified: bool
    condition_number: float
    residual_rms: np.ndarray
    parameters: np.ndarray
    covariance: np.ndarray
    pseudo_inertia_eigenvalues: np.ndarray
    friction: dict | None = None
    details: dict = field(default_factory=dict)

    def franka_set_load(self) -> dict:
        """The three arguments of libfranka's ``Robot::setLoad``.

        Returns
        -------
        dict
            ``mass`` kg, ``F_x_Cload`` (the centre of mass in the flange
            frame, m, 3 numbers) and ``load_inertia`` (about the centre of
            mass, column-major, 9 numbers, kg m^2; zeros where the inertia was
            not identified). The tool frame of the model must be the flange,
            as in :func:`chasles.models.fr3`.
        """
        inertia = self.inertia if self.inertia_identified else np.zeros((3, 3))
        return {
            "mass": float(self.mass),
            "F_x_Cload": [float(x) for x in self.com],
            "load_inertia": [float(x) for x in inertia.flatten(order="F")],
        }


def payload_from_parameters(theta: ArrayLike) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it of 10 tool-frame parameters.

    Parameters
    ----------
    theta : array_like, shape (10,)
        ``(m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` about the frame origin.

    Returns
    -------
    mass : float
        kg (the centre of mass is ``h / m``, so a non-positive mass gives
        a non-finite one).
    com : numpy.ndarray, shape (3,)
        m.
    inertia : numpy.ndarray, shape (3, 3)
        About the centre of mass, kg m^2.
    """
    p = se3.check_finite(theta, "theta", shape=(10,), bound=caps.ARRAY_MAX_MAGNITUDE)
    m, h = float(p[0]), p[1:4]
    J = pseudo_inertia(p)
    origin = np.trace(J[:3, :3]) * np.eye(3) - J[:3, :3]
    with np.errstate(all="ignore"):
        com = h / m
        inertia = origin - (h @ h * np.eye(3) - np.outer(h, h)) / m
    return m, com, inertia


def _friction_shape(robot, qd):
    """``sign(qd)``, or ``tanh(qd / coulomb_velocity)`` where the robot regularises it; shape of ``qd``."""
    v = robot.coulomb_velocity
    return np.where(v > 0, np.tanh(qd / np.where(v > 0, v, 1.0)), np.sign(qd))


def _samples(result, bandwidth):
    """The finite, evenly spaced ``t, q, qd, tau`` of a run and its sampling rate (Hz)."""
    t = np.asarray(result.t, dtype=float)
    q, qd, tau = (np.asarray(getattr(result, k), dtype=float) for k in ("q", "qd", "tau"))
    good = np.all(np.isfinite(tau), axis=1) & np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(qd), axis=1)
    t, q, qd, tau = t[good], q[good], qd[good], tau[good]
    if len(t) < 50:
        raise ArgumentError(f"the run has {len(t)} finite samples; the payload needs at least 50")
    dt = np.diff(t)
    if not np.allclose(dt, dt[0], rtol=1e-6, atol=1e-9):
        raise ArgumentError("the run's samples must be evenly spaced in time (a zero-order-hold run)")
    rate = 1.0 / dt[0]
    if not (0 < bandwidth < 0.5 * rate):
        raise ArgumentError(
            f"bandwidth must be positive and below half the sampling rate {rate:g} Hz, got {bandwidth!r}"
        )
    if getattr(result, "control_period", None) is not None:
        # A zero-order hold applies tau[k] over [t_k, t_k+1): centred on t_k, the torque acting there is
        # the mean of the two holds around it (without this the torque lags the motion by half a step).
        tau = np.concatenate([tau[:1], 0.5 * (tau[1:] + tau[:-1])])
    return t, q, qd, tau, rate


def _moving_min(x, half):
    """The minimum of ``x`` (m, n) over ``[k - half, k + half]`` at every row ``k``."""
    from scipy.ndimage import minimum_filter1d

    return minimum_filter1d(x, size=2 * half + 1, axis=0, mode="nearest")


def _filtered(robot, result, bandwidth, friction):
    """The rows' data low-passed without phase, one every ``1 / (2 bandwidth)`` s.

    Returns ``q, qd, qdd, rest, F, slowest, t``: ``slowest`` is each joint's smallest raw speed within
    one filter length (``1 / bandwidth`` s) of the row; ``rest`` is the torque less the model's friction
    (``friction="model"``), ``F`` the friction columns (``"identify"``, else None), both computed on the
    raw velocities and then filtered like the torque (a friction jump is smeared by the filter in
    both alike).
    """
    from scipy.signal import butter, filtfilt

    t, q, qd, tau, rate = _samples(result, bandwidth)
    if friction == "model":
        tau = tau - dynamics.friction_torque(robot, qd)
    b, a = butter(4, bandwidth / (0.5 * rate))
    F = None
    if friction == "identify":
        F = filtfilt(b, a, np.concatenate([qd, _friction_shape(robot, qd)], axis=1), axis=0)
    slowest = _moving_min(np.abs(qd), int(rate / bandwidth))
    q, qd, tau = (filtfilt(b, a, x, axis=0) for x in (q, qd, tau))
    qdd = np.gradient(qd, 1.0 / rate, axis=0)
    step = max(1, int(rate / (2 * bandwidth)))
    edge = int(rate / bandwidth)  # the filter's start and end transients
    keep = slice(edge, len(t) - edge, step)
    return q[keep], qd[keep], qdd[keep], tau[keep], None if F is None else F[keep], slowest[keep], t[keep]


def _rows(robot, data, gravity, still):
    """The regressor ``A`` (rows, p), the torque left to explain ``b`` (rows,), each row's joint and time."""
    q, qd, qdd, tau, F, slowest, t = data
    n = robot.n
    Yp = dynamics.payload_regressor(robot, q, qd, qdd, gravity)  # (k, n, 10)
    rest = tau - dynamics.inverse_dynamics(robot, q, qd, qdd, gravity=gravity, friction=False)
    columns = [Yp]
    if F is not None:
        eye = np.eye(n)
        columns += [F[:, :n, None] * eye, F[:, n:, None] * eye]
    A = np.concatenate(columns, axis=-1)
    # A joint near rest has an unknown friction (stuck, or a soft constraint), and the filter smears it
    # over its length: rows that slow a joint below `still` within that length are left out.
    moving = slowest >= still
    joint = np.broadcast_to(np.arange(n), qd.shape)
    time = np.broadcast_to(t[:, None], qd.shape)
    return A[moving], rest[moving], joint[moving], time[moving]


def _weighted_fit(A, b, joint, n):
    """Two-pass weighted least squares: weights, solution, scaled design, residual per joint."""
    x = np.linalg.lstsq(A, b, rcond=None)[0]
    r = b - A @ x
    sigma = np.array([np.sqrt(np.mean(r[joint == j] ** 2)) if np.any(joint == j) else 1.0 for j in range(n)])
    sigma = np.maximum(sigma, 1e-6 * max(sigma.max(), 1e-12))
    w = 1.0 / sigma[joint]
    Aw, bw = A * w[:, None], b * w
    x = np.linalg.lstsq(Aw, bw, rcond=None)[0]
    return Aw, bw, x


def _block_covariance(Aw, r, time, block):
    """The covariance of the least squares with residuals correlated within ``block`` s.

    The cluster-robust (sandwich) estimate ``B^-1 (sum_g s_g s_g') B^-1 G / (G - 1)``, ``B = A' A``,
    ``s_g = A_g' r_g`` over the blocks ``g`` of consecutive rows: the residual of a fit is not white
    (a model's error is smooth in time, the filter correlates the noise), and the plain
    ``sigma^2 B^-1`` would understate the spread.
    """
    group = np.floor((time - time.min()) / block).astype(int)
    G = int(group.max()) + 1
    scores = np.zeros((G, Aw.shape[1]))
    np.add.at(scores, group, Aw * r[:, None])
    Binv = np.linalg.pinv(Aw.T @ Aw)
    return Binv @ (scores.T @ scores) @ Binv * (G / max(G - 1, 1))


def _delta_std(theta, cov):
    """Standard deviations of mass, com and inertia by a central-difference Jacobian."""

    def flat(p):
        m, c, inertia = payload_from_parameters(p)
        return np.concatenate([[m], c, inertia.ravel()])

    base = flat(theta)
    G = np.empty((13, 10))
    for i in range(10):
        h = 1e-6 * max(1e-3, abs(theta[i]))
        e = np.zeros(10)
        e[i] = h
        G[:, i] = (flat(theta + e) - flat(theta - e)) / (2 * h)
    std = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", G, cov, G), 0.0))
    return base, std


def _check(robot, result, friction, method, positive, still):
    if not isinstance(robot, SerialRobot):
        raise ArgumentTypeError(f"robot must be a SerialRobot, got {type(robot).__name__}")
    if not robot.has_dynamics:
        raise ArgumentError(f"{robot.name!r} has no link inertias: the payload is what the model does not explain")
    for name in ("t", "q", "qd", "tau"):
        if not hasattr(result, name):
            raise ArgumentTypeError(f"result must have t, q, qd and tau (a SimulationResult), it has no {name!r}")
    if np.asarray(result.q).ndim != 2 or np.asarray(result.q).shape[1] != robot.n:
        raise ArgumentError(f"result.q must have shape (m, {robot.n}), got {np.asarray(result.q).shape}")
    if friction not in FRICTION_OPTIONS:
        raise ArgumentError(f"friction must be one of {FRICTION_OPTIONS}, got {friction!r}")
    if method not in METHODS:
        raise ArgumentError(f"method must be one of {METHODS}, got {method!r}")
    for value, name in zip(positive, ("bandwidth", "max_condition", "inertia_tolerance", "block"), strict=True):
        if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
            raise ArgumentError(f"{name} must be a positive number, got {value!r}")
    if still is not None and not (isinstance(still, int | float) and np.isfinite(still) and still >= 0):
        raise ArgumentError(f"still must be a speed >= 0 in rad/s, got {still!r}")


def payload(
    robot: SerialRobot,
    result: SimulationResult,
    *,
    friction: str = "model",
    method: str = "consistent",
    bandwidth: float = 10.0,
    still: float | None = None,
    max_condition: float = 100.0,
    inertia_tolerance: float = 0.1,
    block: float = 0.25,
    gravity: ArrayLike = dynamics.GRAVITY,
) -> PayloadEstimate:
    """The payload the model ``robot`` is missing, from a run's ``q``, ``qd`` and ``tau``.

    Parameters
    ----------
    robot : SerialRobot
        The model without the payload, with inertias.
    result : SimulationResult
        Or anything with ``t`` (m,), evenly spaced, s, and ``q``, ``qd``,
        ``tau`` (m, n): the measured joint torques.
    friction : {"model", "identify", "none"}
        ``"model"`` subtracts the model's friction; ``"identify"`` fits a
        viscous and a Coulomb coefficient per joint with the payload (the
        model's friction is then not used); ``"none"``: the plant has none.
    method : {"consistent", "least_squares"}
        ``"consistent"`` constrains the pseudo-inertia to be positive
        semi-definite (:mod:`.consistent`).
    bandwidth : float
        Cut-off of the zero-phase low-pass, Hz (above the excitation's
        highest harmonic, below half the sampling rate).
    still : float, optional
        Rows of a joint slower than this (rad/s) are left out, where the
        Coulomb friction is unknown (a stuck joint, a soft friction
        constraint such as MuJoCo's ``frictionloss``, a real joint's Stribeck
        region); default 0.2 where the robot has Coulomb friction or it is
        identified, else 0.
    max_condition : float
        Above this scaled condition number the inertia is reported as not
        identified.
    inertia_tolerance : float
        Above this relative standard deviation of the inertia
        (``|std|_F / |inertia|_F``) it is reported as not identified (0.1:
        three standard deviations are 30 %).
    block : float
        s; residuals are taken as correlated within blocks this long and
        independent across them, for the standard deviations.
    gravity : array_like, shape (3,)
        m/s^2, base frame.

    Returns
    -------
    PayloadEstimate
        In the tool frame.

    Raises
    ------
    chasles.errors.ArgumentError
        On a bad option, a run too short or unevenly sampled.
    """
    _check(robot, result, friction, method, (bandwidth, max_condition, inertia_tolerance, block), still)
    gravity = dynamics._check_gravity(gravity)
    if still is None:
        still = 0.2 if (friction == "identify" or (friction == "model" and np.any(robot.coulomb > 0))) else 0.0
    Aw, x, cov, residual, rows, active = _solve(
        robot, result, friction, method, float(bandwidth), still, gravity, block
    )
    details = {
        "method": method,
        "friction": friction,
        "bandwidth": float(bandwidth),
        "still": float(still),
        "rows": rows,
        "constraint_active": bool(active),
        "robot": robot.name,
        "frame": "tool",
    }
    return _estimate(robot.n, Aw, x, cov, residual, friction == "identify", (max_condition, inertia_tolerance), details)


def _solve(robot, result, friction, method, bandwidth, still, gravity, block):
    """Rows, weighted fit, constraint, covariance and residual RMS of a run."""
    data = _filtered(robot, result, bandwidth, friction)
    A, b, joint, time = _rows(robot, data, gravity, float(still))
    if len(b) < 2 * A.shape[1]:
        raise ArgumentError(f"only {len(b)} rows for {A.shape[1]} parameters: the run is too short or too still")
    Aw, bw, x_ls = _weighted_fit(A, b, joint, robot.n)
    _, R = np.linalg.qr(Aw)
    x, active = (x_ls, False) if method == "least_squares" else consistent_least_squares(R, x_ls)
    cov = _block_covariance(Aw, bw - Aw @ x, time, block)
    rest = b - A @ x
    residual = np.array(
        [np.sqrt(np.mean(rest[joint == j] ** 2)) if np.any(joint == j) else 0.0 for j in range(robot.n)]
    )
    return Aw, x, cov, residual, len(b), active


def _estimate(n, Aw, x, cov, residual, with_friction, thresholds, details) -> PayloadEstimate:
    """The :class:`PayloadEstimate` of a solution ``x`` and its covariance."""
    max_condition, inertia_tolerance = thresholds
    scale = np.linalg.norm(Aw, axis=0)
    s = np.linalg.svd(Aw / np.where(scale > 0, scale, 1.0), compute_uv=False)
    condition = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    base, std = _delta_std(x[:10], cov[:10, :10])
    inertia, inertia_std = base[4:].reshape(3, 3), std[4:].reshape(3, 3)
    relative = np.linalg.norm(inertia_std) / max(float(np.linalg.norm(inertia)), 1e-12)
    fitted = None
    if with_friction:
        fstd = np.sqrt(np.maximum(np.diag(cov)[10:], 0.0))
        fitted = {"viscous": x[10 : 10 + n], "coulomb": x[10 + n :], "viscous_std": fstd[:n], "coulomb_std": fstd[n:]}
    return PayloadEstimate(
        mass=float(base[0]),
        com=base[1:4],
        inertia=inertia,
        mass_std=float(std[0]),
        com_std=std[1:4],
        inertia_std=inertia_std,
        inertia_identified=bool(condition <= max_condition and relative <= inertia_tolerance),
        condition_number=condition,
        residual_rms=residual,
        parameters=x[:10].copy(),
        covariance=cov[:10, :10].copy(),
        pseudo_inertia_eigenvalues=np.linalg.eigvalsh(pseudo_inertia(x[:10])),
        friction=fitted,
        details=details,
    )


def torque_fit(
    robot: SerialRobot, result: SimulationResult, estimate: PayloadEstimate, gravity: ArrayLike = dynamics.GRAVITY
) -> dict:
    """The torque the payload fit explains, against what it predicts, over the run: the fit's residuals.

    The run is filtered as :func:`payload` filtered it (the estimate's ``bandwidth`` and ``friction``).

    Parameters
    ----------
    robot : SerialRobot
        The model the estimate was fitted with.
    result : SimulationResult
        The run it was fitted to.
    estimate : PayloadEstimate
        From :func:`payload`.
    gravity : array_like, shape (3,)
        m/s^2, base frame.

    Returns
    -------
    dict
        ``t`` (k,) s; ``measured`` (k, n): the filtered torque less the
        model's (without the payload), N m; ``fitted`` (k, n): the payload's
        (and fitted friction's) torque by the estimate; ``used`` (k, n) bool:
        the rows the fit used (the others are near a joint's rest).
    """
    if not isinstance(estimate, PayloadEstimate):
        raise ArgumentTypeError(f"estimate must be a PayloadEstimate, got {type(estimate).__name__}")
    _check(robot, result, estimate.details["friction"], "consistent", (estimate.details["bandwidth"], 1, 1, 1), None)
    friction = estimate.details["friction"]
    data = _filtered(robot, result, estimate.details["bandwidth"], friction)
    q, qd, qdd, tau, F, slowest, t = data
    gravity = dynamics._check_gravity(gravity)
    measured = tau - dynamics.inverse_dynamics(robot, q, qd, qdd, gravity=gravity, friction=False)
    fitted = dynamics.payload_regressor(robot, q, qd, qdd, gravity) @ estimate.parameters
    if F is not None and estimate.friction is not None:
        n = robot.n
        fitted = fitted + F[:, :n] * estimate.friction["viscous"] + F[:, n:] * estimate.friction["coulomb"]
    still = estimate.details.get("still", 0.0)
    return {"t": t, "measured": measured, "fitted": fitted, "used": slowest >= still}
