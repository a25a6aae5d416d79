"""Metrics on synthetic results whose answers are known by construction."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from chasles import metrics, paths
from chasles.sim.closed_loop import SimulationResult


def rot(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    W = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return scipy.linalg.expm(angle * W)


G0 = np.eye(4)
G0[:3, :3] = rot([1, 2, 3], 0.7)
G0[:3, 3] = [0.5, -0.2, 0.6]
T = np.linspace(0.0, 2.0, 41)


def result(poses, twists=None, tau=None, t=T, sigma=None, saturated=None, step_times=None):
    m = len(t)
    return SimulationResult(
        t=np.asarray(t, float),
        q=np.zeros((m, 6)),
        qd=np.zeros((m, 6)),
        tau=np.zeros((m, 6)) if tau is None else tau,
        poses=np.asarray(poses),
        twists=np.zeros((m, 6)) if twists is None else twists,
        sigma_min=np.full(m, 0.1) if sigma is None else sigma,
        saturated=np.zeros(m, bool) if saturated is None else saturated,
        step_times=np.zeros(0) if step_times is None else step_times,
    )


def helix():
    return paths.helix(G0, point=G0[:3, 3] + [0.1, 0.05, 0.0], axis=[0.0, 0.0, 1.0], pitch=0.03, rate=1.2)


def test_rotation_angle():
    for angle in (0.0, 1e-9, 0.3, np.pi / 2, 3.0, np.pi - 1e-7):
        assert metrics.rotation_angle(rot([0.3, -1, 2], angle)) == pytest.approx(angle, abs=1e-12)
    Rs = np.array([rot([1, 0, 0], a) for a in (0.1, 0.2)])
    np.testing.assert_allclose(metrics.rotation_angle(Rs), [0.1, 0.2], atol=1e-14)


def test_position_error_of_poses_shifted_by_one_millimetre():
    path = helix()
    gd = path.poses(T)
    shifted = gd.copy()
    shifted[:, :3, 3] += 1e-3 * np.array([2.0, -1.0, 2.0]) / 3.0
    res = result(shifted)
    np.testing.assert_allclose(metrics.position_error(res, path), 1.0, atol=1e-9)
    np.testing.assert_allclose(metrics.orientation_error(res, path), 0.0, atol=1e-6)
    pos, ori = metrics.pose_error(res, path)
    np.testing.assert_allclose(pos, 1.0, atol=1e-9)
    np.testing.assert_allclose(ori, 0.0, atol=1e-6)


def test_orientation_error_of_poses_turned_by_two_degrees():
    path = helix()
    gd = path.poses(T)
    turned = gd.copy()
    turned[:, :3, :3] = rot([0.2, 1.0, -0.4], np.radians(2.0)) @ gd[:, :3, :3]
    res = result(turned)
    np.testing.assert_allclose(metrics.orientation_error(res, path), 2.0, atol=1e-9)
    np.testing.assert_allclose(metrics.position_error(res, path), 0.0, atol=1e-12)


def test_twist_error_absolute_and_relative():
    path = helix()
    delta = np.array([0.0, 0.3, 0.0, 0.4, 0.0, 0.0])  # norm 0.5
    res = result(path.poses(T), twists=np.tile(path.screw + delta, (len(T), 1)))
    np.testing.assert_allclose(metrics.twist_error(res, path), 0.5, atol=1e-14)
    rel = metrics.twist_error(res, path, relative=True)
    np.testing.assert_allclose(rel, 0.5 / np.linalg.norm(path.screw), atol=1e-14)
    np.testing.assert_allclose(metrics.desired_twists(res, path), np.tile(path.screw, (len(T), 1)), atol=0)


def test_axis_distance_of_a_circle_is_its_radius():
    centre = G0[:3, 3] + [0.25, 0.0, 0.0]
    circle = paths.circle(G0, centre=centre, axis=[0.0, 0.0, 1.0], rate=0.8)
    res = result(circle.poses(T))
    np.testing.assert_allclose(metrics.axis_distance(res, circle), 0.25, atol=1e-12)
    # A helix too: the tool origin keeps its distance from the axis.
    hx = helix()
    r = np.linalg.norm((G0[:3, 3] - (G0[:3, 3] + [0.1, 0.05, 0.0]))[:2])
    np.testing.assert_allclose(metrics.axis_distance(result(hx.poses(T)), hx), r, atol=1e-12)
    # A line: distance from the line the tool should travel.
    line = paths.line(G0, direction=[1.0, 0.0, 0.0], speed=0.2)
    off = line.poses(T)
    off[:, :3, 3] += [0.0, 0.003, -0.004]
    np.testing.assert_allclose(metrics.axis_distance(result(off), line), 0.005, atol=1e-12)


@pytest.mark.slow
def test_helix_distance_is_zero_on_the_helix_and_the_offset_off_it():
    hx = helix()
    ahead = np.array([hx.pose(t + 0.4) for t in T])  # on the helix, 0.4 s ahead
    res = result(ahead)
    assert metrics.position_error(res, hx).min() > 1.0  # mm: not where it should be ...
    np.testing.assert_allclose(metrics.helix_distance(res, hx), 0.0, atol=1e-8)  # ... but on the curve
    # Pushed radially out by 2 mm (the helix's principal normal): distance 2 mm.
    point = G0[:3, 3] + [0.1, 0.05, 0.0]
    out = hx.poses(T)
    radial = out[:, :3, 3] - point
    radial[:, 2] = 0.0
    out[:, :3, 3] += 2e-3 * radial / np.linalg.norm(radial, axis=1, keepdims=True)
    np.testing.assert_allclose(metrics.helix_distance(result(out), hx), 2e-3, atol=1e-9)


def test_torque_rms_and_peak():
    tau = np.zeros((len(T), 6))
    tau[:, 0] = 3.0
    tau[::2, 1] = 4.0
    tau[::2, 1] *= -1
    tau[5, 2] = -9.0
    res = result(helix().poses(T), tau=tau)
    rms = metrics.torque_rms(res)
    assert rms[0] == pytest.approx(3.0)
    assert rms[1] == pytest.approx(4.0 * np.sqrt(21 / 41))
    np.testing.assert_allclose(metrics.torque_peak(res), [3.0, 4.0, 9.0, 0, 0, 0], atol=0)


def test_summary_of_a_known_result():
    path = helix()
    gd = path.poses(T)
    shifted = gd.copy()
    shifted[:, :3, 3] += np.where(T[:, None] < 1.0, 5e-3, 1e-3) * np.array([1.0, 0.0, 0.0])
    sigma = np.linspace(0.2, 0.05, len(T))
    saturated = np.zeros(len(T), bool)
    saturated[:4] = True
    tau = np.full((len(T), 6), 2.0)
    steps = np.full(1000, 5e-4)
    steps[0] = 0.2  # a first call that loads compiled code: the median ignores it
    res = result(shifted, tau=tau, sigma=sigma, saturated=saturated, step_times=steps)
    out = metrics.summary(res, path, settle=1.0)
    assert out["position_rms_mm"] == pytest.approx(1.0)
    assert out["position_peak_mm"] == pytest.approx(1.0)
    assert out["final_position_mm"] == pytest.approx(1.0)
    assert out["orientation_peak_deg"] == pytest.approx(0.0, abs=1e-6)
    assert out["torque_rms"] == pytest.approx(2.0) and out["torque_peak"] == pytest.approx(2.0)
    assert out["sigma_min"] == pytest.approx(0.05)
    assert out["saturated_fraction"] == pytest.approx(4 / 41)
    assert out["cost_per_step_us"] == pytest.approx(500.0)
    assert out["duration"] == 2.0 and out["status"] == "ok"
    whole = metrics.summary(res, path)
    assert whole["position_peak_mm"] == pytest.approx(5.0)
    # The twist error here is |0 - V_d|, i.e. |s|.
    assert whole["twist_rms"] == pytest.approx(np.linalg.norm(path.screw))


def test_summary_of_an_empty_run_is_nan_not_an_error():
    empty = result(np.zeros((0, 4, 4)), twists=np.zeros((0, 6)), tau=np.zeros((0, 6)), t=np.zeros(0))
    out = metrics.summary(empty, helix())
    assert np.isnan(out["position_rms_mm"]) and out["duration"] == 0.0
