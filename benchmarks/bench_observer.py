"""The momentum observer's cost per update, and its C^T qd against the Coriolis tensor and Pinocchio.

Run: ``PYTHONPATH=src python benchmarks/bench_observer.py``. Prints medians of 7 runs (200 calls each), in
microseconds per call, and the ratios. A Franka arm's loop has 1 ms per cycle for everything.
"""

from __future__ import annotations

import tempfile
import timeit
from pathlib import Path

import numpy as np

import chasles
from chasles import models
from chasles.estimate import MomentumObserver, coriolis_transpose_rate


def _median_us(fn, number=200, repeat=7) -> float:
    fn()
    return float(np.median(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6)


def main() -> None:
    try:
        import pinocchio as pin
    except ImportError:  # the Pinocchio column is then left out
        pin = None
    print(f"{'arm':10s} {'update':>9s} {'C^T qd O(n)':>12s} {'tensor':>9s} {'pinocchio':>10s} {'O(n)/tensor':>12s}")
    for robot in (models.puma560(), models.fr3()):
        rng = np.random.default_rng(0)
        q, qd, tau = (rng.uniform(-1, 1, robot.n) for _ in range(3))
        observer = MomentumObserver(robot, gain=100.0, period=1e-3)
        observer.update(0.0, q, qd, tau)
        clock = iter(range(1, 10**9))
        update = _median_us(lambda o=observer, c=clock: o.update(next(c) * 1e-3, q, qd, tau))
        fast = _median_us(lambda: coriolis_transpose_rate(robot, q, qd))
        tensor = _median_us(lambda: chasles.dynamics.coriolis_matrix(robot, q, qd).T @ qd)
        pin_us = float("nan")
        if pin is not None:
            with tempfile.TemporaryDirectory() as tmp:
                path = Path(tmp) / "arm.urdf"
                chasles.urdf.to_urdf(robot, path)
                model = pin.buildModelFromUrdf(str(path))
            data = model.createData()
            pin_us = _median_us(lambda: pin.computeCoriolisMatrix(model, data, q, qd).T @ qd)
        print(f"{robot.name:10s} {update:9.1f} {fast:12.1f} {tensor:9.1f} {pin_us:10.1f} {fast / tensor:12.2f}")


if __name__ == "__main__":
    main()
