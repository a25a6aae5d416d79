"""Time-optimal timing of screw paths: chasles.paths.time_optimal beside toppra, and the quintic it beats.

    python benchmarks/bench_timing.py            # full run (RESULTS.md)
    python benchmarks/bench_timing.py --quick    # fewer repetitions, for CI

For each path, on 500 grid points:

- chasles: ``paths.time_optimal`` whole (the joint path of the geodesic ODE, Newton-Euler coefficients,
  reachability, the check between grid points and the grid refinement it may ask for), and its
  reachability passes alone (the compiled kernels);
- toppra 0.6 (``TOPPRA`` with the seidel solver, first-order interpolation like chasles) given the same
  joint path (a spline through 2001 points of chasles' joint path) and chasles' grid after refinement;
  its inverse dynamics is chasles' compiled Newton-Euler, so toppra is timed for its own work:
  building the constraint parameters and the two passes (``compute_trajectory`` alone beside);
- the fastest quintic rest-to-rest timing that meets the same limits at 2001 instants (``gain``: its
  duration over chasles').

Where chasles refined its grid (a limit exceeded between grid points), toppra is also run on the plain
grid, and what its timing reaches between the grid points is printed.

Both durations are checked afterwards at 1 kHz with chasles' inverse dynamics: the largest ratio to
a limit is printed (``peak``), toppra's included. Times are CPU times (``time.process_time``: the machine is
shared, and a wall clock counts the other processes' turns), the fastest of 15 runs (3 with --quick) on
each side; ``speed`` is chasles' whole call over toppra's constraints and passes. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import time
from functools import partial

import numpy as np
import toppra as ta

from chasles import dynamics, models, paths, se3
from chasles.motion import optimal_timing as ot

GRID = 500
# The PUMA 560 model has no limits of its own: joint speeds of the order of the arm's and the peak
# torques of Armstrong, Khatib & Burdick's model.
PUMA = {"velocity": np.array([2.0, 2.0, 2.5, 4.0, 4.0, 4.0]), "torque": np.array([97.6, 186.4, 89.4, 24.2, 20.1, 21.3])}


def cases():
    """(label, robot, path, q0, span, limits)."""
    ur5, puma, panda = models.ur5(), models.puma560(), models.panda()
    out = []
    q = np.array([0.3, -1.2, 1.5, -1.9, -1.5, 0.4])
    g = ur5.fk(q)
    h = paths.helix(g, axis=[0, 0, 1], point=g[:3, 3] - [0.05, 0, 0], pitch=0.02, rate=1.0)
    robot_limits = {"velocity": "robot", "torque": "robot"}
    out.append(("UR5 helix, 1 turn", ur5, h, q, 2 * np.pi, robot_limits))
    strong = {"velocity": 4 * ur5.velocity_limits, "torque": ur5.effort_limits / 2}
    out.append(("UR5 helix, 4x speed, 1/2 torque", ur5, h, q, 2 * np.pi, strong))
    q = np.array([0.2, -1.0, 1.4, -1.9, -1.6, 0.3])
    line = paths.line(ur5.fk(q), direction=[1, 0.5, -0.3], speed=0.1)
    out.append(
        ("UR5 line 30 cm, 1/3 torque", ur5, line, q, 3.0, {"velocity": "robot", "torque": ur5.effort_limits / 3})
    )
    g0 = ur5.fk(q)
    g1 = se3.exp(se3.screw([0.2, -0.3, 1.0], g0[:3, 3] + [0.0, 0.1, 0], 0.05) * 1.2) @ g0
    out.append(("UR5 pose to pose", ur5, paths.pose_to_pose(g0, g1, 1.0), q, None, robot_limits))
    q = np.array([0.2, 0.6, -2.6, 0.3, 0.9, 0.2])
    g = puma.fk(q)
    h = paths.helix(g, axis=[0, 0, 1], point=g[:3, 3] + [0.0, 0.08, 0], pitch=0.01, rate=1.0)
    out.append(("PUMA 560 helix, near the wrist singularity", puma, h, q, 2 * np.pi, PUMA))
    g1 = se3.exp(se3.screw([0.3, 0.4, 1.0], g[:3, 3] + [0.1, 0, 0], 0.1) * np.pi / 3) @ g
    out.append(("PUMA 560 pose to pose", puma, paths.pose_to_pose(g, g1, 1.0), q, None, PUMA))
    q = panda.configurations["qr"]
    g = panda.fk(q)
    h = paths.helix(g, axis=[0, 0, 1], point=g[:3, 3] + [0.05, 0, 0], pitch=0.02, rate=1.0)
    out.append(("Panda (7 joints) helix, least-norm", panda, h, q, 2 * np.pi, robot_limits))
    return out


def resolved(robot, limits):
    v = robot.velocity_limits if isinstance(limits["velocity"], str) else limits["velocity"]
    t = robot.effort_limits if isinstance(limits["torque"], str) else limits["torque"]
    return v, t


def toppra_run(robot, joint, grid, v, t):
    """toppra's duration, its time for constraints + passes, its passes alone, and its timing sigma(t)."""
    ss = np.linspace(0, grid[-1], 2001)
    spline = ta.SplineInterpolator(ss, joint.at(ss)[0])

    def inv_dyn(q, qd, qdd):
        return dynamics.inverse_dynamics(robot, q, qd, qdd, friction=False)

    t0 = time.process_time()
    cons = [
        ta.constraint.JointVelocityConstraint(np.vstack([-v, v]).T),
        ta.constraint.JointTorqueConstraint(
            inv_dyn, np.vstack([-t, t]).T, np.zeros(robot.n), ta.constraint.DiscretizationType.Interpolation
        ),
    ]
    inst = ta.algorithm.TOPPRA(cons, spline, gridpoints=grid, solver_wrapper="seidel")
    t1 = time.process_time()
    traj = inst.compute_trajectory(0, 0)
    t2 = time.process_time()
    return traj.duration, t2 - t0, t2 - t1, inst


def peak(robot, joint, sigma_of_t, duration, v, t):
    """Largest |qd|/v and |tau|/t at 1 kHz along a timing ``sigma_of_t(times) -> (s, sd, sdd)``."""
    times = np.arange(0.0, duration, 1e-3)
    s, sd, sdd = sigma_of_t(times)
    q, qp, qpp = joint.at(np.clip(s, 0, None))
    qd = qp * sd[:, None]
    qdd = qp * sdd[:, None] + qpp * sd[:, None] ** 2
    tau = dynamics.inverse_dynamics(robot, q, qd, qdd, friction=False)
    return float(np.max(np.abs(qd) / v)), float(np.max(np.abs(tau) / t))


def quintic_duration(robot, joint, span, v, t):
    """The shortest rest-to-rest quintic ``sigma = span p(t/T)`` meeting the limits at 2001 instants."""
    x = np.linspace(0, 1, 2001)
    p1 = 30 * x**2 - 60 * x**3 + 30 * x**4
    p2 = 60 * x - 180 * x**2 + 120 * x**3
    q, qp, qpp = joint.at(span * (10 * x**3 - 15 * x**4 + 6 * x**5))
    a, b, c = ot._coefficients(robot, q, qp, qpp, se3.GRAVITY)
    T_vel = np.max(np.abs(qp) * span * p1[:, None] / v)  # |qd| = |q'| span p1 / T

    def ok(T):
        tau = (a * span * p2[:, None] + b * (span * p1[:, None]) ** 2) / T**2 + c
        return np.all(np.abs(tau) <= t) and T >= T_vel

    lo, hi = T_vel, max(T_vel, 1e-3)
    while not ok(hi):
        hi *= 2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return hi


def best_s(fn, repeat):
    """The least CPU time of ``repeat`` runs, s (toppra's is measured likewise)."""
    out = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        out.append(time.process_time() - t0)
    return min(out)


def reach_only(robot, path, q0, span, limits, grid):
    """Seconds of the two reachability passes alone on chasles' grid (the compiled kernels)."""
    lim = ot._limits(robot, limits["velocity"], None, limits["torque"], 1.0)
    joint = ot._JointPath(robot, path.screw, q0, grid[-1])
    q, qp, qpp = joint.at(grid)
    coef = ot._coefficients(robot, q, qp, qpp, se3.GRAVITY)
    rows = ot._constraints(lim, qp, qpp, ot._torque_rows(robot, qp, coef, False), np.ones(len(grid)))
    return lambda: ot._reach(grid, *rows, 0.0, 0.0)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (for CI)")
    args = parser.parse_args(argv)
    repeat = 3 if args.quick else 15
    ta.setup_logging("WARNING")
    rows, notes = [], []
    for label, robot, path, q0, span, limits in cases():
        timed = paths.time_optimal(path, robot, q0, span=span, grid=GRID, **limits)
        t_chasles = best_s(lambda: paths.time_optimal(path, robot, q0, span=span, grid=GRID, **limits), repeat)  # noqa: B023
        t_reach = best_s(reach_only(robot, path, q0, span, limits, timed.knots), repeat)
        v, t = resolved(robot, limits)
        joint = ot._JointPath(robot, path.screw, q0, timed.knots[-1])
        runs = [toppra_run(robot, joint, timed.knots, v, t) for _ in range(repeat)]
        d_toppra, inst = runs[0][0], runs[0][3]
        t_toppra = min(r[1] for r in runs)
        t_passes = min(r[2] for r in runs)
        pk_toppra = peak(robot, joint, partial(_toppra_sigma, inst), d_toppra, v, t)
        pk_chasles = peak(robot, joint, partial(_sigma, timed), timed.duration, v, t)
        d_quintic = quintic_duration(robot, joint, timed.knots[-1], v, t)
        if len(timed.knots) != GRID:  # refined: toppra on the plain grid too, and what it reaches between points
            uniform = np.linspace(0, timed.knots[-1], GRID)
            d_u, _, _, inst_u = toppra_run(robot, joint, uniform, v, t)
            pk_u = peak(robot, joint, partial(_toppra_sigma, inst_u), d_u, v, t)
            notes.append(
                f"{label}: toppra on the plain {GRID}-point grid ends at {d_u:.4f} s and reaches "
                f"{pk_u[0]:.4f} of a velocity limit and {pk_u[1]:.4f} of a torque limit between grid points"
            )
        rows.append(
            (
                label,
                len(timed.knots),
                timed.duration,
                d_toppra,
                t_chasles,
                t_reach,
                t_toppra,
                t_passes,
                pk_chasles,
                pk_toppra,
                d_quintic,
            )
        )
    print(
        f"{'path':44s} {'grid':>5s} {'chasles s':>10s} {'toppra s':>10s} {'ratio':>9s} "
        f"{'chasles ms':>10s} {'reach ms':>9s} {'toppra ms':>10s} {'passes ms':>9s} {'speed':>6s} "
        f"{'peak v/tau chasles':>19s} {'peak v/tau toppra':>18s} {'quintic s':>9s} {'gain':>5s}"
    )
    for r in rows:
        label, n, dc, dt, tc, tr, tt, tp, pc, pt, dq = r
        print(
            f"{label:44s} {n:5d} {dc:10.4f} {dt:10.4f} {dc / dt:9.6f} {tc * 1e3:10.1f} {tr * 1e3:9.2f} "
            f"{tt * 1e3:10.1f} {tp * 1e3:9.1f} {tc / tt:6.3f} {pc[0]:9.4f}/{pc[1]:.4f} {pt[0]:8.4f}/{pt[1]:.4f} {dq:9.3f} "
            f"{dq / dc:5.2f}x"
        )
    for line in notes:
        print(line)
    programs(repeat)


def programs(repeat):
    """The thread-mill program (examples/thread_mill.nc, 66 moves) re-timed on the UR5 of its scenario.

    At the UR5's own joint speeds and at 10 % of them (its torques): the program's duration at its feeds,
    the time-optimal one (never faster than the feeds), the share of grid intervals slowed below the
    program's pace, the peaks and chasles' CPU time (toppra has no bound on the path speed to compare with).
    """
    from pathlib import Path

    from chasles import gcode
    from chasles.model.urdf import load_urdf

    examples = Path(__file__).resolve().parent.parent / "examples"
    robot = load_urdf(examples / "urdf" / "ur5_robot.urdf", tip_link="tool0")
    q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.5708, 0.7])
    program = gcode.load(
        examples / "thread_mill.nc", frame="tool", start_pose=robot.fk(q0), orientation="fixed",
        speed_override=4.0, max_speed=0.15, max_acceleration=2.0,
    )  # fmt: skip
    print(f"\nthread mill ({len(program.spans)} segments), program {program.duration:.3f} s at its feeds:")
    for share in (1.0, 0.1):
        limits = {"velocity": share * robot.velocity_limits, "torque": robot.effort_limits}
        timed = paths.time_optimal(program, robot, q0, **limits)
        cpu = best_s(lambda: paths.time_optimal(program, robot, q0, **limits), repeat)  # noqa: B023
        slowed = np.mean(timed.knot_rates < 0.999)
        print(
            f"  {share:4.0%} of the joint speeds: {timed.duration:.3f} s time-optimal, {len(timed.knots)} grid points, "
            f"{slowed:.1%} slowed, peak v/tau {timed.peaks['velocity']:.4f}/{timed.peaks['torque']:.4f}, "
            f"{cpu * 1e3:.0f} ms"
        )


def _sigma(timed, times):
    out = np.array([timed.progress(t) for t in times])
    return out[:, 0], out[:, 1], out[:, 2]


def _toppra_sigma(inst, times):
    """toppra's own timing (its ``ParametrizeConstAccel``): constant acceleration between grid points."""
    sd = inst.problem_data.sd_vec
    ss = inst.problem_data.gridpoints
    sdd = (sd[1:] ** 2 - sd[:-1] ** 2) / (2 * np.diff(ss))
    dt = 2 * np.diff(ss) / (sd[:-1] + sd[1:])
    tk = np.concatenate([[0.0], np.cumsum(dt)])
    i = np.clip(np.searchsorted(tk, times, side="right") - 1, 0, len(dt) - 1)
    tau = times - tk[i]
    u = sdd[i]
    return ss[i] + sd[i] * tau + 0.5 * u * tau**2, sd[i] + u * tau, u


if __name__ == "__main__":
    main()
