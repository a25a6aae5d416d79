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

#: Smallest path rate (rad/s), speed (m/s) and acceleration (1/s^2, m/s^2, rad/s^2) accepted from a
#: scenario. Why a floor: below about 1e-154 the squares in a norm underflow to 0 (a rate of 1e-320 made
#: the twist's norm 0 and divided by it); 1e-9 is a nanometre a second, far below any motion that runs.
PATH_MIN_RATE = 1e-9
PATH_MIN_SPEED = 1e-9
PATH_MIN_ACCELERATION = 1e-9
#: Largest turn of one program segment (``angle``), rad: about 160 turns.
PATH_MAX_ANGLE = 1e3
#: Largest G-code feed multiplier (``[path] speed_override``) and smallest.
PATH_MAX_SPEED_OVERRIDE = 1e3
PATH_MIN_SPEED_OVERRIDE = 1e-3
#: Largest distance (m) a scenario may give for a position or a displacement: a path's point, centre,
#: translation or segment position (from the tool's start) and a payload's centre of mass (tool frame).
#: A manipulator reaches about a metre; 1e3 m keeps every product of distances and rates finite.
SCENARIO_MAX_DISTANCE = 1e3
#: Longest duration (s) of ``[simulation]`` and of a timed path: at the plant's 1 ms step, 1e4 s is
#: :data:`SIMULATION_MAX_STEPS` integration steps whatever the control rate.
SCENARIO_MAX_DURATION = 1e4
#: Fastest control rate of a scenario, Hz (a 1 ns period; a torque-controlled arm runs at 1 kHz): with
#: ``duration >= 1 / control_rate`` and ``duration * control_rate <= max_steps`` it keeps every time finite.
SCENARIO_MAX_CONTROL_RATE = 1e9
#: Largest gain of a control law, in its own unit (1/s, 1/s^2, 1/s^3, the adaptation gain):
#: a sampled feedback at 1e9 is stable only at half a gigahertz, far beyond any robot controller.
CONTROL_MAX_GAIN = 1e9
#: Heaviest payload (kg) and largest friction scale of a scenario's plant.
SCENARIO_MAX_PAYLOAD = 1e3
SCENARIO_MAX_FRICTION_SCALE = 1e3
#: Largest sensor-noise standard deviation of a scenario (rad and rad/s).
SCENARIO_MAX_NOISE = 1e3

__all__ += [
    "CONTROL_MAX_GAIN",
    "PATH_MAX_ANGLE",
    "PATH_MAX_SPEED_OVERRIDE",
    "PATH_MIN_ACCELERATION",
    "PATH_MIN_RATE",
    "PATH_MIN_SPEED",
    "PATH_MIN_SPEED_OVERRIDE",
    "SCENARIO_MAX_CONTROL_RATE",
    "SCENARIO_MAX_DISTANCE",
    "SCENARIO_MAX_DURATION",
    "SCENARIO_MAX_FRICTION_SCALE",
    "SCENARIO_MAX_NOISE",
    "SCENARIO_MAX_PAYLOAD",
]

#: Smallest positive gain of a control law (a law divides by some, e.g. the adaptation gain: 1/1e-320
#: overflows).
CONTROL_MIN_GAIN = 1e-9
__all__ += ["CONTROL_MIN_GAIN"]

#: Largest joint coordinate (rad or m) and joint rate (rad/s or m/s) a control law's ``torque`` takes, and the
#: largest ``|t|`` (s). Why a bound and not only "finite": ``qd = 1e200`` squares to inf in the Coriolis terms
#: and the torque came back NaN with no error; 1e6 rad is 160,000 turns and 1e6 rad/s ten million rpm, far
#: beyond any joint, and 1e12 s (30,000 years) leaves room for a clock since an epoch. Also compiled into the
#: law kernels (chasles._compiled.law_kernels reads them at its compile: edit that file too when changing them).
JOINT_MAX_COORDINATE = 1e6
JOINT_MAX_RATE = 1e6
CONTROL_MAX_TIME = 1e12
#: Most RK4 substeps a rigid-body plant takes per ``advance`` (one control period): a stiff friction
#: (``friction_scale = 1e9``) asked for 5.6e8 per 1 ms and the run would have taken days. 10^4 substeps of a
#: 1 ms period is a 0.1 us step, for a friction rate of up to 1.4e7 /s (``dynamics.friction_rate``).
PLANT_MAX_SUBSTEPS = 10_000
#: Most plant integration steps of a run (control steps times RK4 or MuJoCo steps per control period), as a
#: multiple of its ``max_steps``: 3 x 10^7 by default (2-8 us each on a 6-joint arm: one to four minutes),
#: 3 x 10^6 for a scenario (``SCENARIO_MAX_STEPS``), which a 1 s run at 1 kHz reaches only past 3000 substeps.
SIMULATION_SUBSTEP_FACTOR = 3
#: The most memory (bytes) the arrays of one ``PlantStack`` or one ``simulate_batch`` call may take, estimated
#: from the number of runs, joints and samples and refused before anything is allocated (a stack of 10^7
#: variants tried to allocate 8.9 GiB): 2 GiB is about 10^6 six-joint plants or 5 x 10^5 summarised runs.
BATCH_MAX_BYTES = 2 * 1024**3
#: Rounds of halving the grid intervals of :func:`chasles.paths.time_optimal` where its check between grid
#: points finds a limit exceeded (each round one more solve of the grid).
TIME_OPTIMAL_REFINE_ROUNDS = 4
#: Then, rounds at most of tightening the limits locally where one is still exceeded.
TIME_OPTIMAL_REPAIR_ROUNDS = 8
#: Largest magnitude of an entry of a mass-like or parameter array a public function takes (inertias, inertial
#: parameters, a regression's unknowns, a twist for a joint velocity): its squares and products with a few others
#: stay finite (1e308 entries gave inf/NaN results, or a LinAlgError in an eigen-solver); 1e100 is beyond any
#: physical value in SI units.
ARRAY_MAX_MAGNITUDE = 1e100
#: Longest step (s) of a plant's integrator (MuJoCo's ``timestep``): a robot's dynamics change within
#: milliseconds; a step of 1e200 s passed and was then refused for its friction, naming the control period.
PLANT_MAX_TIMESTEP = 1.0
#: Most Newton steps of one inverse kinematics (``max_iter``): about 2 s on a 6-joint arm; it converges in
#: tens, and ``max_iter = 10**18`` at a target it cannot reach within the joint bound ran for ever.
IK_MAX_ITERATIONS = 100_000
#: Shortest duration (s) of a timed path (``pose_to_pose``): 5e-324 s made its average speed NaN.
PATH_MIN_DURATION = 1e-9
__all__ += [
    "PATH_MIN_DURATION",
    "IK_MAX_ITERATIONS",
    "ARRAY_MAX_MAGNITUDE",
    "PLANT_MAX_TIMESTEP",
    "BATCH_MAX_BYTES",
    "CONTROL_MAX_TIME",
    "JOINT_MAX_COORDINATE",
    "JOINT_MAX_RATE",
    "PLANT_MAX_SUBSTEPS",
    "SIMULATION_SUBSTEP_FACTOR",
    "TIME_OPTIMAL_REFINE_ROUNDS",
    "TIME_OPTIMAL_REPAIR_ROUNDS",
]
