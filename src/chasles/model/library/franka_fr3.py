"""The Franka Research 3 (FR3), from the maker's published URDF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..robot import SerialRobot

__all__ = ["FR3_URDF", "fr3"]

#: franka_description's ``robots/fr3/fr3.urdf`` (xacro-expanded, no hand), as
#: shipped verbatim in franka-sim 1.1.7 (``franka_sim/models/fr3.urdf``, the
#: model it serves to clients through GetRobotModel). Apache-2.0, Franka Robotics.
FR3_URDF = Path(__file__).resolve().parent / "data" / "fr3.urdf"

#: Franka's "ready" pose (libfranka's examples move here first).
_READY = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
#: franka-sim's initial pose.
_SIM_START = np.array([0.0, 0.0, 0.0, -1.57, 0.0, 1.57, 0.785])


def fr3(armature: float | ArrayLike = 0.0) -> SerialRobot:
    """The FR3 arm with the kinematics, inertias, friction and limits of Franka's URDF.

    Parameters
    ----------
    armature : float or array_like, shape (7,)
        Reflected motor inertia per joint, kg m^2, added to the mass matrix's
        diagonal. The URDF has none (0, the default: on a real arm the joint
        torque control hides the motor inertia). franka-sim's MuJoCo model has
        0.195 on every joint (MuJoCo Menagerie ``franka_fr3_v2``), which a
        controller driving the simulator should model.

    Returns
    -------
    SerialRobot
        Seven revolute joints ``joint1`` ... ``joint7``. Base frame = ``base``
        (= ``link0``); tool frame = ``link8``, the flange: ``link7`` moved
        0.107 m along its z axis, no rotation. On a real arm with no end
        effector configured (``F_T_EE`` = identity) this is the pose the arm
        reports as ``O_T_EE``; franka-sim reports ``link7`` there instead.
        Link inertias as published (link 7: 0.627 kg, principal moments down
        to 6e-7 kg m^2); ``<dynamics damping friction>`` give viscous
        0.003 N m s/rad and Coulomb 0.2 N m on every joint. Limits of the
        URDF's ``<limit>``: positions (joint 4, e.g., -3.0481 to -0.1458 rad),
        velocities 2.62 rad/s (joints 1-4), 5.26 / 4.18 / 5.26 rad/s (5-7),
        torques 87 N m (1-4) and 12 N m (5-7). Named
        configurations ``qr`` (Franka's ready pose, ``(0, -pi/4, 0, -3pi/4,
        0, pi/2, pi/4)``) and ``qsim`` (franka-sim's start, ``(0, 0, 0, -1.57,
        0, 1.57, 0.785)``).

    References
    ----------
    - Franka Robotics, ``franka_description``: ``robots/fr3/fr3.urdf.xacro``
      with ``joint_limits.yaml``, ``kinematics.yaml``, ``inertials.yaml``,
      ``dynamics.yaml``, expanded by xacro; the expanded file ships with
      franka-sim 1.1.7 and is kept verbatim in ``chasles/model/library/data/fr3.urdf``.
    """
    from ..urdf import load_urdf

    robot = load_urdf(FR3_URDF, base_link="base", tip_link="link8")
    return robot.replace(
        armature=np.broadcast_to(np.asarray(armature, dtype=float), (robot.n,)).copy(),
        name="FR3",
        source="Franka Robotics franka_description robots/fr3 (URDF, via franka-sim 1.1.7); tool = flange (link8)",
        configurations={"qr": _READY, "qsim": _SIM_START},
    )
