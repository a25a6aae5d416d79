"""Run a G-code program on a robot in MuJoCo and print the error on each move.

``python examples/run_gcode.py [program.nc] [--arm ur5|puma560] [--override 4] [--plot toolpath.png]``

The program (default ``examples/thread_mill.nc``) is placed with its origin at the tool's start pose and
its -Z along the tool's approach axis (:func:`chasles.gcode.work_frame`); the tool keeps its orientation on
arcs (``orientation="fixed"``, G-code's meaning) and screw tracking follows the whole sequence at 1 kHz on
MuJoCo (RK4, 0.25 ms steps), perfect model.
"""

from __future__ import annotations

import argparse

import numpy as np

import chasles
from chasles import gcode, metrics, models, simulate
from chasles.control import SequenceController
from chasles.plants import MujocoPlant


def arm(name):
    """The robot and a start configuration with the tool pointing down (UR5) or forward (PUMA)."""
    if name == "ur5":
        return chasles.load_urdf("examples/urdf/ur5_robot.urdf", tip_link="tool0"), np.array(
            [0.0, -1.2, 1.5, -1.9, -1.5708, 0.7]
        )
    robot = models.puma560().replace(coulomb=np.zeros(6))  # MuJoCo's dry friction is not chasles' model
    return robot, robot.configurations["qn"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("program", nargs="?", default="examples/thread_mill.nc")
    ap.add_argument("--arm", default="ur5", choices=["ur5", "puma560"])
    ap.add_argument("--override", type=float, default=4.0, help="feed override (default 4: 600 mm/min runs at 40 mm/s)")
    ap.add_argument("--plot", help="write the programmed and executed tool paths to this PNG")
    args = ap.parse_args(argv)

    robot, q0 = arm(args.arm)
    g0 = robot.fk(q0)
    path = gcode.load(
        args.program,
        frame=gcode.work_frame(g0),
        start_pose=g0,
        speed_override=args.override,
        max_speed=0.15,
        max_acceleration=2.0,
    )
    print(
        f"{args.program}: {path.meta['moves']} moves, {len(path.segments)} segments, {path.duration:.2f} s, "
        f"{len(path.blends)} blends, {len(path.stops)} stops"
    )
    plant = MujocoPlant(robot, timestep=1e-3, integrator="RK4", substeps=4, joint_limits=False)
    ctrl = SequenceController(robot, path, segment_law="tracking", kp=400.0, kv=40.0)
    res = simulate(plant, ctrl, q0, None, duration=path.duration, control_period=1e-3)
    errors = metrics.segment_errors(res, path)
    print(
        f"status {res.status}; peak position error {errors['position_peak_mm']:.4f} mm; "
        f"torque() {1e6 * res.cost_per_step:.1f} us per step"
    )
    print(f"{'move':<14} {'kind':<16} {'peak mm':>8} {'rms mm':>8} {'peak deg':>9}")
    for s in errors["segments"]:
        print(
            f"{s['label']:<14} {s['kind']:<16} {s['position_peak_mm']:8.4f} {s['position_rms_mm']:8.4f} "
            f"{s['orientation_peak_deg']:9.5f}"
        )
    worst = max(errors["joins"], key=lambda j: j["blend_deviation_mm"])
    print(
        f"largest blend deviation from a programmed corner: {worst['blend_deviation_mm']:.4f} mm "
        f"(entering {path.segments[worst['index']].label}); largest tracking error at a join: "
        f"{max(j['position_peak_mm'] for j in errors['joins']):.4f} mm"
    )
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        F = path.meta["frame"]
        times = np.linspace(0.0, path.duration, 8000)
        programmed = np.array([path.programmed_pose(t)[:3, 3] for t in times])
        to_prog = lambda p: (p - F[:3, 3]) @ F[:3, :3]  # noqa: E731 - base frame to program axes, mm below
        fig = plt.figure(figsize=(11, 4.8))
        ax = fig.add_subplot(1, 2, 1, projection="3d")
        P, E = 1e3 * to_prog(programmed), 1e3 * to_prog(res.poses[:, :3, 3])
        ax.plot(*P.T, lw=0.8, label="programmed")
        ax.plot(*E.T, lw=0.6, ls="--", label="executed (MuJoCo)")
        ax.set_xlabel("X mm"), ax.set_ylabel("Y mm"), ax.set_zlabel("Z mm")
        ax.set_title(f"{args.program.split('/')[-1]} on the {args.arm}")
        ax.legend(loc="upper left", fontsize=8)
        bx = fig.add_subplot(1, 2, 2)
        bx.plot(res.t, metrics.position_error(res, path), lw=0.6)
        for s in path.segments[1:]:
            bx.axvline(s.t0, color="0.85", lw=0.4, zorder=0)
        bx.set_xlabel("t s (grey: joins)"), bx.set_ylabel("position error mm")
        bx.set_title("tracking error, each move")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=110)
        print("wrote", args.plot)


if __name__ == "__main__":
    main()
