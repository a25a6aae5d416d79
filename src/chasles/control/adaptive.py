"""Adaptive screw tracking: Slotine-Li adaptation on the SE(3) pose error, and integral action.

:class:`AdaptiveScrewTrackingController` tracks a screw motion ``g_d(t)``
while it estimates the inertial parameters its model does not know (a
payload, or every link), so that the offset a wrong model leaves under
:class:`~chasles.control.ScrewTrackingController` is integrated away.
:class:`IntegralScrewTrackingController` is the cheap alternative: integral
action on the pose error, identifying nothing.

Both are stateful (the estimate, the integral): ``torque(t, q, qd)`` must be
called once per control step with non-decreasing ``t`` (as
:func:`chasles.simulate` does under a control period), and ``reset()`` before
a new run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3
from ..algorithms import dynamics
from ..algorithms.task import TASK_COMPONENTS, TASKS, start_velocity, task_map, task_rows
from ..errors import SingularConfigurationError
from ..model.inertia import SpatialInertia, inertia_from_parameters, parameters_from_inertia
from .base import SINGULAR_THRESHOLD, Diagnostics, check_gain, check_model, check_path
from .posture import Posture, check_null_space
from .tracking import ScrewTrackingController

__all__ = [
    "ADAPT_MODES",
    "AdaptiveScrewTrackingController",
    "IntegralScrewTrackingController",
    "PayloadEstimate",
    "RockingPath",
    "se3_left_jacobian",
]

#: What :class:`AdaptiveScrewTrackingController` estimates.
ADAPT_MODES = ("payload", "all")

# Below this rotation angle (rad) the left Jacobian's coefficients use their
# series (the closed forms cancel catastrophically); truncation error < 1e-16.
_SERIES_ANGLE = 0.1


# ------------------------------------------------------------ SE(3) calculus
def _left_jacobian_coefficients(th: float):
    if th < _SERIES_ANGLE:
        t2 = th * th
        a = 0.5 - t2 / 24.0 + t2 * t2 / 720.0 - t2**3 / 40320.0  # (1 - cos) / th^2
        b = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0 - t2**3 / 362880.0  # (th - sin) / th^3
        c = 1.0 / 24.0 - t2 / 720.0 + t2 * t2 / 40320.0 - t2**3 / 3628800.0  # (th^2/2 + cos - 1) / th^4
        d = -1.0 / 120.0 + t2 / 5040.0 - t2 * t2 / 362880.0 + t2**3 / 39916800.0  # (th - sin - th^3/6) / th^5
    else:
        s, co = np.sin(th), np.cos(th)
        a = (1.0 - co) / th**2
        b = (th - s) / th**3
        c = (0.5 * th**2 + co - 1.0) / th**4
        d = (th - s - th**3 / 6.0) / th**5
    return a, b, c, 0.5 * (c + 3.0 * d)


def se3_left_jacobian(e) -> np.ndarray:
    """The left Jacobian of SE(3) at ``e``: ``(d/dt exp(e)) exp(e)^-1 = J(e) de/dt``.

    Parameters
    ----------
    e : array_like, shape (6,)
        Screw ``(omega, v)``, rad and m.

    Returns
    -------
    numpy.ndarray, shape (6, 6)
        ``[[Jw, 0], [Q, Jw]]`` with ``Jw = I + a W + b W^2`` the rotation
        group's left Jacobian (``W = skew(omega)``) and ``Q`` Barfoot's
        coupling block (State Estimation for Robotics, 2017, eq. 7.86 with his
        ``(v, omega)`` order swapped); equal to ``sum_k ad(e)^k / (k + 1)!``.
        Invertible for rotation angles below ``2 pi``.
    """
    e = np.asarray(e, dtype=float)
    w, v = e[:3], e[3:]
    th = float(np.linalg.norm(w))
    a, b, c, d = _left_jacobian_coefficients(th)
    W, P = se3.skew(w), se3.skew(v)
    WP, PW, WW = W @ P, P @ W, W @ W
    WPW = WP @ W
    Jw = np.eye(3) + a * W + b * WW
    Q = 0.5 * P + b * (WP + PW + WPW) + c * (WW @ P + PW @ W - 3.0 * WPW) + d * (WPW @ W + W @ WPW)
    out = np.zeros((6, 6))
    out[:3, :3] = out[3:, 3:] = Jw
    out[3:, :3] = Q
    return out


# ------------------------------------------------------- consistent bodies
def _pseudo_inertia_map(length: float) -> np.ndarray:
    """``L`` (10, 10): ``x = L theta`` has ``|x|^2 = |J_l|_F^2`` for the scaled pseudo-inertia.

    ``J = [[S, h], [h', m]]`` with ``S = tr(Io)/2 I - Io`` (the second moment
    of the mass distribution), scaled to ``J_l = D J D``, ``D = diag(1/l, 1/l,
    1/l, 1)``: every entry in kg.
    """
    cols = [_pseudo_inertia(theta, length) for theta in np.eye(10)]
    r2 = np.sqrt(2.0)
    idx = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2), (0, 3), (1, 3), (2, 3), (3, 3)]
    w = [1, 1, 1, r2, r2, r2, r2, r2, r2, 1]
    return np.array([[wk * Jc[i, j] for Jc in cols] for (i, j), wk in zip(idx, w, strict=True)])


def _pseudo_inertia(theta: np.ndarray, length: float) -> np.ndarray:
    m, h = theta[0], theta[1:4]
    Io = inertia_from_parameters(theta)[:3, :3]
    S = 0.5 * np.trace(Io) * np.eye(3) - Io
    J = np.empty((4, 4))
    J[:3, :3] = S / length**2
    J[:3, 3] = J[3, :3] = h / length
    J[3, 3] = m
    return J


def _parameters_of_pseudo_inertia(J: np.ndarray, length: float) -> np.ndarray:
    S = J[:3, :3] * length**2
    Io = np.trace(S) * np.eye(3) - S
    theta = np.empty(10)
    theta[0] = J[3, 3]
    theta[1:4] = J[:3, 3] * length
    theta[4:] = Io[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]
    return theta


def _project_eigenvalues(lam: np.ndarray, low: float, total: float) -> np.ndarray:
    """Euclidean projection of ``lam`` onto ``{x >= low, sum(x) <= total}``."""
    x = np.maximum(lam, low)
    if x.sum() <= total:
        return x
    # x_i = max(lam_i - nu, low) with sum = total: water-filling on the sorted values.
    u = np.sort(lam)[::-1]
    for k in range(1, len(u) + 1):
        nu = (u[:k].sum() + (len(u) - k) * low - total) / k
        if k == len(u) or u[k] - nu <= low:
            break
    return np.maximum(lam - nu, low)


@dataclass(frozen=True)
class _Body:
    """One adapted rigid body: its slice of the estimate and its consistent set."""

    start: int
    length: float  # m: the length scale of its pseudo-inertia
    low: float  # kg: smallest eigenvalue of J_l allowed
    total: float  # kg: largest trace of J_l allowed
    L: np.ndarray  # (10, 10)
    gamma: np.ndarray  # (10, 10): gamma (L' L)^-1

    def project(self, theta: np.ndarray, method: str = "numpy") -> bool:
        """Project ``theta[start:start+10]`` in place onto the consistent set; whether it moved."""
        if method == "fast":
            from .._compiled import regressor_kernels as rk

            return bool(rk.project_body(theta, self.start, self.length, self.low, self.total))
        sl = slice(self.start, self.start + 10)
        J = _pseudo_inertia(theta[sl], self.length)
        lam, U = np.linalg.eigh(J)
        if lam[0] >= self.low and lam.sum() <= self.total:
            return False
        lam = _project_eigenvalues(lam, self.low, self.total)
        theta[sl] = _parameters_of_pseudo_inertia((U * lam) @ U.T, self.length)
        return True


@dataclass(frozen=True)
class PayloadEstimate:
    """The current estimate of the body held by the tool (tool frame).

    Attributes
    ----------
    mass : float
        kg.
    com : numpy.ndarray, shape (3,)
        Centre of mass in the tool frame, m (zeros while the mass is zero).
    inertia : numpy.ndarray, shape (3, 3)
        Rotational inertia about the centre of mass, tool axes, kg m^2.
    parameters : numpy.ndarray, shape (10,)
        ``(m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` in the tool frame, inertia
        about the tool origin (:data:`chasles.PARAMETER_NAMES`).
    viscous, coulomb : numpy.ndarray, shape (n,), or None
        The friction estimate when it is adapted, N m s/rad and N m.
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray
    parameters: np.ndarray
    viscous: np.ndarray | None = None
    coulomb: np.ndarray | None = None


def _payload_parameters(value) -> np.ndarray:
    if value is None:
        return np.zeros(10)
    if isinstance(value, SpatialInertia):
        return parameters_from_inertia(value.matrix)
    if isinstance(value, tuple | list) and len(value) in (2, 3) and np.ndim(value[0]) == 0:
        body = SpatialInertia.from_mass_com_inertia(*value, name="payload_estimate")
        return parameters_from_inertia(body.matrix)
    theta = np.asarray(value, dtype=float)
    if theta.shape != (10,) or not np.all(np.isfinite(theta)):
        raise ValueError(
            f"payload_estimate must be None, a SpatialInertia, (mass, com[, inertia]) or 10 parameters, got {value!r}"
        )
    return theta.copy()


# ------------------------------------------------- an exciting reference
class RockingPath:
    """A persistently exciting reference for identification: ``exp(x1 s1) exp(x2 s2) g0``.

    ``x_i(t) = amplitude_i sin(2 pi frequency_i t)``: the tool rocks about two
    screws (e.g. two horizontal axes through the tool point) at two
    incommensurate frequencies, so that the direction of gravity in the tool
    frame, the angular velocity and the acceleration all keep changing, which
    a constant-twist helix does not do. Same interface as
    :class:`chasles.paths.ScrewPath` (``pose``, ``twist``, ``twist_rate``,
    ``poses``).

    Parameters
    ----------
    start_pose : array_like, shape (4, 4)
        ``g0``, the pose at ``t = 0``.
    screw1, screw2 : array_like, shape (6,)
        ``s1``, ``s2``, spatial screws ``(omega, v)`` at ``g0``.
    amplitude : (float, float)
        rad (m for a translation screw).
    frequency : (float, float)
        Hz.
    """

    def __init__(self, start_pose, screw1, screw2, amplitude=(0.5, 0.5), frequency=(0.3, 0.47)):
        self.start_pose = se3.check_pose(start_pose, "start_pose").copy()
        self.screws = np.stack([se3.check_screw(screw1, "screw1"), se3.check_screw(screw2, "screw2")])
        if self.screws.shape != (2, 6):
            raise ValueError(f"screw1 and screw2 must have shape (6,), got {self.screws.shape}")
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.omega = 2.0 * np.pi * np.asarray(frequency, dtype=float)
        if self.amplitude.shape != (2,) or self.omega.shape != (2,) or not np.all(np.isfinite(self.amplitude)):
            raise ValueError(
                f"amplitude and frequency must be two finite numbers each, got {amplitude!r}, {frequency!r}"
            )
        if np.any(self.omega <= 0) or not np.all(np.isfinite(self.omega)):
            raise ValueError(f"frequency must be two positive numbers (Hz), got {frequency!r}")

    def _x(self, t):
        a, w = self.amplitude, self.omega
        sn, co = np.sin(w * t), np.cos(w * t)
        return a * sn, a * w * co, -a * w * w * sn

    def pose(self, t) -> np.ndarray:
        """Desired pose at ``t`` (s); shape (4, 4).

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        numpy.ndarray, shape (4, 4)
            ``g_d(t)``, translation in m.
        """
        from .._compiled import api as fast

        x, _, _ = self._x(float(t))
        return fast.exp(x[0] * self.screws[0]) @ fast.exp(x[1] * self.screws[1]) @ self.start_pose

    def poses(self, times) -> np.ndarray:
        """Desired poses at ``times`` (s); shape (m, 4, 4).

        Parameters
        ----------
        times : array_like, shape (m,)
            Times, s.

        Returns
        -------
        numpy.ndarray, shape (m, 4, 4)
            ``g_d`` at each time.
        """
        return np.array([self.pose(t) for t in np.asarray(times, dtype=float)])

    def twist(self, t) -> np.ndarray:
        """Desired spatial twist ``dg_d/dt g_d^-1`` at ``t``; shape (6,).

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``(omega, v)``, rad/s and m/s.
        """
        from .._compiled import api as fast

        x, xd, _ = self._x(float(t))
        return xd[0] * self.screws[0] + xd[1] * (se3._Ad(fast.exp(x[0] * self.screws[0])) @ self.screws[1])

    def twist_rate(self, t) -> np.ndarray:
        """Its time derivative at ``t``; shape (6,).

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        numpy.ndarray, shape (6,)
            rad/s^2 and m/s^2.
        """
        from .._compiled import api as fast

        x, xd, xdd = self._x(float(t))
        s1, s2 = self.screws
        moved = se3._Ad(fast.exp(x[0] * s1)) @ s2  # d/dt moved = xd1 [s1, moved]
        return xdd[0] * s1 + xdd[1] * moved + xd[1] * xd[0] * se3.bracket(s1, moved)


# ------------------------------------------- the null-space reference rate
class _PostureRate:
    """A :class:`~chasles.control.task.Posture` at the velocity level: ``z(q)`` and ``dz/dt``.

    ``z = (kp (q_rest - q) + push(q)) / kd``, the joint rate at which the
    posture spring's acceleration ``kp (q_rest - q) - kd qd + push(q)``
    vanishes (its overdamped limit: a first-order pull toward ``q_rest`` at
    ``kp / kd`` 1/s), and ``dz/dt = (-kp qd + dpush/dt) / kd``, exact
    (``push`` is piecewise linear in ``q``).
    """

    def __init__(self, posture: Posture):
        if not posture.kd > 0:
            raise ValueError(
                f"the adaptive law's posture reference z = (kp (q_rest - q) + push) / kd needs kd > 0, "
                f"got kd = {posture.kd!r}"
            )
        self.posture = posture

    def reset(self) -> None:
        """Forget a rest posture taken from a measured ``q``."""
        self.posture.reset()

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray):
        """``(z, dz/dt)``, each shape (n,), rad/s and rad/s^2.

        Parameters
        ----------
        t : float
            Time, s (unused).
        q, qd : numpy.ndarray, shape (n,)
            Measured joint coordinates and rates.

        Returns
        -------
        tuple of numpy.ndarray
            The reference rate and its time derivative along ``qd``.
        """
        p = self.posture
        if p.q_rest is None:
            p.q_rest = np.array(q, dtype=float)
        z = p.kp * (p.q_rest - q)
        dz = -p.kp * qd
        if p.limit_gain:
            below, above = q < p._lo, q > p._hi
            z = z + p.limit_gain * (np.maximum(p._lo - q, 0.0) - np.maximum(q - p._hi, 0.0))
            dz = dz - p.limit_gain * np.where(below | above, qd, 0.0)
        return z / p.kd, dz / p.kd


def _null_reference(null_space, robot):
    """The null-space reference rate as a callable ``(t, q, qd) -> (z, dz/dt)``, or ``None`` for zero."""
    if isinstance(null_space, str) and null_space not in ("posture", "none"):
        raise ValueError(
            f"null_space must be 'posture', 'none', a Posture or a callable (t, q, qd) -> (z, dz/dt), "
            f"got {null_space!r}"
        )
    if null_space is None or isinstance(null_space, str | Posture):
        task = check_null_space(null_space, robot)  # binds a Posture to the robot's limits
        return None if task is None else _PostureRate(task)
    if callable(null_space):
        return null_space
    raise ValueError(
        f"null_space must be 'posture', 'none', a Posture or a callable (t, q, qd) -> (z, dz/dt), got {null_space!r}"
    )


# ------------------------------------------------------------ the adaptive law
class AdaptiveScrewTrackingController:
    r"""Screw tracking whose model parameters are estimated online (Slotine & Li, on SE(3)).

    Reference twist, sliding variable and reference joint rates, from the
    desired motion ``g_d(t)``, ``V_d(t)`` and the pose error
    ``e = log(E)``, ``E = g_d g^-1`` (the spatial screw carrying the tool onto
    ``g_d``); ``W_d = Ad(E^-1) V_d`` is the desired twist carried to the tool's
    pose::

        V_r   = W_d + lam e
        dV_r/dt = Ad(E^-1) dV_d/dt + [V, W_d] + lam de/dt
        de/dt = Jl(e)^-1 (V_d - Ad(E) V)       (exact; Jl: se3_left_jacobian)
        q_r   = J^-1 V_r                       qd_r = J^-1 (dV_r/dt - Jdot q_r)   (= d q_r/dt)
        s     = qd - q_r = J^-1 (V - V_r)

    (``dE/dt E^-1 = V_d - Ad(E) V``, and ``d/dt Ad(E^-1) = ad(V - W_d) Ad(E^-1)``.)

    Torque and adaptation, with ``Y(q, qd, x, y) theta = A(theta) y + C(q, qd;
    theta) x + gravity(theta)`` (:func:`chasles.dynamics.slotine_li_regressor`,
    the Christoffel ``C`` with ``dA/dt - 2 C`` skew)::

        Ya = Y(q, qd, q_r, qd_r - k s)
        tau = Ya theta_hat (+ armature (qd_r - k s) + friction)
        d theta_hat/dt = -Gamma Ya' s      (then projected, see below)

    Proof (``theta~ = theta_hat - theta``, ``Gamma`` symmetric positive-definite)::

        W = 1/2 s' A(q) s + 1/2 theta~' Gamma^-1 theta~
        A ds/dt = tau - C(q, qd) qd - g - A qd_r       (the plant)
                = tau - C s - Y(q, qd, q_r, qd_r) theta
        s' A ds/dt + 1/2 s' (dA/dt) s = s' (tau - Y theta)        (dA/dt - 2 C skew)
        Ya theta = Y theta - k A(theta) s     (Ya is Y with qd_r - k s: linear in it)
        s' (tau - Y theta) = s' Ya theta~ - k s' A s
        dW/dt = s' Ya theta~ - k s' A s + theta~' Gamma^-1 d theta_hat/dt = -k s' A s <= 0

    (the gain on ``s`` is ``k`` times the TRUE mass matrix, through the
    regressor: no knowledge of it is needed). ``W`` is bounded and decreasing,
    so ``s`` is square-integrable and bounded; ``ds/dt`` is bounded along a
    bounded path away from singularities, so ``s -> 0`` (Barbalat). On
    ``s = 0``, ``V = V_r`` and ``dE/dt E^-1 = V_d - Ad(E) V_r = -lam Ad(E) e =
    -lam e`` (``Ad(exp e) e = e``), so ``de/dt = -lam Jl(e)^-1 e = -lam e``:
    the pose error decays exactly as ``exp(-lam t)``. The estimate
    converges to the true parameters only along a persistently exciting
    motion; otherwise to a set that produces the same torques along it.

    Any number of joints, any task (``n != 6``, or a reduced ``task``): the
    controlled rows ``B = T J`` (k x n, ``T`` of
    :meth:`~chasles.control.base.TwistLaw.task_map`: ``I`` for the full task,
    else rows of ``Ad(g^-1)``) and a reference ``y_r(t, q)`` for them (below)
    give the reference rates by the pseudo-inverse, plus a null-space
    reference rate ``z(t, q)`` (the posture task)::

        q_r   = z + B' mu,   (B B') mu = y_r - B z      (= B# y_r + N z; B# = B' (B B')^-1, N = I - B# B)
        qd_r  = x + B' (B B')^-1 (dy_r/dt - dB/dt q_r - B x),   x = dz/dt + dB/dt' mu   (= d q_r/dt)
        dB/dt = T (Jdot - ad(V) J)                      (d/dt Ad(g^-1) = -Ad(g^-1) ad(V))

    (differentiate ``(B B') mu = y_r - B z`` and ``q_r = z + B' mu``). The
    proof above used nothing of ``q_r`` but that it is a known function of
    ``(t, q)`` whose derivative along the motion is ``qd_r``: it holds
    unchanged for every ``n`` and task, so ``s -> 0``. On ``s = 0``, ``B qd =
    B q_r = y_r``: the controlled rows follow their reference, and ``N (qd -
    z) = 0``: the self-motion follows the posture reference. Full task: ``y_r
    = V_r`` of the six-joint law, so the pose error decays as ``exp(-lam
    t)`` as above. Reduced task (as
    :class:`~chasles.control.ScrewTrackingController`): the tool point's
    rows are ``R' u``, ``u = pd_d + lam (p_d - p)``, so on ``s = 0`` the point
    error decays as ``exp(-lam t)``; two angular rows (the approach axis ``a
    = R e_k``) are ``R' (a x (ad_d + lam (a_d - a)))``, so ``da/dt`` is ``ad_d
    + lam (a_d - a)`` less its component along ``a`` and ``1 - a . a_d``
    decays at ``2 lam`` near the path; one or three angular rows are those of
    the six-joint ``V_r`` (``R' omega_r``); each row's rate is ``R' (d(.)/dt
    - omega x (.))``.

    Why the plain pseudo-inverse, not the inertia-weighted ``A^-1 B' (B A^-1
    B')^-1`` of the other laws: ``qd_r`` must be the exact derivative of
    ``q_r``, and the weighted inverse's derivative needs ``dA/dt`` (the
    ``n^3`` mass-matrix derivatives at every step; with the *estimated* ``A``
    also ``d theta_hat/dt``). The nominal model's ``A`` would serve the proof
    too, but its dynamic consistency is that of the payload-free model, and
    it is not needed: on ``s = 0`` the self-motion is fixed at the velocity
    level, not by an acceleration whose reaction the tool could feel. The
    pseudo-inverse is exact, cheap (kinematics only) and compiled. ``z``:
    ``null_space="posture"`` is a :class:`~chasles.control.task.Posture` at
    the velocity level, ``z = (kp (q_rest - q) + push(q)) / kd`` (the rate at
    which its acceleration vanishes: a first-order pull toward ``q_rest`` at
    ``kp / kd = 2.5 1/s`` with the defaults), ``dz/dt`` exact.

    Friction columns (``adapt_friction``) add ``Yf(qd) phi_hat`` to the torque
    (viscous ``qd_i``, Coulomb ``tanh(qd_i / v_i)``) and ``-Gamma_f Yf' s`` to
    the adaptation: the same argument, with ``theta`` extended by ``phi``.

    Physical consistency: each adapted body is kept in ``{J_l >= low I,
    trace J_l <= total}``, a convex, compact set of pseudo-inertias ``J``
    (``J >= 0`` is non-negative mass, positive semi-definite inertia and the
    triangle inequality; Wensing, Kim & Slotine 2017): ``low = 0`` for the
    payload (no payload is an admissible estimate), ``1e-6`` of its model
    mass for a link (positive mass, positive-definite inertia). ``Gamma = gamma (L' L)^-1``
    makes ``theta' Gamma^-1 theta`` the Frobenius norm of ``J_l`` over
    ``gamma``, so the projection in that metric is an eigenvalue clip:
    exact, and it never increases ``theta~' Gamma^-1 theta~`` (the true
    parameters lie in the set), so ``dW/dt <= -k s' A s`` still holds.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, any number of joints, with inertias (the payload unknown).
    path : chasles.paths.ScrewPath
        ``pose(t)``, ``twist(t)``, ``twist_rate(t)`` of the desired motion.
    kp, kv : float
        The gains of :class:`~chasles.control.ScrewTrackingController`, 1/s^2 and
        1/s, with ``kv^2 >= 4 kp``: ``lam`` and ``k`` are the roots of
        ``x^2 - kv x + kp`` (``lam <= k``), so that, ignoring the Coriolis
        coupling ``C s``, the linearised loop ``e'' + kv e' + kp e = 0`` is
        screw tracking's. ``kp = 100, kv = 20``: ``lam = k = 10``.
    adapt : {"payload", "all"}
        ``"payload"``: the 10 parameters of a rigid body fixed to the tool
        (tool frame), the links as the model says; ``"all"``: the ``10 n``
        parameters of every link (the payload is then part of the last link).
    gamma : float
        Adaptation gain, kg^2/J: ``Gamma = gamma (L' L)^-1`` (see above).
    payload_estimate : None, SpatialInertia, (mass, com[, inertia]) or array_like (10,)
        Initial payload estimate, tool frame; default none (zero mass).
    max_payload : float
        kg: the estimate's mass bound (with ``payload_radius``, the set holds
        every body of at most this mass within that radius of the tool origin).
    payload_radius : float
        m: the payload pseudo-inertia's length scale.
    mass_factor : float
        ``adapt="all"``: each link's estimate is bounded by ``mass_factor``
        times its model mass (its length scale is its model radius of gyration
        about its frame origin); the last link also by ``max_payload``.
    adapt_friction : bool
        Also estimate each joint's viscous and Coulomb friction (``2 n``
        parameters, kept in ``[0, friction_bound]``), starting from the model's.
    gamma_friction : float
        Their adaptation gain, (N m)^2/J.
    friction_bound : float
        N m s/rad and N m.
    coulomb_velocity : float
        rad/s: regularisation ``tanh(qd / v)`` of the adapted Coulomb term
        where the model gives none.
    max_rate : float or None
        Bound on ``|L d theta_hat/dt|``, kg/s (the adaptation rate); steps that
        hit it are counted in :attr:`rate_limited_steps` (there the decrease of
        ``W`` is not guaranteed). Default ``10 max_payload``.
    deadzone : float
        rad/s: no adaptation while ``|s| < deadzone`` (robustness to sensor
        noise; 0 disables).
    torque_limits : None or array_like, shape (n,)
        N m: the actuators' limits. The torque is clipped to them and a
        clipped step does not adapt (the plant did not get ``Ya theta_hat``,
        so ``s`` then says nothing about ``theta~``); counted in
        :attr:`saturated_steps`.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    friction : bool
        Cancel the model's friction (when not adapted).
    method : {"fast", "numpy"}
        Compiled kernels (:mod:`chasles._regressor_kernels`) or the readable
        numpy reference; they agree to round-off.
    singularity : {"raise", "damped"}
        As in :class:`~chasles.control.base.TwistLaw` (damped least squares
        for ``q_r``, ``qd_r``; the proof then no longer holds exactly).
    threshold, damping : float
        As in :class:`~chasles.control.base.TwistLaw`.
    record : bool
        Keep the estimate after every step in :attr:`history`.
    task : str or sequence, optional
        The controlled tool directions, as for
        :class:`~chasles.control.base.TwistLaw` (default by joint count:
        ``"full"`` for ``n >= 6``, ``"position+axis"`` for 5 joints,
        ``"position"`` for 3-4).
    inverse : {"pseudo"}
        The generalised inverse of the reference rates: the plain
        pseudo-inverse only (see above why); ``"dynamic"`` is refused.
    null_space : "posture", "none", Posture or callable
        The null-space reference rate ``z`` when joints are left over:
        ``"posture"`` (default: a :class:`~chasles.control.task.Posture` with
        its defaults, at the velocity level as above), ``"none"`` (``z = 0``:
        the smallest ``q_r``), a ``Posture``, or a callable ``(t, q, qd) ->
        (z, dz/dt)`` (rad/s, rad/s^2; ``z`` a function of ``t`` and ``q``
        only and ``dz/dt`` its derivative along ``qd``, else the proof fails).
    q_rest : array_like, shape (n,), optional
        The posture of ``null_space="posture"`` (default: the configuration at
        the first ``torque`` call after ``reset``).

    Notes
    -----
    With a perfect estimate and zero initial error (``e = 0``, ``V = V_d``)
    the six-joint torque is screw tracking's at every step (``s = 0``,
    ``qd_r = qdd*``); off the path the two differ by the ``C s`` term the
    proof needs. With joints left over, on ``s = 0`` the controlled rows of
    the two laws' accelerations agree (``B qd_r = B qdd*``, the same
    reference), but their null-space parts differ: screw tracking's is its
    posture acceleration ``N qdd0``, the adaptive law's the derivative of its
    velocity-level reference. The torques then differ by ``A (qd_r -
    qdd*)``, with ``qd_r - qdd*`` in the null space of ``B``, and are equal
    when screw tracking is given ``qd_r`` as its null-space acceleration
    (tests/test_adaptive_n.py).

    The estimate is integrated between calls by explicit Euler with the
    actual time since the previous call (the gradient of that call), then
    projected; under sampled control the proof holds to the sampling error
    (tests/test_adaptive.py checks ``W`` along simulated runs). Not
    implemented: the composite (prediction-error) term of Slotine & Li 1989.

    Examples
    --------
    >>> import numpy as np
    >>> from chasles import models, paths
    >>> from chasles.control.adaptive import AdaptiveScrewTrackingController
    >>> robot = models.puma560()
    >>> q0 = robot.configurations["qn"]
    >>> g0 = robot.fk(q0)
    >>> path = paths.helix(g0, point=g0[:3, 3] + [0, 0, -0.1], axis=[1, 0, 0], pitch=0.02, rate=0.5)
    >>> ctrl = AdaptiveScrewTrackingController(robot, path, kp=100.0, kv=20.0, gamma=20.0)
    >>> ctrl.torque(0.0, q0, np.linalg.solve(robot.jacobian(q0), path.twist(0.0))).shape
    (6,)
    >>> ctrl.estimate.mass
    0.0

    Seven joints (the Panda): the full task, the spare joint to the posture.

    >>> panda = models.panda()
    >>> qp = panda.configurations["qr"]
    >>> gp = panda.fk(qp)
    >>> path7 = paths.helix(gp, point=gp[:3, 3] + [0.05, 0, 0], axis=[0, 0, 1], pitch=0.005, rate=0.3)
    >>> ctrl7 = AdaptiveScrewTrackingController(panda, path7, kp=100.0, kv=20.0)
    >>> ctrl7.task, ctrl7.redundancy
    ('full', 1)
    >>> ctrl7.torque(0.0, qp, ctrl7.joint_velocity(qp, path7.twist(0.0))).shape
    (7,)
    """

    needs_pose = True

    def __init__(
        self,
        model,
        path,
        kp: float,
        kv: float,
        adapt: str = "payload",
        gamma: float = 20.0,
        *,
        payload_estimate=None,
        max_payload: float = 10.0,
        payload_radius: float = 0.3,
        mass_factor: float = 3.0,
        adapt_friction: bool = False,
        gamma_friction: float = 50.0,
        friction_bound: float = 100.0,
        coulomb_velocity: float = 0.01,
        max_rate: float | None = None,
        deadzone: float = 0.0,
        torque_limits=None,
        gravity=dynamics.GRAVITY,
        friction: bool = True,
        method: str = "fast",
        singularity: str = "raise",
        threshold: float = SINGULAR_THRESHOLD,
        damping: float = 0.05,
        record: bool = False,
        task=None,
        inverse: str = "pseudo",
        null_space="posture",
        q_rest=None,
    ):
        self.model = check_model(model)
        self.path = check_path(path)
        self.kp = check_gain(kp, "kp")
        self.kv = check_gain(kv, "kv", allow_zero=False)
        disc = self.kv**2 - 4.0 * self.kp
        if disc < -1e-12 * self.kv**2:
            raise ValueError(
                f"the adaptive law needs real poles, kv^2 >= 4 kp; got kp = {kp!r}, kv = {kv!r} "
                f"(e.g. kv = {2 * np.sqrt(self.kp):.6g} for critical damping)"
            )
        root = np.sqrt(max(disc, 0.0))
        #: Slope of the sliding surface, 1/s, and the gain on ``s``, 1/s.
        self.lam, self.k = 0.5 * (self.kv - root), 0.5 * (self.kv + root)
        if adapt not in ADAPT_MODES:
            raise ValueError(f"adapt must be one of {ADAPT_MODES}, got {adapt!r}")
        self.adapt = adapt
        self.gamma = check_gain(gamma, "gamma")
        self.max_payload = check_gain(max_payload, "max_payload", allow_zero=False)
        self.payload_radius = check_gain(payload_radius, "payload_radius", allow_zero=False)
        self.mass_factor = check_gain(mass_factor, "mass_factor", allow_zero=False)
        if self.mass_factor < 1.0:
            raise ValueError(f"mass_factor must be >= 1 (the model's own links must fit), got {mass_factor!r}")
        self.adapt_friction = bool(adapt_friction)
        self.gamma_friction = check_gain(gamma_friction, "gamma_friction")
        self.friction_bound = check_gain(friction_bound, "friction_bound", allow_zero=False)
        self.coulomb_velocity = check_gain(coulomb_velocity, "coulomb_velocity", allow_zero=False)
        self.max_rate = 10.0 * self.max_payload if max_rate is None else check_gain(max_rate, "max_rate", False)
        self.deadzone = check_gain(deadzone, "deadzone")
        if torque_limits is not None:
            lim = np.broadcast_to(np.asarray(torque_limits, dtype=float), (self.model.n,)).copy()
            if np.any(~(lim > 0)):
                raise ValueError(
                    f"torque_limits must be positive (N m), one value or one per joint, got {torque_limits!r}"
                )
            torque_limits = lim
        self.torque_limits = torque_limits
        self.gravity = dynamics._check_gravity(gravity)
        self.friction = bool(friction)
        if method not in ("fast", "numpy"):
            raise ValueError(f"method must be 'fast' or 'numpy', got {method!r}")
        self.method = method
        if singularity not in ("raise", "damped"):
            raise ValueError(f"singularity must be 'raise' or 'damped', got {singularity!r}")
        self.singularity = singularity
        self.threshold = check_gain(threshold, "threshold", allow_zero=False)
        self.damping = check_gain(damping, "damping", allow_zero=False)
        self.record = bool(record)
        self._setup_task(task, inverse, null_space, q_rest)
        self._setup(_payload_parameters(payload_estimate))
        self.reset()

    def _setup_task(self, task, inverse, null_space, q_rest) -> None:
        """The controlled rows, the inverse and the null-space reference (see Notes)."""
        n = self.model.n
        if inverse != "pseudo":
            raise ValueError(
                f"inverse must be 'pseudo' for the adaptive law, got {inverse!r}: its reference rates q_r use "
                "J_t' (J_t J_t')^-1, whose derivative needs no mass-matrix derivative (see the Notes of "
                "AdaptiveScrewTrackingController)"
            )
        self.inverse = inverse
        self.task_rows = task_rows(task, n)
        self.task = next((name for name, r in TASKS.items() if r == self.task_rows), self.task_rows)
        self.controlled_directions = tuple(TASK_COMPONENTS[i] for i in self.task_rows)
        self.free_directions = tuple(c for i, c in enumerate(TASK_COMPONENTS) if i not in self.task_rows)
        self.redundancy = n - len(self.task_rows)
        if q_rest is not None:
            if not (isinstance(null_space, str) and null_space == "posture"):
                raise ValueError("q_rest applies to null_space='posture' only; give a Posture(q_rest=...) instead")
            null_space = Posture(q_rest=q_rest)
        self.null_space = _null_reference(null_space, self.model)
        # Six joints, six rows: the six-joint path (J^-1), unchanged.
        self._square = n == 6 and len(self.task_rows) == 6
        self._full = len(self.task_rows) == 6
        self._rows = np.array(self.task_rows, dtype=np.int64)
        angular = [i for i in self.task_rows if i < 3]
        # The angular reference: 0 none, 1 the SE(3) law's rows, 2 the approach axis (free_axis).
        self._angular_mode = 2 if len(angular) == 2 else (1 if angular else 0)
        self._free_axis = next((i for i in range(3) if i not in angular), -1) if len(angular) == 2 else -1
        self._zero = np.zeros(n)

    # ------------------------------------------------------------- set-up
    def _setup(self, payload0: np.ndarray) -> None:
        model, n = self.model, self.model.n
        self._links = model.inertial_parameters()
        # Writable contiguous copies: what the compiled kernels take.
        self._screws = np.array(model.screws, dtype=float)
        self._home = np.array(model.home_pose, dtype=float)
        self._gravity = np.array(self.gravity, dtype=float)
        self._armature = np.array(model.armature)
        v = np.array(model.coulomb_velocity)
        self._smooth = v > 0
        self._cvel = np.where(self._smooth, v, self.coulomb_velocity)
        self._viscous, self._coulomb = np.array(model.viscous), np.array(model.coulomb)
        tool = model.home_pose
        if self.adapt == "payload":
            L = _pseudo_inertia_map(self.payload_radius)
            body = _Body(0, self.payload_radius, 0.0, 2.0 * self.max_payload, L, self.gamma * np.linalg.inv(L.T @ L))
            self._bodies = [body]
            theta0 = payload0
        else:
            self._bodies = []
            theta0 = self._links.copy()
            # The payload estimate joins the last link, moved from the tool frame to the link frame.
            A = se3.Ad_inv(tool)
            theta0[-10:] += parameters_from_inertia(A.T @ inertia_from_parameters(payload0) @ A)
            for i in range(n):
                th = self._links[10 * i : 10 * i + 10]
                m = th[0]
                second = float(np.trace(_pseudo_inertia(th, 1.0)[:3, :3]))  # int |r|^2 dm about the origin
                length = max(np.sqrt(second / m), 0.05)
                total = 2.0 * self.mass_factor * m
                if i == n - 1:
                    reach = np.linalg.norm(tool[:3, 3]) + self.payload_radius
                    total += self.max_payload * (1.0 + (reach / length) ** 2)
                L = _pseudo_inertia_map(length)
                gamma = self.gamma * np.linalg.inv(L.T @ L)
                self._bodies.append(_Body(10 * i, length, 1e-6 * m, total, L, gamma))
        self._n_inertial = len(theta0)
        if self.adapt_friction:
            f0 = np.concatenate([model.viscous, model.coulomb]) if self.friction else np.zeros(2 * n)
            theta0 = np.concatenate([theta0, np.minimum(f0, self.friction_bound)])
        theta0 = np.array(theta0, dtype=float)
        for body in self._bodies:
            body.project(theta0)
        self._theta0 = theta0
        G = np.zeros((len(theta0), len(theta0)))
        for body in self._bodies:
            sl = slice(body.start, body.start + 10)
            G[sl, sl] = body.gamma
        if self.adapt_friction:
            G[self._n_inertial :, self._n_inertial :] = self.gamma_friction * np.eye(2 * n)
        self._Gamma = G
        Lall = np.zeros((len(theta0), len(theta0)))  # theta -> the bodies' scaled pseudo-inertias (kg)
        for body in self._bodies:
            sl = slice(body.start, body.start + 10)
            Lall[sl, sl] = body.L
        self._Lall = Lall
        self._friction_mode = 2 if self.adapt_friction else (1 if self.friction else 0)
        # Gamma^-1 for the Lyapunov function (zero gains: that block is not adapted).
        self._Gamma_inv = np.linalg.pinv(G) if self.gamma else np.zeros_like(G)

    def reset(self) -> None:
        """Return to the initial estimate and forget the time of the last call and the diagnostics."""
        reset = getattr(self.null_space, "reset", None)
        if callable(reset):
            reset()
        self.diagnostics = Diagnostics()
        #: With ``record=True``: ``(t, theta)`` after each step's update.
        self.history: list[tuple[float, np.ndarray]] = []
        self._pack()

    # ------------------------------------------------------ the packed law
    def _pack(self) -> None:
        """Pack the law and its state into one array (the layout of :mod:`chasles._adaptive_layout`).

        Both methods keep the estimate, the pending gradient, the clock and the
        counters there; ``"fast"`` hands the array to one compiled call per
        :meth:`torque`.
        """
        from .._compiled import adaptive_layout as ak
        from ..motion.paths import ScrewPath

        n = self.model.n
        m, nb = len(self._theta0), len(self._bodies)
        o = ak.offsets(n, m, nb)
        (o_scr, o_home, o_links, o_arm, o_visc, o_coul, o_cvel, o_smooth, o_lim, o_rest, o_plo, o_phi, o_z, o_dz,
         o_theta, o_grad, _o_step, o_bodies, width) = o  # fmt: skip
        law = np.zeros(width)
        law[ak.A_N], law[ak.A_M], law[ak.A_NI], law[ak.A_NB] = n, m, self._n_inertial, nb
        law[ak.A_ALL] = float(self.adapt == "all")
        law[ak.A_FMODE] = self._friction_mode
        law[ak.A_SQUARE] = float(self._square)
        law[ak.A_LAM], law[ak.A_K] = self.lam, self.k
        law[ak.A_GRAVITY : ak.A_GRAVITY + 3] = self._gravity
        law[ak.A_THRESHOLD] = self.threshold
        law[ak.A_ADAPT] = float(self.gamma > 0)
        law[ak.A_DEADZONE] = self.deadzone
        law[ak.A_MAX_RATE] = self.max_rate
        law[ak.A_FBOUND] = self.friction_bound
        law[ak.A_GAMMA_F] = self.gamma_friction
        law[ak.A_NROWS] = len(self.task_rows)
        law[ak.A_ANGULAR] = self._angular_mode
        law[ak.A_FREE] = self._free_axis
        law[ak.A_ROWS : ak.A_ROWS + len(self.task_rows)] = self.task_rows
        law[o_scr : o_scr + 6 * n] = self._screws.ravel()
        law[o_home : o_home + 16] = self._home.ravel()
        law[o_links : o_links + 10 * n] = self._links
        law[o_arm : o_arm + n] = self._armature
        law[o_visc : o_visc + n] = self._viscous
        law[o_coul : o_coul + n] = self._coulomb
        law[o_cvel : o_cvel + n] = self._cvel
        law[o_smooth : o_smooth + n] = self._smooth
        if self.torque_limits is not None:
            law[ak.A_LIMITS] = 1.0
            law[o_lim : o_lim + n] = self.torque_limits
        for b, body in enumerate(self._bodies):
            ob = o_bodies + ak.BODY_WIDTH * b
            law[ob : ob + 4] = body.start, body.length, body.low, body.total
            law[ob + 4 : ob + 104] = body.gamma.ravel()
            law[ob + 104 : ob + 204] = body.L.ravel()
        law[o_theta : o_theta + m] = self._theta0
        path = self.path
        self._path_python = False
        if type(path) is ScrewPath and path.timing in ak.TIMING_CODES:
            law[ak.A_PATH] = 1.0
            law[ak.P_TIMING] = ak.TIMING_CODES[path.timing]
            law[ak.P_DURATION] = path.duration if np.isfinite(path.duration) else 0.0
            law[ak.P_ACCELERATION] = path.acceleration
            law[ak.P_SCREW : ak.P_SCREW + 6] = path.screw
            law[ak.P_START : ak.P_START + 12] = path.start_pose[:3].ravel()
        else:
            self._path_python = True  # g_d, V_d, dV_d written before each call (_write_path)
        ns = self.null_space
        self._posture = None
        self._null_given = False
        if self.redundancy == 0 or ns is None:
            law[ak.A_NULL] = ak.NULL_ZERO
        elif isinstance(ns, _PostureRate):
            p = ns.posture
            law[ak.A_NULL] = ak.NULL_POSTURE
            law[ak.A_PKP], law[ak.A_PKD], law[ak.A_PLG] = p.kp, p.kd, p.limit_gain
            if p.limit_gain:
                law[o_plo : o_plo + n], law[o_phi : o_phi + n] = p._lo, p._hi
            if p.q_rest is not None:
                law[o_rest : o_rest + n] = p.q_rest
                law[ak.S_REST_SET] = 1.0
            else:
                self._posture = p  # given the q_rest the step takes from the first q
        else:
            law[ak.A_NULL] = ak.NULL_GIVEN
            self._null_given = True
        self._law = law
        self._step = None  # the compiled step, imported at the first fast call
        self._fast = None
        self._slots = {
            "theta": slice(o_theta, o_theta + m),
            "grad": slice(o_grad, o_grad + m),
            "rest": slice(o_rest, o_rest + n),
            "z": slice(o_z, o_z + n),
            "dz": slice(o_dz, o_dz + n),
        }

    def _set_fast(self) -> None:
        """What the common case of :meth:`torque` needs, in one tuple (``None``: per-call Python hooks)."""
        self._fast = None
        if self.method != "fast":
            return
        from .._compiled import adaptive_kernels as ak

        self._step = ak.adaptive_law_one
        hooks = self._path_python or self._null_given or self._posture is not None or self.record
        if not hooks:
            self._fast = (self._step, self._law, self.diagnostics.counts, self.model.n)

    # ----------------------------------------------------- the state
    @property
    def theta(self) -> np.ndarray:
        """The estimate, shape (len,): the adapted parameters, then the friction ones when adapted."""
        return self._law[self._slots["theta"]]  # a view: the compiled step updates it in place

    @theta.setter
    def theta(self, value) -> None:
        self._law[self._slots["theta"]] = value

    def _count(self, slot) -> int:
        return int(self._law[slot])

    @property
    def rate_limited_steps(self) -> int:
        """Steps whose adaptation was scaled down to ``max_rate``."""
        from .._compiled import adaptive_layout as ak

        return self._count(ak.S_RATE)

    @rate_limited_steps.setter
    def rate_limited_steps(self, value) -> None:
        from .._compiled import adaptive_layout as ak

        self._law[ak.S_RATE] = value

    @property
    def projected_steps(self) -> int:
        """Steps whose estimate was projected back into the consistent set."""
        from .._compiled import adaptive_layout as ak

        return self._count(ak.S_PROJ)

    @projected_steps.setter
    def projected_steps(self, value) -> None:
        from .._compiled import adaptive_layout as ak

        self._law[ak.S_PROJ] = value

    @property
    def saturated_steps(self) -> int:
        """Steps whose torque was clipped to ``torque_limits`` (and did not adapt)."""
        from .._compiled import adaptive_layout as ak

        return self._count(ak.S_SAT)

    @saturated_steps.setter
    def saturated_steps(self, value) -> None:
        from .._compiled import adaptive_layout as ak

        self._law[ak.S_SAT] = value

    @property
    def _t_prev(self):
        from .._compiled import adaptive_layout as ak

        return float(self._law[ak.S_T_PREV]) if self._law[ak.S_HAS_PREV] else None

    @_t_prev.setter
    def _t_prev(self, t) -> None:
        from .._compiled import adaptive_layout as ak

        self._law[ak.S_HAS_PREV] = t is not None
        self._law[ak.S_T_PREV] = 0.0 if t is None else t

    @property
    def _pending(self):
        from .._compiled import adaptive_layout as ak

        return self._law[self._slots["grad"]] if self._law[ak.S_PENDING] else None

    @_pending.setter
    def _pending(self, grad) -> None:
        from .._compiled import adaptive_layout as ak

        self._law[ak.S_PENDING] = grad is not None
        if grad is not None:
            self._law[self._slots["grad"]] = grad

    def task_map(self, g) -> np.ndarray:
        """``T``, shape (k, 6): the controlled rows of the tool-frame twist as rows on the spatial twist.

        Parameters
        ----------
        g : array_like, shape (4, 4)
            Tool pose of the model.

        Returns
        -------
        numpy.ndarray, shape (k, 6)
            The identity for the full task, else the selected rows of
            ``Ad(g^-1)`` (as :meth:`chasles.control.base.TwistLaw.task_map`).
        """
        return task_map(self.task_rows, g)

    def joint_velocity(self, q, V) -> np.ndarray:
        """Joint rates that give the tool the twist ``V`` in the controlled rows: ``qd = J_t# T V``.

        With ``V = path.twist(0)`` at a start on the path, ``s = 0`` at the
        first call (the posture reference is zero at the start posture).

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint coordinates, rad or m.
        V : array_like, shape (6,)
            Spatial twist ``(omega, v)``, rad/s and m/s.

        Returns
        -------
        numpy.ndarray, shape (n,)
            ``J^-1 V`` on six joints with the full task, else the smallest
            ``|qd|`` solution (``J_t# = J_t' (J_t J_t')^-1``), rad/s (m/s).

        Raises
        ------
        ValueError
            If ``q`` or ``V`` is malformed.
        SingularConfigurationError
            If the controlled rows of the Jacobian are near-singular at ``q``
            (smallest singular value below ``threshold``).
        """
        return start_velocity(
            self.model, q, V, self.task_rows, self.threshold, name=f"{type(self).__name__}.joint_velocity"
        )

    # ------------------------------------------------------------- estimate
    @property
    def estimate(self) -> PayloadEstimate:
        """The current payload estimate (tool frame); for ``adapt="all"`` the last link's change."""
        theta = self.theta
        if self.adapt == "payload":
            p = theta[:10].copy()
        else:
            A = se3.Ad(self.model.home_pose)  # link frame -> tool frame
            delta = inertia_from_parameters(theta[self._n_inertial - 10 : self._n_inertial] - self._links[-10:])
            p = parameters_from_inertia(A.T @ delta @ A)
        m = float(p[0])
        com = p[1:4] / m if m > 1e-12 else np.zeros(3)
        Io = inertia_from_parameters(p)[:3, :3]
        Ic = Io - m * (com @ com * np.eye(3) - np.outer(com, com))
        visc = coul = None
        if self.adapt_friction:
            n = self.model.n
            visc, coul = theta[self._n_inertial : self._n_inertial + n].copy(), theta[self._n_inertial + n :].copy()
        return PayloadEstimate(m, com, Ic, p, visc, coul)

    def lyapunov(self, t: float, q, qd, true_model, true_theta, theta=None) -> float:
        """``W = s' A s / 2 + theta~' Gamma^-1 theta~ / 2`` against the true robot, J.

        Parameters
        ----------
        t : float
            Time, s.
        q, qd : array_like, shape (n,)
            The true state.
        true_model : SerialRobot
            The plant's robot (for the true mass matrix).
        true_theta : array_like
            The true value of the adapted parameters (the layout of :attr:`theta`).
        theta : array_like, optional
            The estimate to evaluate; default the current one, :attr:`theta`.

        Returns
        -------
        float
            J.
        """
        s = self.sliding_variable(t, q, qd)
        err = (self.theta if theta is None else np.asarray(theta, dtype=float)) - np.asarray(true_theta, dtype=float)
        A = dynamics.mass_matrix(true_model, np.asarray(q, dtype=float))
        return float(0.5 * s @ A @ s + 0.5 * err @ self._Gamma_inv @ err)

    def sliding_variable(self, t: float, q, qd) -> np.ndarray:
        """``s = qd - q_r`` at time ``t``, shape (n,), rad/s (m/s).

        Parameters
        ----------
        t : float
            Time, s.
        q, qd : array_like, shape (n,)
            Joint positions and rates.

        Returns
        -------
        numpy.ndarray, shape (n,)
            The sliding variable (no state is changed).
        """
        q, qd = self._state(q, qd)
        terms = self._terms_fast if self.method == "fast" else self._terms_numpy
        return terms(float(t), q, qd)[0]

    # ----------------------------------------------------------- the step
    def _state(self, q, qd):
        q, qd = np.array(q, dtype=float), np.array(qd, dtype=float)
        n = self.model.n
        if q.shape != (n,) or qd.shape != (n,) or not np.isfinite(q @ q + qd @ qd):
            # the full checks, for their messages (a finite sum is a cheap test of finiteness)
            q = self.model.check_configuration(q)
            qd = self.model.check_configuration(qd, "qd")
            if q.shape != (n,) or qd.shape != (n,):
                raise ValueError(f"q and qd must have shape ({n},), got {q.shape} and {qd.shape}")
        return q, qd

    def _solve(self, J, b, lam2):
        # J^-1 of the six-joint full task (damped least squares near a singularity).
        if lam2 == 0.0:
            return np.linalg.solve(J, b)
        return J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), b)

    def _damping2(self, q, sigma: float) -> float:
        damped = sigma < self.threshold
        if damped and self.singularity == "raise":
            raise SingularConfigurationError(
                f"the Jacobian of {self.model.name!r} is near-singular at q = {np.round(q, 6).tolist()}: "
                f"smallest singular value {sigma:.3g} < threshold {self.threshold:.3g} "
                "(pass singularity='damped' to continue with damped least squares)",
                sigma_min=sigma,
                q=q,
            )
        return self.damping**2 * (1.0 - (sigma / self.threshold) ** 2) if damped else 0.0

    def _null_rate(self, t, q, qd):
        """``(z, dz/dt)``: the null-space reference rate and its derivative (zero when none or no joint is free)."""
        if self.redundancy == 0 or self.null_space is None:
            return self._zero, self._zero
        out = self.null_space(t, q, qd)
        try:
            z, dz = (np.asarray(x, dtype=float) for x in out)
        except (TypeError, ValueError):
            raise ValueError(
                f"the null-space reference must return (z, dz/dt), two arrays of shape ({self.model.n},), got {out!r}"
            ) from None
        n = self.model.n
        if z.shape != (n,) or dz.shape != (n,) or not (np.isfinite(z).all() and np.isfinite(dz).all()):
            raise ValueError(
                f"the null-space reference must return (z, dz/dt), {n} finite joint rates each, "
                f"got {z.tolist()} and {dz.tolist()}"
            )
        return z, dz

    def _task_reference(self, t, g, V):
        """``(y_r, dy_r/dt, B, dB/dt)`` of a reduced task: the controlled rows' reference and ``B = T J`` rows."""
        p = self.path
        gd, Vd, dVd = p.pose(t), p.twist(t), p.twist_rate(t)
        lam = self.lam
        R, pt = g[:3, :3], g[:3, 3]
        w, v = V[:3], V[3:]
        wd, vd, dwd, dvd, pd = Vd[:3], Vd[3:], dVd[:3], dVd[3:], gd[:3, 3]
        y, dy = np.zeros(6), np.zeros(6)
        # the tool point: u = pd_d + lam (p_d - p), rows R' u
        dp, dpd = v + np.cross(w, pt), vd + np.cross(wd, pd)
        ddpd = dvd + np.cross(dwd, pd) + np.cross(wd, dpd)
        u, du = dpd + lam * (pd - pt), ddpd + lam * (dpd - dp)
        y[3:], dy[3:] = R.T @ u, R.T @ (du - np.cross(w, u))
        if self._angular_mode == 2:  # the approach axis a = R e_k: omega_r = a x (ad_d + lam (a_d - a))
            kx = self._free_axis
            a, ad = R[:, kx], gd[:3, kx]
            da, dad = np.cross(w, a), np.cross(wd, ad)
            ddad = np.cross(dwd, ad) + np.cross(wd, dad)
            ar, dar = dad + lam * (ad - a), ddad + lam * (dad - da)
            wr, dwr = np.cross(a, ar), np.cross(da, ar) + np.cross(a, dar)
        elif self._angular_mode == 1:  # the rotation rows of the SE(3) law (they involve rotations only)
            E = gd @ se3.inverse(g)
            e = se3.log(E)
            RE = E[:3, :3]
            Wd = RE.T @ wd
            edot = np.linalg.solve(se3_left_jacobian(e), Vd - se3.Ad(E) @ V)[:3]
            wr, dwr = Wd + lam * e[:3], RE.T @ dwd + np.cross(w, Wd) + lam * edot
        else:
            wr = dwr = np.zeros(3)
        y[:3], dy[:3] = R.T @ wr, R.T @ (dwr - np.cross(w, wr))
        return y, dy

    def _terms_numpy(self, t, q, qd):
        """``(s, a, qr, Y_links, Y_payload, sigma)`` by the readable numpy functions."""
        if not self._square:
            return self._terms_task_numpy(t, q, qd)
        model = self.model
        g = model.fk(q)
        J = model.jacobian(q)
        V = J @ qd
        E = self.path.pose(t) @ se3.inverse(g)
        e = se3.log(E)
        Vd = self.path.twist(t)
        back = se3.Ad_inv(E)
        Wd = back @ Vd
        edot = np.linalg.solve(se3_left_jacobian(e), Vd - se3.Ad(E) @ V)
        sigma = float(np.linalg.svd(J, compute_uv=False)[-1])
        lam2 = self._damping2(q, sigma)
        qr = self._solve(J, Wd + self.lam * e, lam2)
        dVr = back @ self.path.twist_rate(t) + se3.bracket(V, Wd) + self.lam * edot
        qdr = self._solve(J, dVr - model.jacobian_rate(q, qd) @ qr, lam2)
        s = qd - qr
        a = qdr - self.k * s
        Y = dynamics.slotine_li_regressor(model, q, qd, qr, a, gravity=self.gravity)
        Yp = dynamics.slotine_li_regressor(model, q, qd, qr, a, gravity=self.gravity, payload=True)
        return s, a, qr, Y, Yp, sigma

    def _terms_task_numpy(self, t, q, qd):
        """:meth:`_terms_numpy` for any joint count and task: ``q_r = z + B' mu`` (see Notes)."""
        model = self.model
        g = model.fk(q)
        J = model.jacobian(q)
        V = J @ qd
        Jdot = model.jacobian_rate(q, qd)
        if self._full:
            E = self.path.pose(t) @ se3.inverse(g)
            e = se3.log(E)
            Vd = self.path.twist(t)
            back = se3.Ad_inv(E)
            Wd = back @ Vd
            edot = np.linalg.solve(se3_left_jacobian(e), Vd - se3.Ad(E) @ V)
            y = Wd + self.lam * e
            dy = back @ self.path.twist_rate(t) + se3.bracket(V, Wd) + self.lam * edot
            B, dB = J, Jdot
        else:
            y, dy = self._task_reference(t, g, V)
            T = se3.Ad(se3.inverse(g))[self._rows]
            y, dy = y[self._rows], dy[self._rows]
            B, dB = T @ J, T @ (Jdot - se3.ad(V) @ J)
        sigma = float(np.linalg.svd(B, compute_uv=False)[-1])
        lam2 = self._damping2(q, sigma)
        z, dz = self._null_rate(t, q, qd)
        M = B @ B.T + lam2 * np.eye(len(y))
        mu = np.linalg.solve(M, y - B @ z)
        qr = z + B.T @ mu
        x = dz + dB.T @ mu
        qdr = x + B.T @ np.linalg.solve(M, dy - dB @ qr - B @ x)
        s = qd - qr
        a = qdr - self.k * s
        Y = dynamics.slotine_li_regressor(model, q, qd, qr, a, gravity=self.gravity)
        Yp = dynamics.slotine_li_regressor(model, q, qd, qr, a, gravity=self.gravity, payload=True)
        return s, a, qr, Y, Yp, sigma

    def _terms_fast(self, t, q, qd):
        """The same as :meth:`_terms_numpy` by one compiled call (numpy again near a singularity)."""
        from .._compiled import regressor_kernels as rk

        n = self.model.n
        p = self.path
        s, a, qr = np.empty(n), np.empty(n), np.empty(n)
        Y, Yp = np.empty((n, 10 * n)), np.empty((n, 10))
        path_terms = (
            np.ascontiguousarray(p.pose(t), dtype=float),
            np.ascontiguousarray(p.twist(t), dtype=float),
            np.ascontiguousarray(p.twist_rate(t), dtype=float),
            self.lam,
            self.k,
            self._gravity,
            self.threshold,
        )
        if self._square:
            sigma = rk.adaptive_terms_one(self._screws, self._home, q, qd, *path_terms, s, a, qr, Y, Yp)
        else:
            sigma = rk.adaptive_terms_task_one(
                self._screws, self._home, q, qd, *path_terms, *self._task_terms(t, q, qd), s, a, qr, Y, Yp
            )
        if sigma < self.threshold:
            return self._terms_numpy(t, q, qd)  # raises, or damps
        return s, a, qr, Y, Yp, sigma

    def _task_terms(self, t, q, qd):
        """The compiled task kernel's task arguments: rows, angular mode, free axis, ``z``, ``dz/dt``."""
        z, dz = self._null_rate(t, q, qd)
        return self._rows, self._angular_mode, self._free_axis, np.ascontiguousarray(z), np.ascontiguousarray(dz)

    def _refuse(self, t, t_prev):
        raise ValueError(
            f"{type(self).__name__}.torque called at t = {t!r} s after t = {t_prev!r} s: the law "
            "integrates its estimate between calls, so t must not decrease (call reset() before a new run; "
            "it needs sampled control, not control inside an adaptive integrator)"
        )

    def _update(self, t: float) -> None:
        """Integrate the estimate from the last call to ``t`` (explicit Euler, projected): the numpy method."""
        t_prev = self._t_prev
        if t_prev is not None and t < t_prev:
            self._refuse(t, t_prev)
        pending = self._pending
        if pending is None:
            return
        dt = t - t_prev
        if dt == 0.0:
            return
        step = -dt * (self._Gamma @ pending)
        x = self._Lall @ step
        rate = np.sqrt(x @ x) / dt
        if rate > self.max_rate:
            step *= self.max_rate / rate
            self.rate_limited_steps += 1
        theta = self.theta + step
        projected = False
        for body in self._bodies:
            projected |= body.project(theta, self.method)
        if self.adapt_friction:
            f = theta[self._n_inertial :]
            projected |= bool(np.any((f < 0) | (f > self.friction_bound)))
            theta[self._n_inertial :] = np.clip(f, 0.0, self.friction_bound)
        self.projected_steps += projected
        self.theta = theta

    def torque(self, t: float, q, qd) -> np.ndarray:
        """Joint torques for the measured state; advances the estimate to ``t`` first.

        With ``method="fast"`` the whole tick (the estimate's update, the
        desired motion of a :class:`~chasles.paths.ScrewPath`, the law, the
        torque limits and :attr:`diagnostics`) is one compiled call
        (:mod:`chasles._adaptive_kernels`).

        Parameters
        ----------
        t : float
            Time, s; not smaller than at the previous call since :meth:`reset`.
        q : array_like, shape (n,)
            Measured joint coordinates, rad or m.
        qd : array_like, shape (n,)
            Measured joint rates, rad/s or m/s.

        Returns
        -------
        numpy.ndarray, shape (n,)
            ``Ya theta_hat`` plus the known terms, N m (N).

        Raises
        ------
        ValueError
            If ``t`` is earlier than at the previous call, or ``t``, ``q``, ``qd`` are bad.
        SingularConfigurationError
            With ``singularity="raise"``, near a singular Jacobian.
        """
        fast = self._fast
        if fast is not None:  # the common case: one compiled call
            step, law, counts, n = fast
            tau = np.empty(n)
            try:
                code = step(law, t, q, qd, tau, counts)
            except TypeError:
                return self._torque_general(t, q, qd)
            if code:
                return self._compiled_failure(code, t, q, qd)
            return tau
        return self._torque_general(t, q, qd)

    def _torque_general(self, t, q, qd):
        """:meth:`torque` with input conversion, the per-call hooks, ``record`` and the numpy method."""
        t = se3.as_real(t, "t")
        if not np.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        q, qd = self._state(q, qd)
        if self.method == "fast":
            law = self._law
            if self._step is None:  # the first call after construction or reset()
                self._set_fast()
            if self._path_python:
                self._write_path(t)
            if self._null_given:
                z, dz = self._null_rate(t, q, qd)
                law[self._slots["z"]], law[self._slots["dz"]] = z, dz
            tau = np.empty(self.model.n)
            code = self._step(law, t, q, qd, tau, self.diagnostics.counts)
            if code:
                tau = self._compiled_failure(code, t, q, qd)
            if self._posture is not None:  # the posture taken from the first q, for the user to see
                self._posture.q_rest = law[self._slots["rest"]].copy()
                self._posture = None
                self._set_fast()
        else:
            self._update(t)
            tau = self._finish(t, *self._law_numpy(t, q, qd))
        if self.record:
            self.history.append((t, self.theta.copy()))
        return tau

    def _write_path(self, t) -> None:
        """``g_d(t)``, ``V_d``, ``dV_d`` of a path without a compiled form into the law's path slots."""
        from .._compiled import adaptive_layout as ak

        law, p = self._law, self.path
        law[ak.P_GD : ak.P_GD + 12] = np.asarray(p.pose(t), dtype=float)[:3].ravel()
        law[ak.P_VD : ak.P_VD + 6] = p.twist(t)
        law[ak.P_DVD : ak.P_DVD + 6] = p.twist_rate(t)

    def _compiled_failure(self, code, t, q, qd):
        """Raise the error that says why the compiled step returned ``code``; below the threshold, the numpy law."""
        from .._compiled import adaptive_layout as ak

        t = se3.as_real(t, "t")
        if not np.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        q, qd = self._state(q, qd)  # raises, naming a bad q or qd
        if code == ak.P_NOT_MONOTONIC:
            self._refuse(t, self._t_prev)
        if code == ak.P_SINGULAR:  # the estimate is updated: the numpy law raises, or damps
            return self._finish(t, *self._law_numpy(t, q, qd))
        raise RuntimeError(f"the compiled step of the adaptive law failed with code {code} at t = {t}")

    def _law_numpy(self, t, q, qd):
        """``(tau, grad, s, sigma)`` of the law by the numpy terms (before limits)."""
        s, a, _qr, Y, Yp, sigma = self._terms_numpy(t, q, qd)
        n, ni = self.model.n, self._n_inertial
        theta = self.theta
        if self.adapt == "payload":
            tau = Y @ self._links + Yp @ theta[:10]
            grad = Yp.T @ s
        else:
            tau = Y @ theta[:ni]
            grad = Y.T @ s
        tau = tau + self._armature * a
        if self.adapt_friction:
            shape = np.tanh(qd / self._cvel)
            tau = tau + theta[ni : ni + n] * qd + theta[ni + n :] * shape
            grad = np.concatenate([grad, qd * s, shape * s])
        elif self.friction:  # the model's, as dynamics.friction_torque (inlined: it is 1/3 of a step)
            tau = (
                tau + self._viscous * qd + self._coulomb * np.where(self._smooth, np.tanh(qd / self._cvel), np.sign(qd))
            )
        return tau, grad, s, sigma

    def _finish(self, t, tau, grad, s, sigma):
        """Torque limits, the pending gradient, the clock and the diagnostics of one tick."""
        adapt = self.gamma > 0 and not (self.deadzone and np.linalg.norm(s) < self.deadzone)
        if self.torque_limits is not None:
            clipped = np.clip(tau, -self.torque_limits, self.torque_limits)
            if np.any(clipped != tau):
                self.saturated_steps += 1
                adapt = False
                tau = clipped
        self._pending = grad if adapt else None
        self._t_prev = t
        self.diagnostics.record(sigma, sigma < self.threshold)
        return tau


# ------------------------------------------------------------ integral action
class IntegralScrewTrackingController(ScrewTrackingController):
    """Screw tracking with integral action on the pose error, with anti-windup.

    ``dV/dt = dV_d/dt + kv (V_d - V) + kp e + ki z``, ``dz/dt = e``, ``e =
    log(g_d g^-1)``: a constant disturbance (the weight of an unknown payload
    at a slowly changing configuration) is integrated away instead of held as
    an offset ``kp e``. Linearised, ``e''' + kv e'' + kp e' + ki e = 0``, stable
    for ``0 <= ki < kp kv`` (Routh).

    Anti-windup: each component of ``ki z`` is clamped to ``integral_limit``
    (rad/s^2 for the angular, m/s^2 for the linear part), and with
    ``torque_limits`` the integral is frozen on a step whose torque exceeds
    them (conditional integration). ``z`` is integrated between calls with the
    actual time step (explicit Euler), so ``torque`` must be called with
    non-decreasing ``t``; ``reset()`` clears it.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, any number of joints (at least six: the
        integral acts on the whole pose error, so the task is the full one),
        with inertias.
    path : chasles.paths.ScrewPath
        The desired motion.
    kp, kv : float
        As in :class:`~chasles.control.ScrewTrackingController`.
    ki : float
        Integral gain, 1/s^3, ``0 <= ki < kp kv``.
    integral_limit : float or array_like, shape (6,)
        Largest ``|ki z_j|``, rad/s^2 and m/s^2, positive.
    torque_limits : None or array_like, shape (n,)
        N m: freeze the integral when ``|tau_i|`` would exceed them.
    **options
        ``gravity``, ``friction``, ``method``, ``singularity``, ``threshold``,
        ``damping``, ``inverse``, ``null_space``, ``q_rest`` of
        :class:`~chasles.control.base.TwistLaw`.
    """

    def __init__(
        self, model, path, kp: float, kv: float, ki: float = 200.0, integral_limit=50.0, torque_limits=None, **options
    ):
        super().__init__(model, path, kp, kv, **options)
        if not self._full:
            raise ValueError(
                f"the integral law integrates the whole pose error log(g_d g^-1) and needs the full task; got "
                f"task={self.task!r} (free directions {self.free_directions}): use screw tracking for a reduced task"
            )
        self.ki = check_gain(ki, "ki")
        if self.ki >= self.kp * self.kv and self.ki > 0:
            raise ValueError(f"ki must be below kp kv = {self.kp * self.kv:g} for a stable loop, got {ki!r}")
        lim = np.broadcast_to(np.asarray(integral_limit, dtype=float), (6,)).copy()
        if not np.all(np.isfinite(lim)) or np.any(lim <= 0):
            raise ValueError(f"integral_limit must be positive and finite (one value or six), got {integral_limit!r}")
        self.integral_limit = lim
        if torque_limits is not None:
            tl = np.broadcast_to(np.asarray(torque_limits, dtype=float), (self.model.n,)).copy()
            if np.any(~(tl > 0)):
                raise ValueError(f"torque_limits must be positive (N m), got {torque_limits!r}")
            torque_limits = tl
        self.torque_limits = torque_limits
        self.reset()

    def reset(self) -> None:
        """Clear the integral, the time of the last call and the diagnostics."""
        super().reset()
        self._z = np.zeros(6)
        self._t_prev = None
        self._e_prev = None
        self._frozen = False
        self._windup = 0

    @property
    def integral(self) -> np.ndarray:
        """The integral ``z`` of the pose error, shape (6,): rad s and m s."""
        if self._law is not None and self._in_step:
            return self._law[self._z_slot].copy()
        return self._z.copy()

    @property
    def windup_steps(self) -> int:
        """Steps on which the integral was frozen or clamped since :meth:`reset`."""
        if self._law is not None and self._in_step:
            return int(self._law[self._windup_slot])
        return self._windup

    def twist_rate(self, t, g, V):
        e = self.pose_error(t, g)
        self._e_prev = e
        dV = self.path.twist_rate(t) + self.kv * (self.path.twist(t) - V) + self.kp * e
        return dV + self.ki * self._z

    def compiled_law(self, law):
        from .._compiled import law_kernels as lk

        update = super().compiled_law(law)
        # The step integrates z itself (the explicit Euler, clamp and freeze of _advance below).
        self._in_step = self.ki > 0
        if self._in_step:
            n = self.model.n
            law[lk.KI] = self.ki
            law[lk.Z_BOUND : lk.Z_BOUND + 6] = self.integral_limit / self.ki
            if self.torque_limits is not None:
                law[lk.LIMIT_TORQUE] = 1.0
                law[lk.JOINTS + 2 * n : lk.JOINTS + 3 * n] = self.torque_limits
        self._z_slot = slice(lk.INTEGRAL, lk.INTEGRAL + 6)
        self._windup_slot = lk.WINDUP
        return update

    def _advance(self, t):
        """Advance ``z`` to ``t`` (the numpy methods)."""
        if self._t_prev is not None:
            if t < self._t_prev:
                self._refuse(t, self._t_prev)
            if self._e_prev is not None and not self._frozen and self.ki > 0:
                z = self._z + (t - self._t_prev) * self._e_prev
                bound = self.integral_limit / self.ki
                clamped = np.clip(z, -bound, bound)
                self._windup += bool(np.any(clamped != z))
                self._z = clamped

    def _refuse(self, t, t_prev):
        raise ValueError(
            f"IntegralScrewTrackingController.torque called at t = {t!r} s after t = {t_prev!r} s: "
            "the integral needs non-decreasing t (call reset() before a new run; use sampled control)"
        )

    def _torque_numpy(self, t, q, qd):
        """The numpy methods: advance ``z`` to ``t``, then the law (the compiled step does both itself)."""
        t = se3.as_real(t, "t")
        if not np.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        self._advance(t)
        tau = super()._torque_numpy(t, q, qd)
        self._t_prev = t
        if self.ki > 0:  # conditional integration: freeze z after a torque beyond the limits
            self._frozen = self.torque_limits is not None and bool(np.any(np.abs(tau) > self.torque_limits))
            self._windup += self._frozen
        return tau

    def _compiled_failure(self, code, t, q, qd):
        from .._compiled import law_kernels as lk

        if code == lk.NOT_MONOTONIC:
            self._refuse(float(t), float(self._law[lk.T_PREV]))
        super()._compiled_failure(code, t, q, qd)
