"""The force laws end to end on the MuJoCo contact scenes (issue 24): the hybrid law runs a nut onto a bolt
0.5 mm / 1 deg from where it thinks, against screw tracking on the same scene; it draws a helix at 10 N on a
plane 2 mm from where it thinks. The wrench, seating and path errors are MuJoCo's (the scene's measured
contact wrench and the simulated poses), the set force and the thread's turns are the scene's numbers."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _runs(name: str) -> dict:
    """Every run of an example, by controller label: (prepared, result, judged run)."""
    from chasles.scenario import build
    from chasles.scenario.load import load_scenario
    from chasles.sim.closed_loop import simulate

    out = {}
    for spec in load_scenario(EXAMPLES / name).runs():
        prepared = build.prepare(spec)
        result = simulate(prepared.plant, prepared.controller, prepared.q0, prepared.qd0, **prepared.options)
        out[spec.controller.label] = (prepared, result, build.finish(prepared, result))
    return out


@pytest.fixture(scope="module")
def bolt():
    return _runs("bolt.toml")


@pytest.mark.slow
def test_hybrid_law_runs_the_nut_home_on_a_bolt_it_misplaces(bolt):
    """Seated, one turn (length / pitch = 1.5 mm / 1.5 mm a turn), the axial push within 1 N RMS of 5 N."""
    prepared, _, run = bolt["hybrid"]
    s = run.summary
    assert prepared.plant.scene.offset == (0.0005, 0.0, 0.0) and prepared.plant.scene.tilt_deg == 1.0
    assert run.status == "ok", run.message
    assert s["force_setpoint_N"] == 5.0
    assert s["seated"] and s["turns_to_seat"] == pytest.approx(1.0)
    # the turns from engagement to seating: the path's rate times the time between them
    rate = tomllib.loads((EXAMPLES / "bolt.toml").read_text())["path"]["rate"]  # rad/s
    turns_at_seat = rate * (s["seated_time_s"] - s["engaged_time_s"]) / (2 * np.pi)
    assert turns_at_seat == pytest.approx(s["turns_to_seat"], abs=0.1)
    assert s["axial_force_rms_error_N"] <= 1.0  # measured 0.145 N
    assert abs(s["axial_force_mean_N"] - 5.0) < 0.1  # measured 5.013 N
    assert s["axis_offset_final_mm"] < 0.05  # the nut ends on the true axis


@pytest.mark.slow
def test_hybrid_law_loads_the_bolt_less_than_screw_tracking(bolt):
    """Against screw tracking on the same scene: 10x less contact torque, and screw tracking loads the part."""
    _, _, hybrid = bolt["hybrid"]
    _, _, tracking = bolt["screw tracking"]
    h, t = hybrid.summary, tracking.summary
    assert h["contact_torque_peak_Nm"] < t["contact_torque_peak_Nm"] / 10  # measured 0.152 against 2.01 N m
    # screw tracking loads the part: an axial push nobody asked for, twice the hybrid law's set 5 N
    assert t["axial_force_mean_N"] > 2 * h["axial_force_mean_N"]  # measured 11.2 N against 5.01 N


@pytest.mark.slow
def test_hybrid_law_lateral_force_peak_ten_times_lower_than_screw_tracking(bolt):
    """Issue 24's 10x: the stiff screw tracking (kp 1e4 1/s^2) holds the nut on the nominal axis, 0.5 mm from
    the true one, and the lead-in's wall pushes it over with 4.0 N (measured 3.99 N); the hybrid law, compliant
    across the axis (200 N/m, 200 N s/m), lets the wall slide the nut over: 0.38 N, when the wall first meets
    it (10.5x)."""
    h, t = bolt["hybrid"][2].summary, bolt["screw tracking"][2].summary
    assert t["lateral_force_peak_N"] > 3.0  # measured 3.99 N
    assert h["lateral_force_peak_N"] < 0.5  # measured 0.380 N
    assert h["lateral_force_peak_N"] <= t["lateral_force_peak_N"] / 10


@pytest.fixture(scope="module")
def plane():
    return _runs("plane.toml")


@pytest.mark.slow
def test_hybrid_law_draws_the_helix_at_ten_newtons_on_a_plane_it_misplaces(plane):
    """The plane 2 mm from where the law thinks: the press averages 10 N after contact and the tool point
    stays within 0.1 mm of the path across the true normal, against 1.3 mm for screw tracking."""
    prepared, result, run = plane["hybrid"]
    s = run.summary
    assert prepared.plant.scene.offset == (0.0, 0.0, 0.002)
    assert run.status == "ok", run.message
    assert s["force_setpoint_N"] == 10.0
    assert abs(s["normal_force_mean_N"] - 10.0) < 0.5  # measured 10.07 N
    assert s["tangential_error_peak_mm"] <= 0.1  # measured 0.032 mm
    tracking = plane["screw tracking"][2].summary
    assert tracking["tangential_error_peak_mm"] > 10 * s["tangential_error_peak_mm"]
    assert result.wrench is not None and np.all(np.isfinite(result.wrench))


@pytest.mark.slow
def test_hybrid_law_holds_the_press_within_half_a_newton_rms(plane):
    """Issue 24's target, the impact included: 0.5 N RMS from first contact (the normal damper brings the tool
    in at 10 mm/s, 17.5 N at impact; the integral holds until contact, so it does not overshoot after it)."""
    s = plane["hybrid"][2].summary
    assert s["normal_force_rms_error_N"] <= 0.5  # measured 0.35 N
    assert s["contact_force_peak_N"] < 35.0  # measured 17.5 N


def _plane_contact(plane):
    """The hybrid run's samples from 50 ms after first contact: normal force, friction force and slip velocity."""
    prepared, result, _ = plane["hybrid"]
    n = prepared.plant.scene.true_normal
    f = result.wrench[:, 3:]
    fn = f @ n
    first = int(np.flatnonzero(np.linalg.norm(f, axis=1) > 0.1)[0])
    x = result.poses[:, :3, 3]
    v = np.gradient(x, result.t, axis=0)
    after = result.t >= result.t[first] + 0.05
    tangential = lambda a: a - np.outer(a @ n, n)  # noqa: E731
    return first, fn, after, tangential(f)[after], tangential(v)[after]


@pytest.mark.slow
def test_hybrid_law_press_stays_on_the_plane_and_is_held_after_the_impact(plane):
    """The tip never leaves the plane after first contact (before the scene's friction time constant it lost
    contact within a control period: 6.3 N RMS), and from 50 ms after the impact the press is within 0.5 N RMS
    of the set 10 N (the issue's target, once the impact is over)."""
    first, fn, after, _, _ = _plane_contact(plane)
    assert np.all(fn[first + 1 :] > 5.0)  # measured: at least 10.0 N
    rms = float(np.sqrt(np.mean((fn[after] - 10.0) ** 2)))
    assert rms <= 0.5  # measured 0.09 N


@pytest.mark.slow
def test_plane_friction_is_coulomb_against_the_slip(plane):
    """Coulomb's law as the oracle: the tip slides (tens of mm/s), so the friction force is the scene's 0.3
    times the normal force and points against the slip velocity (the pyramidal cone put it along its edges)."""
    _, fn, after, ft, vt = _plane_contact(plane)
    sliding = np.linalg.norm(vt, axis=1) > 0.01  # m/s
    assert sliding.mean() > 0.9
    ratio = np.linalg.norm(ft[sliding], axis=1) / fn[after][sliding]
    np.testing.assert_allclose(ratio, 0.3, atol=1e-7)  # measured: within 1.6e-8
    cos = (
        np.sum(ft[sliding] * vt[sliding], axis=1)
        / np.linalg.norm(ft[sliding], axis=1)
        / np.linalg.norm(vt[sliding], axis=1)
    )
    assert np.all(cos < -0.99)  # measured: below -0.9988


@pytest.mark.slow
def test_stiff_wall_hit_at_speed_with_the_tank_does_not_chatter():
    """The UR5's tool hits a stiff MuJoCo wall (contact time constant 1 ms) at 0.2 m/s under the hybrid law
    with the tank: it stays on the wall (no contact loss after the first touch), the tank never goes
    negative, no torque passes the arm's limits, and it ends pressing about the set 20 N."""
    import math

    import chasles
    from chasles import paths
    from chasles.control import EnergyTank, HybridScrewController
    from chasles.model import library as models
    from chasles.sim.plants import MujocoPlant, PlaneScene

    robot = models.by_name("ur5")
    q0 = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])
    g0 = robot.fk(q0)  # the tool's z axis points down, onto the wall
    wall = PlaneScene(point=tuple(g0[:3, 3] - [0, 0, 0.005]), normal=(0, 0, 1), friction=0.3, contact_timeconst=0.001)
    plant = MujocoPlant(robot, timestep=2.5e-4, substeps=4, scene=wall)
    path = paths.line(g0, direction=[1.0, 0, 0], speed=0.01)
    law = HybridScrewController(
        robot,
        path,
        "force_z",
        20.0,
        stiffness=[2.0, 2.0, 2.0, 2e4, 2e4, 2e3],
        damping=[0.05, 0.05, 0.05, 300.0, 300.0, 300.0],
        ki=10.0,
        tank=EnergyTank(energy=0.1),
    )
    qd0 = np.linalg.solve(robot.jacobian(q0), [0, 0, 0, 0.01, 0, -0.2])  # 0.2 m/s down
    r = chasles.simulate(plant, law, q0, qd0, duration=0.6, control_period=1e-3)
    force = np.linalg.norm(r.wrench[:, 3:], axis=1)
    touching = force > 0.1
    first = int(np.argmax(touching))
    assert touching.any() and 0.02 < r.t[first] < 0.06  # 5 mm at 0.2 m/s: 25 ms (measured 48 ms)
    losses = int(np.sum(touching[first:-1] & ~touching[first + 1 :]))
    assert losses == 0  # measured 0
    assert force.max() < 400.0  # the impact, measured 139 N
    assert min(law.tank.energies) >= 0.0  # measured 0.1 J (it never lends)
    assert np.max(np.abs(r.tau) / robot.effort_limits) < 1.0  # measured 0.24
    assert abs(force[-100:].mean() - 20.0) < 3.0  # measured 20.4 N
