"""A program's path evaluated inside the compiled law step, against the Python evaluation and by hand.

``ScrewTrackingController`` on a :class:`chasles.paths.SequencePath` evaluates the program in the
compiled step (``chasles._compiled.program_kernels``: scalar numba code reading the segment table);
``SequencePath.state`` evaluates it in Python (numpy, the motion objects of
:mod:`chasles.motion.programs`). After each ``torque`` call the step's ``g_d``, ``V_d`` and ``dV_d``
are in the law's array: they must equal ``path.pose``, ``twist`` and ``twist_rate`` at many random
times (on segments, inside blends, on ramps, at the joins, before the start and after the end), and
hand-computed tool points where the geometry gives them.
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import gcode, models, paths
from chasles._compiled import law_kernels as lk
from chasles.control import ScrewTrackingController, SequenceController
from chasles.control.adaptive import IntegralScrewTrackingController

Q = np.array([0.0, -1.2, 1.5, -1.9, -1.5708, 0.7])
QD = np.full(6, 0.05)
PROGRAM = """G21 G90 G17
G0 X0 Y0 Z2
G1 Z-1 F600
G1 X10 Y0
G2 X10 Y0 I-5 J0 Z-3 P2 (two turns down: a helix)
G3 X5 Y5 R5
G4 P0.2
G1 X0 Y5
G18 G2 X-5 I-2.5 K0
G0 Z2
"""


def _robot():
    robot = models.ur5()
    return robot, robot.fk(Q)


def _programs():
    _, g0 = _robot()
    frame = gcode.work_frame(g0)
    base = {"frame": frame, "start_pose": g0, "max_acceleration": 2.0}
    seq = paths.sequence(
        [
            paths.Line(by=[0.02, 0, 0], speed=0.05),
            paths.Arc(axis=[0, 0, 1], point=g0[:3, 3] + [0.02, 0.01, 0], angle=1.5, pitch=0.002, speed=0.05),
            paths.Dwell(duration=0.1),
            paths.Screw(twist=[0.1, 0, 0.2, 0, 0.01, 0], duration=0.5),
            paths.Pose(goal=g0, rate=0.5, speed=0.05),
        ],
        start_pose=g0,
        mode="blended",
        acceleration=1.0,
    )
    return {
        "fixed, blended": gcode.parse(PROGRAM, **base),
        "screw, stop and go": gcode.parse(PROGRAM, orientation="screw", mode="stop_and_go", **base),
        "fixed, constant ramps": gcode.parse(PROGRAM, ramp="constant", **base),
        "sequence": seq,
    }


def _times(path, rng, n=200):
    """Random times over the path and beyond its ends, inside every blend, and at every join."""
    t = [*rng.uniform(-0.5, path.duration + 0.5, n), 0.0, path.duration]
    for _, tj, h in path.blends:
        t += [tj, *(tj + rng.uniform(-1, 1, 3) * h)]
    t += [s.t0 for s in path.segments] + [s.t0 + 1e-9 for s in path.segments]
    return rng.permutation(np.array(t))


def _compiled_reference(controller, t):
    controller.torque(t, Q, QD)
    law = controller._law
    g = np.vstack([law[lk.GD : lk.GD + 12].reshape(3, 4), [0, 0, 0, 1]])
    return g, law[lk.VD : lk.VD + 6].copy(), law[lk.DVD : lk.DVD + 6].copy()


@pytest.mark.parametrize("name", ["fixed, blended", "screw, stop and go", "fixed, constant ramps", "sequence"])
def test_the_compiled_program_equals_the_python_path_at_random_times(name):
    path = _programs()[name]
    robot, _ = _robot()
    controller = ScrewTrackingController(robot, path, kp=400.0, kv=40.0)
    controller.torque(0.1, Q, QD)
    assert controller._law[lk.KIND] == lk.PROGRAM and controller._law_update is None  # no Python per tick
    rng = np.random.default_rng(7)
    for t in _times(path, rng):
        g, V, dV = _compiled_reference(controller, t)
        np.testing.assert_allclose(g, path.pose(t), rtol=0, atol=1e-14)
        scale = max(1.0, np.abs(path.twist_rate(t)).max())
        np.testing.assert_allclose(V, path.twist(t), rtol=0, atol=1e-14)
        np.testing.assert_allclose(dV, path.twist_rate(t), rtol=0, atol=1e-13 * scale)


def test_the_compiled_program_follows_hand_computed_tool_points():
    # A lone stop-and-go segment's ramps are symmetric: at its mid-time sigma = 1/2.
    robot, g0 = _robot()
    frame = gcode.work_frame(g0)
    text = "G21 G90 G17\nG1 X10 F600\nG2 X10 Y0 I-10 J0 Z-3 P2\n"
    path = gcode.parse(text, frame=frame, start_pose=g0, mode="stop_and_go")
    controller = ScrewTrackingController(robot, path, kp=400.0, kv=40.0)
    F = frame
    line, helix = path.segments
    # The line from the origin to X10 mm: at mid-time X5; at its end X10, at rest.
    g, V, _ = _compiled_reference(controller, 0.5 * (line.t0 + line.t1))
    np.testing.assert_allclose(g[:3, 3], F[:3, :3] @ [0.005, 0, 0] + F[:3, 3], atol=1e-15)
    g, V, _ = _compiled_reference(controller, line.t1)
    np.testing.assert_allclose(g[:3, 3], F[:3, :3] @ [0.010, 0, 0] + F[:3, 3], atol=1e-15)
    np.testing.assert_allclose(V, 0.0, atol=1e-15)
    # Two clockwise turns about (0, 0) of radius 10 mm, 3 mm down: at mid-time one whole turn, back at X10 Y0
    # and 1.5 mm down; the speed there is the feed, 10 mm/s along the helix (the ramps are long over), its
    # direction -Y (clockwise seen from +Z) and down.
    g, V, _ = _compiled_reference(controller, 0.5 * (helix.t0 + helix.t1))
    np.testing.assert_allclose(g[:3, 3], F[:3, :3] @ [0.010, 0, -0.0015] + F[:3, 3], atol=1e-14)
    np.testing.assert_allclose(g[:3, :3], g0[:3, :3], atol=1e-15)  # orientation fixed
    turn = 2 * 2 * np.pi * 0.010
    direction = np.array([0, -turn, -0.003]) / np.hypot(turn, 0.003)
    point_velocity = V[3:] + np.cross(V[:3], g[:3, 3])
    np.testing.assert_allclose(point_velocity, 0.010 * (F[:3, :3] @ direction), atol=1e-12)


@pytest.mark.parametrize("cls", [ScrewTrackingController, IntegralScrewTrackingController])
def test_the_torque_on_a_program_equals_the_numpy_law(cls):
    robot, _ = _robot()
    path = _programs()["fixed, blended"]
    options = {"ki": 50.0} if cls is IntegralScrewTrackingController else {}
    compiled = cls(robot, path, kp=400.0, kv=40.0, **options)
    numpy_law = cls(robot, path, kp=400.0, kv=40.0, method="numpy", **options)
    rng = np.random.default_rng(3)
    for t in np.sort(rng.uniform(0, path.duration, 60)):
        q, qd = Q + rng.normal(0, 0.05, 6), rng.normal(0, 0.2, 6)
        a, b = compiled.torque(t, q, qd), numpy_law.torque(t, q, qd)
        np.testing.assert_allclose(a, b, rtol=1e-11, atol=1e-9)
    # six joints and the full task, but a program: the general step (the square one prunes the programs'
    # kernels and refuses a program law rather than tracking nothing)
    assert compiled._step is lk.law_step_one
    n = robot.n
    code = lk.law_step_square_one(compiled._links, compiled._home, compiled._law, 0.0, Q, np.zeros(n), np.empty(n),
                                  np.zeros(lk.DIAG_WIDTH))  # fmt: skip
    assert code == -1


def test_a_batch_runs_programs_of_different_lengths_as_simulate_does():
    from chasles import simulate
    from chasles.plants import RigidBodyPlant
    from chasles.sim.batch import simulate_batch

    robot, g0 = _robot()
    frame = gcode.work_frame(g0)
    long_ = gcode.parse(PROGRAM, frame=frame, start_pose=g0, max_acceleration=2.0)
    short = gcode.parse("G21 G90\nG1 X5 F1200\n", frame=frame, start_pose=g0, max_acceleration=2.0)
    controllers = [ScrewTrackingController(robot, p, kp=400.0, kv=40.0) for p in (long_, short)]
    batch = simulate_batch([robot, robot], controllers, np.tile(Q, (2, 1)), None, 0.3, keep="trajectories")
    for i, c in enumerate(controllers):
        ref = simulate(RigidBodyPlant(robot), c, Q, None, 0.3)
        run = batch.result(i)
        np.testing.assert_allclose(run.q, ref.q, rtol=0, atol=1e-14)
        np.testing.assert_allclose(run.tau, ref.tau, rtol=1e-12, atol=1e-11)


@pytest.mark.parametrize("law", ["tracking", "stabilized", "geodesic"])
def test_the_sequence_laws_run_the_program_in_the_step_and_count_its_segments(law):
    robot, _ = _robot()
    path = _programs()["screw, stop and go"]
    compiled = SequenceController(robot, path, segment_law=law, kp=400.0, kv=40.0, gain=10.0)
    numpy_law = SequenceController(robot, path, segment_law=law, kp=400.0, kv=40.0, gain=10.0, method="numpy")
    rng = np.random.default_rng(5)
    for t in np.sort(rng.uniform(-0.1, path.duration + 0.1, 80)):
        q, qd = Q + rng.normal(0, 0.05, 6), rng.normal(0, 0.2, 6)
        np.testing.assert_allclose(compiled.torque(t, q, qd), numpy_law.torque(t, q, qd), rtol=1e-11, atol=1e-9)
        assert (compiled.segment, compiled.switches) == (numpy_law.segment, numpy_law.switches)
    assert compiled._law[lk.KIND] == lk.PROGRAM


def test_a_pickled_program_and_its_controller_evaluate_as_the_originals():
    import pickle

    robot, _ = _robot()
    path = _programs()["fixed, blended"]
    copy = pickle.loads(pickle.dumps(path))
    assert not copy.table.flags.writeable
    assert copy.blends == path.blends and copy.stops == path.stops and copy.meta["lines"] == path.meta["lines"]
    controller = ScrewTrackingController(robot, path, kp=400.0, kv=40.0)
    controller.torque(0.5, Q, QD)
    twin = pickle.loads(pickle.dumps(controller))
    for t in np.linspace(0.0, path.duration, 23):
        np.testing.assert_array_equal(copy.pose(t), path.pose(t))
        np.testing.assert_array_equal(twin.torque(t, Q, QD), controller.torque(t, Q, QD))


def test_the_constructor_rebuilds_a_path_from_its_segments():
    from chasles.paths import SequencePath

    path = _programs()["fixed, blended"]
    again = SequencePath(list(path.segments), path.mode, path.ramp, path.blends, stops=path.stops, meta=path.meta)
    assert again.blends == path.blends and again.stops == path.stops and len(again.segments) == len(path.segments)
    np.testing.assert_array_equal(again.table, path.table)
    for t in np.linspace(-0.1, path.duration + 0.1, 41):
        np.testing.assert_array_equal(again.pose(t), path.pose(t))
        np.testing.assert_array_equal(again.twist_rate(t), path.twist_rate(t))
