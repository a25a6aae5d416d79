"""The checks of a control law's arguments: each refusal is an :class:`~chasles.errors.ArgumentError`.

(:class:`~chasles.errors.ArgumentTypeError` for a wrong type; both are
:class:`ValueError`, and the second also a :class:`TypeError`.)
"""

from __future__ import annotations

import numpy as np

from .. import caps, se3
from ..errors import ArgumentError, ArgumentTypeError, NonfiniteResultError
from ..model.robot import SerialRobot

__all__ = [  # private module
    "check_choice",
    "check_gain",
    "check_law_state",
    "check_law_time",
    "check_model",
    "check_path",
    "check_torque_limits",
    "refuse_nonfinite_torque",
]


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
    """A finite, non-negative (or positive) gain as a float, at most ``caps.CONTROL_MAX_GAIN``.

    The bound is where a law's numbers enter, for the Python step and the compiled one
    (:func:`chasles.simulate_batch` packs them unchecked): a gain of 1e308 made the torque overflow.
    """
    x = se3.as_real(value, name)  # refuses None, strings, complex and bools, naming the gain
    if not np.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        expected = "non-negative" if allow_zero else "positive"
        raise ArgumentError(f"{name} must be a finite {expected} number, got {value!r}")
    if x > caps.CONTROL_MAX_GAIN:
        raise ArgumentError(
            f"{name} must be at most {caps.CONTROL_MAX_GAIN:g} (chasles.caps.CONTROL_MAX_GAIN), got {value!r}"
        )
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


def check_law_time(t) -> float:
    """``t`` (s) of a law's ``torque`` as a float: finite and ``|t| <= caps.CONTROL_MAX_TIME``, else refused."""
    x = se3.as_real(t, "t")
    if not np.isfinite(x):
        raise ArgumentError(f"t must be finite, got {t!r}")
    if not abs(x) <= caps.CONTROL_MAX_TIME:
        raise ArgumentError(f"t must be within |t| <= {caps.CONTROL_MAX_TIME:g} s, got {t!r}")
    return x


def check_law_state(model: SerialRobot, q, qd) -> tuple[np.ndarray, np.ndarray]:
    """``(q, qd)`` of a law's ``torque`` as writable float64 copies of shape ``(n,)``, within the caps.

    Finite, ``|q| <= caps.JOINT_MAX_COORDINATE`` (rad or m) and ``|qd| <= caps.JOINT_MAX_RATE`` (rad/s or
    m/s): beyond, the dynamics overflow (``qd^2`` in the Coriolis terms) and the torque would be NaN.
    Refused otherwise, naming the argument.
    """
    # Copies: writable float64 arrays are what the compiled kernels take directly (a read-only one, e.g. a
    # named configuration, is slow there). se3.as_real_array refuses complex (np.array(q, float) would drop
    # the imaginary part).
    q = np.array(se3.as_real_array(q, "q"), dtype=float)
    qd = np.array(se3.as_real_array(qd, "qd"), dtype=float)
    q = model.check_configuration(q)  # raises, naming the bad value
    qd = model.check_configuration(qd, "qd")
    n = model.n
    if q.shape != (n,) or qd.shape != (n,):
        raise ArgumentError(f"q and qd must have shape ({n},) for this {n}-joint model, got {q.shape} and {qd.shape}")
    for a, name, bound, unit in (
        (q, "q", caps.JOINT_MAX_COORDINATE, "rad or m"),
        (qd, "qd", caps.JOINT_MAX_RATE, "rad/s or m/s"),
    ):
        if not np.all(np.abs(a) <= bound):
            raise ArgumentError(f"{name} must be within +-{bound:g} ({unit}) for a control law, got {a.tolist()}")
    return q, qd


def refuse_nonfinite_torque(law: str, t, q, qd):
    """Raise :class:`~chasles.errors.NonfiniteResultError`: the law's torque at bounded inputs is not finite."""
    raise NonfiniteResultError(
        f"{law}: the torque overflows at t = {t!r}, q = {np.asarray(q).tolist()}, qd = {np.asarray(qd).tolist()} "
        "(the inputs are within their bounds, but too large for this model and law)"
    )
