"""Franka arms (FR3, Panda) through ``pylibfranka``: :func:`drive` (see :mod:`.driver`).

The driver is small pieces, each a module with one job: :mod:`.limits`,
:mod:`.model_check`, :mod:`.startup`, :mod:`.ramp`, :mod:`.arm`,
:mod:`.rehearsal`, :mod:`.monitors`, :mod:`.rate`, :mod:`.loop`, :mod:`.elapsed`,
:mod:`.recording`, :mod:`.session`, :mod:`.result`, :mod:`.wrench` (the arm's ``O_F_ext_hat_K``); :mod:`.driver` composes them; :mod:`.load`
sets the payload on the arm and :mod:`.identification` runs an identification excitation as a drive.
"""

from __future__ import annotations

from .driver import drive
from .limits import RATE_MARGIN, SafetyLimits
from .model_check import ModelCheck, ModelMismatchError, check_model
from .ramp import ramp_in
from .result import FRANKA_STATUSES, FrankaResult
from .startup import JointMove, StartupError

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
