"""Screw a nut three turns down an M10 x 1.5 thread with a UR5: a program of screw motions.

The tool (a nut gripper) sits on the thread's axis, its approach axis (tool z) along the bolt. A right-hand
thread advances 1.5 mm per turn when the nut turns positively about the advance direction: the screw motion
``exp(theta s)`` with ``s = se3.screw(axis, point, pitch=1.5e-3 / (2 pi))``, ``theta`` = 2 pi per turn.

Three turns in one stroke need 6 pi rad of roll; the UR5's last joint has 4 pi in all (+-2 pi), so
``roll_limits`` refuses that program before anything runs. The program below does it as a screwdriver does:
1.5 turns, release, turn back 1.5 turns, grip, 1.5 turns more, release, retract. Every move is a screw motion
(the tool point on the axis), joined at rest, so the geodesic laws run segment by segment
(``SequenceController(segment_law="stabilized")``): no inverse kinematics anywhere.

Run: ``python examples/screwing.py`` (needs the ``mujoco`` extra). It prints the per-segment errors.
"""

from __future__ import annotations

import numpy as np

from chasles import gcode, metrics, models, paths, simulate
from chasles.control import SequenceController
from chasles.plants import MujocoPlant

PITCH = 1.5e-3 / (2 * np.pi)  # m/rad: M10 coarse thread, 1.5 mm per turn
RATE = 2.0  # rad/s of the nut


def program(g0):
    """The screwing program from the tool pose ``g0`` above the bolt (tool z along the bolt)."""
    axis, point = g0[:3, 2], g0[:3, 3]  # the bolt's axis: through the tool point along the approach axis
    down = 0.02 * axis
    start = point + down  # the nut on the thread's start, 20 mm further along

    def turn(angle, pitch, label):
        return paths.Arc(axis=axis, point=start, angle=angle, pitch=pitch, rate=RATE, label=label)

    return [
        paths.Line(by=down, speed=0.02, label="approach"),
        turn(3 * np.pi, PITCH, "screw 1.5 turns"),
        turn(-3 * np.pi, 0.0, "released: turn back"),
        turn(3 * np.pi, PITCH, "screw 1.5 turns"),
        paths.Line(by=-down, speed=0.02, label="release, retract"),
    ]


def main():
    robot = models.ur5()
    q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.5708, -3.5])
    g0 = robot.fk(q0)
    limits = gcode.wrist_roll_limits(robot, q0)
    print(f"wrist roll available from q0: {limits[0]:.3f} to {limits[1]:.3f} rad")

    one_stroke = [program(g0)[0], paths.Arc(axis=g0[:3, 2], point=g0[:3, 3], angle=6 * np.pi, pitch=PITCH, rate=RATE)]
    try:
        paths.sequence(one_stroke, start_pose=g0, roll_limits=limits)
    except ValueError as exc:
        print("three turns in one stroke:", exc)

    path = paths.sequence(program(g0), start_pose=g0, mode="stop_and_go", roll_limits=limits, angular_acceleration=4.0)
    print(path, "roll range", np.round(path.roll_range(), 3))
    for law in ("stabilized", "tracking"):
        plant = MujocoPlant(robot, timestep=1e-3, integrator="RK4", substeps=4, joint_limits=False)
        ctrl = SequenceController(robot, path, segment_law=law, gain=20.0, kp=400.0, kv=40.0)
        res = simulate(plant, ctrl, q0, None, duration=path.duration, control_period=1e-3)
        errors = metrics.segment_errors(res, path)
        print(
            f"\n{law}: status {res.status}, {res.t[-1]:.2f} s, peak position error {errors['position_peak_mm']:.4f} mm"
        )
        print(f"  {'segment':<22} {'peak mm':>9} {'peak deg':>9}")
        for s in errors["segments"]:
            print(f"  {s['label']:<22} {s['position_peak_mm']:9.4f} {s['orientation_peak_deg']:9.4f}")
        # What the nut did, read from the executed motion: turns while gripped, advance along the bolt.
        axis = g0[:3, 2]
        spin = res.twists[:, :3] @ axis
        gripped = np.zeros(len(res.t), bool)
        for k in (1, 3):
            seg = path.segments[k]
            gripped |= (res.t >= seg.t0) & (res.t < seg.t1)
        turns = np.trapezoid(np.where(gripped, spin, 0.0), res.t) / (2 * np.pi)
        i1 = np.searchsorted(res.t, path.segments[1].t0)
        i3 = np.searchsorted(res.t, path.segments[3].t1) - 1
        advance = (res.poses[i3, :3, 3] - res.poses[i1, :3, 3]) @ axis
        print(
            f"  the nut turned {turns:.4f} turns gripped and advanced {1e3 * advance:.4f} mm (3 turns, 4.5 mm programmed)"
        )


if __name__ == "__main__":
    main()
