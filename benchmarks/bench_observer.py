"""The momentum observer's cost per update, compiled and in Python, and its C^T qd against Pinocchio.

Run: ``PYTHONPATH=src python benchmarks/bench_observer.py``. Prints microseconds per call: the median
and the best of 25 runs of 100 calls each (on a shared machine the best is the cost of the code, the
median adds the other processes' share), and the ratios. A Franka arm's loop has 1 ms per cycle for
everything. The first compiled call compiles the kernels (or loads them from numba's cache); it is made
before timing.
"""

from __future__ import annotations

import os
import tempfile
import timeit
from pathlib import Path

import numpy as np

import chasles
from chasles import models
from chasles._compiled.observer import coriolis_transpose_rate as compiled_coriolis_transpose_rate
from chasles.estimate import MomentumObserver, coriolis_transpose_rate


def _us(fn, number=100, repeat=25) -> tuple[float, float]:
    """``(median, best)`` microseconds per call of ``fn``."""
    fn()
    runs = np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6
    return float(np.median(runs)), float(runs.min())


def _pinocchio(robot):
    try:
        import pinocchio as pin
    except ImportError:  # the Pinocchio column is then left out
        return None, None, None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "arm.urdf"
        chasles.urdf.to_urdf(robot, path)
        model = pin.buildModelFromUrdf(str(path))
    return pin, model, model.createData()


def _columns(robot) -> dict[str, tuple[float, float]]:
    rng = np.random.default_rng(0)
    q, qd, tau = (rng.uniform(-1, 1, robot.n) for _ in range(3))
    out = {}
    for name, compiled in (("update (compiled)", True), ("update (Python)", False)):
        observer = MomentumObserver(robot, gain=100.0, period=1e-3, compiled=compiled)
        observer.update(0.0, q, qd, tau)
        clock = iter(range(1, 10**9))
        number = 100 if compiled else 5
        out[name] = _us(lambda o=observer, c=clock: o.update(next(c) * 1e-3, q, qd, tau), number=number)
    out["C^T qd (compiled)"] = _us(lambda: compiled_coriolis_transpose_rate(robot, q, qd))
    out["C^T qd (numpy)"] = _us(lambda: coriolis_transpose_rate(robot, q, qd), number=5)
    out["tensor"] = _us(lambda: chasles.dynamics.coriolis_matrix(robot, q, qd).T @ qd, number=5)
    pin, model, data = _pinocchio(robot)
    if pin is not None:
        out["pinocchio"] = _us(lambda: pin.computeCoriolisMatrix(model, data, q, qd).T @ qd)
    return out


def main() -> None:
    print(f"load average {os.getloadavg()[0]:.1f}; us per call, median / best of 25 runs")
    header = None
    for robot in (models.puma560(), models.fr3()):
        columns = _columns(robot)
        if header is None:
            header = list(columns) + ["compiled C^T qd / pinocchio"]
            print(f"{'arm':10s} " + " ".join(f"{h:>22s}" for h in header))
        cells = [f"{median:9.1f} / {best:9.1f}" for median, best in columns.values()]
        ratio = columns["C^T qd (compiled)"][1] / columns.get("pinocchio", (np.nan, np.nan))[1]
        cells.append(f"{ratio:22.2f}")
        print(f"{robot.name:10s} " + " ".join(f"{c:>22s}" for c in cells))


if __name__ == "__main__":
    main()
