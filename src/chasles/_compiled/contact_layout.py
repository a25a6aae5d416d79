"""The layout of the contact laws' packed ``params`` and ``state`` arrays (private; pure Python, so that the
control layer packs them without numba). :func:`chasles._compiled.contact_kernels.contact_wrench_one` reads them.

``params`` (:data:`PARAMS_WIDTH`): the screw-frame stiffness ``K`` (the hybrid law's motion stiffness, the rows
and columns of ``S`` zeroed), damping ``D`` and inertia ``M`` (6 x 6 each, row-major), flags, the hybrid law's
gains, its selection of ``S`` (1 in a row of ``S``) and set wrench (0 elsewhere), and the tank's constants.
``state`` (:data:`STATE_WIDTH`): the hybrid law's integral ``z`` (all six rows), its last time, and the
tank's energy, last time and scale.
"""

from __future__ import annotations

STIFFNESS = 0  # 36
DAMPING = 36  # 36
INERTIA = 72  # 36
HAS_INERTIA = 108
HYBRID = 109
HAS_TANK = 110
KF = 111
KI = 112
INTEGRAL_BOUND = 113  # integral_limit / ki (N s), used when ki > 0
SELECT = 114  # 6
FORCE = 120  # 6
TANK_CAPACITY = 126
TANK_TAU = 127
PARAMS_WIDTH = 128

Z = 0  # 6
T_PREV = 6
T_HAS = 7
TANK_E = 8
TANK_T = 9
TANK_HAS_T = 10
TANK_SCALE = 11
STATE_WIDTH = 12

#: N (N m): the hybrid law's :data:`chasles.control.hybrid.OUT_OF_CONTACT` (defined here, for the kernel).
OUT_OF_CONTACT = 0.1
