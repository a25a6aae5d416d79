"""The batch kernel's inputs are bounded where they enter (issue 29): states, gains and a PlantStack's robots.

Each case was accepted before and overflowed inside the compiled loop (a
``nonfinite`` run, or a stack whose inertias were inf); now it is an
``ArgumentError`` naming the value, raised before any work.
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import control, models, paths
from chasles.errors import ArgumentError
from chasles.sim.batch import PlantStack, simulate_batch


@pytest.fixture(scope="module")
def setup():
    robot = models.puma560()
    q0 = robot.configurations["qn"]
    g = robot.fk(q0)
    path = paths.helix(g, point=g[:3, 3] + [-0.1, 0.0, 0.0], axis=[0, 0, 1], pitch=0.01, rate=1.0)
    return robot, q0, control.ScrewTrackingController(robot, path, kp=100.0, kv=20.0)


@pytest.mark.parametrize(
    ("which", "value", "match"),
    [
        ("q0", 1e200, r"q0\[0\] must be within \+-1e\+06"),
        ("qd0", 1e200, r"qd0\[0\] must be within \+-1e\+06"),
        ("qd0", -1e7, r"qd0\[0\] must be within"),
    ],
)
def test_initial_states_beyond_the_laws_bounds_are_refused_naming_the_row(setup, which, value, match):
    robot, q0, ctrl = setup
    states = {"q0": q0.copy(), "qd0": np.zeros(robot.n)}
    states[which][2] = value
    with pytest.raises(ArgumentError, match=match):
        simulate_batch(robot, ctrl, states["q0"], states["qd0"], 0.01)


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"payload_mass": [0.5, 1e308]}, r"payload_mass must be N finite masses"),
        ({"payload_mass": [0.5], "payload_com": [0.0, 0.0, 1e200]}, r"payload_com must be .* within \+-1000 m"),
        ({"mass_scale": [1.0, 1e300]}, r"mass_scale must be .* at most 1e\+100"),
    ],
)
def test_a_plant_stack_refuses_overflowing_variants(setup, options, match):
    robot, _, _ = setup
    with pytest.raises(ArgumentError, match=match):
        PlantStack(robot, **options)


@pytest.mark.parametrize("gain", ["kp", "kv"])
def test_a_gain_beyond_the_cap_is_refused_where_the_law_is_built(setup, gain):
    robot, _, ctrl = setup
    gains = {"kp": 100.0, "kv": 20.0, gain: 1e300}
    with pytest.raises(ArgumentError, match=rf"{gain} must be at most 1e\+09 \(chasles.caps.CONTROL_MAX_GAIN\)"):
        control.ScrewTrackingController(robot, ctrl.path, **gains)


def test_a_run_whose_state_leaves_the_laws_bounds_ends_named_not_with_a_nan_torque(setup):
    """The compiled loop checks the law's bounds before each step (a code, named by Python), as the laws do."""
    robot, q0, ctrl = setup
    wild = control.ScrewTrackingController(robot, ctrl.path, kp=1e9, kv=1e9)  # unstable at 1 kHz: qd ~1e12 in a step
    result = simulate_batch(robot, wild, q0, None, 0.2, stop_at_joint_limits=False, stop_at_velocity_limits=False)
    assert result.status.tolist() == ["nonfinite"]
    assert "left the control law's bounds (|q| <= 1e+06, |qd| <= 1e+06" in result.messages[0]
    assert np.all(np.isfinite(result.q_last)) and np.all(np.isfinite(result.qd_last))
