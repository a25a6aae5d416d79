"""The controller's model against the arm's own ``Model``, before anything is sent: :func:`check_model`.

The arm's ``Model`` (mass matrix, Coriolis, gravity) is compared with the
controller's model at the start state, and the tool pose of the model with
the pose the arm reports (``O_T_EE``), which also tells which frame the arm
reports (the flange on a real arm with no end effector configured, ``link7``
in franka-sim). A disagreement refuses the run (:class:`ModelMismatchError`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ... import se3
from ..._compiled import api as fast
from ...errors import ArgumentError, ChaslesError
from ...model.robot import SerialRobot

__all__ = [
    "PROBE_SPEED",
    "check_model",
    "ModelCheck",
    "ModelMismatchError",
    "pose_from_column_major",
    "reported_offsets",
]

#: franka-sim reports ``link7`` as ``O_T_EE``; the flange is 0.107 m along its z.
_FLANGE_FROM_LINK7 = 0.107
#: Velocity of each joint at which the Coriolis term is compared, rad/s.
PROBE_SPEED = 0.5


@dataclass
class ModelCheck:
    """How the controller's model compares with the arm's own ``Model`` at the start state.

    Attributes
    ----------
    mass_error, coriolis_error, gravity_error : float
        ``max |chasles - arm|`` of the mass matrix (kg m^2; the model's
        armature, which the arm's link-side model does not have, taken off
        its diagonal), the Coriolis
        torque at a probe velocity (N m) and the gravity torque (N m).
    mass_scale, coriolis_scale, gravity_scale : float
        ``max |arm|`` of each, for the relative figures.
    pose_error : float
        Distance of the model's tool origin from the reported one, m.
    angle_error : float
        Rotation between the two, rad.
    frame : str
        What the arm reports as ``O_T_EE``: ``"flange"`` or ``"link7"``
        (franka-sim), composed with the arm's ``F_T_EE``.
    gravity : numpy.ndarray, shape (3,)
        The gravity vector the comparison used, m/s^2.
    gravity_reported : bool
        Whether the arm reported it (``O_ddP_O``); franka-sim reports zero, and
        the controller's gravity is used for both models.
    rtol : float
        The relative tolerance applied.
    ok : bool
        Whether every figure is within tolerance.
    """

    mass_error: float
    mass_scale: float
    coriolis_error: float
    coriolis_scale: float
    gravity_error: float
    gravity_scale: float
    pose_error: float
    angle_error: float
    frame: str
    gravity: np.ndarray
    gravity_reported: bool
    rtol: float
    ok: bool

    def summary(self) -> str:
        """One line with every figure.

        Returns
        -------
        str
            Errors, relative errors and the frame.
        """
        rel = [e / max(s, 1e-12) for e, s in self.pairs()]
        return (
            f"mass matrix max error {self.mass_error:.3g} kg m^2 ({rel[0]:.2%}), "
            f"Coriolis {self.coriolis_error:.3g} N m ({rel[1]:.2%}) at {PROBE_SPEED} rad/s per joint, "
            f"gravity {self.gravity_error:.3g} N m ({rel[2]:.2%}) with g = {np.round(self.gravity, 4).tolist()} m/s^2"
            f"{'' if self.gravity_reported else ' (the arm reported no gravity vector)'}; "
            f"tool {self.pose_error * 1e3:.3f} mm / {np.degrees(self.angle_error):.3f} deg from the reported "
            f"O_T_EE ({self.frame}); tolerance {self.rtol:.2%}"
        )

    def pairs(self) -> list[tuple[float, ...]]:
        """``(error, scale)`` of the mass matrix, Coriolis and gravity.

        Returns
        -------
        list of tuple of float
            Three ``(max |chasles - arm|, max |arm|)`` pairs.
        """
        return [
            (self.mass_error, self.mass_scale),
            (self.coriolis_error, self.coriolis_scale),
            (self.gravity_error, self.gravity_scale),
        ]


class ModelMismatchError(ChaslesError):
    """The controller's model disagrees with the arm's own; nothing was sent to the arm.

    Parameters
    ----------
    message : str
        What disagrees, with the figures.
    check : ModelCheck
        The comparison.

    Attributes
    ----------
    check : ModelCheck
        The figures.
    """

    def __init__(self, message: str, check: ModelCheck) -> None:
        super().__init__(message)
        self.check = check


def check_model(
    model: SerialRobot,
    state: Any,
    arm_model: Any,
    gravity: ArrayLike = (0.0, 0.0, -9.81),
    rtol: float = 0.02,
    pose_tolerance: float = 1e-3,
    angle_tolerance: float = np.radians(0.1),
) -> ModelCheck:
    """Compare ``model`` with the arm's ``Model`` at ``state``; never raises on a mismatch.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, ``n`` joints as the arm.
    state : pylibfranka.RobotState
        A state read from the arm (its ``dq`` and ``O_ddP_O`` are changed for
        the probes and restored).
    arm_model : pylibfranka.Model
        ``robot.load_model()``: ``mass(state)``, ``coriolis(state)``,
        ``gravity(state)``.
    gravity : array_like, shape (3,)
        The controller's gravity, m/s^2, base frame; used for both models when
        the arm reports none (franka-sim's ``O_ddP_O`` is zero).
    rtol : float
        Largest ``max |chasles - arm| / max |arm|`` of each quantity.
    pose_tolerance : float
        Largest distance of the model's tool origin from the reported one, m.
    angle_tolerance : float
        Largest rotation between them, rad.

    Returns
    -------
    ModelCheck

    Raises
    ------
    ArgumentError
        If the arm and the model have different numbers of joints.
    """
    n = model.n
    q = np.array(state.q, dtype=float)
    if q.shape != (n,):
        raise ArgumentError(f"the arm has {q.shape[0]} joints; the model {model.name!r} has {n}")
    probe = PROBE_SPEED * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    (mass_arm, coriolis_arm, gravity_arm), g, reported = _arm_terms(state, arm_model, gravity, probe)
    zeros = np.zeros(n)
    # The arm's Model is the link-side rigid-body model; a motor armature the
    # controller's model carries (franka-sim has one) is not in it.
    mass = fast.mass_matrix(model, q) - np.diag(model.armature)
    coriolis = fast.inverse_dynamics(model, q, probe, zeros, gravity=np.zeros(3), friction=False)
    grav = fast.inverse_dynamics(model, q, zeros, zeros, gravity=g, friction=False)
    pose_error, angle_error, frame = _frame_error(model, state)
    errors = (
        (float(np.max(np.abs(mass - mass_arm))), float(np.max(np.abs(mass_arm)))),
        (float(np.max(np.abs(coriolis - coriolis_arm))), float(np.max(np.abs(coriolis_arm)))),
        (float(np.max(np.abs(grav - gravity_arm))), float(np.max(np.abs(gravity_arm)))),
    )
    ok = all(e <= rtol * max(s, 1e-9) for e, s in errors) and pose_error <= pose_tolerance
    ok = ok and angle_error <= angle_tolerance
    return ModelCheck(
        mass_error=errors[0][0],
        mass_scale=errors[0][1],
        coriolis_error=errors[1][0],
        coriolis_scale=errors[1][1],
        gravity_error=errors[2][0],
        gravity_scale=errors[2][1],
        pose_error=pose_error,
        angle_error=angle_error,
        frame=frame,
        gravity=g,
        gravity_reported=reported,
        rtol=float(rtol),
        ok=bool(ok),
    )


def _arm_terms(state, arm_model, gravity, probe):
    """The arm's mass matrix, Coriolis torque at ``probe`` and gravity torque; the gravity used; whether reported.

    ``state.dq`` and ``state.O_ddP_O`` are set for the probes and restored.
    """
    n = len(probe)
    g = np.array(gravity, dtype=float)
    saved_dq, saved_g = list(state.dq), list(state.O_ddP_O)
    reported = bool(np.linalg.norm(saved_g) > 1e-6)
    try:
        if reported:
            g = np.array(saved_g, dtype=float)
        else:
            state.O_ddP_O = [float(x) for x in g]
        state.dq = [float(x) for x in probe]
        mass_arm = np.array(arm_model.mass(state), dtype=float).reshape(n, n).T
        coriolis_arm = np.array(arm_model.coriolis(state), dtype=float)
        gravity_arm = np.array(arm_model.gravity(state), dtype=float)
    finally:
        state.dq, state.O_ddP_O = saved_dq, saved_g
    return (mass_arm, coriolis_arm, gravity_arm), g, reported


def pose_from_column_major(values: Sequence[float]) -> np.ndarray:
    """A pose from the arm's 16 column-major numbers (``O_T_EE``, ``F_T_EE``).

    Parameters
    ----------
    values : sequence of float
        16 numbers, column-major.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
    """
    return np.array(values, dtype=float).reshape(4, 4).T


def reported_offsets(state: Any) -> dict:
    """Tool (flange) pose = reported ``O_T_EE`` @ offset, for each frame the arm may report.

    Parameters
    ----------
    state : pylibfranka.RobotState
        Its ``F_T_EE``.

    Returns
    -------
    dict
        ``"flange"`` and ``"link7"``, each a 4 x 4 offset.
    """
    ee_inv = se3.inverse(pose_from_column_major(state.F_T_EE))
    link7 = np.eye(4)
    link7[2, 3] = _FLANGE_FROM_LINK7
    return {"flange": ee_inv, "link7": ee_inv @ link7}


def _frame_error(model: SerialRobot, state):
    g = fast.fk(model, np.array(state.q, dtype=float))
    reported = pose_from_column_major(state.O_T_EE)
    best = None
    for frame, offset in reported_offsets(state).items():
        tool = reported @ offset
        dist = float(np.linalg.norm(tool[:3, 3] - g[:3, 3]))
        cos = np.clip((np.trace(tool[:3, :3].T @ g[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
        angle = float(np.arccos(cos))
        if best is None or dist + angle < best[0] + best[1]:
            best = (dist, angle, frame)
    return best
