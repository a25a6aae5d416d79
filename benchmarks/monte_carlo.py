"""Monte Carlo of screw tracking under payload and parameter errors, with chasles.simulate_batch.

    python benchmarks/monte_carlo.py                     # 10^4 runs of 3 s at 1 kHz (issue 16's target)
    python benchmarks/monte_carlo.py --quick             # 200 runs of 0.5 s, for CI
    python benchmarks/monte_carlo.py --plot error.png    # also the plot of peak error against payload

The study: a PUMA 560 tracks the helix of ``examples/helix.toml`` (0.1 m
radius about the x axis, pitch 0.02 m/rad, 1 rad/s) with
``ScrewTrackingController(kp=100, kv=20)`` whose model is the nominal PUMA.
Each run's *true* robot differs from the model by

- a payload of uniform mass in ``[0, 2]`` kg, its centre of mass uniform in a
  6 cm cube centred on the flange (tool frame), a point mass;
- link mass errors: each link's spatial inertia scaled by ``1 + e``, ``e``
  uniform in ``[-0.1, 0.1]`` (mass and rotational inertia together, centre of
  mass kept).

Every run starts on the path (``q0 = qn``, ``qd0`` the joint rates of the
path's twist), so the error is the model mismatch's alone. Seeded
(``--seed``): the same runs every time.

Printed: the wall time of the whole study (building the robots and the
batch) against the 2-minute target ("met"/"missed"), the statuses, the
percentiles of the peak position error by payload bin, the cost of one run
in the batch against a Python loop over :func:`chasles.simulate` on the same
runs (both measured here), and the batch's wall time on 1 and on 2 threads.
Nothing is asserted.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from chasles import control, models, paths, simulate
from chasles.plants import RigidBodyPlant
from chasles.sim.batch import PlantStack, simulate_batch

TARGET_S = 120.0


def study(n_runs: int, seed: int):
    """The nominal model, path, controller, start state, ``n_runs`` true robots and their draws."""
    model = models.puma560()
    q0 = model.configurations["qn"]
    g0 = model.fk(q0)
    path = paths.helix(g0, axis=[1.0, 0.0, 0.0], point=g0[:3, 3] + [0.0, 0.0, -0.1], pitch=0.02, rate=1.0)
    ctrl = control.ScrewTrackingController(model, path, kp=100.0, kv=20.0)
    qd0 = ctrl.joint_velocity(q0, path.twist(0.0))
    rng = np.random.default_rng(seed)
    mass = rng.uniform(0.0, 2.0, n_runs)
    com = rng.uniform(-0.03, 0.03, (n_runs, 3))
    scale = 1.0 + rng.uniform(-0.1, 0.1, (n_runs, model.n))
    # the true robots, packed directly (PlantStack.true_robot(i) builds run i's SerialRobot)
    robots = PlantStack(model, payload_mass=mass, payload_com=com, mass_scale=scale)
    return model, path, ctrl, q0, qd0, robots, mass, com, scale


def percentiles_by_bin(mass, err, edges):
    rows = []
    for a, b in itertools.pairwise(edges):
        sel = (mass >= a) & (mass < b) if b < edges[-1] else (mass >= a) & (mass <= b)
        e = err[sel]
        e = e[np.isfinite(e)]
        p = np.percentile(e, [5, 50, 95, 100]) if len(e) else [np.nan] * 4
        rows.append((a, b, len(e), *p))
    return rows


def plot(path, mass, err, scale, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    sc = ax.scatter(mass, err, c=100 * (scale.mean(axis=1) - 1.0), s=4, cmap="coolwarm", alpha=0.7)
    fig.colorbar(sc, ax=ax, label="mean link mass error, %")
    edges = np.linspace(0.0, 2.0, 11)
    mid = 0.5 * (edges[:-1] + edges[1:])
    for q, style in ((50, "-"), (95, "--")):
        curve = [np.nanpercentile(err[(mass >= a) & (mass < b)], q) for a, b in itertools.pairwise(edges)]
        ax.plot(mid, curve, "k" + style, label=f"{q}th percentile")
    ax.set_xlabel("payload mass, kg")
    ax.set_ylabel("peak position error, mm")
    ax.set_title(title)
    ax.legend(loc="upper left")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=None, help="number of runs (default 10000; --quick 200)")
    ap.add_argument("--duration", type=float, default=None, help="s (default 3; --quick 0.5)")
    ap.add_argument("--quick", action="store_true", help="200 runs of 0.5 s, for CI")
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--plot", metavar="PATH", help="write the plot of peak error against payload (PNG)")
    ap.add_argument("--compare", type=int, default=None, help="runs of the simulate loop comparison (default 20)")
    ap.add_argument("--scaling", type=int, default=None, help="runs of the 1- vs 2-thread comparison (default 1000)")
    args = ap.parse_args(argv)
    n_runs = args.runs or (200 if args.quick else 10_000)
    duration = args.duration or (0.5 if args.quick else 3.0)
    n_compare = args.compare or (5 if args.quick else 20)
    n_scaling = args.scaling or (100 if args.quick else 1000)

    # compile (or load the cached kernels) first: not part of the study's figure
    started = time.perf_counter()
    _, _, ctrl, q0, qd0, robots, _, _, _ = study(2, args.seed)
    simulate_batch(robots, ctrl, q0, qd0, 0.01)
    simulate(RigidBodyPlant(robots.true_robot(0)), ctrl, q0, qd0, 0.01)
    print(f"kernels compiled or loaded in {time.perf_counter() - started:.1f} s (not counted below)")

    started = time.perf_counter()
    model, _, ctrl, q0, qd0, robots, mass, com, scale = study(n_runs, args.seed)
    built = time.perf_counter() - started
    cpu = time.process_time()  # all threads of this process
    batch = simulate_batch(robots, ctrl, q0, qd0, duration)
    cpu = time.process_time() - cpu
    total = time.perf_counter() - started
    steps = round(duration / 1e-3)
    print(
        f"\n{n_runs} runs of {duration:g} s at 1 kHz (PUMA 560, screw tracking kp=100 kv=20 on a helix; "
        f"payload U(0, 2) kg, CoM within 3 cm of the flange, link masses +-10 %)"
    )
    print(
        f"  wall time {total:.1f} s (drawing and packing the robots {built:.2f} s, batch {batch.wall_time:.1f} s on {batch.threads} threads; "
        f"{1e6 * batch.wall_time / (n_runs * steps):.2f} us a control step over all runs)"
    )
    print(
        f"  the batch used {cpu:.1f} CPU s, {cpu / batch.wall_time:.2f} of the {batch.threads} threads' cores on "
        "average (other jobs on the machine take the rest)"
    )
    if n_runs >= 10_000 and duration >= 3.0:
        print(f"  target: 10^4 runs of 3 s in at most {TARGET_S:.0f} s: {'met' if total <= TARGET_S else 'missed'}")
    statuses, counts = np.unique(batch.status, return_counts=True)
    print("  engine statuses: " + ", ".join(f"{s} {c}" for s, c in zip(statuses, counts, strict=True)))
    verdicts, vcounts = np.unique(batch.verdicts(), return_counts=True)
    print("  verdicts (default tolerances): " + ", ".join(f"{s} {c}" for s, c in zip(verdicts, vcounts, strict=True)))

    err = batch.position_peak_mm
    print("\n  peak position error, mm, by payload mass:")
    print(f"  {'payload kg':>12} {'runs':>6} {'p5':>8} {'median':>8} {'p95':>8} {'max':>8}")
    for a, b, m, p5, p50, p95, pmax in percentiles_by_bin(mass, err, np.linspace(0.0, 2.0, 5)):
        print(f"  {a:5.1f} - {b:4.1f} {m:6d} {p5:8.3f} {p50:8.3f} {p95:8.3f} {pmax:8.3f}")
    slope, icpt = np.polyfit(mass[np.isfinite(err)], err[np.isfinite(err)], 1)
    print(f"  least-squares line: {icpt:.3f} mm + {slope:.3f} mm/kg x payload")
    ori = batch.orientation_peak_deg
    print(f"  peak orientation error: median {np.nanmedian(ori):.3f} deg, p95 {np.nanpercentile(ori, 95):.3f} deg")

    # per-run cost: the batch against a Python loop over simulate, on the same runs
    sub = list(range(n_compare))
    true = [robots.true_robot(i) for i in sub]
    t0 = time.perf_counter()
    loop = [simulate(RigidBodyPlant(true[i]), ctrl, q0, qd0, duration) for i in sub]
    loop_s = (time.perf_counter() - t0) / n_compare
    small = simulate_batch(true, ctrl, q0, qd0, duration, threads=1)
    batch_s = small.wall_time / n_compare
    worst = max(abs(loop[k].q[-1] - small.q_last[k]).max() for k in range(n_compare))
    print(
        f"\n  one run: simulate loop {1e3 * loop_s:.1f} ms, batch {1e3 * batch_s:.2f} ms on 1 thread, "
        f"{1e3 * batch.wall_time / n_runs:.2f} ms in the full batch on {batch.threads} threads: "
        f"{loop_s / batch_s:.0f}x per thread, {loop_s / (batch.wall_time / n_runs):.0f}x overall "
        f"(final states agree to {worst:.1e} rad)"
    )

    # thread scaling on a subset
    k = slice(0, n_scaling)
    part = PlantStack(model, payload_mass=mass[k], payload_com=com[k], mass_scale=scale[k])
    times = {}
    for th in (1, 2):
        times[th] = simulate_batch(part, ctrl, q0, qd0, duration, threads=th).wall_time
    print(
        f"  threads: {n_scaling} runs in {times[1]:.2f} s on 1 thread, {times[2]:.2f} s on 2 "
        f"(speed-up {times[1] / times[2]:.2f}x; other jobs on the machine share its cores)"
    )
    if args.plot:
        plot(args.plot, mass, err, scale, f"PUMA 560 helix, {n_runs} runs of {duration:g} s: peak position error")
        print(f"\n  plot: {args.plot}")


if __name__ == "__main__":
    main()
