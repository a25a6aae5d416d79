"""Every cap on what one call may ask for, in one place.

A cap is not a physical limit of a robot (those are the robot's own
``limits``): it bounds the size or speed of a request, so that a typing error
(``rate = 1e300``) is refused with its bound before any work instead of
overflowing, filling the memory or running for hours. Each module that
enforces a cap takes it from here; error messages name the cap's value.
"""

from __future__ import annotations

__all__ = [
    "PATH_MAX_ACCELERATION",
    "PATH_MAX_RATE",
    "PATH_MAX_SPEED",
    "PRECHECK_MAX_SAMPLES",
    "SCENARIO_MAX_STEPS",
    "SIMULATION_MAX_SAMPLES",
    "SIMULATION_MAX_STEPS",
]

#: Largest path rate (rad/s), speed (m/s) and acceleration (1/s^2) accepted.
#: Why a bound: the paths are followed by sampled laws; at 1e3 rad/s the
#: tool turns a full radian per 1 ms control period (a 1 kHz law cannot
#: follow it, and at 10 kHz it turns 0.1 rad per step), two orders of
#: magnitude beyond any manipulator; larger values are typing errors.
PATH_MAX_RATE = 1e3
PATH_MAX_SPEED = 1e3
PATH_MAX_ACCELERATION = 1e6

#: Default cap on the number of result samples of :func:`chasles.simulate` (1000 s at
#: 1 kHz; about 0.34 GB for a 6-joint arm). Override with ``simulate(..., max_samples=)``.
SIMULATION_MAX_SAMPLES = 1_000_000
#: Default cap on the control steps (zero-order hold) or right-hand-side evaluations
#: (continuous control) of :func:`chasles.simulate`. Override with ``max_steps=``.
SIMULATION_MAX_STEPS = 10_000_000
#: Default cap on the control steps of one scenario run (``duration * control_rate``),
#: overridable with ``[simulation] max_steps``: a run holds about 0.4 kB per step, so
#: 10^6 steps are ~0.4 GB. Lower than :data:`SIMULATION_MAX_STEPS` because a scenario
#: also keeps and writes every sample.
SCENARIO_MAX_STEPS = 1_000_000
#: Largest number of samples of one path in the inverse-kinematics precheck.
PRECHECK_MAX_SAMPLES = 2000
