"""The layout of a twist law's packed ``law`` array (private; pure Python, so that it packs without numba).

:class:`chasles.control.base.TwistLaw` writes it through the names below
(as attributes of :mod:`chasles._compiled.law_kernels`, which re-exports
them), :func:`chasles._compiled.law_kernels.law_step` reads it. Slots
``0 .. 96`` are also the path slots of the adaptive law's array
(:mod:`chasles._compiled.adaptive_layout` puts its own header after
them), so that ``_desired_pose`` evaluates a
:class:`~chasles.paths.ScrewPath` in either.

The slots from :data:`R0` on hold one of two variants, by ``law[KIND]``:
the affine rate ``dV* = r0 + t r1 - gain V + [b0 + t b1, V]`` (``AFFINE``) or the tracking
law's gains, path and state (``SCREW_PATH``, ``REFERENCE`` and ``PROGRAM``). A ``PROGRAM`` law's
array is longer: after :func:`law_width` slots it carries the program (the header and the segment
rows of :mod:`chasles._compiled.program_layout`).
"""

from __future__ import annotations

from .layout import Layout

LAW = Layout("law")
KIND = LAW.field("KIND")  # AFFINE, SCREW_PATH, REFERENCE or PROGRAM
GRAVITY = LAW.field("GRAVITY", 3)  # m/s^2
FRICTION = LAW.field("FRICTION")  # 1.0: cancel the model's friction
THRESHOLD = LAW.field("THRESHOLD")
DAMPING = LAW.field("DAMPING")
DAMPED_MODE = LAW.field("DAMPED_MODE")  # 1.0: damped least squares below the threshold; 0.0: return SINGULAR
SQUARE = LAW.field("SQUARE")  # 1.0: six joints and the full task (the six-joint step)
TOOL_FRAME = LAW.field("TOOL_FRAME")  # reduced task: rows of the tool-frame twist
WEIGHTED = LAW.field("WEIGHTED")  # inertia-weighted generalised inverse
N_ROWS = LAW.field("N_ROWS")
ROWS = LAW.field("ROWS", 6)  # indices of the controlled rows
NULL = LAW.field("NULL")  # NULL_NONE, NULL_POSTURE or NULL_GIVEN
POSTURE_KP = LAW.field("POSTURE_KP")
POSTURE_KD = LAW.field("POSTURE_KD")
REST_SET = LAW.field("REST_SET")  # 1.0 once q_rest holds the posture (else taken from the first q)
LAW.reserve(2)
LAW.overlay()
LAW.variant("affine")
R0 = LAW.field("R0", 6)
R1 = LAW.field("R1", 6)
GAIN = LAW.field("GAIN")
B0 = LAW.field("B0", 6)  # reduced task: dV* += [b0 + t b1, V] (the target's motion seen from the tool)
B1 = LAW.field("B1", 6)
LAW.variant("tracking")  # SCREW_PATH, REFERENCE and PROGRAM
KP = LAW.field("KP")
KV = LAW.field("KV")
TIMING = LAW.field("TIMING")  # SCREW_PATH: code of TIMING_CODES
DURATION = LAW.field("DURATION")
ACCELERATION = LAW.field("ACCELERATION")
SCREW = LAW.field("SCREW", 6)
START = LAW.field("START", 12)  # g_d(0) rows 0..2 of the 4x4, row-major
GD = LAW.field("GD", 12)  # g_d(t) (written by the step for SCREW_PATH)
VD = LAW.field("VD", 6)
DVD = LAW.field("DVD", 6)
ERROR = LAW.field("ERROR", 6)  # log(g_d g^-1) of the last step (written by the step)
INTEGRAL = LAW.field("INTEGRAL", 6)  # z of the integral law (its rate gains ki z)
KI = LAW.field("KI")  # integral gain, 1/s^3; 0: no integral action
Z_BOUND = LAW.field("Z_BOUND", 6)  # integral_limit / ki: the anti-windup clamp of z
T_PREV = LAW.field("T_PREV")  # time of the previous step (integral law)
HAS_PREV = LAW.field("HAS_PREV")  # 1.0 once a step was taken since the last reset
FROZEN = LAW.field("FROZEN")  # 1.0: the previous torque exceeded the torque limits (conditional integration)
WINDUP = LAW.field("WINDUP")  # steps on which the integral was frozen or clamped
LIMIT_TORQUE = LAW.field("LIMIT_TORQUE")  # 1.0: freeze the integral when |tau_i| > TORQUE_LIMITS
LAW.reserve(1)
LAW.join()
HOLD_T = LAW.field("HOLD_T")  # time of the previous step (the held period of the friction compensation)
HOLD_SET = LAW.field("HOLD_SET")  # 1.0 once HOLD_T holds a step's time
HOLD_PERIOD = LAW.field("HOLD_PERIOD")  # the interval between the last two steps, s (0: none yet)
JOINTS = LAW.field("JOINTS", n=1)  # q_rest
QDD0 = LAW.field("QDD0", n=1)  # the given null-space acceleration; (a, b): at a + b n
TORQUE_LIMITS = LAW.field("TORQUE_LIMITS", n=1)  # |tau_i| above which the integral freezes
LAW_WIDTH = LAW.close()  # (JOINTS, 3): JOINTS + 3 n
LAW.check(globals())

AFFINE, SCREW_PATH, REFERENCE, PROGRAM = 0, 1, 2, 3
NULL_NONE, NULL_POSTURE, NULL_GIVEN = 0, 1, 2
#: Codes of :attr:`chasles.paths.ScrewPath.timing`.
TIMING_CODES = {"constant": 0, "accelerating": 1, "quintic": 2, "cubic": 3, "trapezoid": 4}

D_STEPS, D_SIGMA, D_LOWEST, D_DAMPED, D_LAST = 0, 1, 2, 3, 4
DIAG_WIDTH = 5
#: Returned (and nothing counted) below the threshold when the law raises there.
SINGULAR = 300
#: Returned by the integral law for a ``t`` before the previous step's.
NOT_MONOTONIC = 301
#: Returned by a step (law_step_one, adaptive_law_one) whose torque came out non-finite from bounded inputs.
OVERFLOW = 302


def law_width(n: int) -> int:
    """Length of the ``law`` array of an ``n``-joint model."""
    return LAW_WIDTH[0] + LAW_WIDTH[1] * n
