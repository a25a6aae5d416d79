"""The checks of a control law's arguments: each refusal is an :class:`~chasles.errors.ArgumentError`.

(:class:`~chasles.errors.ArgumentTypeError` for a wrong type; both are
:class:`ValueError`, and the second also a :class:`TypeError`.)
"""

from __future__ import annotations

import numpy as np

from .. import se3
from ..errors import ArgumentError, ArgumentTypeError
from ..model.robot import SerialRobot

__all__ = ["check_choice", "check_gain", "check_model", "check_path", "check_torque_limits"]  # private module


def check_model(model) -> SerialRobot:
    """The model a controller needs: a robot (any number of joints) with inertias."""
    if not isinstance(model, SerialRobot):
        raise ArgumentTypeError(f"model must be a SerialRobot, got {type(model).__name__}")
    if not model.has_dynamics:
        raise ArgumentError(f"model {model.name!r} has no link inertias; a controller needs its dynamics")
    return model


def check_path(path):
    """A desired motion: anything with ``pose(t)``, ``twist(t)`` and ``twist_rate(t)``."""
    for attr in ("pose", "twist", "twist_rate"):
        if not callable(getattr(path, attr, None)):
            raise ArgumentTypeError(f"path must have pose(t), twist(t) and twist_rate(t); {path!r} has no {attr}")
    return path


def check_gain(value, name: str, allow_zero: bool = True) -> float:
    """A finite, non-negative (or positive) gain as a float."""
    x = se3.as_real(value, name)  # refuses None, strings, complex and bools, naming the gain
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        expected = "non-negative" if allow_zero else "positive"
        raise ArgumentError(f"{name} must be a finite {expected} number, got {value!r}")
    return x


def check_choice(value, choices: tuple, name: str):
    """``value`` if it is one of ``choices``, else :class:`~chasles.errors.ArgumentError` naming them.

    Parameters
    ----------
    value : object
        The argument given.
    choices : tuple of str
        What it may be.
    name : str
        The argument's name, for the message.

    Returns
    -------
    str
        ``value``.
    """
    if not (isinstance(value, str) and value in choices):
        raise ArgumentError(f"{name} must be one of {choices}, got {value!r}")
    return value


def check_torque_limits(value, n: int):
    """``None``, or positive actuator limits (N m) broadcast to ``(n,)``."""
    if value is None:
        return None
    lim = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if np.any(~(lim > 0)):
        raise ArgumentError(f"torque_limits must be positive (N m), one value or one per joint, got {value!r}")
    return lim
