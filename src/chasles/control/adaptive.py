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

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import adaptive_layout as ak
from .._compiled.layout import at
from .._docstrings import fill
from ..algorithms import dynamics
from ..errors import ArgumentError
from ..model.inertia import SpatialInertia, inertia_from_parameters, parameters_from_inertia
from ..model.robot import METHODS as MODEL_METHODS
from . import gains
from ._bodies import gain_matrices, link_bodies, payload_body
from ._checks import check_choice, check_gain, check_path, check_torque_limits
from .base import SINGULAR_THRESHOLD, TaskLaw
from .posture import Posture, check_null_space
from .tracking import ScrewTrackingController, _pack_screw_path

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath

__all__ = [
    "ADAPT_MODES",
    "AdaptiveScrewTrackingController",
    "IntegralScrewTrackingController",
    "PayloadEstimate",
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


def se3_left_jacobian(e: ArrayLike) -> np.ndarray:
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


@fill
@dataclass(frozen=True)
class PayloadEstimate:
    """The current estimate of the body held by the tool (tool frame; ``com`` zeros while the mass is zero).

    %(attrs_payload)s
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
    if not isinstance(value, np.ndarray) and hasattr(value, "mass") and hasattr(value, "com"):
        # an identified payload (chasles.identify.load / payload): mass, com and inertia about the com
        value = (value.mass, value.com, getattr(value, "inertia", None))
    if isinstance(value, tuple | list) and len(value) in (2, 3) and np.ndim(value[0]) == 0:
        body = SpatialInertia.from_mass_com_inertia(*value, name="payload_estimate")  # type: ignore[misc]  # 2 or 3 values
        return parameters_from_inertia(body.matrix)
    theta = np.asarray(value, dtype=float)
    if theta.shape != (10,) or not np.all(np.isfinite(theta)):
        raise ArgumentError(
            f"payload_estimate must be None, a SpatialInertia, (mass, com[, inertia]) or 10 parameters, got {value!r}"
        )
    return theta.copy()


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
            raise ArgumentError(
                f"the adaptive law's posture reference z = (kp (q_rest - q) + push) / kd needs kd > 0, "
                f"got kd = {posture.kd!r}"
            )
        self.posture = posture

    def reset(self) -> None:
        """Forget a rest posture taken from a measured ``q``."""
        self.posture.reset()

    def __call__(self, t: float, q: np.ndarray, qd: np.ndarray):
        """``(z, dz/dt)``, each shape (n,), rad/s and rad/s^2, at the measured ``q``, ``qd`` (``t`` unused)."""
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
    named = isinstance(null_space, str) and null_space in ("posture", "none")
    if null_space is None or named or isinstance(null_space, Posture):
        task = check_null_space(null_space, robot)  # binds a Posture to the robot's limits
        return None if task is None else _PostureRate(task)  # type: ignore[arg-type]  # a Posture for these
    if callable(null_space):  # (a string is not)
        return null_space
    raise ArgumentError(
        f"null_space must be 'posture', 'none', a Posture or a callable (t, q, qd) -> (z, dz/dt), got {null_space!r}"
    )


# ------------------------------------------------------------ the adaptive law
class _Count:
    """A count kept in the packed law array, where the compiled step updates it in place."""

    def __init__(self, slot: int, doc: str):
        self.slot = slot
        self.__doc__ = doc

    def __get__(self, ctrl, owner=None):
        return self if ctrl is None else int(ctrl._law[self.slot])

    def __set__(self, ctrl, value) -> None:
        ctrl._law[self.slot] = value


def _sliding_gains(kp, kv):
    """``(kp, kv, lam, k)``: the gains checked, and ``lam <= k`` the roots of ``x^2 - kv x + kp``."""
    kp_, kv_ = check_gain(kp, "kp"), check_gain(kv, "kv", allow_zero=False)
    disc = kv_**2 - 4.0 * kp_
    if disc < -1e-12 * kv_**2:
        raise ArgumentError(
            f"the adaptive law needs real poles, kv^2 >= 4 kp; got kp = {kp!r}, kv = {kv!r} "
            f"(e.g. kv = {2 * np.sqrt(kp_):.6g} for critical damping)"
        )
    root = np.sqrt(max(disc, 0.0))
    return kp_, kv_, 0.5 * (kv_ - root), 0.5 * (kv_ + root)


class AdaptiveScrewTrackingController(TaskLaw):
    r"""Screw tracking whose model parameters are estimated online (Slotine & Li, on SE(3)).

    The reference rates ``q_r`` come from the desired motion ``g_d(t)`` and
    the pose error ``e = log(g_d g^-1)``: ``V_r = Ad(E^-1) V_d + lam e``
    (``E = g_d g^-1``) for the full task, the controlled rows' references
    for a reduced one, and ``N z`` in the null space (the posture at the
    velocity level). With ``s = qd - q_r`` and the Slotine-Li regressor
    ``Ya = Y(q, qd, q_r, qd_r - k s)``::

        tau = Ya theta_hat (+ armature (qd_r - k s) + friction)
        d theta_hat/dt = -Gamma Ya' s      (then projected onto consistent bodies)

    ``W = s' A s / 2 + theta~' Gamma^-1 theta~ / 2`` does not increase
    (``dW/dt = -k s' A s``), so ``s -> 0``, and on ``s = 0`` the pose error
    decays as ``exp(-lam t)``. The closed loop, the Lyapunov function, the
    parameter update, the reduced tasks and physical consistency are derived
    in ``docs/theory/adaptive.md``.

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
        screw tracking's. ``kp = 100, kv = 20``
        (:data:`chasles.control.gains.KP`, ``KV``): ``lam = k = 10``.
    adapt : {"payload", "all"}
        ``"payload"``: the 10 parameters of a rigid body fixed to the tool
        (tool frame), the links as the model says; ``"all"``: the ``10 n``
        parameters of every link (the payload is then part of the last link).
    gamma : float
        Adaptation gain, kg^2/J: ``Gamma = gamma (L' L)^-1`` (default
        :data:`chasles.control.gains.GAMMA`).
    payload_estimate : None, SpatialInertia, (mass, com[, inertia]), a payload or array_like (10,)
        Initial payload estimate, tool frame; default none (zero mass). A
        payload is anything with ``mass``, ``com`` and ``inertia``, such as
        ``chasles.identify.load("payload.json")``.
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
        Their adaptation gain, (N m)^2/J (default
        :data:`chasles.control.gains.GAMMA_FRICTION`).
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
        Cancel the model's friction (when not adapted), for the period the
        torque is held as the twist laws do
        (:func:`chasles.dynamics.held_friction_torque` with the law's
        commanded acceleration ``qd_r - k s`` and its estimate's joint
        inertia; at ``qd`` outside a sampled loop). A joint that the model's
        ideal dry friction holds at rest (``qd = 0``) does not adapt the
        estimate: its friction is then any torque that keeps it there.
    method : {"compiled", "numpy"}
        Compiled kernels (:mod:`chasles._compiled.adaptive_kernels`) or the
        readable numpy reference; they agree to round-off.
    singularity : {"raise", "damped"}
        As in :class:`~chasles.control.base.TaskLaw` (damped least squares
        for ``q_r``, ``qd_r``; the proof then no longer holds exactly).
    threshold, damping : float
        As in :class:`~chasles.control.base.TaskLaw`.
    record : bool
        Keep the estimate after every step in :attr:`history`.
    task : str or sequence, optional
        The controlled tool directions, as for
        :class:`~chasles.control.base.TaskLaw` (default by joint count:
        ``"full"`` for ``n >= 6``, ``"position+axis"`` for 5 joints,
        ``"position"`` for 3-4).
    inverse : {"pseudo"}
        The generalised inverse of the reference rates: the plain
        pseudo-inverse only (its derivative needs no mass-matrix
        derivative; see the theory page); ``"dynamic"`` is refused.
    null_space : "posture", "none", Posture or callable
        The null-space reference rate ``z`` when joints are left over:
        ``"posture"`` (default: a :class:`~chasles.control.task.Posture` with
        its defaults, at the velocity level, ``z = (kp (q_rest - q) +
        push(q)) / kd``), ``"none"`` (``z = 0``: the smallest ``q_r``), a
        ``Posture``, or a callable ``(t, q, qd) -> (z, dz/dt)`` (rad/s,
        rad/s^2; ``z`` a function of ``t`` and ``q`` only and ``dz/dt`` its
        derivative along ``qd``, else the proof fails).
    q_rest : array_like, shape (n,), optional
        The posture of ``null_space="posture"`` (default: the configuration at
        the first ``torque`` call after ``reset``).
    limits : None, "robot" or Limits
        Limits kept inside each control step, as for the twist laws
        (:mod:`chasles.control.limits`; needs ``method="compiled"``): the
        law's torque, the acceleration the current estimate says it gives,
        then the same constrained step with the estimate's mass matrix
        (:mod:`chasles.control._adaptive_limits`; on a step the limits change,
        the null-space sliding variable's coupling into the task is taken out
        first). The estimate keeps adapting, but not on a step whose task the
        limits relax (as a clipped step). ``limits_log`` says what they did.

    Attributes
    ----------
    lam, k : float
        Slope of the sliding surface and gain on ``s``, 1/s.
    theta : numpy.ndarray
        The estimate: the adapted inertial parameters, then the friction
        ones when adapted.
    estimate : PayloadEstimate
        The payload that the estimate amounts to.
    history : list of (float, numpy.ndarray)
        With ``record=True``: ``(t, theta)`` after each step's update.
    rate_limited_steps, projected_steps, saturated_steps : int
        Steps whose adaptation was scaled down to ``max_rate``, whose estimate
        was projected back into the consistent set, whose torque was clipped.
    task_rows, controlled_directions, free_directions, redundancy, diagnostics
        As in :class:`~chasles.control.base.TaskLaw`.

    Notes
    -----
    With a perfect estimate and zero initial error (``e = 0``, ``V = V_d``)
    the six-joint torque is screw tracking's at every step (``s = 0``,
    ``qd_r = qdd*``); off the path the two differ by the ``C s`` term the
    proof needs. With joints left over, on ``s = 0`` the controlled rows of
    the two laws' accelerations agree, their null-space parts differ (screw
    tracking's posture acceleration ``N qdd0`` against the derivative of the
    velocity-level reference), and the torques are equal when screw tracking
    is given ``qd_r`` as its null-space acceleration
    (tests/test_adaptive_n.py).

    :meth:`torque` returns ``Ya theta_hat`` plus the known terms, N m (N),
    after advancing the estimate to ``t``; ``t`` must not be smaller than at
    the previous call since :meth:`reset` (a :class:`ValueError` otherwise,
    as for a bad ``t``, ``q`` or ``qd``). With ``method="compiled"`` the whole
    tick (the estimate's update, the desired motion of a
    :class:`~chasles.paths.ScrewPath`, the law, the torque limits and
    :attr:`diagnostics`) is one compiled call
    (:mod:`chasles._compiled.adaptive_kernels`).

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
    law_name = "adaptive screw tracking"
    methods: tuple[str, ...] = MODEL_METHODS

    rate_limited_steps = _Count(ak.S_RATE, "Steps whose adaptation was scaled down to ``max_rate``.")
    projected_steps = _Count(ak.S_PROJ, "Steps whose estimate was projected back into the consistent set.")
    saturated_steps = _Count(ak.S_SAT, "Steps whose torque was clipped to ``torque_limits`` (and did not adapt).")

    def __init__(
        self,
        model: SerialRobot,
        path: ScrewPath,
        kp: float,
        kv: float,
        adapt: str = "payload",
        gamma: float = gains.GAMMA,
        *,
        payload_estimate: Any = None,
        max_payload: float = 10.0,
        payload_radius: float = 0.3,
        mass_factor: float = 3.0,
        adapt_friction: bool = False,
        gamma_friction: float = gains.GAMMA_FRICTION,
        friction_bound: float = 100.0,
        coulomb_velocity: float = 0.01,
        max_rate: float | None = None,
        deadzone: float = 0.0,
        torque_limits: ArrayLike | None = None,
        gravity: ArrayLike = dynamics.GRAVITY,
        friction: bool = True,
        method: str = "compiled",
        singularity: str = "raise",
        threshold: float = SINGULAR_THRESHOLD,
        damping: float = gains.DAMPING,
        record: bool = False,
        task: str | Sequence[Any] | None = None,
        inverse: str = "pseudo",
        null_space: str | Posture | Callable[..., Any] = "posture",
        q_rest: ArrayLike | None = None,
        limits: Any = None,
    ) -> None:
        super().__init__(
            model, gravity=gravity, friction=friction, method=method, singularity=singularity,
            threshold=threshold, damping=damping, task=task, inverse=inverse, null_space=null_space, q_rest=q_rest,
            limits=limits,
        )  # fmt: skip
        self._estimated = None  # the estimate as a packed model, made at the first limited step
        self.path = check_path(path)
        self.kp, self.kv, self.lam, self.k = _sliding_gains(kp, kv)
        self.adapt = check_choice(adapt, ADAPT_MODES, "adapt")
        self.gamma = check_gain(gamma, "gamma")
        self.max_payload = check_gain(max_payload, "max_payload", allow_zero=False)
        self.payload_radius = check_gain(payload_radius, "payload_radius", allow_zero=False)
        self.mass_factor = check_gain(mass_factor, "mass_factor", allow_zero=False)
        if self.mass_factor < 1.0:
            raise ArgumentError(f"mass_factor must be >= 1 (the model's own links must fit), got {mass_factor!r}")
        self.adapt_friction = bool(adapt_friction)
        self.gamma_friction = check_gain(gamma_friction, "gamma_friction")
        self.friction_bound = check_gain(friction_bound, "friction_bound", allow_zero=False)
        self.coulomb_velocity = check_gain(coulomb_velocity, "coulomb_velocity", allow_zero=False)
        self.max_rate = 10.0 * self.max_payload if max_rate is None else check_gain(max_rate, "max_rate", False)
        self.deadzone = check_gain(deadzone, "deadzone")
        self.torque_limits = check_torque_limits(torque_limits, self.model.n)
        self.record = bool(record)
        angular = [i for i in self.task_rows if i < 3]
        # The angular reference: 0 none, 1 the SE(3) law's rows, 2 the approach axis (free_axis).
        self._angular_mode = 2 if len(angular) == 2 else (1 if angular else 0)
        self._free_axis = next((i for i in range(3) if i not in angular), -1) if len(angular) == 2 else -1
        self._setup(_payload_parameters(payload_estimate))
        self.reset()

    def _check_inverse(self, inverse) -> str:
        if inverse != "pseudo":
            raise ArgumentError(
                f"inverse must be 'pseudo' for the adaptive law, got {inverse!r}: its reference rates q_r use "
                "J_t' (J_t J_t')^-1, whose derivative needs no mass-matrix derivative (see "
                "docs/theory/adaptive.md)"
            )
        return inverse

    def _null_task(self, null_space):
        return _null_reference(null_space, self.model)

    # ------------------------------------------------------------- set-up
    def _setup(self, payload0: np.ndarray) -> None:
        """The model's arrays, the adapted bodies, the initial estimate and the gain matrices."""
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
        if self.adapt == "payload":
            self._bodies, theta0 = payload_body(payload0, self.payload_radius, self.max_payload, self.gamma)
        else:
            self._bodies, theta0 = link_bodies(
                self._links, payload0, model.home_pose, self.gamma, self.max_payload, self.payload_radius,
                self.mass_factor,
            )  # fmt: skip
        self._n_inertial = len(theta0)
        if self.adapt_friction:
            f0 = np.concatenate([model.viscous, model.coulomb]) if self.friction else np.zeros(2 * n)
            theta0 = np.concatenate([theta0, np.minimum(f0, self.friction_bound)])
        theta0 = np.array(theta0, dtype=float)
        for body in self._bodies:
            body.project(theta0)
        self._theta0 = theta0
        friction_gain = self.gamma_friction if self.adapt_friction else None
        self._Gamma, self._Lall = gain_matrices(self._bodies, len(theta0), self._n_inertial, friction_gain)
        self._friction_mode = 2 if self.adapt_friction else (1 if self.friction else 0)
        # Gamma^-1 for the Lyapunov function (zero gains: that block is not adapted).
        self._Gamma_inv = np.linalg.pinv(self._Gamma) if self.gamma else np.zeros_like(self._Gamma)

    def reset(self) -> None:
        """Return to the initial estimate and forget the time of the last call and the diagnostics."""
        super().reset()
        #: With ``record=True``: ``(t, theta)`` after each step's update.
        self.history: list[tuple[float, np.ndarray]] = []
        self._pack()

    # ------------------------------------------------------ the packed law
    def _pack(self) -> None:
        """Pack the law and its state into one array (the layout of :mod:`chasles._compiled.adaptive_layout`).

        Both methods keep the estimate, the pending gradient, the clock and the
        counters there; ``"compiled"`` hands the array to one compiled call per
        :meth:`torque`.
        """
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
            law[ob + ak.B_START], law[ob + ak.B_LENGTH] = body.start, body.length
            law[ob + ak.B_LOW], law[ob + ak.B_TOTAL] = body.low, body.total
            law[ob + ak.B_GAMMA : ob + ak.B_GAMMA + 100] = body.gamma.ravel()
            law[ob + ak.B_L : ob + ak.B_L + 100] = body.L.ravel()
        law[o_theta : o_theta + m] = self._theta0
        self._path_python = self._pack_path(law)
        self._pack_null(law, slice(o_rest, o_rest + n), slice(o_plo, o_plo + n), slice(o_phi, o_phi + n))
        self._law = law
        self._step: Callable[..., int] | None = None  # the compiled step, imported at the first compiled call
        self._fast: tuple[Callable[..., int], np.ndarray, np.ndarray, int] | None = None
        self._slots = {
            "theta": slice(o_theta, o_theta + m),
            "grad": slice(o_grad, o_grad + m),
            "rest": slice(o_rest, o_rest + n),
            "z": slice(o_z, o_z + n),
            "dz": slice(o_dz, o_dz + n),
        }

    def _pack_path(self, law) -> bool:
        """Pack a :class:`~chasles.paths.ScrewPath` for the step; whether the path needs Python at every call."""
        if _pack_screw_path(law, self.path, ak.P_TIMING, ak.P_DURATION, ak.P_ACCELERATION, ak.P_SCREW, ak.P_START):
            law[ak.A_PATH] = 1.0
            return False
        return True  # g_d, V_d, dV_d written before each call (_write_path)

    def _pack_null(self, law, rest, lower, upper) -> None:
        """Pack the null-space reference: none, the posture (its gains, limits and rest), or a given one."""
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
                law[lower], law[upper] = p._lo, p._hi
            if p.q_rest is not None:
                law[rest] = p.q_rest
                law[ak.S_REST_SET] = 1.0
            else:
                self._posture = p  # given the q_rest the step takes from the first q
        else:
            law[ak.A_NULL] = ak.NULL_GIVEN
            self._null_given = True

    def _set_fast(self) -> None:
        """What the common case of :meth:`torque` needs, in one tuple (``None``: per-call Python hooks)."""
        self._fast = None
        if self.method != "compiled":
            return
        from .._compiled import adaptive_kernels, jit_cache

        # six joints and the full task: the step without the reduced task's reference (a shorter cold compile)
        self._step = jit_cache.compiled(adaptive_kernels, adaptive_kernels.STEP_KERNEL[self._square])
        hooks = self._path_python or self._null_given or self._posture is not None or self.record
        hooks = hooks or self.limits is not None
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

    @property
    def _t_prev(self):
        return float(self._law[ak.S_T_PREV]) if self._law[ak.S_HAS_PREV] else None

    @_t_prev.setter
    def _t_prev(self, t) -> None:
        self._law[ak.S_HAS_PREV] = t is not None
        self._law[ak.S_T_PREV] = 0.0 if t is None else t

    @property
    def _pending(self):
        return self._law[self._slots["grad"]] if self._law[ak.S_PENDING] else None

    @_pending.setter
    def _pending(self, grad) -> None:
        self._law[ak.S_PENDING] = grad is not None
        if grad is not None:
            self._law[self._slots["grad"]] = grad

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

    def lyapunov(
        self,
        t: float,
        q: ArrayLike,
        qd: ArrayLike,
        true_model: SerialRobot,
        true_theta: ArrayLike,
        theta: ArrayLike | None = None,
    ) -> float:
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

    def sliding_variable(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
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
        terms = self._terms_compiled if self.method == "compiled" else self._terms_numpy
        return terms(float(t), q, qd)[0]

    # ------------------------------------------------- the reference rates
    def _solve(self, J, b, lam2):
        # J^-1 of the six-joint full task (damped least squares near a singularity).
        if lam2 == 0.0:
            return np.linalg.solve(J, b)
        return J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), b)

    def _null_rate(self, t, q, qd):
        """``(z, dz/dt)``: the null-space reference rate and its derivative (zero when none or no joint is free)."""
        if self.redundancy == 0 or self.null_space is None:
            return self._zero, self._zero
        out = self.null_space(t, q, qd)
        try:
            z, dz = (np.asarray(x, dtype=float) for x in out)
        except (TypeError, ValueError):
            raise ArgumentError(
                f"the null-space reference must return (z, dz/dt), two arrays of shape ({self.model.n},), got {out!r}"
            ) from None
        n = self.model.n
        if z.shape != (n,) or dz.shape != (n,) or not (np.isfinite(z).all() and np.isfinite(dz).all()):
            raise ArgumentError(
                f"the null-space reference must return (z, dz/dt), {n} finite joint rates each, "
                f"got {z.tolist()} and {dz.tolist()}"
            )
        return z, dz

    def _pose_reference(self, t, g, V):
        """``(V_r, dV_r/dt)`` of the full task: ``V_r = Ad(E^-1) V_d + lam e``, ``E = g_d g^-1``, ``e = log E``."""
        p = self.path
        E = p.pose(t) @ se3.inverse(g)
        e = se3.log(E)
        Vd = p.twist(t)
        back = se3.Ad_inv(E)
        Wd = back @ Vd
        edot = np.linalg.solve(se3_left_jacobian(e), Vd - se3.Ad(E) @ V)
        return Wd + self.lam * e, back @ p.twist_rate(t) + se3.bracket(V, Wd) + self.lam * edot

    def _task_reference(self, t, g, V):
        """``(y_r, dy_r/dt)``, each (6,), of a reduced task: the tool-frame rows' reference (its rows are kept)."""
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

    def _regressors(self, q, qd, qr, qdr, sigma):
        """``(s, a, qr, Y_links, Y_payload, sigma)`` from the reference rates: ``s = qd - q_r``, ``a = qd_r - k s``."""
        s = qd - qr
        a = qdr - self.k * s
        Y = dynamics.slotine_li_regressor(self.model, q, qd, qr, a, gravity=self.gravity, method="numpy")
        Yp = dynamics.slotine_li_regressor(self.model, q, qd, qr, a, gravity=self.gravity, payload=True, method="numpy")
        return s, a, qr, Y, Yp, sigma

    def _terms_numpy(self, t, q, qd):
        """``(s, a, qr, Y_links, Y_payload, sigma)`` by the readable numpy functions."""
        if not self._square:
            return self._terms_task_numpy(t, q, qd)
        model = self.model
        J = model.jacobian(q)
        Vr, dVr = self._pose_reference(t, model.fk(q), J @ qd)
        sigma = float(np.linalg.svd(J, compute_uv=False)[-1])
        lam2 = self._damping2(q, sigma)
        qr = self._solve(J, Vr, lam2)
        qdr = self._solve(J, dVr - model.jacobian_rate(q, qd) @ qr, lam2)
        return self._regressors(q, qd, qr, qdr, sigma)

    def _terms_task_numpy(self, t, q, qd):
        """:meth:`_terms_numpy` for any joint count and task: ``q_r = z + B' mu`` (docs/theory/adaptive.md)."""
        model = self.model
        g = model.fk(q)
        J = model.jacobian(q)
        V = J @ qd
        Jdot = model.jacobian_rate(q, qd)
        if self._full:
            y, dy = self._pose_reference(t, g, V)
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
        return self._regressors(q, qd, qr, qdr, sigma)

    def _terms_compiled(self, t, q, qd):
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

    # ----------------------------------------------------------- the step
    def _refuse(self, t, t_prev):
        # A plain ValueError, not a ChaslesError: chasles.simulate ends a run at a ChaslesError from the
        # law (a singularity, a state it refuses) and reports it, but a decreasing clock is a misuse of
        # the law (continuous control) that must reach the caller.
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

    def torque(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        # Controller.torque's contract; advances the estimate to t first (see the class docstring's Notes)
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
        t = self._time(t)
        q, qd = self._state(q, qd)
        if self.method == "compiled":
            tau = self._tick_compiled(t, q, qd)
            if self.limits is not None:
                from ._adaptive_limits import limited_torque

                tau = limited_torque(self, t, q, qd, tau)
        else:
            self._update(t)
            tau = self._finish(t, *self._law_numpy(t, q, qd))
        if self.record:
            self.history.append((t, self.theta.copy()))
        return tau

    def _tick_compiled(self, t, q, qd):
        """One compiled tick with the Python hooks: the path, the null-space reference, the posture's first ``q``."""
        law = self._law
        if self._step is None:  # the first call after construction or reset()
            self._set_fast()
        if self._path_python:
            self._write_path(t)
        if self._null_given:
            z, dz = self._null_rate(t, q, qd)
            law[self._slots["z"]], law[self._slots["dz"]] = z, dz
        tau = np.empty(self.model.n)
        code = self._step(law, t, q, qd, tau, self.diagnostics.counts)  # type: ignore[misc]  # set by _set_fast
        if code:
            tau = self._compiled_failure(code, t, q, qd)
        if self._posture is not None:  # the posture taken from the first q, for the user to see
            self._posture.q_rest = law[self._slots["rest"]].copy()
            self._posture = None
            self._set_fast()
        return tau

    def _write_path(self, t) -> None:
        """``g_d(t)``, ``V_d``, ``dV_d`` of a path without a compiled form into the law's path slots."""
        law, p = self._law, self.path
        law[ak.P_GD : ak.P_GD + 12] = np.asarray(p.pose(t), dtype=float)[:3].ravel()
        law[ak.P_VD : ak.P_VD + 6] = p.twist(t)
        law[ak.P_DVD : ak.P_DVD + 6] = p.twist_rate(t)

    def _compiled_failure(self, code, t, q, qd):
        """Raise the error that says why the compiled step returned ``code``; below the threshold, the numpy law."""
        t = self._time(t)
        q, qd = self._state(q, qd)  # raises, naming a bad q or qd
        if code == ak.P_NOT_MONOTONIC:
            self._refuse(t, self._t_prev)
        if code == ak.P_SINGULAR:  # the estimate is updated: the numpy law raises, or damps
            return self._finish(t, *self._law_numpy(t, q, qd))
        self._refuse_overflow(code, t, q, qd)
        raise RuntimeError(f"the compiled step of the adaptive law failed with code {code} at t = {t}")

    def _law_numpy(self, t, q, qd):
        """``(tau, grad, s, sigma)`` of the law by the numpy terms (before limits)."""
        s, a, _qr, Y, Yp, sigma = self._terms_numpy(t, q, qd)
        n, ni = self.model.n, self._n_inertial
        theta = self.theta
        # a joint held at rest by the model's ideal dry friction tells nothing about theta~ (the kernel's
        # _torque_and_gradient says why): it does not adapt the estimate
        stuck = (self._friction_mode == 1) & (qd == 0.0) & (self._coulomb > 0) & ~self._smooth
        s_adapt = np.where(stuck, 0.0, s)
        if self.adapt == "payload":
            tau = Y @ self._links + Yp @ theta[:10]
            grad = Yp.T @ s_adapt
        else:
            tau = Y @ theta[:ni]
            grad = Y.T @ s_adapt
        tau = tau + self._armature * a
        if self.adapt_friction:
            shape = np.tanh(qd / self._cvel)
            tau = tau + theta[ni : ni + n] * qd + theta[ni + n :] * shape
            grad = np.concatenate([grad, qd * s, shape * s])
        elif self.friction:  # the model's, for the period the torque is held (0: the friction at qd)
            previous, last = self._t_prev, float(self._law[ak.S_HOLD_DT])
            dt = t - previous if previous is not None and t > previous else 0.0
            self._law[ak.S_HOLD_DT] = dt
            h = dt if dt > 0 and last > 0 and abs(dt - last) <= 1e-3 * last else 0.0
            inertia = self._joint_inertias(q) if h > 0 else None
            tau = tau + dynamics.held_friction_torque(self.model, q, qd, a, h, joint_inertia=inertia)
        return tau, grad, s, sigma

    def _joint_inertias(self, q):
        """Each joint's inertia ``A_ii(q)`` by the estimate (links and payload) plus the armature, shape (n,).

        Column ``i`` of ``A`` is ``Ya theta_hat`` at ``qd = q_r = 0``, ``a = e_i``, no gravity.
        """
        n, theta = self.model.n, self.theta
        qs, zero, unit = np.broadcast_to(q, (n, n)), np.zeros((n, n)), np.eye(n)
        Y = dynamics.slotine_li_regressor(self.model, qs, zero, zero, unit, gravity=np.zeros(3), method="numpy")
        if self.adapt == "payload":
            Yp = dynamics.slotine_li_regressor(
                self.model, qs, zero, zero, unit, gravity=np.zeros(3), payload=True, method="numpy"
            )
            columns = Y @ self._links + Yp @ theta[:10]
        else:
            columns = Y @ theta[: self._n_inertial]
        return np.diagonal(columns) + self._armature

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
        Integral gain, 1/s^3, ``0 <= ki < kp kv`` (default
        :data:`chasles.control.gains.KI`).
    integral_limit : float or array_like, shape (6,)
        Largest ``|ki z_j|``, rad/s^2 and m/s^2, positive (default
        :data:`chasles.control.gains.INTEGRAL_LIMIT`).
    torque_limits : None or array_like, shape (n,)
        N m: freeze the integral when ``|tau_i|`` would exceed them.
    **options
        ``gravity``, ``friction``, ``method``, ``singularity``, ``threshold``,
        ``damping``, ``inverse``, ``null_space``, ``q_rest`` of
        :class:`~chasles.control.base.TwistLaw`.
    """

    def __init__(
        self,
        model: SerialRobot,
        path: ScrewPath,
        kp: float,
        kv: float,
        ki: float = gains.KI,
        integral_limit: float | ArrayLike = gains.INTEGRAL_LIMIT,
        torque_limits: ArrayLike | None = None,
        **options: Any,
    ) -> None:
        super().__init__(model, path, kp, kv, **options)
        if not self._full:
            raise ArgumentError(
                f"the integral law integrates the whole pose error log(g_d g^-1) and needs the full task; got "
                f"task={self.task!r} (free directions {self.free_directions}): use screw tracking for a reduced task"
            )
        self.ki = check_gain(ki, "ki")
        if self.ki >= self.kp * self.kv and self.ki > 0:
            raise ArgumentError(f"ki must be below kp kv = {self.kp * self.kv:g} for a stable loop, got {ki!r}")
        lim = np.broadcast_to(np.asarray(integral_limit, dtype=float), (6,)).copy()
        if not np.all(np.isfinite(lim)) or np.any(lim <= 0):
            raise ArgumentError(
                f"integral_limit must be positive and finite (one value or six), got {integral_limit!r}"
            )
        self.integral_limit = lim
        self.torque_limits = check_torque_limits(torque_limits, self.model.n)
        self.reset()

    def reset(self) -> None:
        """Clear the integral, the time of the last call and the diagnostics."""
        super().reset()
        self._z = np.zeros(6)
        self._t_prev = None
        self._e_prev: np.ndarray | None = None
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

    def twist_rate(self, t: float, g: np.ndarray | None, V: np.ndarray) -> np.ndarray:
        e = self.pose_error(t, g)  # type: ignore[arg-type]  # needs_pose: g given
        self._e_prev = e
        dV = self.path.twist_rate(t) + self.kv * (self.path.twist(t) - V) + self.kp * e
        return dV + self.ki * self._z

    def compiled_law(self, law: np.ndarray) -> Callable[..., Any] | None:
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
                limits = at(lk.TORQUE_LIMITS, n)
                law[limits : limits + n] = self.torque_limits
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
        raise ValueError(  # not a ChaslesError, as the adaptive law's (chasles.simulate must not swallow it)
            f"IntegralScrewTrackingController.torque called at t = {t!r} s after t = {t_prev!r} s: "
            "the integral needs non-decreasing t (call reset() before a new run; use sampled control)"
        )

    def _torque_numpy(self, t, q, qd):
        """The numpy methods: advance ``z`` to ``t``, then the law (the compiled step does both itself)."""
        t = self._time(t)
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
