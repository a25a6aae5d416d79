"""Where the time of one control step goes: ``controller.torque`` taken apart.

    python benchmarks/profile_step.py            # full run (RESULTS.md)
    python benchmarks/profile_step.py --quick    # a few repetitions, for CI

A sampling profiler sees one opaque compiled call; this script times the
parts instead. Each core of the compiled step is run ``reps`` times inside
one compiled loop (so no call overhead is counted) on the state of the
benchmark, for screw tracking on the PUMA 560 (six joints, the LU step) and
on the Panda (seven joints, the dynamically consistent step with the posture
task). Then the layers around the cores: the compiled step alone
(``law_step`` in a compiled loop), the same through its typed entry point
(``law_step_one``: numba's argument dispatch and the step's scratch
allocation), and the public ``torque()`` (the Python method around it).
Nothing is asserted.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
from numba import njit

from chasles import control, models, paths
from chasles._compiled import kernels as K
from chasles._compiled import law_kernels as LK


@njit(cache=True)
def _loop_kinematics(links, q, reps):
    work, _, _ = K.new_work(links.shape[0])
    pose = np.empty((3, 4))
    for _ in range(reps):
        K._kinematics(links, q, work, True, pose)
    return work[0, 0]


@njit(cache=True)
def _loop_rate(links, home, law, q, qd, reps):
    n = links.shape[0]
    work, _, _ = K.new_work(n)
    pose = np.empty((3, 4))
    scratch = LK.new_law_scratch(n)
    K._kinematics(links, q, work, True, pose)
    V = scratch[7]
    for c in range(6):
        x = 0.0
        for i in range(n):
            x += work[i, c] * qd[i]
        V[c] = x
    for _ in range(reps):
        LK._desired_pose(law, 0.3, scratch)
        LK._tracking_rate(law, links, home, pose, V, scratch, scratch[8])
    return scratch[8, 0]


@njit(cache=True)
def _loop_jdot(links, q, qd, reps):
    work, _, _ = K.new_work(links.shape[0])
    pose = np.empty((3, 4))
    out = np.empty(6)
    K._kinematics(links, q, work, True, pose)
    for _ in range(reps):
        K._jdot_qd(work, qd, out)
    return out[0]


@njit(cache=True)
def _loop_rnea(links, q, qd, gravity, reps):
    n = links.shape[0]
    work, _, _ = K.new_work(n)
    pose = np.empty((3, 4))
    tau = np.empty(n)
    K._kinematics(links, q, work, True, pose)
    for _ in range(reps):
        K._rnea(links, work, qd, qd, gravity, gravity, False, True, tau)
    return tau[0]


@njit(cache=True)
def _loop_mass_matrix(links, q, reps):
    n = links.shape[0]
    work, square, _ = K.new_work(n)
    pose = np.empty((3, 4))
    K._kinematics(links, q, work, True, pose)
    for _ in range(reps):
        K._mass_matrix(links, work, square)
        K._cholesky_factor(square)
    return square[0, 0]


@njit(cache=True)
def _loop_step(links, home, law, q, qd, reps):
    n = links.shape[0]
    work, square, vecs = K.new_work(n)
    pose = np.empty((3, 4))
    svd = np.empty((15, 6))
    scratch = LK.new_law_scratch(n)
    tau = np.empty(n)
    diag = np.zeros(LK.DIAG_WIDTH)
    for _ in range(reps):
        LK.law_step(links, home, law, 0.3, q, qd, work, square, vecs, pose, svd, scratch, tau, diag)
    return tau[0]


def per_call(fn, reps, repeat):
    """Median over ``repeat`` runs of ``fn(reps)``'s wall time per repetition, us."""
    fn(10)  # compile or load
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn(reps)
        times.append((time.perf_counter() - t) / reps * 1e6)
    return statistics.median(times)


def profile(name, robot, q, reps, repeat):
    qd = np.linspace(-0.3, 0.3, robot.n)
    g0 = robot.fk(q)
    path = paths.helix(g0, point=g0[:3, 3] + [0.0, 0.0, -0.1], axis=[1.0, 0.0, 0.0], pitch=0.02, rate=0.5)
    ctrl = control.ScrewTrackingController(robot, path, 100.0, 20.0)
    ctrl.torque(0.0, q, qd)
    links, home, law = ctrl._links, ctrl._home, ctrl._law
    grav = law[LK.GRAVITY : LK.GRAVITY + 3].copy()
    tau = np.empty(robot.n)
    counts = ctrl.diagnostics.counts
    step_one = ctrl._step
    rows = [
        (
            "kinematics: joint screws, link inertias, pose (O(n))",
            per_call(lambda r: _loop_kinematics(links, q, r), reps, repeat),
        ),
        (
            "the law's dV*/dt: g_d(t), V_d, log(g_d g^-1), gains",
            per_call(lambda r: _loop_rate(links, home, law, q, qd, r), reps, repeat),
        ),
        ("Jdot qd (O(n))", per_call(lambda r: _loop_jdot(links, q, qd, r), reps, repeat)),
        ("Newton-Euler with friction (O(n))", per_call(lambda r: _loop_rnea(links, q, qd, grav, r), reps, repeat)),
    ]
    if robot.n != 6:
        rows.append(
            (
                "mass matrix + Cholesky (the weighted inverse)",
                per_call(lambda r: _loop_mass_matrix(links, q, r), reps, repeat),
            )
        )
    step = per_call(lambda r: _loop_step(links, home, law, q, qd, r), reps, repeat)

    def entry(r):
        for _ in range(r):
            step_one(links, home, law, 0.3, q, qd, tau, counts)

    def public(r):
        for _ in range(r):
            ctrl.torque(0.3, q, qd)

    one = per_call(entry, reps // 10, repeat)
    top = per_call(public, reps // 10, repeat)
    print(f"\n{name}: ScrewTrackingController.torque, {robot.n} joints\n")
    print("| part | us | share of torque() |")
    print("|---|---:|---:|")
    parts = sum(us for _, us in rows)
    for label, us in rows:
        print(f"| {label} | {us:.2f} | {us / top:.0%} |")
    print(f"| rest of the compiled step (solve, sigma_min, copies) | {step - parts:.2f} | {(step - parts) / top:.0%} |")
    print(f"| **compiled step, in a compiled loop** | **{step:.2f}** | {step / top:.0%} |")
    print(
        f"| + numba dispatch of 8 arguments and scratch allocation (`law_step_one`) | {one - step:.2f} | {(one - step) / top:.0%} |"
    )
    print(f"| + the Python method `torque()` (np.empty, tuple, checks) | {top - one:.2f} | {(top - one) / top:.0%} |")
    print(f"| **torque()** | **{top:.2f}** | 100% |")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a few repetitions, to check the script runs (CI)")
    args = parser.parse_args(argv)
    reps, repeat = (2000, 3) if args.quick else (200_000, 7)
    print(f"command: python {' '.join(sys.argv)}")
    puma = models.puma560()
    profile("puma560", puma, np.array(puma.configurations["qn"]), reps, repeat)
    profile("Panda", models.panda(), np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]), reps, repeat)


if __name__ == "__main__":
    main()
