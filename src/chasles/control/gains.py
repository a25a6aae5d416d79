"""The default gains of the control laws, written once.

The control classes take their keyword defaults from here; the scenario
registry, the hardware driver and the documentation should too, so that a
default is changed in one place. With a perfect model each law's closed loop
is linear in its error, and these values place its poles:

- ``KP``, ``KV``: pose and twist gains of the tracking laws
  (``e'' + kv e' + kp e = 0``); ``KV**2 = 4 KP`` is critical damping, both
  poles at ``-KV / 2 = -10 1/s`` (the adaptive law's ``lam = k = 10``);
- ``GAIN``: the twist feedback of the stabilised and accelerating geodesic
  laws (``dV/dt = GAIN (twist - V)``, one pole at ``-10 1/s``);
- ``GAMMA``, ``GAMMA_FRICTION``: the adaptation gains of the adaptive law;
- ``KI``, ``INTEGRAL_LIMIT``: the integral law (stable for ``KI < KP KV``);
- ``POSTURE_KP``, ``POSTURE_KD``: the null-space posture spring, a
  critically damped 5 rad/s mode, slow beside the task's 10-20 rad/s;
- ``IMPEDANCE_STIFFNESS``, ``IMPEDANCE_DAMPING``, ``FORCE_KP``, ``FORCE_KI``,
  ``FORCE_INTEGRAL_LIMIT``: the contact laws (:mod:`chasles.control.impedance`,
  :mod:`chasles.control.hybrid`), in N, m, rad and s;
- ``DAMPING``: the largest damping of the damped least squares near a
  singular Jacobian.
"""

from __future__ import annotations

__all__ = [
    "DAMPING",
    "GAIN",
    "GAMMA",
    "GAMMA_FRICTION",
    "INTEGRAL_LIMIT",
    "KI",
    "EXCITATION_FLOOR",
    "FORCE_INTEGRAL_LIMIT",
    "FORCE_KI",
    "FORCE_KP",
    "IMPEDANCE_DAMPING",
    "IMPEDANCE_STIFFNESS",
    "EXCITATION_KP",
    "EXCITATION_KV",
    "KP",
    "KV",
    "POSTURE_KD",
    "POSTURE_KP",
]

#: Pose gain of the tracking laws, 1/s^2.
KP = 100.0
#: Twist gain of the tracking laws, 1/s (``KV**2 = 4 KP``: critically damped).
KV = 20.0
#: Twist feedback gain of the stabilised and accelerating geodesic laws and of the sequence controller, 1/s.
GAIN = 10.0
#: Adaptation gain of the adaptive law's inertial parameters, kg^2/J.
GAMMA = 20.0
#: Adaptation gain of the adaptive law's friction parameters, (N m)^2/J.
GAMMA_FRICTION = 50.0
#: Integral gain of the integral law, 1/s^3 (below ``KP KV = 2000``).
KI = 200.0
#: Anti-windup bound of the integral law on each ``|ki z_j|``, rad/s^2 and m/s^2.
INTEGRAL_LIMIT = 50.0
#: Stiffness of the null-space posture spring, 1/s^2.
POSTURE_KP = 25.0
#: Damping of the null-space posture spring, 1/s.
POSTURE_KD = 10.0
#: Largest damping of the damped least squares near a singular Jacobian (``singularity="damped"``).
DAMPING = 0.05
#: Joint-space gains of the identification's excitation tracker (:class:`chasles.identify.ExcitationTracker`):
#: stiff position feedback, 1/s^2, light damping, 1/s, and the inertia added to every joint, kg m^2 (why
#: these: the tracker's docstring).
EXCITATION_KP = 1600.0
EXCITATION_KV = 25.0
EXCITATION_FLOOR = 0.01
#: Stiffness of the impedance and hybrid laws in the screw frame: rotation, N m/rad, and translation, N/m.
IMPEDANCE_STIFFNESS = (50.0, 2000.0)
#: Damping of the impedance and hybrid laws in the screw frame: rotation, N m s/rad, and translation, N s/m.
IMPEDANCE_DAMPING = (5.0, 200.0)
#: Proportional gain of the hybrid law on the force error (dimensionless: N per N).
FORCE_KP = 0.0
#: Integral gain of the hybrid law on the force error, 1/s (N per N s).
FORCE_KI = 10.0
#: Anti-windup bound of the hybrid law on each ``|ki z_j|``, N (or N m).
FORCE_INTEGRAL_LIMIT = 20.0
