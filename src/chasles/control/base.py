"""The controller protocol and the one torque computation every twist law shares.

A twist law commands a rate of change ``dV*/dt`` of the tool's spatial twist.
Its torque is the model's inverse dynamics at the joint acceleration that
realises it::

    qdd* = J^-1 (dV*/dt - Jdot qd),      tau = ID(q, qd, qdd*)

(O(n) recursive Newton-Euler plus one solve: the ``"fast"`` method with the
compiled kernels of :mod:`chasles.fast`, the ``"numpy"`` method with the
readable ones), or, the same number written as in the paper (the ``"tensor"``
method)::

    tau = B[qd, qd] + C + friction + A (J^-1 dV*/dt - Gamma[qd, qd])

With a perfect model the closed loop is then exactly ``dV/dt = dV*/dt``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from .. import dynamics, geometry, se3
from ..errors import SingularConfigurationError
from ..robot import SerialRobot

__all__ = ["METHODS", "SINGULARITY_MODES", "SINGULAR_THRESHOLD", "Controller", "Diagnostics", "TwistLaw"]

#: Smallest singular value of ``J`` (units of J: 1 and m) below which the
#: twist laws treat the configuration as singular: raise, or damp.
SINGULAR_THRESHOLD = 1e-3
#: How a twist law computes its torque: ``"fast"`` (compiled kernels of
#: :mod:`chasles.fast`), ``"numpy"`` (the same steps with the readable numpy
#: functions) or ``"tensor"`` (the paper's ``A``, ``B``, ``C``, ``Gamma`` form).
METHODS = ("fast", "numpy", "tensor")
#: What a twist law does near a singular Jacobian.
SINGULARITY_MODES = ("raise", "damped")


@runtime_checkable
class Controller(Protocol):
    """The protocol of every controller: ``torque(t, q, qd) -> tau`` and ``reset()``."""

    model: SerialRobot

    def torque(self, t: float, q, qd) -> np.ndarray:
        """Joint torques for the measured state at time ``t``.

        Parameters
        ----------
        t : float
            Time, s.
        q : array_like, shape (6,)
            Measured joint coordinates, rad or m.
        qd : array_like, shape (6,)
            Measured joint rates, rad/s or m/s.

        Returns
        -------
        numpy.ndarray, shape (6,)
            Joint torques, N m (N for prismatic joints).
        """
        ...

    def reset(self) -> None:
        """Forget any state kept between calls, before a new run."""
        ...


@dataclass
class Diagnostics:
    """What a controller saw, updated on every ``torque`` call.

    Attributes
    ----------
    steps : int
        Calls of ``torque`` since the last ``reset``.
    sigma_min : float
        Smallest singular value of ``J`` at the last call.
    lowest_sigma_min : float
        The lowest seen since ``reset``.
    damped_steps : int
        Calls that used damped least squares (``singularity="damped"``).
    """

    steps: int = 0
    sigma_min: float = np.nan
    lowest_sigma_min: float = np.inf
    damped_steps: int = 0

    def record(self, sigma: float, damped: bool) -> None:
        """Count one ``torque`` call.

        Parameters
        ----------
        sigma : float
            Smallest singular value of ``J`` at that call.
        damped : bool
            Whether the call used damped least squares.
        """
        self.steps += 1
        self.sigma_min = float(sigma)
        self.lowest_sigma_min = min(self.lowest_sigma_min, float(sigma))
        self.damped_steps += bool(damped)


def check_model(model) -> SerialRobot:
    """The model a controller needs: a 6-joint robot with inertias."""
    if not isinstance(model, SerialRobot):
        raise ValueError(f"model must be a SerialRobot, got {type(model).__name__}")
    if not model.has_dynamics:
        raise ValueError(f"model {model.name!r} has no link inertias; a controller needs its dynamics")
    if model.n != 6:
        raise ValueError(
            f"model {model.name!r} has {model.n} joints; the twist laws need J^-1, which exists only for 6 joints"
        )
    return model


def check_path(path):
    """A desired motion: anything with ``pose(t)``, ``twist(t)`` and ``twist_rate(t)``."""
    for attr in ("pose", "twist", "twist_rate"):
        if not callable(getattr(path, attr, None)):
            raise ValueError(f"path must have pose(t), twist(t) and twist_rate(t); {path!r} has no {attr}")
    return path


def check_gain(value, name: str, allow_zero: bool = True) -> float:
    """A finite, non-negative (or positive) gain as a float."""
    x = se3.as_real(value, name)  # refuses None, strings, complex and bools, naming the gain
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        expected = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a finite {expected} number, got {value!r}")
    return x


class TwistLaw:
    """Base of every controller that commands ``dV*/dt`` (see the module docstring).

    Parameters
    ----------
    model : SerialRobot
        The controller's model of the robot, 6 joints, with inertias.
    gravity : array_like, shape (3,)
        The gravity the model assumes, m/s^2, base frame.
    friction : bool
        Cancel the model's friction.
    method : {"fast", "numpy", "tensor"}
        How the torque is computed (see :data:`METHODS`; they agree to round-off).
    singularity : {"raise", "damped"}
        Below ``threshold``: raise :class:`~chasles.SingularConfigurationError`,
        or solve ``J qdd = ...`` by damped least squares with damping
        ``damping * sqrt(1 - (sigma_min / threshold)^2)`` (zero at the
        threshold, so the law is continuous) and count it in
        :attr:`diagnostics`.
    threshold : float
        Singular-value threshold, default :data:`SINGULAR_THRESHOLD`.
    damping : float
        Largest damping of the damped mode.
    """

    #: Whether :meth:`twist_rate` needs the tool pose ``g``.
    needs_pose = False

    def __init__(
        self,
        model,
        *,
        gravity=dynamics.GRAVITY,
        friction: bool = True,
        method: str = "fast",
        singularity: str = "raise",
        threshold: float = SINGULAR_THRESHOLD,
        damping: float = 0.05,
    ):
        self.model = check_model(model)
        self.gravity = dynamics._check_gravity(gravity)
        self.friction = bool(friction)
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {method!r}")
        if singularity not in SINGULARITY_MODES:
            raise ValueError(f"singularity must be one of {SINGULARITY_MODES}, got {singularity!r}")
        self.method = method
        self.singularity = singularity
        self.threshold = check_gain(threshold, "threshold", allow_zero=False)
        self.damping = check_gain(damping, "damping", allow_zero=False)
        self.diagnostics = Diagnostics()

    def reset(self) -> None:
        """Forget the diagnostics (the twist laws keep no other state)."""
        self.diagnostics = Diagnostics()

    def twist_rate(self, t: float, g, V: np.ndarray) -> np.ndarray:
        """The commanded ``dV*/dt`` (6,) at time ``t``, tool pose ``g``, twist ``V``.

        Parameters
        ----------
        t : float
            Time, s.
        g : numpy.ndarray, shape (4, 4), or None
            Tool pose of the model at the measured ``q``; ``None`` when the law
            does not need it (class attribute ``needs_pose`` false).
        V : numpy.ndarray, shape (6,)
            Tool spatial twist ``J(q) qd``, ``(omega, v)``, rad/s and m/s.

        Returns
        -------
        numpy.ndarray, shape (6,)
            Commanded rate of the spatial twist, rad/s^2 and m/s^2.
        """
        raise NotImplementedError

    def affine_twist_rate(self, t: float):
        """``(r, k)`` with ``dV*/dt = r - k V`` if the law is affine in ``V`` alone, else ``None``.

        The compiled path then forms ``V`` inside the kernel, in one call.

        Parameters
        ----------
        t : float
            Time, s.

        Returns
        -------
        tuple of (numpy.ndarray, float), or None
            ``r``, shape (6,), rad/s^2 and m/s^2, and the gain ``k``, 1/s;
            ``None`` for a law that needs the pose or is not affine in ``V``.
        """
        return None

    def _state(self, q, qd):
        # Copies: writable float64 arrays are what the compiled kernels take
        # directly (a read-only one, e.g. a named configuration, is slow there).
        # se3.as_real_array refuses complex (np.array(q, float) would drop the imaginary part).
        q = np.array(se3.as_real_array(q, "q"), dtype=float)
        qd = np.array(se3.as_real_array(qd, "qd"), dtype=float)
        if self.method != "fast":  # the compiled kernels check finiteness themselves
            q = self.model.check_configuration(q)  # raises, naming the bad value
            qd = self.model.check_configuration(qd, "qd")
        if q.shape != (6,) or qd.shape != (6,):
            raise ValueError(f"q and qd must have shape (6,), got {q.shape} and {qd.shape}")
        return q, qd

    def torque(self, t: float, q, qd) -> np.ndarray:
        """Joint torques, shape (6,), N m, at time ``t`` (s) for the measured ``q``, ``qd``.

        Parameters
        ----------
        t : float
            Time, s.
        q : array_like, shape (6,)
            Measured joint coordinates, rad or m.
        qd : array_like, shape (6,)
            Measured joint rates, rad/s or m/s.

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``ID(q, qd, qdd*)`` of the model, N m (N for prismatic joints).

        Raises
        ------
        SingularConfigurationError
            With ``singularity="raise"``, when the smallest singular value of
            ``J(q)`` is below ``threshold``.
        """
        q, qd = self._state(q, qd)
        if self.method != "fast":
            J = self.model.jacobian(q)
            g = self.model.fk(q) if self.needs_pose else None
            dV = self.twist_rate(float(t), g, J @ qd)
            return self.torque_for_twist_rate(q, qd, J, dV)
        from .. import fast

        model = self.model
        affine = self.affine_twist_rate(float(t))
        if affine is None:
            g = fast.fk(model, q) if self.needs_pose else None
            rate, gain = self.twist_rate(float(t), g, fast.jacobian(model, q) @ qd), 0.0
        else:
            rate, gain = affine
        tau, sigma = fast.twist_control_torque(
            model, q, qd, rate, gravity=self.gravity, friction=self.friction, twist_gain=gain
        )
        sigma = float(sigma)
        damped = sigma < self.threshold
        if damped:
            self._check_singular(q, sigma)
            lam = self.damping * np.sqrt(1.0 - (sigma / self.threshold) ** 2)
            tau, _ = fast.twist_control_torque(
                model, q, qd, rate, gravity=self.gravity, friction=self.friction, damping=lam, twist_gain=gain
            )
        self.diagnostics.record(sigma, damped)
        return tau

    def _check_singular(self, q, sigma):
        if self.singularity == "raise":
            raise SingularConfigurationError(
                f"the Jacobian of {self.model.name!r} is near-singular at q = {np.round(q, 6).tolist()}: "
                f"smallest singular value {sigma:.3g} < threshold {self.threshold:.3g} "
                "(pass singularity='damped' to continue with damped least squares)",
                sigma_min=sigma,
                q=q,
            )

    def torque_for_twist_rate(self, q, qd, J, dV) -> np.ndarray:
        """The torque that makes ``dV/dt = dV`` for the model at ``(q, qd)``, by numpy.

        The readable reference of the ``"numpy"`` and ``"tensor"`` methods.

        Parameters
        ----------
        q : numpy.ndarray, shape (6,)
            Joint coordinates, rad or m.
        qd : numpy.ndarray, shape (6,)
            Joint rates, rad/s or m/s.
        J : numpy.ndarray, shape (6, 6)
            Spatial Jacobian of the model at ``q``.
        dV : numpy.ndarray, shape (6,)
            Commanded rate of the tool's spatial twist, rad/s^2 and m/s^2.

        Returns
        -------
        numpy.ndarray, shape (6,)
            Joint torques, N m (N for prismatic joints).

        Raises
        ------
        SingularConfigurationError
            With ``singularity="raise"``, when the smallest singular value of
            ``J`` is below ``threshold``.
        """
        model = self.model
        sigma = float(np.linalg.svd(J, compute_uv=False)[-1])
        damped = sigma < self.threshold
        if damped:
            self._check_singular(q, sigma)
        self.diagnostics.record(sigma, damped)
        jdqd = model.jacobian_rate(q, qd) @ qd
        if damped:
            lam2 = self.damping**2 * (1.0 - (sigma / self.threshold) ** 2)
            qdd = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), dV - jdqd)
        else:
            qdd = np.linalg.solve(J, dV - jdqd)
        if self.method == "numpy":
            return dynamics.inverse_dynamics(model, q, qd, qdd, gravity=self.gravity, friction=self.friction)
        # The paper's form: B[qd, qd] + C + A (J^-1 dV - Gamma[qd, qd]). Damped,
        # there is no J^-1 and no Gamma; A qdd* is the same term by definition.
        A = dynamics.mass_matrix(model, q)
        B = dynamics.coriolis_tensor(model, q)
        C = dynamics.gravity_torque(model, q, gravity=self.gravity)
        if damped:
            inertial = A @ qdd
        else:
            Gamma = geometry.christoffel(model, q, tol=0.0)
            inertial = A @ (np.linalg.solve(J, dV) - np.einsum("ijk,j,k->i", Gamma, qd, qd))
        tau = np.einsum("ijk,j,k->i", B, qd, qd) + C + inertial
        if self.friction:
            tau = tau + dynamics.friction_torque(model, qd)
        return tau
