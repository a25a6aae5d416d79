"""The layout of the adaptive law's packed ``law`` array (private; pure Python, so that it packs without numba).

:class:`chasles.control.adaptive.AdaptiveScrewTrackingController` writes it,
:mod:`chasles._adaptive_kernels` reads it. Slots ``0 .. 96`` are the path
slots of :mod:`chasles._law_kernels` (``P_*`` below, checked equal when the
kernels are imported), so that its ``_desired_pose`` evaluates a
:class:`~chasles.paths.ScrewPath` in place; the law's own header follows at
100, then the arrays at the offsets of :func:`offsets`.
"""

from __future__ import annotations

# chasles._law_kernels' path slots and return codes
P_TIMING = 26
P_DURATION = 27
P_ACCELERATION = 28
P_SCREW = 29  # 29:35
P_START = 35  # 35:47
P_GD = 47  # 47:59
P_VD = 59  # 59:65
P_DVD = 65  # 65:71
P_SINGULAR = 300
P_NOT_MONOTONIC = 301
#: chasles._law_kernels.TIMING_CODES
TIMING_CODES = {"constant": 0, "accelerating": 1, "quintic": 2, "cubic": 3, "trapezoid": 4}

# the law's header
A_N = 100  # joints
A_M = 101  # length of theta
A_NI = 102  # inertial parameters in theta
A_ALL = 103  # 1.0: adapt every link (else the payload)
A_FMODE = 104  # friction: 0 none, 1 the model's, 2 adapted
A_SQUARE = 105  # six joints, full task
A_PATH = 106  # 1.0: a ScrewPath evaluated here; 0.0: g_d, V_d, dV_d written by Python
A_LAM = 107
A_K = 108
A_GRAVITY = 109  # 109:112
A_THRESHOLD = 112
A_ADAPT = 113  # 1.0: gamma > 0
A_DEADZONE = 114
A_LIMITS = 115  # 1.0: torque limits
A_MAX_RATE = 116
A_FBOUND = 117
A_NB = 118  # adapted bodies
A_GAMMA_F = 119  # friction adaptation gain
S_T_PREV = 120
S_HAS_PREV = 121
S_PENDING = 122  # 1.0: the gradient slot holds the previous call's gradient
S_RATE = 123  # rate_limited_steps
S_PROJ = 124  # projected_steps
S_SAT = 125  # saturated_steps
A_NROWS = 126
A_ANGULAR = 127  # 0 none, 1 the SE(3) law's rows, 2 the approach axis
A_FREE = 128
A_ROWS = 129  # 129:135
A_NULL = 135  # NULL_ZERO, NULL_POSTURE, NULL_GIVEN
A_PKP = 136
A_PKD = 137
A_PLG = 138  # posture limit gain
S_REST_SET = 139
BASE = 140
BODY_WIDTH = 221  # start, length, low, total, Gamma (10 x 10), L (10 x 10), last eigenvectors (4 x 4), their flag

NULL_ZERO, NULL_POSTURE, NULL_GIVEN = 0, 1, 2
# Cold compile of adaptive_law_one on the 2-core development machine, s.
LAW_SECONDS = 20


def offsets(n, m, nb):
    """Offsets in ``law`` of ``(screws, home, links, armature, viscous, coulomb, cvel, smooth, limits, q_rest,
    posture low, posture high, z, dz, theta, gradient, step, bodies, width)``."""
    o = BASE
    screws = o
    o += 6 * n
    home = o
    o += 16
    links = o
    o += 10 * n
    arm = o
    visc = arm + n
    coul = visc + n
    cvel = coul + n
    smooth = cvel + n
    lim = smooth + n
    rest = lim + n
    plo = rest + n
    phi = plo + n
    z = phi + n
    dz = z + n
    theta = dz + n
    grad = theta + m
    step = grad + m
    bodies = step + m
    width = bodies + BODY_WIDTH * nb
    return (
        screws,
        home,
        links,
        arm,
        visc,
        coul,
        cvel,
        smooth,
        lim,
        rest,
        plo,
        phi,
        z,
        dz,
        theta,
        grad,
        step,
        bodies,
        width,
    )
