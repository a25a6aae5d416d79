"""Controllers: the geodesic laws of the paper and the usual alternatives.

Every controller holds a *model* robot (which may differ from the simulated
plant) and follows one protocol (:class:`Controller`): ``torque(t, q, qd) ->
tau`` and ``reset()``. Controllers never integrate; the simulator never knows
which law it runs.

Geodesic laws (closed loops in terms of the tool's spatial twist ``V``):

- :class:`GeodesicController`: ``dV/dt = 0``;
- :class:`StabilizedGeodesicController`: ``dV/dt = gain (twist - V)``;
- :class:`AcceleratingGeodesicController`:
  ``dV/dt = acceleration twist + gain (acceleration t twist - V)``;
- :class:`ScrewTrackingController` (beyond the paper): pose and twist
  feedback, ``dV/dt = dV_d/dt + kv (V_d - V) + kp log(g_d g^-1)``.

Any number of joints: ``task=`` (the tool rows controlled, see
:mod:`chasles.control.task`), ``inverse=`` (``"dynamic"``, the
inertia-weighted generalised inverse, or ``"pseudo"``), ``null_space=``
(:class:`Posture` by default, ``"none"``, or a callable ``qdd0(t, q, qd)``)
on every twist law; ``task=`` and ``q_rest=`` on the joint-space baselines.

Default gains, written once for every law and its callers: :mod:`chasles.control.gains`
(``KP``, ``KV``, ``GAIN``, ``GAMMA``, ``KI``, ...).

Contact laws (a wrench measured or estimated, :mod:`chasles.control.impedance`):
:class:`ScrewImpedanceController` (stiffness and damping on the path's SE(3) error),
:class:`HybridScrewController` (force along chosen screw-frame directions, motion along the
others) and their passivity guard :class:`EnergyTank`.

Baselines of the paper's section 4 (Spong & Vidyasagar):
:class:`ComputedTorqueController`, :class:`InverseDynamicsController`,
:class:`TaskSpaceInverseDynamicsController`.
"""

from __future__ import annotations

from ..algorithms.obstacles import Plane, Sphere
from ..algorithms.task import TASK_COMPONENTS, TASKS
from .adaptive import AdaptiveScrewTrackingController, IntegralScrewTrackingController
from .base import SINGULAR_THRESHOLD, Controller, Diagnostics
from .baselines import ComputedTorqueController, InverseDynamicsController, TaskSpaceInverseDynamicsController
from .geodesic import AcceleratingGeodesicController, GeodesicController, StabilizedGeodesicController
from .hybrid import WRENCH_DIRECTIONS, HybridScrewController
from .impedance import ScrewImpedanceController
from .limits import Limits
from .posture import Posture
from .segmented import SEQUENCE_LAWS, SequenceController
from .tank import EnergyTank
from .tracking import ScrewTrackingController

__all__ = [
    "SEQUENCE_LAWS",
    "WRENCH_DIRECTIONS",
    "EnergyTank",
    "HybridScrewController",
    "ScrewImpedanceController",
    "AdaptiveScrewTrackingController",
    "IntegralScrewTrackingController",
    "SequenceController",
    "SINGULAR_THRESHOLD",
    "TASKS",
    "TASK_COMPONENTS",
    "Posture",
    "Plane",
    "Sphere",
    "AcceleratingGeodesicController",
    "ComputedTorqueController",
    "Controller",
    "Diagnostics",
    "GeodesicController",
    "InverseDynamicsController",
    "Limits",
    "ScrewTrackingController",
    "StabilizedGeodesicController",
    "TaskSpaceInverseDynamicsController",
]
