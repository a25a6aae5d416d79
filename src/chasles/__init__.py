"""chasles: drive a robot's gripper along screw motions by geodesic feedback.

The method is Selig & Ovseevitch, "Manipulating Robots along Helical
Trajectories": nonlinear feedback that makes the closed-loop dynamics of the
arm the geodesic equations of a bi-invariant metric on SE(3).

Submodules are imported on first use, so ``import chasles`` stays light.
"""

from __future__ import annotations

import importlib

from .errors import ChaslesError, SingularConfigurationError, URDFError
from .inertia import SpatialInertia
from .robot import SerialRobot
from .simulate import SimulationResult, simulate  # the function shadows its module's name here

__version__ = "0.1.0"

__all__ = [
    "ChaslesError",
    "SerialRobot",
    "SimulationResult",
    "SingularConfigurationError",
    "SpatialInertia",
    "URDFError",
    "__version__",
    "simulate",
]

_SUBMODULES = {
    "se3",
    "geometry",
    "dynamics",
    "models",
    "urdf",
    "control",
    "paths",
    "metrics",
    "plants",
    "ik",
    "fast",
    "sequence",
    "gcode",
    "batch",
}
_LAZY = {
    "load_urdf": ("urdf", "load_urdf"),
    "to_urdf": ("urdf", "to_urdf"),
    "with_payload": ("models", "with_payload"),
    "simulate_batch": ("batch", "simulate_batch"),
}


def __getattr__(name):
    if name in _SUBMODULES:
        return importlib.import_module(f".{name}", __name__)
    if name in _LAZY:
        module, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{module}", __name__), attr)
    raise AttributeError(f"module 'chasles' has no attribute {name!r}")
