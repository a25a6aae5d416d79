"""Franka arms (FR3, Panda) through ``pylibfranka``: see :mod:`.driver`."""

from __future__ import annotations

from .driver import (
    FRANKA_STATUSES,
    RATE_MARGIN,
    FrankaResult,
    JointMove,
    ModelCheck,
    ModelMismatchError,
    SafetyLimits,
    StartupError,
    check_model,
    drive,
    ramp_in,
)

__all__ = [
    "FRANKA_STATUSES",
    "RATE_MARGIN",
    "FrankaResult",
    "JointMove",
    "ModelCheck",
    "ModelMismatchError",
    "SafetyLimits",
    "StartupError",
    "check_model",
    "drive",
    "ramp_in",
]
