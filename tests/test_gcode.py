"""The G-code reader against hand-computed paths, and every documented error with its line.

Expected values are worked out by hand in the comments (circle centres, angles, helix pitch
``dZ / angle``, unit conversions), not taken from a run of the reader.
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import gcode, models, se3

FAST = {"max_acceleration": 1e6, "max_angular_acceleration": 1e6}  # ramps negligible: cruise = programmed speed


def _point(path, t):
    return path.pose(t)[:3, 3]


def _arc_segment(path, k=-1):
    seg = path.segments[k]
    return seg


def _mid_point(path, seg):
    # The middle of a segment's sigma range (the ramps are symmetric on a lone stop-and-go segment).
    t = next(t for t in np.linspace(seg.t0, seg.t1, 20001) if path.segment_progress(t)[1] >= 0.5)
    return _point(path, t), path.segment_progress(t)[1]


def test_lines_absolute_incremental_and_units():
    prog = """
    N10 G21 G90 G0 X10 Y20 Z5   (mm, absolute)
    N20 G91 G1 X5 Y-5 F600      ; incremental
    N30 X5
    N40 G20 G90 X1 Y1 Z0        (inch, absolute)
    """
    path = gcode.parse(prog, mode="stop_and_go", **FAST)
    ends = [s.end_pose[:3, 3] for s in path.segments]
    np.testing.assert_allclose(ends[0], [0.010, 0.020, 0.005], atol=1e-15)
    np.testing.assert_allclose(ends[1], [0.015, 0.015, 0.005], atol=1e-15)
    np.testing.assert_allclose(ends[2], [0.020, 0.015, 0.005], atol=1e-15)
    np.testing.assert_allclose(ends[3], [0.0254, 0.0254, 0.0], atol=1e-15)
    assert path.meta["lines"] == [2, 3, 4, 5]
    assert [s.label for s in path.segments] == ["line 2: N10 G0", "line 3: N20 G1", "line 4: N30 G1", "line 5: N40 G1"]
    # Feeds: G0 at rapid_speed (0.1 m/s), F600 mm/min = 0.01 m/s.
    assert path.segments[0].rate * path.segments[0].length == pytest.approx(0.1)
    assert path.segments[1].rate * path.segments[1].length == pytest.approx(0.01)


def test_inch_feed():
    # G20 F60 = 60 in/min = 1 in/s = 0.0254 m/s.
    path = gcode.parse("G20 G1 X2 F60", **FAST)
    seg = path.segments[0]
    assert seg.length == pytest.approx(0.0508)
    assert seg.rate * seg.length == pytest.approx(0.0254)


def test_default_tool_orientation_and_work_frame():
    # Frame: program origin at (0.5, 0.1, 0.2), program X along base y, Z along base z.
    F = np.eye(4)
    F[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    F[:3, 3] = [0.5, 0.1, 0.2]
    path = gcode.parse("G0 X10 Y0 Z0", frame=F)
    g0 = path.start_pose
    np.testing.assert_allclose(g0[:3, 3], [0.5, 0.1, 0.2])
    np.testing.assert_allclose(g0[:3, 2], [0, 0, -1], atol=1e-15)  # tool approach axis along program -Z
    np.testing.assert_allclose(g0[:3, 0], [0, 1, 0], atol=1e-15)  # tool x along program X
    np.testing.assert_allclose(path.end_pose[:3, 3], [0.5, 0.11, 0.2], atol=1e-15)
    # work_frame: the frame whose -Z is a tool's approach axis, at its point.
    tool = se3.exp(np.array([0.3, -0.2, 0.1, 0.4, 0.5, 0.6]))
    W = gcode.work_frame(tool)
    p = gcode.parse("G1 Z-10 F100", frame=W, start_pose=tool)
    np.testing.assert_allclose(p.start_pose, tool, atol=1e-15)
    assert p.segments[0].kind == "line"  # no reorientation needed
    np.testing.assert_allclose(
        p.end_pose[:3, 3], tool[:3, 3] + 0.010 * tool[:3, 2], atol=1e-15
    )  # 10 mm down = along tool z


@pytest.mark.parametrize(
    "plane, words, normal",
    [(17, ("X", "Y", "I", "J"), 2), (18, ("Z", "X", "K", "I"), 1), (19, ("Y", "Z", "J", "K"), 0)],
)
@pytest.mark.parametrize("direction", [2, 3])
def test_quarter_arcs_in_each_plane_and_direction(plane, words, normal, direction):
    # Start at 10 mm on the plane's first axis, end at 10 mm on its second, centre at the origin:
    # G3 (counter-clockwise about the +normal) turns +90 deg, G2 turns -270 deg.
    a, b, ca, _ = words
    prog = f"G21 G{plane} G90 G0 {a}10 F600\nG{direction} {a}0 {b}10 {ca}-10"
    path = gcode.parse(prog, mode="stop_and_go", **FAST)
    seg = path.segments[-1]
    angle = np.pi / 2 if direction == 3 else -1.5 * np.pi
    n = np.eye(3)[normal]
    assert seg.kind == "arc_translation"
    np.testing.assert_allclose(seg.screw[:3], angle * n, atol=1e-15)  # the axis the point turns about
    assert seg.length == pytest.approx(0.010 * abs(angle))
    start = np.eye(3)[{"X": 0, "Y": 1, "Z": 2}[a]] * 0.010
    mid, sigma = _mid_point(path, seg)
    expected = se3.exp(np.concatenate([sigma * angle * n, [0, 0, 0]]))[:3, :3] @ start
    np.testing.assert_allclose(mid, expected, atol=1e-12)
    np.testing.assert_allclose(seg.end_pose[:3, 3], np.eye(3)[{"X": 0, "Y": 1, "Z": 2}[b]] * 0.010, atol=1e-15)
    np.testing.assert_allclose(seg.end_pose[:3, :3], path.start_pose[:3, :3], atol=0)  # orientation fixed


def test_helix_pitch_turns_and_full_circles():
    # Two full turns (P2) of radius 10 mm about (0, 0) clockwise, Z from 0 to -3 mm:
    # angle -4 pi, pitch dZ / angle = 3e-3 / (4 pi) m/rad, length sqrt((4 pi 10)^2 + 3^2) mm.
    path = gcode.parse("G0 X10 Y0 Z0\nG2 X10 Y0 I-10 Z-3 P2 F1200", mode="stop_and_go", **FAST)
    seg = path.segments[-1]
    assert seg.length == pytest.approx(1e-3 * np.hypot(40 * np.pi, 3.0))
    np.testing.assert_allclose(seg.end_pose[:3, 3], [0.010, 0.0, -0.003], atol=1e-15)
    mid, sigma = _mid_point(path, seg)
    phi = -4 * np.pi * sigma
    np.testing.assert_allclose(mid, [0.010 * np.cos(phi), 0.010 * np.sin(phi), -0.003 * sigma], atol=1e-12)
    assert seg.rate * seg.length == pytest.approx(0.02)  # F1200 mm/min
    # As a screw (orientation="screw"): the same point path, the tool turns by -4 pi about +Z.
    screw = gcode.parse("G0 X10 Y0 Z0\nG2 X10 Y0 I-10 Z-3 P2 F1200", orientation="screw", **FAST)
    s = screw.segments[-1].screw
    np.testing.assert_allclose(s[:3], [0, 0, -4 * np.pi], atol=1e-15)
    assert float(se3.pitch(s)) == pytest.approx(-0.003 / (-4 * np.pi))
    assert screw.segments[-1].kind == "arc"
    # A full circle: end = start, one turn.
    full = gcode.parse("G0 X5 Y0\nG3 X5 Y0 I-5 J0 F600", **FAST)
    assert full.segments[-1].length == pytest.approx(2 * np.pi * 0.005)


def test_radius_format_and_absolute_centres():
    # R10 from (10, 0) to (0, 10): the short arc (90 deg) about (0, 0) for G3; R-10 the long one (270 deg)
    # about (10, 10).
    short = gcode.parse("G0 X10 Y0\nG3 X0 Y10 R10 F600", **FAST).segments[-1]
    assert short.length == pytest.approx(0.010 * np.pi / 2)
    np.testing.assert_allclose(short.screw[:3], [0, 0, np.pi / 2], atol=1e-15)
    long_ = gcode.parse("G0 X10 Y0\nG3 X0 Y10 R-10 F600", **FAST).segments[-1]
    assert long_.length == pytest.approx(0.010 * 1.5 * np.pi)
    r, _d, _ = long_._motion.axis()
    np.testing.assert_allclose(r[:2], [0.010, 0.010], atol=1e-15)
    # G2 with R10 from (10, 0) to (0, 10): the short clockwise arc, about (10, 10).
    cw = gcode.parse("G0 X10 Y0\nG2 X0 Y10 R10 F600", **FAST).segments[-1]
    np.testing.assert_allclose(cw.screw[:3], [0, 0, -np.pi / 2], atol=1e-15)
    np.testing.assert_allclose(cw._motion.axis()[0][:2], [0.010, 0.010], atol=1e-15)
    # G90.1: I, J are the centre itself.
    ab = gcode.parse("G0 X10 Y0\nG90.1 G3 X0 Y10 I0 J0 F600", **FAST).segments[-1]
    np.testing.assert_allclose(ab.screw[:3], [0, 0, np.pi / 2], atol=1e-15)
    inc = gcode.parse("G0 X10 Y0\nG91.1 G3 X0 Y10 I-10 J0 F600", **FAST).segments[-1]
    np.testing.assert_allclose(inc.screw, ab.screw, atol=1e-15)


def test_records_comments_and_end_of_program():
    prog = "%\nO1000 (part)\nN5 T1 M6\nN10 S12000 M3 ; spindle on\nG0 X1\nM5\nM30\nG0 X50 (after the end: not run)\n%"
    path = gcode.parse(prog)
    assert path.meta["records"] == [(3, "M6"), (3, "T1"), (4, "M3"), (4, "S12000"), (6, "M5"), (7, "M30")]
    np.testing.assert_allclose(path.end_pose[:3, 3], [0.001, 0, 0], atol=1e-15)


def test_speed_override_and_limits():
    base = gcode.parse("G1 X100 F6000", **FAST).segments[0]  # 0.1 m/s
    slow = gcode.parse("G1 X100 F6000", speed_override=0.25, **FAST).segments[0]
    capped = gcode.parse("G1 X100 F6000", max_speed=0.02, **FAST).segments[0]
    assert base.rate * base.length == pytest.approx(0.1)
    assert slow.rate * slow.length == pytest.approx(0.025)
    assert capped.rate * capped.length == pytest.approx(0.02)
    path = gcode.parse("G1 X100 F6000", max_acceleration=0.2, mode="stop_and_go")
    peak = max(np.linalg.norm(path.twist_rate(t)[3:]) for t in np.linspace(0, path.duration, 2001))
    assert peak <= 0.2 * (1 + 1e-9)


def test_orientations():
    prog = "G0 X10 Y0\nG3 X10 Y0 I-10 F600 P3"
    fixed = gcode.parse(prog)
    screw = gcode.parse(prog, orientation="screw")
    free = gcode.parse(prog, orientation="free-roll")
    assert fixed.task == "pose" and free.task == "position+axis"
    np.testing.assert_allclose(fixed.end_pose, free.end_pose)
    assert screw.segments[-1].is_screw and not fixed.segments[-1].is_screw
    # Three turns counter-clockwise about +Z: the tool (approach along -Z) rolls -6 pi about its own axis.
    assert screw.roll_range() == pytest.approx((-6 * np.pi, 0.0))
    with pytest.raises(ValueError, match=r"rolls the tool about its axis from -18\.85 to 0 rad"):
        gcode.parse(prog, orientation="screw", roll_limits=(-2 * np.pi, 2 * np.pi))
    gcode.parse(prog, orientation="screw", roll_limits=(-7 * np.pi, 0.0))
    gcode.parse(prog, orientation="fixed", roll_limits=(-1.0, 1.0))  # nothing turns: no limit applies


def test_wrist_roll_limits_of_the_ur5():
    robot = models.ur5()
    q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.5708, 0.7])
    lo, hi = gcode.wrist_roll_limits(robot, q0)
    g = robot.fk(q0)
    w = robot.jacobian(q0)[:3, -1]
    sign = np.sign(w @ g[:3, 2])
    expected = sorted([sign * (robot.lower[-1] - 0.7), sign * (robot.upper[-1] - 0.7)])
    assert (lo, hi) == pytest.approx(tuple(expected))
    with pytest.raises(ValueError, match="does not turn the tool about its axis"):
        gcode.wrist_roll_limits(robot, q0, tool_axis=(1.0, 0.0, 0.0))


def test_start_pose_with_another_orientation_turns_on_the_first_move():
    start = np.eye(4)  # tool z up, not along -Z
    path = gcode.parse("G0 X10\nG1 X20 F600", start_pose=start)
    assert path.segments[0].kind == "pose"
    np.testing.assert_allclose(path.segments[0].end_pose[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-14)
    np.testing.assert_allclose(path.segments[0].end_pose[:3, 3], [0.010, 0, 0], atol=1e-15)
    with pytest.raises(gcode.GCodeError, match=r"<string>:1: the first move is an arc"):
        gcode.parse("G3 X0 Y10 I-10 F600", start_pose=np.eye(4) @ se3.exp([0, 0, 0, 0.01, 0, 0]))


@pytest.mark.parametrize(
    "prog, line, match",
    [
        ("G0 X1\nG41 D1 X2", 2, r"unsupported word G41 \(cutter radius compensation\)"),
        ("G0 X1\n\nG81 X1 Y1 Z-1 R1", 3, r"unsupported word G81 \(canned cycle\)"),
        ("G28", 1, r"unsupported word G28 \(return to home\)"),
        ("G0 X1\nG1 A90 F100", 2, r"rotary or extra axis A90"),
        ("M98 P100", 1, r"unsupported word M98 \(subprogram call\)"),
        ("G0 X10\nG2 X0 Y10.1 I-10 F600", 2, r"G2 arc: the start is 10 mm from the centre, the end 10.1 mm"),
        ("G0 X10\nG2 X10 R5 F600", 2, r"an R arc cannot be a full circle"),
        ("G0 X10\nG2 X0 Y10 R2 F600", 2, r"radius R2 is shorter than half the chord"),
        ("G0 X1\nG1 X2", 2, r"no feed rate: give F before the first G1"),
        ("X2 Y3", 1, r"axis words with no motion mode"),
        ("G0 X10\nG2 X0 Y10 K-10 F600", 2, r"K is not a centre word in the G17 plane"),
        ("G0 X10\nG2 X10 I-10 P1.5 F600", 2, r"P1.5 must be a whole number of turns"),
        ("G1 X1 F100 (open comment", 1, r"comment '\(' not closed"),
        ("G0 G1 X1 F100", 1, r"G0 and G1 on one line"),
        ("G0 X10\nG2 X0 Y10 R10 I-10 F600", 2, r"both R and I/J/K"),
        ("G1 X1 X2 F100", 1, r"word X given twice"),
        ("G0 X1 #1", 1, r"cannot read '#1'"),
        ("G1 X1 F0", 1, r"feed F0 must be positive"),
        ("G0 X1\nG1 X2 I3 F100", 2, r"I/J/K/R words on a G1 line"),
        ("G0 X0\nG3 X5 Y5 F100", 2, r"G3 arc without a centre"),
        ("G0 X0\nG3 X0 Y0 I0 J0 F100", 2, r"arc of zero radius"),
        ("G55 G0 X1", 1, r"G55 \(work offset"),
        ("(only a comment)\nM3", 2, r"the program has no motion"),
        ("G0 X0 Y0\nG1 X0 F100", 2, r"does not move the tool"),
    ],
)
def test_every_unsupported_or_inconsistent_line_is_an_error_naming_it(prog, line, match):
    with pytest.raises(gcode.GCodeError, match=match) as info:
        gcode.parse(prog)
    assert info.value.line == line
    assert str(info.value).startswith(f"<string>:{line}: ")


def test_arc_radius_tolerance_is_the_documented_rule():
    # 10 mm radius: 0.005 mm of difference is allowed, 0.02 mm too (0.1 % of 10 mm = 0.01 mm: no, beyond both).
    gcode.parse("G0 X10\nG2 X0 Y10.005 I-10 F600")
    with pytest.raises(gcode.GCodeError, match="beyond the tolerance"):
        gcode.parse("G0 X10\nG2 X0 Y10.02 I-10 F600")
    # On a 100 mm radius 0.05 mm is within 0.1 %.
    gcode.parse("G0 X100\nG2 X0 Y100.05 I-100 F600")


def test_frame_as_tool_or_dict():
    tool = se3.exp(np.array([0.3, -0.2, 0.1, 0.4, 0.5, 0.6]))
    a = gcode.parse("G1 X5 Z-2 F100", frame="tool", start_pose=tool)
    b = gcode.parse("G1 X5 Z-2 F100", frame=gcode.work_frame(tool), start_pose=tool)
    np.testing.assert_allclose(a.end_pose, b.end_pose, atol=0)
    # rpy = (0, 0, pi/2): program X along base y; origin shifted.
    d = gcode.parse("G0 X10", frame={"origin": [0.1, 0.2, 0.3], "rpy": [0, 0, np.pi / 2]})
    np.testing.assert_allclose(d.end_pose[:3, 3], [0.1, 0.21, 0.3], atol=1e-15)
    # roll pi about x: program Z along base -z (a frame for a tool pointing down from above).
    e = gcode.parse("G0 Z10", frame={"rpy": [np.pi, 0, 0]})
    np.testing.assert_allclose(e.end_pose[:3, 3], [0, 0, -0.01], atol=1e-15)
    with pytest.raises(ValueError, match="give start_pose"):
        gcode.parse("G0 X1", frame="tool")
    with pytest.raises(ValueError, match=r"unknown frame key\(s\) \['xyz'\]"):
        gcode.parse("G0 X1", frame={"xyz": [0, 0, 0]})
    with pytest.raises(ValueError, match="frame must be a"):
        gcode.parse("G0 X1", frame="world")


def test_bad_options():
    with pytest.raises(ValueError, match="orientation must be one of"):
        gcode.parse("G0 X1", orientation="rolling")
    with pytest.raises(ValueError, match="speed_override must be a positive factor"):
        gcode.parse("G0 X1", speed_override=0.0)
    with pytest.raises(ValueError, match="tool_orientation must be a rotation"):
        gcode.parse("G0 X1", tool_orientation=np.eye(3) * 2)
    with pytest.raises(TypeError, match="text must be a str"):
        gcode.parse(b"G0 X1")


def test_load_names_the_file(tmp_path):
    f = tmp_path / "part.nc"
    f.write_text("G0 X1\nG42 X2\n")
    with pytest.raises(gcode.GCodeError, match=r"^part\.nc:2: unsupported word G42"):
        gcode.load(f)
    f.write_text("G0 X1 Y2\n")
    assert gcode.load(f).meta["source"] == "part.nc"


# ------------------------------------------------------- end to end on MuJoCo
def _mujoco_tool_position(plant, q):
    import mujoco

    site = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_SITE, "tool")
    plant.data.qpos[:] = q
    mujoco.mj_kinematics(plant.model, plant.data)
    return plant.data.site_xpos[site].copy()


@pytest.mark.slow
@pytest.mark.parametrize("arm", ["ur5", "puma560"])
def test_thread_milling_program_runs_on_mujoco_within_0_05_mm(arm):
    # examples/thread_mill.nc: 66 moves, four 3-turn helices and a 2-turn helical ramp, run at 1 kHz
    # on MuJoCo (RK4, 0.25 ms steps) by screw tracking along the whole sequence, perfect model
    # (dry friction zero in both: MuJoCo's frictionloss is not chasles' model of it).
    pytest.importorskip("mujoco")
    import chasles
    from chasles import metrics, simulate
    from chasles.control import SequenceController
    from chasles.plants import MujocoPlant

    if arm == "ur5":
        robot = chasles.load_urdf("examples/urdf/ur5_robot.urdf", tip_link="tool0")
        q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.5708, 0.7])
    else:
        robot = models.puma560().replace(coulomb=np.zeros(6))
        q0 = robot.configurations["qn"]
    g0 = robot.fk(q0)
    path = gcode.load(
        "examples/thread_mill.nc",
        frame=gcode.work_frame(g0),
        start_pose=g0,
        speed_override=4.0,
        max_speed=0.15,
        max_acceleration=2.0,
    )
    assert path.meta["moves"] >= 50
    turns = [np.linalg.norm(s.screw[:3]) / (2 * np.pi) for s in path.segments if s.kind == "arc_translation"]
    advance = [abs(s.screw[:3] @ s.screw[3:]) for s in path.segments if s.kind == "arc_translation"]
    assert sum(1 for n, a in zip(turns, advance, strict=True) if n >= 1 - 1e-9 and a > 0) >= 3  # full helical turns
    plant = MujocoPlant(robot, timestep=1e-3, integrator="RK4", substeps=4, joint_limits=False)
    ctrl = SequenceController(robot, path, segment_law="tracking", kp=400.0, kv=40.0)
    res = simulate(plant, ctrl, q0, None, duration=path.duration, control_period=1e-3)
    assert res.status == "ok", res.message
    assert res.t[-1] == pytest.approx(path.duration, abs=1e-3)
    errors = metrics.segment_errors(res, path)
    assert errors["position_peak_mm"] < 0.05, errors["position_peak_mm"]
    assert all(s["samples"] > 0 for s in errors["segments"])
    assert len(errors["joins"]) == len(path.segments) - 1
    # The blends' own deviation from the programmed corners is reported apart from the tracking error.
    assert max(j["blend_deviation_mm"] for j in errors["joins"]) > 0.0
    # The positions are MuJoCo's own (its site), not only chasles' kinematics of MuJoCo's q.
    for k in np.linspace(0, len(res.t) - 1, 7).astype(int):
        np.testing.assert_allclose(_mujoco_tool_position(plant, res.q[k]), res.poses[k, :3, 3], atol=1e-9)


def test_g18_and_g19_helices_advance_along_the_normal():
    # G18: the normal is Y; a full counter-clockwise turn of radius 5 mm about (X0, Z0) moving Y by 2 mm:
    # pitch dY / angle = 2e-3 / (2 pi) m/rad about +Y.
    p = gcode.parse("G18 G0 X5 Y0 Z0\nG3 X5 Z0 I-5 K0 Y2 F600", orientation="screw")
    s = p.segments[-1].screw
    np.testing.assert_allclose(s[:3], [0, 2 * np.pi, 0], atol=1e-15)
    assert float(se3.pitch(s)) == pytest.approx(2e-3 / (2 * np.pi))
    np.testing.assert_allclose(p.end_pose[:3, 3], [0.005, 0.002, 0.0], atol=1e-15)
    # G19: the normal is X; clockwise half turn from Y5 to Y-5 about (Y0, Z0), X from 0 to -1 mm.
    q = gcode.parse("G19 G0 X0 Y5 Z0\nG2 Y-5 Z0 J-5 K0 X-1 F600", orientation="screw")
    s = q.segments[-1].screw
    np.testing.assert_allclose(s[:3], [-np.pi, 0, 0], atol=1e-15)
    assert float(se3.pitch(s)) == pytest.approx(-1e-3 / -np.pi)
    # Half way round a clockwise turn about +X from +Y: at -Z (rotation by -pi/2 takes y to -z).
    mid = q.pose(0.5 * (q.segments[-1].t0 + q.segments[-1].t1))[:3, 3]
    np.testing.assert_allclose(mid, [-0.0005, 0.0, -0.005], atol=1e-12)


def test_lower_case_leading_zeros_and_spaces():
    a = gcode.parse("G0 X1 Y2\nG1 X3 F100")
    b = gcode.parse("g00 x1 y2\ng01\tX 3  f100")
    np.testing.assert_allclose(a.end_pose, b.end_pose, atol=0)
    assert a.duration == b.duration


def test_accepted_modal_words_change_nothing():
    plain = gcode.parse("G0 X1 Y2\nG1 X3 F100")
    noisy = gcode.parse("G17 G21 G40 G49 G54 G80 G94 G90\nG0 X1 Y2\nG1 X3 F100")
    np.testing.assert_allclose(plain.end_pose, noisy.end_pose, atol=0)
    assert plain.duration == noisy.duration


def test_geodesic_claim_on_a_gcode_program_in_screw_mode():
    # orientation="screw", stop and go: every move is a screw motion and the stabilised law, switched
    # segment by segment with a perfect model and continuous control, keeps the tool on
    # exp(sigma_k(t) s_k) g_k on every move.
    from chasles import simulate
    from chasles.control import SequenceController

    robot = models.puma560().replace(coulomb=np.zeros(6))
    q0 = robot.configurations["qn"]
    g0 = robot.fk(q0)
    limits = gcode.wrist_roll_limits(robot, q0)
    full_turn = "G21 G90 G17\nG1 X5 Y0 Z-2 F1200\nG3 X5 Y0 I-5 J0 Z-4 (a helical turn)\nG0 X0 Y0 Z0"
    # A full turn rolls the tool by 2 pi, beyond the PUMA's last joint from qn (+-4.64 rad): refused up front
    # (run anyway, the arm leaves its joint limit at the end of the turn).
    with pytest.raises(ValueError, match="beyond the wrist's"):
        gcode.parse(full_turn, frame="tool", start_pose=g0, orientation="screw", roll_limits=limits)
    prog = "G21 G90 G17\nG1 X5 Y0 Z-2 F1200\nG3 X-5 Y0 I-5 J0 Z-4 (half a helical turn)\nG2 X0 Y5 R5\nG0 X0 Y0 Z0"
    path = gcode.parse(prog, frame="tool", start_pose=g0, orientation="screw", mode="stop_and_go", roll_limits=limits)
    assert path.is_screw_sequence and len(path.segments) == 4
    # About +Z of the program, which is -z of the tool: the G3 half turn rolls the tool by -pi, the G2
    # quarter turn back by +pi/2.
    assert path.roll_range() == pytest.approx((-np.pi, 0.0), abs=1e-12)
    ctrl = SequenceController(robot, path, segment_law="stabilized", gain=5.0)
    res = simulate(robot, ctrl, q0, None, duration=path.duration, control_period=None, sample_period=0.01)
    assert res.status == "ok", res.message
    worst = 0.0
    for t, g in zip(res.t, res.poses, strict=True):
        k, sigma, _, _ = path.segment_progress(t)
        seg = path.segments[k]
        worst = max(worst, np.abs(g - se3.exp(sigma * seg.screw) @ seg.start_pose).max())
    assert worst < 1e-8, worst


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"speed_override": "fast"}, "speed_override must be a number, got 'fast'"),
        ({"rapid_speed": [1, 2]}, r"rapid_speed must be a number, got \[1, 2\]"),
        ({"arc_tolerance": {}}, "arc_tolerance must be a number"),
        ({"max_speed": None}, "max_speed must be a number, got None"),
        ({"orientation": "screw", "roll_limits": 1.0}, r"roll_limits must be a pair \(lowest, highest\)"),
    ],
)
def test_options_of_the_wrong_type_are_refused_naming_them(options, match):
    from chasles.errors import ArgumentTypeError

    with pytest.raises(ArgumentTypeError, match=match):
        gcode.parse("G1 X10 F100", **options)
    with pytest.raises(ArgumentTypeError, match=r"path must be a str or os\.PathLike"):
        gcode.load(3.0)
