"""Tracking an excitation: joint-space inverse dynamics with PD, and the run on a plant."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ...algorithms import dynamics
from ...caps import ARRAY_MAX_MAGNITUDE
from ...control import gains
from ...control._checks import check_gain, check_law_state, check_law_time, check_model
from ...errors import ArgumentError, ArgumentTypeError
from ..closed_loop import SimulationResult, simulate
from .fourier import Excitation

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.sim.plants.protocol import Plant

__all__ = ["ExcitationTracker", "run_excitation"]


class ExcitationTracker:
    """``tau = ID(q, qd, a) + floor a``, ``a = qdd_d + kv (qd_d - qd) + kp (q_d - q)``, along an :class:`Excitation`.

    The model need not carry the payload: the tracking error it leaves does
    not matter to the identification, which uses the measured motion. The
    ``floor`` inertia added to every joint keeps the stiffness of a wrist
    joint, whose own inertia is tiny in the model, high enough to hold the
    unknown payload's weight (at ``kp = 1600``, ``floor = 0.01``: 16 N m/rad
    or more). The damping ``kv`` is low for the same reason turned round:
    ``(M_jj + floor) kv`` acts on the true inertia, which for a light
    payload on a wrist joint is little more than the model's (1e-4 kg m^2
    on the FR3's last joint), and under a 1 ms hold a damping beyond about
    ``2 M_jj / period`` diverges.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, with inertias.
    reference : Excitation
        The joint trajectory.
    kp : float
        1/s^2.
    kv : float
        1/s.
    floor : float
        kg m^2 (kg for a prismatic joint), >= 0.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    friction : bool
        Add the model's friction at the measured ``qd``.
    """

    def __init__(
        self,
        model: SerialRobot,
        reference: Excitation,
        kp: float = gains.EXCITATION_KP,
        kv: float = gains.EXCITATION_KV,
        floor: float = gains.EXCITATION_FLOOR,
        gravity: ArrayLike = dynamics.GRAVITY,
        friction: bool = True,
    ) -> None:
        self.model = check_model(model)
        if not isinstance(reference, Excitation):
            raise ArgumentTypeError(f"reference must be an Excitation, got {type(reference).__name__}")
        self.reference = reference
        self.kp, self.kv = check_gain(kp, "kp"), check_gain(kv, "kv")
        if not (isinstance(floor, int | float) and 0 <= floor <= ARRAY_MAX_MAGNITUDE):  # 1e308: inf torques
            raise ArgumentError(
                f"floor must be an inertia >= 0 in kg m^2, at most {ARRAY_MAX_MAGNITUDE:g}, got {floor!r}"
            )
        self.floor = float(floor)
        self.gravity = dynamics._check_gravity(gravity)
        self.friction = bool(friction)

    def reset(self) -> None:
        """Nothing is kept between calls."""

    def torque(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Joint torques at time ``t`` for the measured state.

        Parameters
        ----------
        t : float
            s.
        q, qd : array_like, shape (n,)
            Measured joint positions (rad) and velocities (rad/s).

        Returns
        -------
        numpy.ndarray, shape (n,)
            N m.
        """
        t, (q, qd) = check_law_time(t), check_law_state(self.model, q, qd)
        q_d, qd_d, qdd_d = self.reference.state(t)
        qdd = qdd_d + self.kv * (qd_d - qd) + self.kp * (q_d - q)
        tau = dynamics.inverse_dynamics(self.model, q, qd, qdd, gravity=self.gravity, friction=self.friction)
        return tau + self.floor * qdd


def run_excitation(
    plant: Plant | SerialRobot, model: SerialRobot, reference: Excitation, *, settle: float = 0.5, **options: Any
) -> SimulationResult:
    """Track ``reference`` on ``plant`` from rest at its ``q0``, with ``settle`` s of rest after it.

    Parameters
    ----------
    plant : Plant or SerialRobot
        The plant (its payload unknown to ``model``).
    model : SerialRobot
        The controller's model.
    reference : Excitation
        The motion.
    settle : float
        s at rest at ``q0`` after the motion, >= 0.
    **options
        ``kp``, ``kv``, ``floor``, ``friction`` go to :class:`ExcitationTracker`, the
        rest to :func:`chasles.simulate` (``control_period``,
        ``torque_limits``, ...).

    Returns
    -------
    SimulationResult
        The run; its ``tau`` is the applied torque.
    """
    gains = {k: options.pop(k) for k in ("kp", "kv", "floor", "friction") if k in options}
    controller = ExcitationTracker(model, reference, gravity=options.get("gravity", dynamics.GRAVITY), **gains)
    options.pop("gravity", None)
    return simulate(plant, controller, reference.q0, duration=reference.duration + float(settle), **options)
