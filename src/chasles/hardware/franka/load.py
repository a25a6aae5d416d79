"""The payload on a Franka arm: libfranka's ``Robot::setLoad`` from a payload the model carries.

A Franka arm compensates the weight of its links and of the load it is told about; a gripper and
part the arm does not know about sag and bias every torque the law sends. :func:`arm_load` makes
the three arguments of ``setLoad`` (``mass`` kg; ``F_x_Cload``, the centre of mass in the flange
frame, m, 3 numbers; ``load_inertia``, the inertia about the centre of mass, kg m^2, column-major,
9 numbers) from a payload (a :class:`chasles.identify.Payload` read from ``payload.json``, or its
``franka_set_load`` dict), and :func:`set_load` sends them, before the session starts
(``chasles drive franka`` with ``[robot] payload``, :func:`~chasles.hardware.franka.drive` with
``load=``). The model check that follows then compares the arm's model, the load included, with
the controller's model, which carries the same payload.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ...errors import ArgumentError, ArmConditionError

if TYPE_CHECKING:
    from ...sim.identify.payload_file import Payload

__all__ = ["arm_load", "set_load"]


def arm_load(payload: Payload | dict[str, Any]) -> dict[str, Any]:
    """The three arguments of ``setLoad`` for ``payload``, checked.

    Parameters
    ----------
    payload : chasles.identify.Payload or dict
        A payload read from ``payload.json`` (``mass`` kg, ``com`` m, ``inertia`` (3, 3) kg m^2 about the
        centre of mass, tool frame = flange), or a dict with ``mass``, ``F_x_Cload`` (3,) and
        ``load_inertia`` (9,), column-major (``payload.json``'s ``franka_set_load``).

    Returns
    -------
    dict
        ``mass`` (float), ``F_x_Cload`` (list of 3 floats), ``load_inertia`` (list of 9 floats,
        column-major).

    Raises
    ------
    chasles.errors.ArgumentError
        A mass that is negative or not finite, a centre of mass that is not 3 finite numbers, an
        inertia that is not 3x3 (9 numbers) finite and symmetric.
    """
    if isinstance(payload, dict):
        mass: Any = payload.get("mass")
        com: Any = payload.get("F_x_Cload")
        inertia: np.ndarray = np.asarray(payload.get("load_inertia", np.zeros(9)), dtype=float).reshape(-1)
        if inertia.size == 9:
            inertia = inertia.reshape(3, 3, order="F")
    else:
        mass, com, inertia = getattr(payload, "mass", None), getattr(payload, "com", None), payload.inertia
    try:
        mass = float(mass)
        com = np.asarray(com, dtype=float)
        inertia = np.asarray(inertia, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError(f"the load needs a mass (kg) and a centre of mass (m), got {mass!r}, {com!r}") from None
    if not np.isfinite(mass) or mass < 0:
        raise ArgumentError(f"the load's mass must be finite and >= 0 kg, got {mass!r}")
    if com.shape != (3,) or not np.all(np.isfinite(com)):
        raise ArgumentError(f"the load's centre of mass must be 3 finite numbers (m, flange frame), got {com!r}")
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)) or not np.allclose(inertia, inertia.T):
        raise ArgumentError(f"the load's inertia must be a finite symmetric 3x3 (kg m^2), got {inertia.tolist()!r}")
    return {
        "mass": mass,
        "F_x_Cload": [float(x) for x in com],
        "load_inertia": [float(x) for x in inertia.flatten(order="F")],
    }


def set_load(arm: Any, payload: Payload | dict[str, Any]) -> dict[str, Any]:
    """Tell the arm its load (``Robot::setLoad``), before the session starts.

    Parameters
    ----------
    arm : object
        The connection (:mod:`.arm` or :mod:`.rehearsal`): its ``set_load(mass, F_x_Cload,
        load_inertia)``.
    payload : chasles.identify.Payload or dict
        As :func:`arm_load` takes.

    Returns
    -------
    dict
        The arguments sent (:func:`arm_load`).

    Raises
    ------
    chasles.errors.ArgumentError
        A bad payload (:func:`arm_load`), before anything is sent.
    chasles.errors.ArmConditionError
        The arm refused the command (its message), or the connection cannot set a load.
    """
    load = arm_load(payload)
    send = getattr(arm, "set_load", None)
    if not callable(send):
        raise ArmConditionError(f"the connection {type(arm).__name__} cannot set the arm's load")
    send(load["mass"], load["F_x_Cload"], load["load_inertia"])
    return load
