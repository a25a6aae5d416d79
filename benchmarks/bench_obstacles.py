"""Cost of the clearance rows of obstacles (issue 25), compiled beside the numpy reference.

    python benchmarks/bench_obstacles.py            # the run recorded in RESULTS.md
    python benchmarks/bench_obstacles.py --quick    # fewer repetitions

Timed on the 7-joint Panda at ``qr`` with a plane and a sphere, each against the links of joints 3-7 and the
tool point (17 rows): the kernel a compiled control step calls (``link_motion_into`` then
``clearance_rows_into``, through ``obstacle_kernels.clearance_rows_one`` with preallocated arrays),
``clearance_rows(..., method="compiled")`` (the public call: checks, packing, allocation) and the numpy
reference ``clearance_rows(...)``, beside the stabilised geodesic law's ``torque`` on the same arm (the
unconstrained step a constrained one adds these rows to). Rows timed in alternating rounds (medians).
Nothing is asserted; the figures are printed.
"""

from __future__ import annotations

import argparse
import statistics
import timeit

import numpy as np

from chasles import control, models, paths
from chasles._compiled import api, obstacle_kernels, obstacle_layout
from chasles.algorithms.obstacles import Plane, Sphere, clearance_rows, pack_obstacles


def interleaved_us(fns: dict, number: int, repeat: int) -> dict:
    """Median microseconds per call of each function, timed in alternating rounds."""
    times: dict = {k: [] for k in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            times[name].append(timeit.timeit(fn, number=number) / number * 1e6)
    return {k: statistics.median(v) for k, v in times.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    robot = models.panda()
    q, qd = robot.configurations["qr"].copy(), np.full(7, 0.1)
    links = list(robot.joint_names[2:]) + ["tool"]
    obstacles = [Plane([0, 0, 0.2], [0, 0, 1], links, radius=0.06), Sphere([0.5, 0.3, 0.4], 0.1, links, 0.04)]
    table = pack_obstacles(robot, obstacles)
    k = table.shape[0]
    packed = api._packed(robot).links
    d, J, bias = np.zeros(k), np.zeros((k, 7)), np.zeros(k)
    scratch = np.zeros((7, obstacle_layout.SCRATCH_WIDTH))
    g0 = robot.fk(q)
    law = control.StabilizedGeodesicController(robot, paths.line(g0, direction=[0, 1, 0], speed=0.1).screw, gain=10.0)
    fns = {
        f"kernel, {k} rows (clearance_rows_one)": lambda: obstacle_kernels.clearance_rows_one(
            packed, table, q, qd, scratch, d, J, bias
        ),
        'clearance_rows(..., method="compiled")': lambda: clearance_rows(robot, q, qd, obstacles, method="compiled"),
        "clearance_rows(...) numpy reference": lambda: clearance_rows(robot, q, qd, obstacles),
        "stabilised geodesic law torque(t, q, qd), 7 joints": lambda: law.torque(0.0, q, qd),
    }
    for fn in fns.values():
        fn()  # compile or load
    number, repeat = (50, 3) if args.quick else (500, 7)
    us = interleaved_us(fns, number, repeat)
    base = us[next(iter(fns))]
    print("| call | us/call | / kernel |\n| --- | --- | --- |")
    for name, t in us.items():
        print(f"| {name} | {t:.1f} | {t / base:.1f} |")


if __name__ == "__main__":
    main()
