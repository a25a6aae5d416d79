"""Sequences of screw motions: continuity at the joins, exactness on each segment, derivatives, errors.

Oracles: central finite differences of the pose and twist; ``exp(sigma s_k) g_k`` written out with
``se3.exp``; the hand-computed geometry of lines, arcs and helices.
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import paths, se3
from chasles.errors import ChaslesError

G0 = np.eye(4)
G0[:3, 3] = [0.4, 0.1, 0.3]
R_GOAL = se3.exp(np.array([0.3, -0.2, 0.5, 0.0, 0.0, 0.0]))


LIMITS = {"acceleration": 2.0, "angular_acceleration": 20.0}


def _segments():
    return [
        paths.Line(by=[0.05, 0.0, 0.0], speed=0.05, label="line"),
        paths.Arc(axis=[0, 0, 1], point=[0.45, 0.12, 0.3], angle=2.5 * np.pi, pitch=0.001, speed=0.04),
        paths.ArcTranslation(axis=[0, 1, 1], point=[0.4, 0.1, 0.2], angle=-1.0, pitch=0.002, speed=0.03),
        paths.Pose(goal=R_GOAL @ G0, duration=1.0),
        paths.Screw(twist=[0.1, 0.2, -0.1, 0.01, 0.02, 0.0], duration=0.7),
        {"kind": "line", "to": [0.4, 0.1, 0.3], "speed": 0.05},
    ]


@pytest.fixture(scope="module", params=["stop_and_go", "blended"])
def path(request):
    return paths.sequence(_segments(), start_pose=G0, mode=request.param, **LIMITS)


def _joins(path):
    return [s.t0 for s in path.segments[1:]] + [tj + e * h for _, tj, h in path.blends for e in (-1.0, 1.0)]


@pytest.mark.slow
def test_twist_and_rate_are_the_derivatives_of_pose_and_twist(path):
    h = 1e-6
    for t in np.linspace(0.0, path.duration, 1501)[1:-1]:
        Vfd = se3.vee((path.pose(t + h) - path.pose(t - h)) / (2 * h) @ se3.inverse(path.pose(t)))
        np.testing.assert_allclose(path.twist(t), Vfd, atol=5e-9)
        dVfd = (path.twist(t + h) - path.twist(t - h)) / (2 * h)
        np.testing.assert_allclose(path.twist_rate(t), dVfd, atol=5e-8)


@pytest.mark.parametrize("eps", [1e-7, 1e-9])
def test_pose_twist_and_twist_rate_are_continuous_at_every_join(path, eps):
    # A jump would be O(1); a continuous function changes by at most 2 eps times its slope.
    for t in _joins(path):
        (g1, V1, A1), (g2, V2, A2) = path.state(t - eps), path.state(t + eps)
        slope_V = max(np.abs(path.twist_rate(t + s)).max() for s in (-eps, eps))
        assert np.abs(g1 - g2).max() < 2.1 * eps * np.abs(se3.hat(V1) @ g1).max() + 1e-15
        assert np.abs(V1 - V2).max() < 2.2 * eps * slope_V + 2e-15 * max(1.0, np.abs(V1).max())
        dA = (path.twist_rate(t + 2 * eps) - path.twist_rate(t - 2 * eps)) / 4
        assert np.abs(A1 - A2).max() < 3 * np.abs(dA).max() + 1e-14 * max(1.0, np.abs(A1).max())


def test_stop_and_go_is_at_rest_at_every_join_and_the_ends():
    path = paths.sequence(_segments(), start_pose=G0, mode="stop_and_go")
    for seg in path.segments:
        for t in (seg.t0, seg.t1):
            assert np.abs(path.twist(t)).max() < 1e-15
            assert np.abs(path.twist_rate(t)).max() < 1e-12  # smooth ramps: no acceleration either
        np.testing.assert_allclose(path.pose(seg.t0), seg.start_pose, atol=1e-15)
        np.testing.assert_allclose(path.pose(seg.t1), seg.end_pose, atol=1e-14)


def test_stop_and_go_stays_on_each_segment_screw():
    path = paths.sequence(_segments(), start_pose=G0, mode="stop_and_go")
    for seg in path.segments:
        if not seg.is_screw:
            continue
        for t in np.linspace(seg.t0, seg.t1, 41):
            k, sigma, dsigma, _ = path.segment_progress(min(t, np.nextafter(seg.t1, 0)))
            assert k == seg.index
            np.testing.assert_allclose(path.pose(t), se3.exp(sigma * seg.screw) @ seg.start_pose, atol=1e-14)
            np.testing.assert_allclose(path.twist(t), dsigma * seg.screw, atol=1e-15)


def test_blended_path_passes_through_every_corner_and_keeps_the_time_spans():
    stop = paths.sequence(_segments(), start_pose=G0, mode="stop_and_go", **LIMITS)
    blend = paths.sequence(_segments(), start_pose=G0, mode="blended", **LIMITS)
    # Every join is blended, or (too little cruise to blend within the limits) a stop.
    assert sorted([j for j, _, _ in blend.blends] + blend.stops) == list(range(1, len(blend.segments)))
    assert len(blend.blends) >= 3
    for j in blend.stops:
        assert np.abs(blend.twist(blend.segments[j].t0)).max() < 1e-15
    for seg in blend.segments[1:]:
        np.testing.assert_allclose(blend.pose(seg.t0), seg.start_pose, atol=1e-14)
    # The same programmed corners in both modes.
    for a, b in zip(stop.segments, blend.segments, strict=True):
        np.testing.assert_allclose(a.end_pose, b.end_pose, atol=1e-14)
    # Outside the blends, the blended path is the programmed one.
    for seg in blend.segments:
        t = 0.5 * (seg.t0 + seg.t1)
        if blend.blend_at(t) is None:
            np.testing.assert_allclose(blend.pose(t), blend.programmed_pose(t), atol=1e-15)
    devs = blend.blend_deviations()
    assert all(d["position_m"] > 0 for d in devs)


@pytest.mark.slow
def test_blend_of_two_lines_is_the_closed_form_corner_rounding():
    # Two perpendicular lines at 0.1 m/s: translations commute, so the blended point is
    # c + u (beta v2 + (1 - beta) v1), whose largest distance from the programmed one is
    # max_u |u beta (v2 - v1)| over u in [-h, 0] (by symmetry, [0, h] too).
    g0 = np.eye(4)
    segs = [paths.Line(to=[0.1, 0, 0], speed=0.1), paths.Line(to=[0.1, 0.1, 0], speed=0.1)]
    path = paths.sequence(segs, start_pose=g0, mode="blended", blend=0.05, acceleration=10.0)
    (_j, tj, h) = path.blends[0]
    assert h == 0.05
    u = np.linspace(-h, 0, 20001)
    x = (u + h) / (2 * h)
    beta = x**3 * (10 - 15 * x + 6 * x * x)
    expected = np.max(np.abs(u * beta)) * np.sqrt(2) * 0.1
    assert path.blend_deviations(samples=2001)[0]["position_m"] == pytest.approx(expected, rel=1e-6)
    p = path.pose(tj - 0.02)[:3, 3]
    xx = 0.03 / 0.1
    b = xx**3 * (10 - 15 * xx + 6 * xx * xx)
    np.testing.assert_allclose(p, [0.1, 0, 0] + (-0.02) * (b * np.array([0, 0.1, 0]) + (1 - b) * np.array([0.1, 0, 0])))


@pytest.mark.slow
def test_segment_geometry_by_hand():
    g0 = np.eye(4)
    g0[:3, 3] = [0.2, 0.0, 0.0]
    helix = paths.Arc(axis=[0, 0, 1], point=[0.1, 0.0, 0.0], angle=4 * np.pi, pitch=0.003, speed=0.02)
    path = paths.sequence([helix], start_pose=g0)
    seg = path.segments[0]
    # Two turns of radius 0.1 about z through (0.1, 0, 0), 0.003 m/rad: back over the start, 12 pi mm up.
    np.testing.assert_allclose(seg.end_pose[:3, 3], [0.2, 0.0, 0.012 * np.pi], atol=1e-15)
    np.testing.assert_allclose(seg.end_pose[:3, :3], np.eye(3), atol=1e-14)  # 4 pi: the tool turned twice
    assert seg.length == pytest.approx(4 * np.pi * np.hypot(0.1, 0.003))
    assert seg.angle == pytest.approx(4 * np.pi)
    # Half way (the timing is symmetric): one turn, back over the start 6 pi mm up.
    _k, sigma, _, _ = path.segment_progress(path.duration / 2)
    assert sigma == pytest.approx(0.5)
    np.testing.assert_allclose(path.pose(path.duration / 2)[:3, 3], [0.2, 0.0, 0.006 * np.pi], atol=1e-12)
    # A quarter turn on: the point at (0.1, 0.1), the tool turned by pi / 2 about z.
    t = next(t for t in np.linspace(0, path.duration, 200001) if path.segment_progress(t)[1] >= 0.5625)
    _k, sigma, _, _ = path.segment_progress(t)
    phi = 4 * np.pi * sigma
    g = path.pose(t)
    np.testing.assert_allclose(g[:3, 3], [0.1 + 0.1 * np.cos(phi), 0.1 * np.sin(phi), 0.003 * phi], atol=1e-14)
    np.testing.assert_allclose(g[:3, :3], se3.exp([0, 0, phi, 0, 0, 0])[:3, :3], atol=1e-14)
    trans = paths.ArcTranslation(axis=[0, 0, 1], point=[0.1, 0.0, 0.0], angle=np.pi / 2, speed=0.02)
    p2 = paths.sequence([trans], start_pose=g0)
    np.testing.assert_allclose(p2.end_pose[:3, 3], [0.1, 0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(p2.end_pose[:3, :3], np.eye(3), atol=0)


def test_speeds_and_limits_set_the_durations():
    g0 = np.eye(4)
    line = paths.Line(by=[0.3, 0.4, 0.0], speed=0.1)  # 0.5 m at 0.1 m/s: 5 s nominal
    path = paths.sequence([line], start_pose=g0, mode="blended", acceleration=1e6)
    assert path.segments[0].rate == pytest.approx(0.2)
    capped = paths.sequence([line], start_pose=g0, max_speed=0.05, acceleration=1e6)
    assert capped.segments[0].rate == pytest.approx(0.1)
    # Stop and go with smooth ramps: ramp time 1.5 v / a; the path covers 0.5 m by the end.
    sg = paths.sequence([line], start_pose=g0, acceleration=0.2)
    seg = sg.segments[0]
    Ta = 1.5 * 0.1 / 0.2
    assert seg.t1 == pytest.approx(5.0 + Ta)
    assert np.linalg.norm(sg.twist(Ta + 0.1)[3:]) == pytest.approx(0.1)
    peak = max(np.linalg.norm(sg.twist_rate(t)[3:]) for t in np.linspace(0, Ta, 201))
    assert peak == pytest.approx(0.2, rel=1e-4)
    # The paper's constant-acceleration ramp: V = a t s on the first phase.
    const = paths.sequence([line], start_pose=g0, ramp="constant", acceleration=0.2)
    for t in (0.1, 0.3):
        np.testing.assert_allclose(const.twist(t)[3:], 0.2 * t * np.array([0.6, 0.8, 0.0]), atol=1e-15)


def test_short_segments_lower_their_peak_speed_to_fit_the_ramps():
    g0 = np.eye(4)
    path = paths.sequence([paths.Line(by=[0.001, 0, 0], speed=1.0)], start_pose=g0, acceleration=0.5)
    seg = path.segments[0]
    np.testing.assert_allclose(path.pose(seg.t1)[:3, 3], [0.001, 0, 0], atol=1e-15)
    peak = max(np.linalg.norm(path.twist_rate(t)) for t in np.linspace(0, seg.t1, 401))
    assert peak <= 0.5 * (1 + 1e-9)


def test_roll_range_counts_turns_about_the_tool_axis():
    g0 = np.diag([1.0, -1.0, -1.0, 1.0])  # tool z along -z of the base
    segs = [
        paths.Arc(axis=[0, 0, 1], point=[0.01, 0, 0], angle=6 * np.pi, pitch=0.0, speed=0.01),
        paths.Arc(axis=[0, 0, 1], point=[0.01, 0, 0], angle=-2 * np.pi, pitch=0.0, speed=0.01),
    ]
    path = paths.sequence(segs, start_pose=g0)
    # About +z of the base is about -z of the tool.
    assert path.roll_range() == pytest.approx((-6 * np.pi, 0.0))


@pytest.mark.slow
def test_a_join_without_room_to_blend_stops():
    # 5 mm at 0.2 m/s leaves 12.5 ms of cruise; turning 90 deg at 0.5 m/s^2 needs a blend of
    # 1.875 * 0.2 * sqrt(2) / 0.5 = 1.06 s: the join stops instead (and the acceleration stays within 0.5).
    g0 = np.eye(4)
    segs = [paths.Line(by=[0.1, 0, 0], speed=0.2), paths.Line(by=[0, 0.005, 0], speed=0.2)]
    path = paths.sequence(segs, start_pose=g0, mode="blended", acceleration=0.5)
    assert path.stops == [1] and path.blends == []
    assert np.abs(path.twist(path.segments[1].t0)).max() < 1e-15
    peak = max(np.linalg.norm(path.twist_rate(t)) for t in np.linspace(0, path.duration, 4001))
    assert peak <= 0.5 * (1 + 1e-9)
    # With room, the same corner is blended over 1.06 s, its peak acceleration 0.5 m/s^2 at the corner.
    long_ = paths.sequence(
        [paths.Line(by=[0.8, 0, 0], speed=0.2), paths.Line(by=[0, 0.8, 0], speed=0.2)], start_pose=g0, mode="blended"
    )
    assert long_.stops == []
    (_, tj, h) = long_.blends[0]
    assert h == pytest.approx(1.875 * 0.2 * np.sqrt(2) / 0.5)
    acc = [np.linalg.norm(long_.twist_rate(t)) for t in np.linspace(tj - h, tj + h, 2001)]
    assert max(acc) == pytest.approx(0.5, rel=1e-9)
    assert np.linalg.norm(long_.twist_rate(tj)) == pytest.approx(0.5, rel=1e-12)


def test_zero_moves_are_dropped_and_bad_segments_are_named():
    g0 = np.eye(4)
    path = paths.sequence([paths.Line(by=[0, 0, 0], speed=0.1), paths.Line(by=[0.1, 0, 0], speed=0.1)], start_pose=g0)
    assert len(path.segments) == 1
    with pytest.raises(ValueError, match="at least one segment that moves"):
        paths.sequence([paths.Line(by=[0, 0, 0], speed=0.1)], start_pose=g0)
    with pytest.raises(ValueError, match=r"segment 1 \(N20\): give speed="):
        paths.sequence([paths.Line(by=[0.1, 0, 0], speed=0.1), paths.Line(by=[0.1, 0, 0], label="N20")], start_pose=g0)
    with pytest.raises(ValueError, match="segment 0: axis must be a non-zero vector"):
        paths.sequence([paths.Arc(axis=[0, 0, 0], point=[0, 0, 0], angle=1.0, rate=1.0)], start_pose=g0)
    with pytest.raises(ValueError, match="exactly one of to="):
        paths.sequence([paths.Line(speed=0.1)], start_pose=g0)
    with pytest.raises(ValueError, match="speed must be positive"):
        paths.sequence([paths.Line(by=[0.1, 0, 0], speed=-1.0)], start_pose=g0)
    with pytest.raises(ValueError, match="mode must be one of"):
        paths.sequence([paths.Line(by=[0.1, 0, 0], speed=0.1)], start_pose=g0, mode="smooth")
    with pytest.raises(ValueError, match="segment kind must be one of"):
        paths.sequence([{"kind": "spline"}], start_pose=g0)
    with pytest.raises(ValueError, match=r"unknown argument\(s\) \['centre'\]"):
        paths.segment_from_dict({"kind": "arc", "centre": [0, 0, 0]})
    with pytest.raises(TypeError, match="must be a Line, Arc"):
        paths.sequence([np.eye(4)], start_pose=g0)
    with pytest.raises(TypeError, match="segments must be a list of segments"):
        paths.sequence(paths.Line(by=[0.1, 0, 0], speed=0.1), start_pose=g0)
    with pytest.raises(ValueError, match="t must be finite"):
        path.pose(np.nan)


# ------------------------------------------------------------ the controller
def _puma_program(mode="stop_and_go", ramp="smooth"):
    from chasles import models

    robot = models.puma560().replace(coulomb=np.zeros(6))  # sign(qd) at the stops is not smooth
    q0 = robot.configurations["qn"]
    g0 = robot.fk(q0)
    p0 = g0[:3, 3]
    roll = paths.Arc(axis=[1, 0, 0], point=p0 + [0.03, 0.02, -0.02], angle=-0.6 * np.pi, pitch=0.005, speed=0.04)
    after_line = g0.copy()
    after_line[:3, 3] += [0.03, 0, -0.02]
    after_roll = se3.exp(-0.6 * np.pi * se3.screw([1, 0, 0], p0 + [0.03, 0.02, -0.02], 0.005)) @ after_line
    goal = se3.exp(np.array([0, 0.2, 0, 0, 0, 0])) @ after_roll
    goal[:3, 3] = after_roll[:3, 3] + [0.0, 0.02, 0.01]
    segs = [
        paths.Line(by=[0.03, 0, -0.02], speed=0.05),
        roll,
        paths.Pose(goal=goal, duration=1.5),
        paths.Screw(twist=[0.1, -0.2, 0.1, 0.01, 0.0, 0.02], duration=0.8),
    ]
    path = paths.sequence(segs, start_pose=g0, mode=mode, ramp=ramp, acceleration=0.3, angular_acceleration=2.0)
    return robot, q0, path


@pytest.mark.slow
@pytest.mark.parametrize("law", ["geodesic", "stabilized"])
def test_geodesic_claim_on_each_segment(law):
    # Perfect model, continuous control: on segment k the tool is on exp(sigma_k(t) s_k) g_k.
    from chasles import simulate
    from chasles.control import SequenceController

    robot, q0, path = _puma_program()
    ctrl = SequenceController(robot, path, segment_law=law, gain=5.0)
    res = simulate(robot, ctrl, q0, None, duration=path.duration, control_period=None, sample_period=0.01)
    assert res.status == "ok", res.message
    seen = set()
    worst = 0.0
    for t, g in zip(res.t, res.poses, strict=True):
        k, sigma, _, _ = path.segment_progress(t)
        seg = path.segments[k]
        seen.add(k)
        worst = max(worst, np.abs(g - se3.exp(sigma * seg.screw) @ seg.start_pose).max())
    assert seen == set(range(len(path.segments)))
    assert worst < 1e-8, worst
    # At rest at every join.
    for seg in path.segments[1:]:
        i = int(np.argmin(np.abs(res.t - seg.t0)))
        if abs(res.t[i] - seg.t0) < 1e-12:
            assert np.abs(res.twists[i]).max() < 1e-8


def test_constant_ramp_is_the_papers_accelerating_law():
    from chasles.control import AcceleratingGeodesicController, SequenceController

    robot, q0, path = _puma_program(ramp="constant")
    seq = SequenceController(robot, path, segment_law="stabilized", gain=4.0)
    rng = np.random.default_rng(3)
    for seg in path.segments:
        timing = seg._timing
        a = seg.rate / timing.Ta  # the constant acceleration of sigma
        paper = AcceleratingGeodesicController(robot, seg.screw, acceleration=a, gain=4.0)
        for tau in rng.uniform(0, timing.Ta, 3):
            q = q0 + rng.normal(0, 0.05, 6)
            qd = rng.normal(0, 0.2, 6)
            np.testing.assert_allclose(seq.torque(seg.t0 + tau, q, qd), paper.torque(tau, q, qd), rtol=1e-12, atol=1e-9)


def _increments(res):
    return np.abs(np.diff(res.tau, axis=0)).max(axis=1)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["stop_and_go", "blended"])
def test_no_torque_jump_at_the_joins_with_smooth_timing(mode):
    # 1 kHz zero-order hold: the torque step across a join (or a blend's edge) is as small as
    # the steps next to it; a jump in the commanded twist rate would stand out by orders.
    from chasles import simulate
    from chasles.control import SequenceController

    robot, q0, path = _puma_program(mode=mode)
    ctrl = SequenceController(robot, path, segment_law="stabilized", gain=5.0)
    res = simulate(robot, ctrl, q0, None, duration=path.duration, control_period=1e-3)
    assert res.status == "ok", res.message
    inc = _increments(res)
    edges = [s.t0 for s in path.segments[1:]] + [tj + e * h for _, tj, h in path.blends for e in (-1, 1)]
    assert edges
    for te in edges:
        k = int(np.floor(te / 1e-3))
        around = np.concatenate([inc[k - 6 : k - 1], inc[k + 2 : k + 7]])
        assert inc[k] <= 2.0 * around.max() + 1e-9, (te, inc[k], around.max())


@pytest.mark.slow
def test_constant_ramp_torque_jumps_by_what_the_timing_implies():
    # With constant-acceleration ramps dV*/dt jumps by Delta(sigma'') s_k where the phases
    # change; the torque jumps by A(q) J(q)^-1 times that (qd and V are continuous).
    from chasles import dynamics, simulate
    from chasles.control import SequenceController

    robot, q0, path = _puma_program(ramp="constant")
    ctrl = SequenceController(robot, path, segment_law="stabilized", gain=5.0)
    dt = 1e-3
    res = simulate(robot, ctrl, q0, None, duration=path.duration, control_period=dt)
    assert res.status == "ok", res.message
    seg = path.segments[1]
    T_phase = seg.t0 + seg._timing.Ta  # end of the first ramp of segment 1: sigma'' from a to 0
    k = int(np.floor(T_phase / dt)) + 1  # first sample after the change
    q = res.q[k]
    jump_rate = -(seg.rate / seg._timing.Ta) * seg.screw
    predicted = dynamics.mass_matrix(robot, q) @ np.linalg.solve(robot.jacobian(q), jump_rate)
    observed = res.tau[k] - res.tau[k - 1]
    smooth_step = _increments(res)[k - 5 : k - 1].max()
    np.testing.assert_allclose(observed, predicted, atol=3 * smooth_step + 1e-9)
    assert np.abs(predicted).max() > 20 * smooth_step  # a real jump, well above the smooth steps


def test_sequence_controller_refuses_what_it_cannot_follow():
    from chasles import models
    from chasles.control import SequenceController

    robot = models.puma560()
    g0 = robot.fk(robot.configurations["qn"])
    fixed = paths.sequence(
        [
            paths.Line(by=[0.01, 0, 0], speed=0.1),
            paths.ArcTranslation(
                axis=[0, 0, 1], point=g0[:3, 3] + [0.02, 0.01, 0], angle=1.0, speed=0.01, label="N30 G2"
            ),
        ],
        start_pose=g0,
    )
    with pytest.raises(ValueError, match=r"segment 1 \(arc_translation, N30 G2\) is not one"):
        SequenceController(robot, fixed, segment_law="stabilized")
    SequenceController(robot, fixed, segment_law="tracking")  # tracking follows any path
    with pytest.raises(ValueError, match="law must be one of"):
        SequenceController(robot, fixed, segment_law="accelerating")
    with pytest.raises(TypeError, match=r"must be a chasles\.paths\.SequencePath"):
        SequenceController(robot, paths.line(g0, direction=[1, 0, 0], speed=0.1))
    free = paths.sequence([paths.Line(by=[0.01, 0, 0], speed=0.1)], start_pose=g0, task="position+axis")
    with pytest.raises(ValueError, match="task='position\\+axis' option"):
        SequenceController(robot, free, segment_law="tracking")


def test_roll_limits_refuse_a_sequence_up_front():
    g0 = np.diag([1.0, -1.0, -1.0, 1.0])
    three_turns = paths.Arc(axis=[0, 0, -1], point=[0, 0, 0], angle=6 * np.pi, pitch=0.0015 / (2 * np.pi), rate=2.0)
    with pytest.raises(
        ValueError, match=r"from 0 to 18\.85 rad \(0 to 3 turns\), beyond the wrist's \[-6\.283, 12\.57\]"
    ):
        paths.sequence([three_turns], start_pose=g0, roll_limits=(-2 * np.pi, 4 * np.pi))
    paths.sequence([three_turns], start_pose=g0, roll_limits=(-2 * np.pi, 6 * np.pi))


@pytest.mark.slow
def test_segment_errors_against_a_known_offset():
    # A synthetic run: the desired poses themselves, shifted by 1 mm along z on segment 1 only.
    from chasles import metrics
    from chasles.sim.closed_loop import SimulationResult

    g0 = np.eye(4)
    segs = [
        paths.Line(by=[0.1, 0, 0], speed=0.1),
        paths.Line(by=[0, 0.1, 0], speed=0.1),
        paths.Line(by=[0, 0, 0.1], speed=0.1),
    ]
    path = paths.sequence(segs, start_pose=g0, mode="stop_and_go", acceleration=1.0)
    t = np.arange(0.0, path.duration, 1e-3)
    poses = path.poses(t)
    s1 = path.segments[1]
    on1 = (t >= s1.t0) & (t < s1.t1)
    poses[on1, 2, 3] += 1e-3
    twists = np.array([path.twist(x) for x in t])
    m = len(t)
    res = SimulationResult(
        t=t,
        q=np.zeros((m, 6)),
        qd=np.zeros((m, 6)),
        tau=np.zeros((m, 6)),
        poses=poses,
        twists=twists,
        sigma_min=np.ones(m),
    )
    out = metrics.segment_errors(res, path)
    peaks = [s["position_peak_mm"] for s in out["segments"]]
    assert peaks[0] == 0.0 and peaks[2] == 0.0
    assert peaks[1] == pytest.approx(1.0, rel=1e-9)
    assert out["segments"][1]["position_rms_mm"] == pytest.approx(1.0, rel=1e-9)
    assert [s["samples"] for s in out["segments"]] == [
        int(np.count_nonzero((t >= s.t0) & (t < s.t1))) for s in path.segments
    ]
    # Both joins touch segment 1 within their 10 ms windows; no blends, so no blend deviation.
    assert [j["position_peak_mm"] for j in out["joins"]] == pytest.approx([1.0, 1.0], rel=1e-9)
    assert [j["blend_deviation_mm"] for j in out["joins"]] == [0.0, 0.0]
    assert out["position_peak_mm"] == pytest.approx(1.0, rel=1e-9)


def test_builders_take_their_geometry_by_keyword_only():
    kw = paths.helix(G0, axis=[0, 0, 1], point=[0.5, 0, 0], pitch=0.02, rate=1.0)
    np.testing.assert_array_equal(kw.screw, 1.0 * se3.screw([0, 0, 1], [0.5, 0, 0], 0.02))
    # se3.screw takes (axis, point); the builders take both by name, so neither order can be confused
    with pytest.raises(TypeError, match="positional argument"):
        paths.helix(G0, [0.5, 0, 0], [0, 0, 1], 0.02, 1.0)
    with pytest.raises(TypeError, match="positional argument"):
        paths.circle(G0, [0.5, 0, 0], [0, 0, 1], 1.0)
    with pytest.raises(TypeError, match="positional argument"):
        paths.line(G0, [1, 0, 0], 0.1)


def test_options_of_the_wrong_type_are_refused_naming_them():
    from chasles.errors import ArgumentTypeError

    line = [paths.Line(by=[0.1, 0, 0], speed=0.1)]
    with pytest.raises(ArgumentTypeError, match="acceleration and angular_acceleration must be positive numbers"):
        paths.sequence(line, start_pose=G0, acceleration=None)
    with pytest.raises(ArgumentTypeError, match="max_angular_speed must be a number, got 'x'"):
        paths.sequence(line, start_pose=G0, max_angular_speed="x")
    with pytest.raises(ArgumentTypeError, match="segment 0: angle must be a real number"):
        paths.sequence([paths.Arc(axis=[0, 0, 1], point=[0, 0, 0], angle=np.complex128(1j), speed=0.1)], start_pose=G0)


def test_a_dwell_holds_the_pose_between_two_stops_and_is_refused_alone_or_with_a_speed():
    g0 = np.eye(4)
    path = paths.sequence(
        [paths.Line(to=[0.01, 0, 0], speed=0.01), paths.Dwell(duration=0.3), paths.Line(to=[0, 0, 0], speed=0.01)],
        start_pose=g0,
        mode="blended",
    )
    assert [s.kind for s in path.segments] == ["line", "dwell", "line"] and path.stops == [1, 2]
    d = path.segments[1]
    assert d.t1 - d.t0 == pytest.approx(0.3, abs=1e-12)
    for t in np.linspace(d.t0, d.t1, 5):
        np.testing.assert_allclose(path.pose(t)[:3, 3], [0.01, 0, 0], atol=1e-12)
        np.testing.assert_allclose(path.twist(t), np.zeros(6), atol=1e-12)
    with pytest.raises(ChaslesError, match="at least one segment that moves"):
        paths.sequence([paths.Dwell(duration=1.0)], start_pose=g0)
    with pytest.raises(ChaslesError, match=r"segment 0: a dwell takes duration= \(s\) only"):
        paths.sequence([paths.Dwell(duration=1.0, speed=0.1), paths.Line(to=[0.01, 0, 0], speed=0.01)], start_pose=g0)
