"""The layout of the contact laws' packed ``params`` and ``state`` arrays (private; pure Python, so that the
control layer packs them without numba). :func:`chasles._compiled.contact_kernels.contact_wrench_one` reads them.

``params`` (:data:`PARAMS_WIDTH`): the screw-frame stiffness ``K`` (the hybrid law's motion stiffness, the rows
and columns of ``S`` zeroed), damping ``D`` and inertia ``M`` (6 x 6 each, row-major), flags, the hybrid law's
gains, its selection of ``S`` (1 in a row of ``S``) and set wrench (0 elsewhere), and the tank's constants.
``state`` (:data:`STATE_WIDTH`): the hybrid law's integral ``z`` (all six rows), its last time, and the
tank's energy, last time and scale.
"""

from __future__ import annotations

from .layout import Layout

PARAMS = Layout("contact law params")
STIFFNESS = PARAMS.field("STIFFNESS", 36)  # K, screw frame, row-major (the hybrid law's motion stiffness)
DAMPING = PARAMS.field("DAMPING", 36)  # D
INERTIA = PARAMS.field("INERTIA", 36)  # M (read when HAS_INERTIA)
HAS_INERTIA = PARAMS.field("HAS_INERTIA")
HYBRID = PARAMS.field("HYBRID")
HAS_TANK = PARAMS.field("HAS_TANK")
KF = PARAMS.field("KF")
KI = PARAMS.field("KI")
INTEGRAL_BOUND = PARAMS.field("INTEGRAL_BOUND")  # integral_limit / ki (N s), used when ki > 0
SELECT = PARAMS.field("SELECT", 6)  # 1.0 in the rows of S
FORCE = PARAMS.field("FORCE", 6)  # the set wrench in the rows of S, 0 elsewhere
TANK_CAPACITY = PARAMS.field("TANK_CAPACITY")
TANK_TAU = PARAMS.field("TANK_TAU")
PARAMS_WIDTH = PARAMS.close()
PARAMS.check(globals())

STATE = Layout("contact law state")
Z = STATE.field("Z", 6)  # the integral, all six rows
T_PREV = STATE.field("T_PREV")
T_HAS = STATE.field("T_HAS")
TANK_E = STATE.field("TANK_E")
TANK_T = STATE.field("TANK_T")
TANK_HAS_T = STATE.field("TANK_HAS_T")
TANK_SCALE = STATE.field("TANK_SCALE")
STATE_WIDTH = STATE.close()
STATE.check(globals())

#: N (N m): the hybrid law's :data:`chasles.control.hybrid.OUT_OF_CONTACT` (defined here, for the kernel).
OUT_OF_CONTACT = 0.1
