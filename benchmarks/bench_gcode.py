"""Throughput of G-code programs: parsing a 10,000-line program, and evaluating its path inside a 1 kHz loop.

``python benchmarks/bench_gcode.py`` prints three tables:

1. parsing: the wall and CPU time of ``gcode.parse`` on a generated 10,000-line program (rapids, feeds,
   two-turn helices, R arcs; every move a segment) and on ``examples/thread_mill.nc`` repeated to about as
   many lines, median of 5 runs after one warm-up, against the 0.3 s budget (on a loaded machine the wall
   time grows with the load; the CPU time much less);
2. memory: tracemalloc's peak during ``gcode.parse`` of a 20,000-line program and what the path keeps,
   bytes per line;
3. per control tick, side by side: the cost of evaluating the program's path (``path.state(t)`` at a new
   time each call, on a segment and inside a blend) against a control step (``controller.torque``) of the
   law that follows it, and the same law on a single helix; ratio = program / single path. The
   ``ScrewTrackingController`` rows evaluate the program inside the compiled step (target: at most 1.5x the
   helix, for a 10-line and a 10,000-line program), at times that advance as in a 1 kHz loop and at random
   times (the segment looked up by bisection), in 200 blocks of 50 calls alternating with blocks of the
   helix's, the ratio the median of adjacent blocks' ratios (robust to the load of a shared machine).
"""

from __future__ import annotations

import gc
import os
import statistics
import time
import tracemalloc
from pathlib import Path

import numpy as np

from chasles import gcode, models, paths
from chasles.control import ScrewTrackingController, SequenceController, StabilizedGeodesicController


def program(n_lines: int, seed: int = 0) -> str:
    """A pocket-like program of ``n_lines`` lines: five moves repeated at random places."""
    rng = np.random.default_rng(seed)
    lines = ["%", "G21 G90 G17 G94 (generated benchmark program)", "F1200", "G0 X0 Y0 Z2"]
    x, y, z, i = 0.0, 0.0, 2.0, 0
    while len(lines) < n_lines - 2:
        i += 1
        k = i % 5
        if k == 0:
            x, y = rng.uniform(-40, 40, 2)
            lines.append(f"N{i} G0 X{x:.3f} Y{y:.3f} Z2")
        elif k == 1:
            z = -1.0
            lines.append(f"N{i} G1 Z{z:.3f}")
        elif k == 2:
            x += 3
            lines.append(f"N{i} G1 X{x:.3f} Y{y:.3f}")
        elif k == 3:
            z -= 1.5
            lines.append(f"N{i} G3 X{x:.3f} Y{y:.3f} I-3 J0 Z{z:.3f} P2 (helix)")
        else:
            x, y = x - 3, y + 3
            lines.append(f"N{i} G2 X{x:.3f} Y{y:.3f} R3")
    return "\n".join([*lines, "M30", "%"])


def _median_time(fn, repeat=5):
    fn()  # warm-up (first use loads the compiled kernels)
    walls, cpus = [], []
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return statistics.median(walls), statistics.median(cpus)


def _per_call(fn, times, repeat=7):
    """Median over ``repeat`` runs of the mean time of ``fn(t)`` over ``times``, in microseconds."""
    fn(times[0])
    runs = []
    for _ in range(repeat):
        start = time.perf_counter()
        for t in times:
            fn(t)
        runs.append((time.perf_counter() - start) / len(times))
    return 1e6 * statistics.median(runs)


def thread_mill(n_lines: int) -> str:
    """``examples/thread_mill.nc`` (threads, a helical pocket, a contour) repeated to about ``n_lines`` lines."""
    body = Path(__file__).resolve().parent.parent.joinpath("examples", "thread_mill.nc").read_text()
    lines = [x for x in body.splitlines() if x.strip() and not x.startswith("%") and "M30" not in x]
    return "\n".join(lines * max(1, n_lines // len(lines)) + ["M30"])


def memory_per_line(text: str) -> tuple[float, float]:
    """``(peak, kept)`` bytes per line that tracemalloc measures while ``gcode.parse(text)`` runs and after."""
    gc.collect()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    path = gcode.parse(text)
    gc.collect()
    kept, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    n = text.count("\n") + 1
    del path
    return (peak - base) / n, (kept - base) / n


def _pair(fn_a, times_a, fn_b, times_b, blocks=200, size=50):
    """``(a, b, ratio)``: ``fn_a`` and ``fn_b`` timed in ``blocks`` alternating blocks of ``size`` calls
    (``times_a``, ``times_b`` cycled), microseconds per call (the median block of each) and the median of
    the ratios of adjacent blocks: two blocks a fraction of a millisecond apart see the same load, so the
    ratio holds on a loaded machine where the absolute times do not."""
    fn_a(times_a[0])
    fn_b(times_b[0])
    clock = time.perf_counter
    per_a, per_b, ratios = [], [], []
    for k in range(blocks):
        ta = [times_a[(k * size + i) % len(times_a)] for i in range(size)]
        tb = [times_b[(k * size + i) % len(times_b)] for i in range(size)]
        start = clock()
        for t in ta:
            fn_a(t)
        middle = clock()
        for t in tb:
            fn_b(t)
        end = clock()
        per_a.append((middle - start) / size)
        per_b.append((end - middle) / size)
        ratios.append((middle - start) / (end - middle))
    return 1e6 * statistics.median(per_a), 1e6 * statistics.median(per_b), statistics.median(ratios)


def main():
    text = program(10_000)
    n_lines = len(text.splitlines())
    parsed = gcode.parse(text)
    wall, cpu = _median_time(lambda: gcode.parse(text))
    mill = thread_mill(10_000)
    mill_lines = mill.count("\n") + 1
    mill_wall, mill_cpu = _median_time(lambda: gcode.parse(mill, mode="stop_and_go"))
    print("command: python benchmarks/bench_gcode.py")
    print(f"load average at start: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (wall times grow with it)")
    print(f"program: {n_lines} lines, {len(parsed.segments)} segments, {parsed.duration:.0f} s of motion\n")
    print("| operation | wall (s) | CPU (s) | per line (us) | budget (s) | CPU / budget |")
    print("|---|---:|---:|---:|---:|---:|")
    print(
        f"| gcode.parse, {n_lines} lines | {wall:.3f} | {cpu:.3f} | {1e6 * cpu / n_lines:.1f} | 0.3 | {cpu / 0.3:.2f} |"
    )
    print(
        f"| gcode.parse, thread_mill.nc repeated, {mill_lines} lines, stop and go | {mill_wall:.3f} "
        f"| {mill_cpu:.3f} | {1e6 * mill_cpu / mill_lines:.1f} | 0.3 | {mill_cpu / 0.3:.2f} |"
    )
    print("\nmemory of gcode.parse (tracemalloc), bytes per line:\n")
    print("| program | peak while parsing | kept by the path |")
    print("|---|---:|---:|")
    for name, t in (("generated, 20,000 lines", program(20_000)), ("thread_mill.nc repeated", thread_mill(20_000))):
        peak, kept = memory_per_line(t)
        print(f"| {name} | {peak:.0f} | {kept:.0f} |")

    robot = models.ur5()
    q = np.array([0.0, -1.2, 1.5, -1.9, -1.5708, 0.7])
    qd = np.full(6, 0.05)
    g0 = robot.fk(q)
    frame = gcode.work_frame(g0)
    fixed = gcode.parse(text, frame=frame, start_pose=g0, max_acceleration=2.0)
    screw = gcode.parse(text, frame=frame, start_pose=g0, orientation="screw", mode="stop_and_go")
    helix = paths.helix(g0, point=g0[:3, 3] + [0.003, 0, 0], axis=[0, 0, 1], pitch=0.0015 / (2 * np.pi), rate=1.0)
    rng = np.random.default_rng(1)
    n = 2000

    def on_segments(path):
        t = rng.uniform(0.0, path.duration, 4 * n)
        return np.array([x for x in t if path.blend_at(x) is None][:n])

    def in_blends(path):
        picks = rng.integers(0, len(path.blends), n)
        return np.array([path.blends[k][1] + rng.uniform(-0.9, 0.9) * path.blends[k][2] for k in picks])

    rows = []
    t_fixed, t_blend, t_screw = on_segments(fixed), in_blends(fixed), on_segments(screw)
    t_helix = rng.uniform(0.0, 100.0, n)
    eval_fixed = _per_call(fixed.state, t_fixed)
    eval_blend = _per_call(fixed.state, t_blend)
    eval_screw = _per_call(screw.state, t_screw)
    eval_helix = _per_call(lambda t: (helix.pose(t), helix.twist(t), helix.twist_rate(t)), t_helix)
    rows.append(("path.state(t): arc translation / line (fixed)", eval_fixed, "helix pose, twist, rate", eval_helix))
    rows.append(("path.state(t): inside a blend", eval_blend, "helix pose, twist, rate", eval_helix))
    rows.append(("path.state(t): screw segment (screw)", eval_screw, "helix pose, twist, rate", eval_helix))

    for lines in (10, 10_000):
        prog = (
            fixed if lines == 10_000 else gcode.parse(program(lines), frame=frame, start_pose=g0, max_acceleration=2.0)
        )
        law = ScrewTrackingController(robot, prog, kp=400.0, kv=40.0)
        ticks = np.arange(0.0, prog.duration, 1e-3)[:n]
        ref = ScrewTrackingController(robot, helix, kp=400.0, kv=40.0)
        helix_ticks = np.arange(n) * 1e-3
        name = f"ScrewTrackingController.torque, {lines}-line program"
        for what, times in (("1 kHz ticks", ticks), ("random times", rng.uniform(0.0, prog.duration, n))):
            a, b, ratio = _pair(
                lambda t, c=law: c.torque(t, q, qd), times, lambda t, c=ref: c.torque(t, q, qd), helix_ticks
            )
            helix_name = "the same law on one helix, 1 kHz ticks (alternating blocks)"
            rows.append((f"{name}, {what}", a, helix_name, b, ratio))
    seq_track = SequenceController(robot, fixed, segment_law="tracking", kp=400.0, kv=40.0)
    one_track = ScrewTrackingController(robot, helix, kp=400.0, kv=40.0)
    seq_stab = SequenceController(robot, screw, segment_law="stabilized", gain=10.0)
    one_stab = StabilizedGeodesicController(robot, helix.screw, gain=10.0)
    track = _per_call(lambda t: seq_track.torque(t, q, qd), t_fixed)
    track_blend = _per_call(lambda t: seq_track.torque(t, q, qd), t_blend)
    track_one = _per_call(lambda t: one_track.torque(t, q, qd), t_helix)
    stab = _per_call(lambda t: seq_stab.torque(t, q, qd), t_screw)
    stab_one = _per_call(lambda t: one_stab.torque(t, q, qd), t_helix)
    rows.append(("SequenceController(tracking).torque", track, "ScrewTrackingController.torque, helix", track_one))
    rows.append(("  the same inside blends", track_blend, "ScrewTrackingController.torque, helix", track_one))
    rows.append(("SequenceController(stabilised).torque", stab, "StabilizedGeodesicController.torque", stab_one))
    print(f"\nper control tick, UR5 (models.ur5()), the {n_lines}-line program; 1 kHz leaves 1000 us per tick:\n")
    print("| program | us | single path | us | ratio | share of a 1 ms tick |")
    print("|---|---:|---|---:|---:|---:|")
    for name, a, ref, b, *paired in rows:
        ratio = paired[0] if paired else a / b
        print(f"| {name} | {a:.1f} | {ref} | {b:.1f} | {ratio:.2f} | {a / 1000:.1%} |")


if __name__ == "__main__":
    main()
