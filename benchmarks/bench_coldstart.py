"""Cold start of ``chasles demo``: its wall time with an empty numba cache against a warm one.

Run::

    python benchmarks/bench_coldstart.py              # 2 cold + 2 warm runs (about 2-3 minutes on 2 cores)
    python benchmarks/bench_coldstart.py --repeat 3   # more pairs
    python benchmarks/bench_coldstart.py -- run my.toml   # another chasles command line

Each pair: a new empty ``NUMBA_CACHE_DIR``, one ``chasles demo --json`` in a
fresh process (cold: numba compiles every kernel the run uses and fills the
cache), then the same command again (warm: it loads them). The script prints
the wall and CPU (user + sys) seconds of each, side by side, and their
difference, which is the cold-start cost a new environment pays. The machine
may be shared: the CPU time says how much of a wall figure was waiting for a
core, and the load average is printed before and after.

Per module: the child process wraps numba's ``Dispatcher.compile`` (which
compiles a signature or loads it from the disk cache) and sums, per module of
``chasles._compiled``, the CPU time of the calling thread spent in it
(robust to other jobs on the machine) excluding nested compiles of other
dispatchers (a kernel's callees are compiled inside its own compile), and
the number of signatures. Cold, that is the compile time of each module;
warm, its cache load. Time not in any dispatcher (imports, the simulation,
the pictures) is the rest. A module compiled by a background process
(:mod:`chasles._compiled.warmup`) shows as a cache load in the run; the
process's CPU time is in the run's CPU figure.

No time is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


# ------------------------------------------------------------------ child
def _child(record: str, argv: list[str]) -> int:
    """Run ``chasles argv`` in this process with numba's compiles timed per module, into ``record``."""
    from collections import defaultdict

    from numba.core import dispatcher

    seconds: dict[str, float] = defaultdict(float)
    count: dict[str, int] = defaultdict(int)
    functions: dict[str, float] = defaultdict(float)
    signatures: dict[str, int] = defaultdict(int)
    entries: list[str] = []  # compiles not nested in another (called from Python, or eager at import)
    stack: list[float] = []  # time spent in nested compiles, one entry per open compile
    original = dispatcher.Dispatcher.compile

    def timed(self, sig):
        module = getattr(self.py_func, "__module__", "?") or "?"
        known = tuple(sig.args) if hasattr(sig, "args") else tuple(sig) if isinstance(sig, (tuple, list)) else None
        fresh = known is None or known not in self.overloads
        stack.append(0.0)
        start = time.thread_time()  # CPU seconds of this thread: numba compiles in the calling thread
        try:
            return original(self, sig)
        finally:
            total = time.thread_time() - start
            nested = stack.pop()
            if stack:
                stack[-1] += total
            if fresh:
                seconds[module] += total - nested
                count[module] += 1
                name = f"{_short(module)}.{self.py_func.__name__}"
                functions[name] += total - nested
                signatures[name] += 1
                if not stack:
                    entries.append(f"{name} {total:.2f}")

    dispatcher.Dispatcher.compile = timed
    from chasles.cli import main

    start = time.perf_counter()
    try:
        code = main(argv)
    finally:
        Path(record).write_text(
            json.dumps(
                {
                    "seconds": dict(seconds),
                    "count": dict(count),
                    "functions": dict(functions),
                    "signatures": dict(signatures),
                    "entries": entries,
                    "wall": time.perf_counter() - start,
                }
            )
        )
    return code


# ------------------------------------------------------------------ parent
def _run(argv: list[str], cache: str, out: str) -> dict:
    """One ``chasles`` process with ``NUMBA_CACHE_DIR=cache``: wall, CPU and the per-module record."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    record = os.path.join(out, "record.json")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, __file__, "--child", record, "--", *argv],
        env=env,
        cwd=out,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.stderr.write(done.stderr)
        raise SystemExit(f"chasles {' '.join(argv)} exited {done.returncode}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    rec = json.loads(Path(record).read_text())
    announced = [line for line in done.stderr.splitlines() if line.startswith("chasles: compiling")]
    return {"wall": wall, "cpu": cpu, "record": rec, "announced": announced, "stdout": done.stdout}


def _short(module: str) -> str:
    return module.removeprefix("chasles._compiled.")


def _load() -> str:
    return "load average {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2, help="cold/warm pairs (default 2)")
    parser.add_argument("--functions", type=int, default=0, help="also list the N slowest compiles (first pair)")
    parser.add_argument(
        "--save", help="write every run's record (wall, cpu, per module and function) to this JSON file"
    )
    parser.add_argument("--child", help=argparse.SUPPRESS)
    parser.add_argument("argv", nargs="*", help="the chasles command line (default: demo --json)")
    args = parser.parse_args()
    argv = args.argv or ["demo", "--json", "--out", "out"]
    if args.child:
        return _child(args.child, argv)

    print(f"chasles {' '.join(argv)}: {args.repeat} cold/warm pairs on {os.cpu_count()} cores; {_load()}")
    pairs = []
    for i in range(args.repeat):
        with tempfile.TemporaryDirectory(prefix="chasles-cold-") as tmp:
            cache = os.path.join(tmp, "numba-cache")
            cold = _run(argv, cache, tmp)
            warm = _run(argv, cache, tmp)
        if cold["stdout"] != warm["stdout"]:
            print("  note: the cold and warm runs printed different output")
        pairs.append((cold, warm))
        print(
            f"  pair {i + 1}: cold {cold['wall']:6.1f} s wall {cold['cpu']:6.1f} s cpu | "
            f"warm {warm['wall']:5.1f} s wall {warm['cpu']:5.1f} s cpu | "
            f"cold - warm {cold['wall'] - warm['wall']:5.1f} s wall {cold['cpu'] - warm['cpu']:5.1f} s cpu"
        )
        for line in cold["announced"]:
            print(f"    {line[:110]}")

    def med(which, key):
        return statistics.median(p[which][key] for p in pairs)

    modules = sorted({m for p in pairs for w in p for m in w["record"]["seconds"]})
    print("\nper module (median over pairs; CPU seconds inside numba's Dispatcher.compile, nested compiles excluded):")
    print(f"  {'module':<28} {'cold s':>7} {'sigs':>5} {'warm s':>7} {'sigs':>5}")
    for m in sorted(modules, key=lambda m: -statistics.median(p[0]["record"]["seconds"].get(m, 0.0) for p in pairs)):
        c = statistics.median(p[0]["record"]["seconds"].get(m, 0.0) for p in pairs)
        w = statistics.median(p[1]["record"]["seconds"].get(m, 0.0) for p in pairs)
        nc = max(p[0]["record"]["count"].get(m, 0) for p in pairs)
        nw = max(p[1]["record"]["count"].get(m, 0) for p in pairs)
        print(f"  {_short(m):<28} {c:7.2f} {nc:5d} {w:7.2f} {nw:5d}")
    cold_in = statistics.median(sum(p[0]["record"]["seconds"].values()) for p in pairs)
    warm_in = statistics.median(sum(p[1]["record"]["seconds"].values()) for p in pairs)
    print(f"  {'(all)':<28} {cold_in:7.2f} {'':>5} {warm_in:7.2f}")
    if args.functions:
        print(f"\nthe {args.functions} slowest functions to compile (first cold run, CPU s, nested compiles excluded):")
        slowest = sorted(pairs[0][0]["record"]["functions"].items(), key=lambda kv: -kv[1])[: args.functions]
        for name, s in slowest:
            print(f"  {name:<50} {s:6.2f} s {pairs[0][0]['record']['signatures'][name]:4d} sig")
    print(
        f"\nmedian: cold {med(0, 'wall'):.1f} s wall ({med(0, 'cpu'):.1f} s cpu), "
        f"warm {med(1, 'wall'):.1f} s wall ({med(1, 'cpu'):.1f} s cpu); "
        f"cold - warm = {med(0, 'wall') - med(1, 'wall'):.1f} s wall, {med(0, 'cpu') - med(1, 'cpu'):.1f} s cpu"
    )
    print(_load())
    if args.save:
        Path(args.save).write_text(json.dumps([[dict(w, stdout=None) for w in p] for p in pairs], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
