"""Per-call cost of the contact laws on a reduced task, side by side with the full task.

    python benchmarks/bench_contact_tasks.py

``torque(t, q, qd)`` of the impedance law (own and shaped inertia) and of the hybrid law on the
PUMA 560 with ``task="position"`` (the wrench step and the controlled quantities' feedforward in
Python) against the same law on the full task (its compiled wrench step), best of 5 loops of 2000
calls, and their ratio.
"""

import timeit

import numpy as np

import chasles
from chasles import models, paths
from chasles.control import HybridScrewController, ScrewImpedanceController


def per_call_us(law, calls=2000, repeat=5):
    """Best per-call time of ``law.torque`` over ``repeat`` loops of ``calls`` calls, microseconds."""
    q, qd, w = np.array([0.1, -0.4, 0.3, 0.2, 0.5, -0.1]), np.full(6, 0.1), np.ones(6)
    law.observe_wrench(w)
    law.torque(0.1, q, qd)  # compile and pack
    times = [0.1 + i * 1e-3 for i in range(calls)]

    def loop():
        for t in times:
            law.observe_wrench(w)
            law.torque(t, q, qd)

    return min(timeit.repeat(loop, number=1, repeat=repeat)) / calls * 1e6


def main():
    robot = models.puma560()
    g0 = robot.fk(np.array([0.1, -0.4, 0.3, 0.2, 0.5, -0.1]))
    path = paths.pose_to_pose(g0, g0 @ chasles.se3.exp([0.2, -0.1, 0.3, 0.05, 0.02, -0.04]), 2.0)
    laws = {
        "impedance": lambda **k: ScrewImpedanceController(robot, path, **k),
        "impedance, shaped": lambda **k: ScrewImpedanceController(robot, path, inertia=(0.05, 5.0), **k),
        "hybrid": lambda **k: HybridScrewController(robot, path, **k),
    }
    print(f"{'law':20s} {'full task, us':>14s} {'position, us':>13s} {'ratio':>6s}")
    for name, build in laws.items():
        full, reduced = per_call_us(build()), per_call_us(build(task="position"))
        print(f"{name:20s} {full:14.0f} {reduced:13.0f} {reduced / full:6.1f}")


if __name__ == "__main__":
    main()
