"""Issue 29, the numbers: each test here failed on main 7add06b (a hang, a NaN, a wrong error) and passes now.

Items 1 (substeps), 2 (NaN torque), 3 (scenario numbers), 5 (stacks and batches) and 6 (small places)
of the issue; the G-code and output items are tested elsewhere. The random-input fuzzing of every public
function and law is tests/test_fuzz.py.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from chasles import caps, dynamics, paths, se3, simulate
from chasles._compiled import api as fast
from chasles.control import (
    AcceleratingGeodesicController,
    AdaptiveScrewTrackingController,
    ComputedTorqueController,
    GeodesicController,
    IntegralScrewTrackingController,
    InverseDynamicsController,
    ScrewTrackingController,
    StabilizedGeodesicController,
    TaskSpaceInverseDynamicsController,
)
from chasles.errors import ArgumentError, ChaslesError, NonfiniteResultError
from chasles.models import panda, puma560
from chasles.plants import RigidBodyPlant
from chasles.sim.batch import PlantStack, simulate_batch

Q0 = np.array([0.2, 0.7, -2.5, 0.3, 0.9, 0.2])
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def robot():
    return puma560()


@pytest.fixture(scope="module")
def path(robot):
    g = robot.fk(Q0)
    return paths.helix(g, point=g[:3, 3] + [-0.1, 0.05, 0.0], axis=[0, 0, 1], pitch=0.02, rate=0.5)


class GravityOnly:
    def __init__(self, robot):
        self.robot = robot

    def torque(self, t, q, qd):
        return dynamics.gravity_torque(self.robot, q)


# ------------------------------------------------------------------ item 1: substeps bounded
def test_a_stiff_friction_is_refused_before_the_run_instead_of_taking_days(robot, monkeypatch):
    """friction x 1e9 asked for ~3.5e6 RK4 substeps per 1 ms period (the issue's friction_scale = 1e9)."""
    stiff = robot.replace(viscous=robot.viscous * 1e9)
    plant = RigidBodyPlant(stiff)
    plant.reset(Q0, np.zeros(6))
    with pytest.raises(ArgumentError, match=r"would need 3\.50\de\+06 substeps per 1 ms"):
        plant.steps_for(1e-3)  # on main: 3.5e6, and the run below took days
    # Refused before the run: the law is never asked for a torque and the plant never advances (counted,
    # not timed: a wall-clock bound also fails a refusal that is immediate on a loaded machine).
    law, work = GravityOnly(stiff), []
    real_torque, real_advance = law.torque, RigidBodyPlant.advance
    law.torque = lambda t, q, qd: work.append(("torque", t)) or real_torque(t, q, qd)
    monkeypatch.setattr(
        RigidBodyPlant, "advance", lambda self, *a: work.append(("advance", a[1])) or real_advance(self, *a)
    )
    with pytest.raises(ArgumentError, match=r"PLANT_MAX_SUBSTEPS = 10000.*friction"):
        simulate(stiff, law, Q0, duration=0.2)
    assert work == []


def test_the_substeps_needed_are_those_of_the_stability_bound(robot):
    """The refusal is at ceil(period * rate / (2.785 / 2)) > 10^4 substeps: hand-computed rates either side."""
    from chasles.sim.plants.rigid_body import rk4_substeps

    at_cap = caps.PLANT_MAX_SUBSTEPS * (2.785293563405282 / 2) / 1e-3  # /s: h * rate = 2.785 / 2 at 10^4 steps
    assert rk4_substeps(0.9999999 * at_cap, 1e-3) == caps.PLANT_MAX_SUBSTEPS
    with pytest.raises(ArgumentError, match=r"would need 1\.001e\+04 substeps"):
        rk4_substeps(1.001 * at_cap, 1e-3)


@pytest.mark.parametrize("substeps", [10**9, 10_001, math.inf, 0, 2.5, "many"])
def test_a_given_number_of_substeps_is_bounded(robot, substeps):
    with pytest.raises(ArgumentError, match=r"substeps must be a positive integer.*PLANT_MAX_SUBSTEPS = 10000"):
        RigidBodyPlant(robot, substeps=substeps)
    with pytest.raises(ArgumentError, match=r"substeps must be a positive integer.*PLANT_MAX_SUBSTEPS = 10000"):
        PlantStack(robot, substeps=substeps)


def test_a_run_of_too_many_integration_steps_is_refused_before_any_work(robot):
    """100 substeps a period: 1000 steps x 100 = 1e5 integration steps > 3 x max_steps = 3e4."""
    plant = RigidBodyPlant(robot, substeps=100)
    with pytest.raises(ArgumentError, match=r"100000 plant integration steps.*3 x max_steps = 30000"):
        simulate(plant, GravityOnly(robot), Q0, duration=1.0, max_steps=10_000)


def test_a_mujoco_step_that_divides_the_period_too_finely_is_refused():
    pytest.importorskip("mujoco")
    from chasles.plants import MujocoPlant

    r = panda()
    q = np.clip(np.zeros(r.n), r.lower, r.upper)
    plant = MujocoPlant(r, timestep=1e-8)
    with pytest.raises(ArgumentError, match=r"MuJoCo steps.*PLANT_MAX_SUBSTEPS"):
        simulate(plant, GravityOnly(r), q, duration=0.01)


# --------------------------------------------------- item 2: NaN torque refused, naming the argument
def _laws(robot, path):
    return {
        "stabilized": StabilizedGeodesicController(robot, path.screw, gain=5.0),
        "stabilized numpy": StabilizedGeodesicController(robot, path.screw, gain=5.0, method="numpy"),
        "geodesic": GeodesicController(robot),
        "accelerating": AcceleratingGeodesicController(robot, path.screw, 1.0, 5.0),
        "tracking": ScrewTrackingController(robot, path, kp=10.0, kv=5.0),
        "integral": IntegralScrewTrackingController(robot, path, kp=100.0, kv=20.0),
        "adaptive": AdaptiveScrewTrackingController(robot, path, kp=100.0, kv=20.0),
        "task-space ID": TaskSpaceInverseDynamicsController(robot, path, kp=100.0, kv=20.0),
        "computed torque": ComputedTorqueController(robot, path),
        "inverse dynamics": InverseDynamicsController(robot, path, kp=100.0, kv=20.0),
    }


LAWS = [
    "stabilized",
    "stabilized numpy",
    "geodesic",
    "accelerating",
    "tracking",
    "integral",
    "adaptive",
    "task-space ID",
    "computed torque",
    "inverse dynamics",
]


def test_the_law_list_is_every_law(robot, path):
    assert list(_laws(robot, path)) == LAWS


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("big", [1e200, 1e250, 1e308, -1e300, np.inf, np.nan])
def test_every_law_refuses_a_huge_q_or_qd_naming_it(robot, path, law, big):
    """On main the twist laws returned NaN torque for q or qd of 1e200..1e308 (no error)."""
    for arg in ("q", "qd"):
        ctrl = _laws(robot, path)[law]
        q, qd = Q0.copy(), np.zeros(6)
        (q if arg == "q" else qd)[2] = big
        with pytest.raises(ArgumentError, match=rf"^{arg} must be"):
            ctrl.torque(0.0, q, qd)


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("t", [1e308, -1e308, 2e12, np.inf, np.nan])
def test_every_law_refuses_a_time_beyond_its_bound_naming_t(robot, path, law, t):
    """On main t = 1e308 gave NaN torque (tracking, integral, adaptive) or an error about exp's screw."""
    with pytest.raises(ArgumentError, match=r"^t must be (finite|a finite time in s|within \|t\| <= 1e\+12 s), got"):
        _laws(robot, path)[law].torque(t, Q0, np.zeros(6))


@pytest.mark.parametrize("law", LAWS)
def test_every_law_at_the_bounds_gives_a_finite_torque_or_names_the_overflow(robot, path, law):
    """Just inside the bounds: a finite torque, or a NonfiniteResultError naming the state (never NaN)."""
    for t, q, qd in [
        (caps.CONTROL_MAX_TIME, Q0, np.zeros(6)),
        (0.0, Q0 + caps.JOINT_MAX_COORDINATE - 1.0, np.zeros(6)),
        (0.0, Q0, np.full(6, caps.JOINT_MAX_RATE)),
    ]:
        ctrl = _laws(robot, path)[law]
        try:
            tau = ctrl.torque(t, q, qd)
        except NonfiniteResultError as exc:
            assert "q = " in str(exc) or "overflow" in str(exc)
            continue
        except ChaslesError as exc:  # a singular Jacobian or an unreachable path at that state
            assert type(exc).__name__ in ("SingularConfigurationError", "InverseKinematicsError"), exc
            continue
        assert np.all(np.isfinite(tau)), (law, t, tau)


def test_the_compiled_step_returns_a_code_for_a_nonfinite_torque(robot, path):
    """The kernel's codes: OVERFLOW for a non-finite torque (here from a NaN gain written into the packed law,
    which no constructor accepts), 1 / 2 for q / qd beyond their bounds, -1 for t beyond its bound."""
    from chasles._compiled import law_kernels as lk

    ctrl = StabilizedGeodesicController(robot, path.screw, gain=5.0)
    ctrl.torque(0.0, Q0, np.zeros(6))  # packs the law
    step, links, home, law, counts, _n = ctrl._fast
    law = law.copy()
    law[lk.GAIN] = np.nan  # what no constructor accepts: the step's own output check
    tau = np.empty(6)
    assert step(links, home, law, 0.0, Q0.copy(), np.zeros(6), tau, counts.copy()) == lk.OVERFLOW
    assert step(links, home, law, 0.0, np.full(6, 1e7), np.zeros(6), tau, counts.copy()) == 1
    assert step(links, home, law, 0.0, Q0.copy(), np.full(6, 2e6), tau, counts.copy()) == 2
    assert step(links, home, law, 1e13, Q0.copy(), np.zeros(6), tau, counts.copy()) == -1


@pytest.mark.parametrize(
    "kwargs",
    [
        {"q": Q0, "qd": np.full(6, 1e300)},
        {"q": Q0 + 1e300, "qd": np.zeros(6)},
        {"q": Q0, "qd": np.zeros(6), "twist_rate": np.full(6, 1e307)},
    ],
)
def test_twist_control_torque_refuses_an_overflow_instead_of_nan_and_sigma_inf(robot, kwargs):
    """On main: tau NaN, and sigma_min = inf at q = 1e300."""
    args = {"twist_rate": np.zeros(6), **kwargs}
    with pytest.raises(NonfiniteResultError, match=r"the result overflows: the inputs are too large \(q = "):
        fast.twist_control_torque(robot, damping=0.01, twist_gain=1.0, **args)
    # the documented case stays: an exactly singular J, undamped, may give a non-finite torque with its sigma
    _tau, sigma = fast.twist_control_torque(robot, np.zeros(6), np.zeros(6), np.ones(6))
    assert sigma < 1e-8


# ------------------------------------------------ item 3 (non-G-code): a scenario's numbers, exit 2
@pytest.mark.slow
@pytest.mark.parametrize(
    ("example", "key", "value", "message"),
    [
        ("line.toml", "speed", "1e300", r"path.speed = 1e\+300: expected a positive number between 1e-09 and 1000"),
        ("helix.toml", "rate", "1e5", r"path.rate = 100000.0: expected a positive number between 1e-09 and 1000"),
        ("helix.toml", "pitch", "1e6", r"path.pitch = 1000000.0: expected \|pitch\| <= 1000 m/rad"),
        ("line.toml", "friction_scale", "1e9", r"plant\[1\].friction_scale = 1000000000.0: expected a number >= 0"),
    ],
)
def test_a_scenario_number_beyond_its_bound_is_bad_input_naming_the_key(tmp_path, example, key, value, message):
    import re

    text = (EXAMPLES / example).read_text()
    text, count = re.subn(rf"\n{key} *=[^\n#]*", f"\n{key} = {value}", text, count=1)
    assert count == 1
    scenario = tmp_path / example
    scenario.write_text(text)
    proc = subprocess.run(
        [sys.executable, "-m", "chasles", "run", str(scenario), "--out", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 2, proc.stderr
    assert re.search(message, proc.stderr), proc.stderr
    assert "internal error" not in proc.stderr


# -------------------------------------------------- item 5: memory refused before allocation
def test_a_plant_stack_of_ten_million_is_refused_before_allocating(robot):
    import tracemalloc

    mass = np.zeros(10**7)  # 80 MB the caller holds; the stack would add ~15 GiB
    tracemalloc.start()
    try:
        with pytest.raises(ArgumentError, match=r"PlantStack of 10000000 variants.*BATCH_MAX_BYTES = 2 GiB"):
            PlantStack(robot, payload_mass=mass)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 50e6, peak


def test_a_batch_too_large_for_memory_is_refused_before_allocating(robot, path):
    ctrl = StabilizedGeodesicController(robot, path.screw, gain=5.0)
    q0 = np.broadcast_to(Q0, (10**6, 6))
    with pytest.raises(ArgumentError, match=r"a batch of 1000000 runs needs about .* GiB"):
        simulate_batch(robot, ctrl, q0, duration=0.01)


# ---------------------------------------------------------------- item 6: small places
def test_qp_of_a_huge_pitch_is_refused_and_a_large_one_is_exact():
    with pytest.raises(ArgumentError, match=r"p must be a pitch with \|2 p\| finite"):
        se3.Qp(1e308)
    Q = se3.Qp(1e300)  # -2 p on the Killing block, the Klein form elsewhere, no NaN from 0 * inf
    assert np.all(np.isfinite(Q))
    assert np.array_equal(np.diag(Q)[:3], [-2e300] * 3) and np.array_equal(Q[:3, 3:], np.eye(3))


def test_pitch_of_a_huge_screw_is_an_error_not_nan():
    with pytest.raises(NonfiniteResultError, match="overflows"):
        se3.pitch([1e300] * 6)


@pytest.mark.parametrize("bad", [np.nan, -1.0, 0.0, np.inf, 2.0])
def test_sample_period_is_checked_with_a_control_period(robot, bad):
    """On main sample_period = nan, -1 or 0 was ignored when a control period was set."""
    with pytest.raises(ArgumentError, match=r"sample_period must be positive and at most the duration"):
        simulate(robot, GravityOnly(robot), Q0, duration=0.01, control_period=1e-3, sample_period=bad)


@pytest.mark.parametrize("control_period", [1e-3, None])
def test_a_huge_duration_is_refused_by_its_cap_naming_it(robot, control_period):
    """On main: OverflowError('cannot convert float infinity to integer'), naming nothing."""
    with pytest.raises(ArgumentError, match=r"the run needs 1e\+300 (control steps|samples) \(1e\+308 s"):
        simulate(robot, GravityOnly(robot), Q0, duration=1e308, control_period=control_period)


def test_a_batch_of_no_run_is_refused_naming_what_is_empty(robot, path):
    """On main: numpy's 'need at least one array to stack'."""
    ctrl = StabilizedGeodesicController(robot, path.screw, gain=5.0)
    with pytest.raises(ArgumentError, match=r"at least one variant; got none \(payload_mass of length 0\)"):
        simulate_batch(PlantStack(robot, payload_mass=np.zeros(0)), ctrl, Q0, duration=0.01)
    with pytest.raises(ArgumentError, match=r"q0 must have shape \(6,\) or \(N, 6\)"):
        simulate_batch(robot, ctrl, np.zeros((0, 6)), duration=0.01)


@pytest.mark.parametrize(
    ("call", "qd"),
    [
        (lambda r, qd: dynamics.friction_torque(r, qd), [0.0, 0.5, -1e308, 1e12, -1e308, -1e250]),  # the fuzz's case
        (lambda r, qd: dynamics.kinetic_energy(r, np.zeros(6), qd), [1e200] * 6),
    ],
    ids=["friction_torque", "kinetic_energy"],
)
def test_dynamics_that_overflow_say_so_naming_qd(call, qd):
    # found by tests/fuzz_cases.py: friction_torque returned -inf for qd = -1e308 (viscous qd overflows)
    with pytest.raises(NonfiniteResultError, match=r"overflows.*qd = "):
        call(puma560(), np.array(qd))
