"""chasles: drive a robot's gripper along screw motions by geodesic feedback.

The method is Selig & Ovseevitch, "Manipulating Robots along Helical
Trajectories": nonlinear feedback that makes the closed-loop dynamics of the
arm the geodesic equations of a bi-invariant metric on SE(3).

The code lives in layers, each a subpackage that imports only those below it:
:mod:`chasles.se3` and :mod:`chasles.errors` (ground floor), ``_compiled``
(numba kernels), :mod:`chasles.model`, :mod:`chasles.algorithms`,
:mod:`chasles.motion`, :mod:`chasles.control`, :mod:`chasles.sim`,
:mod:`chasles.scenario`, :mod:`chasles.output`, :mod:`chasles.hardware` and
the command line, :mod:`chasles.cli`.

The short names are the public namespaces users write: ``chasles.models``
(the built-in robots), ``chasles.paths`` (paths and programs),
``chasles.gcode``, ``chasles.plants``, ``chasles.metrics``,
``chasles.dynamics``, ``chasles.geometry``, ``chasles.ik``, ``chasles.urdf``,
``chasles.identify``,
``chasles.control``, ``chasles.se3``. Each is one module of a layer
(:data:`PUBLIC_MODULES`), importable under either name: ``import
chasles.paths`` and ``import chasles.motion`` give the same module.
Submodules are imported on first use, so ``import chasles`` stays light.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
from types import MappingProxyType

from ._version import __version__
from .errors import ChaslesError, SingularConfigurationError, URDFError
from .model.inertia import SpatialInertia
from .model.robot import SerialRobot
from .sim.closed_loop import SimulationResult, simulate

__all__ = [
    "PUBLIC_MODULES",
    "ChaslesError",
    "SerialRobot",
    "SimulationResult",
    "SingularConfigurationError",
    "SpatialInertia",
    "URDFError",
    "__version__",
    "algorithms",
    "batch",
    "control",
    "dynamics",
    "estimate",
    "gcode",
    "geometry",
    "hardware",
    "identify",
    "ik",
    "load_urdf",
    "metrics",
    "model",
    "models",
    "motion",
    "output",
    "paths",
    "plants",
    "scenario",
    "se3",
    "sim",
    "simulate",
    "simulate_batch",
    "time_optimal_closed_loop",
    "to_urdf",
    "urdf",
    "with_payload",
]

#: Short public name -> the module of its layer (both names import the same module).
PUBLIC_MODULES = MappingProxyType(
    {
        "models": "model.library",
        "urdf": "model.urdf",
        "meshes": "model.meshes",
        "robot": "model.robot",
        "inertia": "model.inertia",
        "dynamics": "algorithms.dynamics",
        "geometry": "algorithms.geometry",
        "ik": "algorithms.ik",
        "paths": "motion",
        "sequence": "motion",
        "gcode": "motion.gcode",
        "plants": "sim.plants",
        "metrics": "sim.metrics",
        "verdict": "sim.verdict",
        "batch": "sim.batch",
        "identify": "sim.identify",
        "robots": "hardware",
        "control.task": "algorithms.task",
        "control.sequence": "control.segmented",
    }
)
# Module names of releases before the layers, still resolved for code written then.
_FORMER_MODULES = {
    "fast": "_compiled.api",
    "fields": "scenario.fields",
    "laws": "scenario.laws",
    "build": "scenario.build",
    "precheck": "scenario.precheck",
    "sweep": "scenario.sweep",
    "plot": "output.plot",
    "report": "output.report",
    "export": "output.export",
}
# Every name the finder resolves, short and former alike.
_ALIASES = MappingProxyType({**_FORMER_MODULES, **PUBLIC_MODULES})
_LAYERS = (
    "se3",
    "errors",
    "caps",
    "model",
    "algorithms",
    "estimate",
    "motion",
    "control",
    "sim",
    "scenario",
    "output",
    "hardware",
    "cli",
)
_LAZY = {
    "load_urdf": ("model.urdf", "load_urdf"),
    "to_urdf": ("model.urdf", "to_urdf"),
    "with_payload": ("model.library", "with_payload"),
    "simulate_batch": ("sim.batch", "simulate_batch"),
    "time_optimal_closed_loop": ("sim.law_timing", "time_optimal_closed_loop"),
}


def _target(name: str) -> str | None:
    """The layered module behind a short or former name under ``chasles.`` (longest prefix), or None."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        head = ".".join(parts[:k])
        if head in _ALIASES:
            return ".".join([_ALIASES[head], *parts[k:]])
    return None


class _SameModule(importlib.abc.Loader):
    """Loads a short name as the module it stands for (one module object, two names)."""

    def __init__(self, target: str):
        self.target = target
        self.spec: importlib.machinery.ModuleSpec | None = None

    def create_module(self, spec):
        module = importlib.import_module(self.target)
        self.spec = module.__spec__
        return module

    def exec_module(self, module):
        # The import system has just set module.__spec__ to the short name's spec; the module keeps its own
        # (its relative imports and pickling go by its real name).
        module.__spec__ = self.spec


class _ShortNames(importlib.abc.MetaPathFinder):
    """Finds ``chasles.<short name>`` for ``import`` statements (see :data:`PUBLIC_MODULES`)."""

    def find_spec(self, fullname, path=None, target=None):
        if not fullname.startswith(__name__ + "."):
            return None
        new = _target(fullname[len(__name__) + 1 :])
        if new is None:
            return None
        return importlib.util.spec_from_loader(fullname, _SameModule(f"{__name__}.{new}"))


if not any(isinstance(f, _ShortNames) for f in sys.meta_path):
    sys.meta_path.insert(0, _ShortNames())


def __getattr__(name):
    if name in _LAZY:
        module, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{module}", __name__), attr)
    if name in _LAYERS or _target(name) is not None:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'chasles' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))
