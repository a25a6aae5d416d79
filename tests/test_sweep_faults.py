"""Fault injection on sweeps: kill -9 mid-sweep, two sweeps on one table, a truncated table, a lost scheduler.

Each test runs real processes (``chasles sweep`` as a subprocess) and checks
what a user would see afterwards: no worker process left, every row of the
grid exactly once after a resume, a second sweep refused with exit 2, the
finished rows kept when the Dask scheduler goes away.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from chasles.cli import main
from chasles.errors import InterruptedSweepError
from chasles.scenario.sweep import parse_sweep, read_table, run_sweep

# End to end with real processes: slow (run by CI; skip with -m "not slow").
pytestmark = pytest.mark.slow

GRID = """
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
duration = DURATION
[sweep]
controllers = [{law = "stabilized"}, {law = "tracking"}]
payload_mass = [0.0, 0.5, 1.0, 1.5]
control_rate = [500.0, 1000.0]
"""


def _sweep_file(tmp_path, duration=0.4) -> Path:
    p = tmp_path / "grid.toml"
    p.write_text(GRID.replace("DURATION", str(duration)))
    return p


def _start(args) -> subprocess.Popen:
    exe = Path(sys.executable).with_name("chasles")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "chasles"]
    return subprocess.Popen(cmd + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _children(pid: int) -> set[int]:
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _rows_in(path: Path) -> int:
    return max(0, len(path.read_text().splitlines()) - 1) if path.exists() else 0


def _wait_for(condition, timeout: float, what: str):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return
        time.sleep(0.05)
    pytest.fail(f"timed out waiting for {what}")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_leaves_no_worker_and_a_resume_gives_every_row_once(tmp_path):
    sweep_file = _sweep_file(tmp_path)
    out = tmp_path / "out"
    table = out / "sweep.csv"
    # --no-batch: the parent is killed between rows, and a batched sweep writes a chunk's rows together
    # (this 16-run grid is a single chunk); the batched path's rows are those of this one (test_sweep_batch).
    args = ["sweep", str(sweep_file), "--out", str(out), "--workers", "2", "--quiet", "--no-precheck", "--no-batch"]
    proc = _start(args)
    try:
        _wait_for(lambda: _rows_in(table) >= 1, 240, "the first row")
        workers = _children(proc.pid)
        assert workers, "the sweep runs no worker process"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    _wait_for(lambda: not any(_alive(w) for w in workers), 15, f"worker processes {sorted(workers)} to end")
    kept = _rows_in(table)
    sweep = parse_sweep(sweep_file.read_text(), base_dir=tmp_path)
    assert 1 <= kept < len(sweep)
    ran = []

    def counting(job):
        from chasles.scenario.sweep import run_row

        ran.append(job[0])
        return run_row(job)

    rows = run_sweep(sweep, table, workers=1, runner=counting)
    ids = [i for i, _ in sweep.plan()]
    assert [r["run_id"] for r in rows] == ids
    assert sorted(r["run_id"] for r in read_table(table)) == sorted(ids)  # every row exactly once
    assert len(ran) == len(set(ran)) and len(ran) <= len(ids) - kept + 1  # only the missing rows ran again


def test_a_second_sweep_on_the_same_table_is_refused(tmp_path, capsys):
    sweep_file = _sweep_file(tmp_path, duration=0.6)
    out = tmp_path / "out"
    # --no-batch: rows are written one by one, so the table exists while the first sweep still holds the lock
    first = ["sweep", str(sweep_file), "--out", str(out), "--workers", "1", "--quiet", "--no-precheck", "--no-batch"]
    proc = _start(first)
    try:
        _wait_for(lambda: (out / "sweep.csv.lock").exists() and (out / "sweep.csv").exists(), 120, "the first sweep")
        before = (out / "sweep.csv").read_text()
        code = main(["sweep", str(sweep_file), "--out", str(out), "--workers", "1", "--quiet", "--no-precheck"])
        err = capsys.readouterr().err
        assert code == 2, err
        assert "another sweep" in err and f"pid {proc.pid}" in err, err
        assert (out / "sweep.csv").read_text().startswith(before)  # the refused sweep wrote nothing
        assert proc.wait(timeout=600) in (0, 1)  # 1: some verdicts are not ok (unknown payloads)
        err = proc.stderr.read()
        assert "error" not in err and "interrupted" not in err, err
    finally:
        if proc.poll() is None:
            proc.kill()
    sweep = parse_sweep(sweep_file.read_text(), base_dir=tmp_path)
    assert sorted(r["run_id"] for r in read_table(out / "sweep.csv")) == sorted(i for i, _ in sweep.plan())
    assert not list(out.glob(".sweep.csv.*.tmp"))  # no temporary file left behind


def test_a_truncated_table_keeps_its_complete_rows_and_resumes(tmp_path):
    sweep = parse_sweep(GRID.replace("DURATION", "0.1"))
    table = tmp_path / "t.csv"
    first = run_sweep(sweep, table, workers=1)
    text = table.read_text()
    lines = text.splitlines(keepends=True)
    for cut in (len(text) - 7, len(text) - len(lines[-1]) // 2, len("".join(lines[:3])) + 5):
        table.write_text(text[:cut])
        complete = text[:cut].count("\n") - 1
        ran = []

        def counting(job, ran=ran):
            from chasles.scenario.sweep import run_row

            ran.append(job[0])
            return run_row(job)

        again = run_sweep(sweep, table, workers=1, runner=counting)
        assert len(ran) == len(sweep) - complete
        assert [r["run_id"] for r in again] == [r["run_id"] for r in first]
        assert [r["position_rms_mm"] for r in again] == [r["position_rms_mm"] for r in first]
        assert len(read_table(table)) == len(sweep)


def test_a_lost_dask_scheduler_stops_with_the_rows_kept(tmp_path):
    distributed = pytest.importorskip("distributed")
    sweep = parse_sweep(GRID.replace("DURATION", "0.2"))
    table = tmp_path / "t.csv"
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None)
    seen = []

    def kill_scheduler(done, total, row):
        seen.append(row["run_id"])
        if len(seen) == 2:
            cluster.close(timeout=10)

    try:
        with pytest.raises(InterruptedSweepError, match=r"lost the Dask scheduler.*finished rows are in .*resume"):
            # One run per unit: 16 units, at most 8 submitted at once, so runs are left when the
            # scheduler goes (a batched grid is two units, which may both be done by the second row).
            run_sweep(sweep, table, scheduler=cluster.scheduler_address, progress=kill_scheduler, batch=False)
    finally:
        cluster.close()
    kept = [r["run_id"] for r in read_table(table)]
    assert seen[:2] == kept[:2] and len(kept) >= 2
    rows = run_sweep(sweep, table, workers=1)  # resume in this process
    assert sorted(r["run_id"] for r in rows) == sorted(i for i, _ in sweep.plan())


def test_an_error_of_a_reconnecting_dask_client_is_a_lost_scheduler():
    # dask.distributed can raise its own errors (a ValueError from unpacking a cancelled result was
    # seen) while its client reconnects after the scheduler has gone: the sweep must report that
    # as a lost scheduler, not as runs that failed on their worker.
    from types import SimpleNamespace

    from chasles.scenario.sweep import _scheduler_lost

    error = ValueError("too many values to unpack (expected 3)")
    assert _scheduler_lost(error, SimpleNamespace(status="connecting"))
    assert _scheduler_lost(error, SimpleNamespace(status="closed"))
    assert not _scheduler_lost(error, SimpleNamespace(status="running"))  # a worker lost, the cluster up
    assert _scheduler_lost(OSError("connection refused"), SimpleNamespace(status="running"))
