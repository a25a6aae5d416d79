"""A sweep of short runs on chasles' own plant, batched (``chasles.simulate_batch``) and run alone.

Runs the same 200-run sweep (two compiled laws x 100 unknown payloads on the
PUMA 560, 0.5 s at 1 kHz) twice in this process, ``workers=1``: with the
sweep's batching and with ``batch=False``; checks that the tables agree and
prints the wall times and their ratio::

    python benchmarks/bench_sweep_batch.py [--runs 200] [--duration 0.5]
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from chasles.scenario.sweep import METRICS, parse_sweep, run_sweep

SWEEP = """
[robot]
model = "puma560"
start = "qn"

[path]
kind = "helix"
point = [0.0, 0.0, -0.1]
axis = [1.0, 0.0, 0.0]
pitch = 0.02
rate = 0.5

[simulation]
duration = {duration}
torque_limits = "robot"

[sweep]
controllers = [{{law = "stabilized", gain = 10.0}}, {{law = "tracking", kp = 100.0, kv = 20.0}}]
payload_mass = {payloads}
payload_com = [[0.0, 0.0, 0.05]]
"""


def main() -> None:
    """Time the sweep both ways and print the ratio."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200, help="runs (two laws x runs/2 payloads)")
    ap.add_argument("--duration", type=float, default=0.5, help="s, each run")
    args = ap.parse_args()
    k = max(1, args.runs // 2)
    payloads = [round(5.0 * i / k, 6) for i in range(k)]
    sweep = parse_sweep(SWEEP.format(duration=args.duration, payloads=payloads))
    warm = parse_sweep(SWEEP.format(duration=0.01, payloads=[0.0, 1.0]))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for batch in (True, False):  # load the compiled kernels first
            run_sweep(warm, tmp / f"warm{batch}.csv", workers=1, batch=batch)
        started = time.perf_counter()
        alone = run_sweep(sweep, tmp / "alone.csv", workers=1, batch=False)
        t_alone = time.perf_counter() - started
        started = time.perf_counter()
        batched = run_sweep(sweep, tmp / "batched.csv", workers=1)
        t_batched = time.perf_counter() - started
    worst = 0.0
    for a, b in zip(batched, alone, strict=True):
        assert a["status"] == b["status"] and a["message"] == b["message"]
        for key in METRICS:
            if key in ("cost_per_step_us",) or (math.isnan(a[key]) and math.isnan(b[key])):
                continue
            worst = max(worst, abs(a[key] - b[key]) / max(abs(b[key]), 1e-300))
    steps = round(args.duration * 1000)
    print(
        f"{len(alone)} runs of {steps} steps, one process: alone {t_alone:.2f} s, batched {t_batched:.2f} s: "
        f"{t_alone / t_batched:.1f}x; largest relative difference of a metric {worst:.1e}"
    )


if __name__ == "__main__":
    main()
