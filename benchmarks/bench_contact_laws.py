"""The contact laws' torque call beside compiled screw tracking, side by side (issue 24).

The impedance and hybrid laws run their wrench part (spring, damper, force loop, tank) as a compiled
kernel beside the compiled feedforward step; this prints microseconds per ``torque`` call and the ratio
to screw tracking on the same arm and path, medians of alternating runs (``bench_controllers.py
--contact-only`` also times their Python wrench step, the reference).

    python benchmarks/bench_contact_laws.py
"""

from __future__ import annotations

import time

import numpy as np

from chasles import models, paths
from chasles.control import HybridScrewController, ScrewImpedanceController, ScrewTrackingController

CALLS, RUNS = 2000, 5


def _per_call(law, q, qd) -> float:
    start = time.perf_counter()
    for i in range(CALLS):
        law.torque(0.1 + i * 1e-3, q, qd)
    return (time.perf_counter() - start) / CALLS * 1e6


def main() -> None:
    robot = models.puma560()
    q = np.array([0.1, -0.4, 0.3, 0.2, 0.5, -0.1])
    qd = np.full(6, 0.1)
    g0 = robot.fk(q)
    path = paths.circle(g0, axis=g0[:3, 2], centre=g0[:3, 3] + [0.03, 0.0, 0.0], rate=1.0)
    laws = {
        "ScrewTrackingController": ScrewTrackingController(robot, path, 100.0, 20.0),
        "ScrewImpedanceController": ScrewImpedanceController(robot, path),
        "ScrewImpedanceController (shaped, tank)": ScrewImpedanceController(
            robot, path, inertia=(0.05, 5.0), tank=True
        ),
        "HybridScrewController (tank)": HybridScrewController(robot, path, tank=True),
    }
    for law in laws.values():
        if hasattr(law, "observe_wrench"):
            law.observe_wrench(np.zeros(6))
        for i in range(50):  # compile or load the kernels, warm the caches
            law.torque(i * 1e-3, q, qd)
    times: dict[str, list[float]] = {name: [] for name in laws}
    for _ in range(RUNS):  # alternate, so that load drift does not bias a ratio
        for name, law in laws.items():
            times[name].append(_per_call(law, q, qd))
    base = float(np.median(times["ScrewTrackingController"]))
    print("| law (puma560) | torque() us | ratio to screw tracking |")
    print("|---|---|---|")
    for name, t in times.items():
        m = float(np.median(t))
        print(f"| {name} | {m:.1f} | {m / base:.1f} |")


if __name__ == "__main__":
    main()
