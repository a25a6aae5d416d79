"""The Unimation Puma 560: two published parameter sets of one arm.

:func:`puma560` is the Corke & Armstrong-Helouvry consensus model, exactly as
the standard-DH ``Puma560`` of the Robotics Toolbox; :func:`puma560_akb` is the
Armstrong, Khatib & Burdick (1986) model, re-expressed with the same joint
zeros and signs and the same base and tool frames, so that one can be the
controller's model and the other the simulated plant.
"""

from __future__ import annotations

import numpy as np

from ..robot import SerialRobot
from ._dh import DHLink, dh_to_poe, link_inertia

__all__ = [
    "COULOMB_VELOCITY",
    "PEDESTAL",
    "puma560",
    "puma560_akb",
]

_DEG = np.pi / 180.0
_INCH = 0.0254
#: Height of the shoulder axis above the mounting surface (26.45 in).
PEDESTAL = 26.45 * _INCH

_JOINT_NAMES = ("waist", "shoulder", "elbow", "wrist_1", "wrist_2", "wrist_3")

#: Joint limits of the Robotics Toolbox model (Wang & Chen 1991), rad.
_QLIM = np.array([[-160, 160], [-45, 225], [-225, 45], [-110, 170], [-100, 100], [-266, 266]], float) * _DEG

#: Named configurations, as in the Robotics Toolbox ``Puma560``.
_CONFIGURATIONS = {
    "qz": [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],  # zero angles: upper arm horizontal, forearm up ("L")
    "qr": [0.0, np.pi / 2, -np.pi / 2, 0.0, 0.0, 0.0],  # ready: arm vertical
    "qs": [0.0, 0.0, -np.pi / 2, 0.0, 0.0, 0.0],  # stretched out along x
    "qn": [0.0, np.pi / 4, -np.pi, 0.0, np.pi / 4, 0.0],  # nominal table-top picking pose
}

#: Gear ratios G (motor/joint), the same in both parameter sets.
_GEAR = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])

# Link 1 has no reported mass: only its inertia about the (vertical, fixed)
# waist axis enters the joint-space dynamics, so its mass and centre of mass
# are unobservable. SerialRobot needs a positive mass; this token value
# changes no joint torque (the centre of mass is put on the waist axis).
_UNOBSERVED_MASS = 1e-3

# The consensus link-3 inertia (Ixx, Iyy, Izz) = (0.066, 0.086, 0.0125) breaks
# the triangle inequality (0.066 + 0.0125 < 0.086), so no rigid body has it.
# Adding delta (I - y y') (y: link-3 axis along the elbow and shoulder joints)
# to link 3 adds delta * qd1^2 / 2 to the kinetic energy at every state,
# because the angular velocity of link 3 is qd1 z0 + (qd2 + qd3) y with z0
# perpendicular to y; taking delta off link 1's waist inertia cancels it. The
# joint-space dynamics (mass matrix, Coriolis, gravity) are unchanged.
_LINK3_TRIANGLE_FIX = 0.005

#: Regularisation of the Coulomb friction, rad/s: ``coulomb tanh(qd / 0.01)``
#: instead of the toolbox's ``coulomb sign(qd)`` (equal to it above about
#: 0.05 rad/s). With the ideal sign, joints that reverse (every joint but the
#: last on the demo helix) make a sampled law's friction compensation and an
#: explicit integrator chatter, and the simulated result depends on the step.
COULOMB_VELOCITY = 0.01


# ------------------------------------------------------------ consensus (Corke & Armstrong-Helouvry)
#: Standard DH table of :func:`puma560` (m, rad).
_CONSENSUS_DH = (
    DHLink(d=PEDESTAL, a=0.0, alpha=np.pi / 2),
    DHLink(d=0.0, a=0.4318, alpha=0.0),
    DHLink(d=0.15005, a=0.0203, alpha=-np.pi / 2),
    DHLink(d=0.4318, a=0.0, alpha=np.pi / 2),
    DHLink(d=0.0, a=0.0, alpha=-np.pi / 2),
    DHLink(d=0.0, a=0.0, alpha=0.0),
)
#: Link masses, kg, the same in both parameter sets (link 1: the token mass).
_MASSES = (_UNOBSERVED_MASS, 17.4, 4.8, 0.82, 0.34, 0.09)
#: Centres of mass, m, in the DH link axes.
_CONSENSUS_COMS = (
    (0.0, 0.0, 0.0),
    (-0.3638, 0.006, 0.2275),
    (-0.0203, -0.0141, 0.070),
    (0.0, 0.019, 0.0),
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 0.032),
)
_CONSENSUS_WAIST = 0.35 - _LINK3_TRIANGLE_FIX  # link-1 inertia about the waist axis (its y axis)
#: (Ixx, Iyy, Izz, Ixy, Iyz, Ixz) about the centre of mass, link axes, kg m^2.
_CONSENSUS_INERTIAS = (
    (_CONSENSUS_WAIST, _CONSENSUS_WAIST, _CONSENSUS_WAIST, 0, 0, 0),  # only Iyy (waist axis) is observable
    (0.13, 0.524, 0.539, 0, 0, 0),
    (0.066 + _LINK3_TRIANGLE_FIX, 0.086, 0.0125 + _LINK3_TRIANGLE_FIX, 0, 0, 0),
    (1.8e-3, 1.3e-3, 1.8e-3, 0, 0, 0),
    (0.3e-3, 0.4e-3, 0.3e-3, 0, 0, 0),
    (0.15e-3, 0.15e-3, 0.04e-3, 0, 0, 0),
)
#: Motor inertias Jm (kg m^2), motor-side viscous B (N m s/rad), Coulomb Tc+ and Tc- (N m).
_CONSENSUS_MOTOR_INERTIA = (200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6)
_CONSENSUS_MOTOR_VISCOUS = (1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6)
_CONSENSUS_COULOMB_PLUS = (0.395, 0.126, 0.132, 11.2e-3, 9.26e-3, 3.96e-3)
_CONSENSUS_COULOMB_MINUS = (-0.435, -0.071, -0.105, -16.9e-3, -14.5e-3, -10.5e-3)

# ------------------------------------------------------------ Armstrong, Khatib & Burdick
#: Modified DH table of :func:`puma560_akb` (m, rad), offsets making its zeros those of :func:`puma560`.
_AKB_DH = (
    DHLink(alpha=0.0, a=0.0, d=0.0, offset=np.pi),
    DHLink(alpha=-np.pi / 2, a=0.0, d=0.2435, offset=np.pi),
    DHLink(alpha=0.0, a=0.4318, d=-0.0934, offset=np.pi),
    DHLink(alpha=np.pi / 2, a=-0.0203, d=0.4331),
    DHLink(alpha=-np.pi / 2, a=0.0, d=0.0),
    DHLink(alpha=np.pi / 2, a=0.0, d=0.0),
)
_AKB_COMS = (
    (0.0, 0.0, 0.0),
    (0.068, 0.006, -0.016),
    (0.0, -0.070, 0.014),
    (0.0, 0.0, -0.019),
    (0.0, 0.0, 0.0),
    (0.0, 0.0, 0.032),
)
_AKB_WAIST = 0.35
_AKB_INERTIAS = (
    (_AKB_WAIST, _AKB_WAIST, _AKB_WAIST, 0, 0, 0),  # only Izz (waist axis) is observable
    (0.13, 0.524, 0.539, 0, 0, 0),
    (0.066, 0.0125, 0.066, 0, 0, 0),
    (1.8e-3, 1.8e-3, 1.3e-3, 0, 0, 0),
    (0.3e-3, 0.3e-3, 0.4e-3, 0, 0, 0),
    (0.15e-3, 0.15e-3, 0.04e-3, 0, 0, 0),
)
_AKB_MOTOR_INERTIA = (291e-6, 409e-6, 299e-6, 35e-6, 35e-6, 35e-6)


def _puma_robot(frames_screws, masses, coms, inertias, *, armature, viscous, coulomb, name, source):
    screws, frames, home, kinds = frames_screws
    links = [link_inertia(frames[i], masses[i], coms[i], inertias[i], name=_JOINT_NAMES[i] + " link") for i in range(6)]
    return SerialRobot.from_screws(
        screws,
        home,
        kinds,
        inertias=links,
        armature=armature,
        viscous=viscous,
        coulomb=coulomb,
        coulomb_velocity=None if coulomb is None else np.full(6, COULOMB_VELOCITY),
        lower=_QLIM[:, 0],
        upper=_QLIM[:, 1],
        joint_names=_JOINT_NAMES,
        name=name,
        source=source,
        configurations=_CONFIGURATIONS,
    )


def puma560() -> SerialRobot:
    """The Puma 560 with the consensus parameters of Corke & Armstrong-Helouvry.

    Standard DH kinematics, link masses, centres of mass, inertias, motor
    inertias, gear ratios and friction exactly as the Robotics Toolbox for
    Python ``roboticstoolbox.models.DH.Puma560`` (the base frame is on the
    mounting surface, 26.45 in below the shoulder), with the same joint-angle
    zeros and signs: gravity torque, mass matrix and friction in joint space
    equal the toolbox's.

    Returns
    -------
    SerialRobot
        Six revolute joints; tool frame = DH frame 6 at the wrist centre.
        Named configurations ``qz``, ``qr``, ``qs``, ``qn`` (as in the
        toolbox); joint limits from the toolbox's ``qlim``.

    Notes
    -----
    DH table (standard; m, rad)::

        joint   d         a        alpha
        1       0.6718    0         pi/2
        2       0         0.4318    0
        3       0.15005   0.0203   -pi/2
        4       0.4318    0         pi/2
        5       0         0        -pi/2
        6       0         0         0

    - Armature ``G^2 Jm`` with ``Jm`` the motor inertia and ``G`` the gear
      ratio, as the toolbox adds to the mass-matrix diagonal.
    - Friction: the toolbox stores motor-side viscous ``B`` and asymmetric
      Coulomb ``(Tc+, Tc-)`` and its ``friction(qd)`` returns
      ``-(G^2 B qd + |G| Tc(sign qd))`` at the joint. Here ``viscous =
      G^2 B`` (identical) and, since the Coulomb term here is symmetric,
      ``coulomb = |G| (Tc+ + |Tc-|) / 2``: the mean of the two directions.
      The toolbox's Coulomb torque differs from this by
      ``|G| (Tc+ - |Tc-|) / 2``, at most 2.96 N m (joint 2), 1.25 N m at
      the waist; the viscous parts are equal. The Coulomb friction is
      regularised as ``coulomb tanh(qd / 0.01 rad/s)`` (see
      :data:`COULOMB_VELOCITY`); ``robot.replace(coulomb_velocity=0)`` gives
      the ideal ``sign(qd)``.
    - Link 1 has no published mass; a token 1 g on the waist axis is used
      (no effect on any joint torque). The consensus link-3 inertia breaks
      the triangle inequality; 0.005 kg m^2 is moved between link 3 (added
      to ``Ixx`` and ``Izz``) and link 1 (taken off its waist inertia) in a
      way that leaves all joint-space dynamics exactly unchanged.

    References
    ----------
    - P. Corke and B. Armstrong-Helouvry, "A search for consensus among model
      parameters reported for the PUMA 560 robot", Proc. IEEE ICRA, San
      Diego, 1994, pp. 1608-1613.
    - P. Corke, Robotics Toolbox for Python, ``models/DH/Puma560.py``
      (roboticstoolbox-python 1.5.0); joint limits from Wang & Chen, IEEE
      Trans. Robotics and Automation 7(4), 1991.
    """
    G = _GEAR
    return _puma_robot(
        dh_to_poe(_CONSENSUS_DH, "standard"),
        _MASSES,
        _CONSENSUS_COMS,
        _CONSENSUS_INERTIAS,
        armature=G**2 * np.array(_CONSENSUS_MOTOR_INERTIA),
        viscous=G**2 * np.array(_CONSENSUS_MOTOR_VISCOUS),
        coulomb=np.abs(G) * (np.array(_CONSENSUS_COULOMB_PLUS) + np.abs(np.array(_CONSENSUS_COULOMB_MINUS))) / 2,
        name="Puma 560",
        source="Corke & Armstrong-Helouvry, ICRA 1994 (consensus); Robotics Toolbox Puma560",
    )


def puma560_akb() -> SerialRobot:
    """The Puma 560 with the parameters of Armstrong, Khatib & Burdick (1986).

    The modified-DH model of the Robotics Toolbox (``mdl_puma560akb``),
    re-expressed so that it can stand in for :func:`puma560`: the same joint
    zeros and signs (``q`` here is the ``q`` of :func:`puma560`), the same
    base frame (on the mounting surface, the shoulder 26.45 in above it) and
    the same tool-frame orientation at the wrist centre, the same named
    configurations and joint limits.

    Returns
    -------
    SerialRobot

    Notes
    -----
    Modified DH table of AKB (row ``i`` holds ``alpha_{i-1}``, ``a_{i-1}``,
    ``d_i``; m, rad)::

        joint   alpha    a         d
        1        0       0         0
        2       -pi/2    0         0.2435
        3        0       0.4318   -0.0934
        4        pi/2   -0.0203    0.4331
        5       -pi/2    0         0
        6        pi/2    0         0

    AKB follow Lee's sign of the link twist, for which the zero-angle arm is
    a "lefty" where the toolbox's (Paul's) is a "righty". The two agree for
    ``theta_AKB = q + (pi, pi, pi, 0, 0, 0)``, with the AKB frame 0 lifted
    by 26.45 in and the tool turned by ``Rz(pi)`` about the last axis; that
    is the model built here. What remains different is what the two papers
    measured:

    - kinematics: forearm length ``d4`` 0.4331 m here, 0.4318 m in
      :func:`puma560`; shoulder offset 0.1501 m vs 0.15005 m. The wrist
      centres differ by about 1.3 mm.
    - inertial parameters and motor inertias (AKB's ``Jm`` are
      291, 409, 299, 35, 35, 35 x 1e-6 kg m^2); the gear ratios are the same.
    - friction: AKB report none, so viscous and Coulomb friction are zero.
    - link 1: no mass reported; a token 1 g on the waist axis is used, which
      changes no joint torque.

    References
    ----------
    - B. Armstrong, O. Khatib and J. Burdick, "The explicit dynamic model
      and inertial parameters of the PUMA 560 arm", Proc. IEEE ICRA, 1986,
      pp. 510-518.
    - P. Corke, Robotics Toolbox for MATLAB, ``models/mdl_puma560akb.m``.
    """
    base = np.eye(4)
    base[2, 3] = PEDESTAL
    tool = np.diag([-1.0, -1.0, 1.0, 1.0])  # Rz(pi)
    return _puma_robot(
        dh_to_poe(_AKB_DH, "modified", base=base, tool=tool),
        _MASSES,
        _AKB_COMS,
        _AKB_INERTIAS,
        armature=_GEAR**2 * np.array(_AKB_MOTOR_INERTIA),
        viscous=None,
        coulomb=None,
        name="Puma 560 (AKB)",
        source="Armstrong, Khatib & Burdick, ICRA 1986; Robotics Toolbox mdl_puma560akb",
    )
