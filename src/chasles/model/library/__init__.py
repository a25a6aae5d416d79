"""Built-in robots with published parameters.

Each model is a function returning a fresh :class:`chasles.SerialRobot`
whose ``source`` attribute says where its numbers come from; the docstrings
give the full references and every departure from the source.

=================  ===========================================================
name               model
=================  ===========================================================
``fr3``            Franka Research 3, Franka's franka_description URDF (7 R,
                   tool = flange)
``puma560``        Puma 560, Corke & Armstrong-Helouvry consensus parameters,
                   as the Robotics Toolbox standard-DH ``Puma560``
``puma560_akb``    Puma 560, Armstrong, Khatib & Burdick 1986, with the joint
                   zeros and frames of ``puma560`` (model vs plant)
``ur5``            Universal Robots UR5 (CB3): UR's DH and mass table,
                   cylinder inertias of ur_description
``stanford_arm``   Stanford arm (R R P R R R), Paul 1981 dynamics
``panda``          Franka Emika Panda (7 R), franka_ros URDF kinematics and
                   inertials, hand as the tool
=================  ===========================================================

Examples
--------
>>> from chasles import models
>>> robot = models.by_name("puma560")
>>> robot.n, sorted(robot.configurations)
(6, ['qn', 'qr', 'qs', 'qz'])
>>> [name for name, _ in models.available()]
['fr3', 'panda', 'puma560', 'puma560_akb', 'stanford_arm', 'ur5']
"""

from __future__ import annotations

from collections.abc import Callable
from types import MappingProxyType

from ...errors import ArgumentError
from ..robot import SerialRobot
from .franka_fr3 import fr3
from .franka_panda import panda
from .payload import with_payload
from .stanford import stanford_arm
from .unimation_puma560 import puma560, puma560_akb
from .universal_robots_ur5 import ur5

__all__ = [
    "MODELS",
    "available",
    "by_name",
    "fr3",
    "panda",
    "puma560",
    "puma560_akb",
    "stanford_arm",
    "ur5",
    "with_payload",
]

#: Model name -> function returning the robot.
MODELS: MappingProxyType[str, Callable[[], SerialRobot]] = MappingProxyType(
    {
        "fr3": fr3,
        "panda": panda,
        "puma560": puma560,
        "puma560_akb": puma560_akb,
        "stanford_arm": stanford_arm,
        "ur5": ur5,
    }
)


def available() -> list[tuple[str, str]]:
    """``(name, source)`` of every built-in model, sorted by name.

    ``source`` is the one-line provenance the robot carries in its
    ``source`` attribute.
    """
    return [(name, MODELS[name]().source) for name in sorted(MODELS)]


def by_name(name: str) -> SerialRobot:
    """Build the built-in model called ``name``.

    Parameters
    ----------
    name : str
        One of :data:`MODELS` (case-insensitive; ``-`` counts as ``_``).

    Returns
    -------
    SerialRobot
        A new instance, built by the model's own function in :data:`MODELS`.

    Raises
    ------
    ValueError
        For an unknown name; the message lists the valid ones.
    """
    key = str(name).strip().lower().replace("-", "_")
    if key not in MODELS:
        raise ArgumentError(f"unknown model {name!r}; built-in models are: {', '.join(sorted(MODELS))}")
    return MODELS[key]()
