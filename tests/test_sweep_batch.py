"""Sweeps run chasles-plant runs of compiled laws many at a time: the same rows as run alone.

- a sweep of two compiled laws x three payloads gives the same table batched
  (:func:`chasles.simulate_batch`) and with ``batch=False`` (every metric
  equal: the batch's runs are ``simulate``'s; seen equal to the last bit);
- a mixed sweep (a baseline law, a reduced task, MuJoCo) runs those alone and
  the others batched, with the same rows;
- a batch that raises falls back to the runs alone; ``[sweep] batch = false``
  and ``--no-batch`` turn batching off; chunks are bounded in memory.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import chasles.sim.batch
from chasles.cli import main
from chasles.scenario import ScenarioError
from chasles.scenario import sweep as sweep_module
from chasles.scenario.sweep import COLUMNS, METRICS, batch_rows, parse_sweep, read_table, run_row, run_sweep

BASE = """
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
duration = 0.1
torque_limits = "robot"
"""

GRID = (
    BASE
    + """
[sweep]
controllers = [{law = "stabilized", gain = 10.0}, {law = "tracking", kp = 100.0, kv = 20.0}]
payload_mass = [0.0, 1.0, 3.0]
payload_com = [[0.0, 0.0, 0.05]]
"""
)

MIXED = (
    BASE
    + """
[sweep]
controllers = [
    {law = "stabilized"},
    {law = "computed_torque"},
    {law = "tracking", label = "tracking, position", task = "position"},
    {law = "geodesic"},
]
payload_mass = [0.0, 2.0]
"""
)

# Columns that measure this machine, not the run.
_TIMING = {"wall_time_s", "cost_per_step_us"}
# Every metric of a batched row has been seen equal to the last bit to the row of the run alone;
# the tolerance asserted is round-off on the scale of each metric, not a looser agreement.
_RTOL = 1e-13


def _same_rows(a, b):
    assert [r["run_id"] for r in a] == [r["run_id"] for r in b]
    for ra, rb in zip(a, b, strict=True):
        for key in COLUMNS:
            if key in _TIMING:
                continue
            if key in METRICS:
                x, y = ra[key], rb[key]
                assert (math.isnan(x) and math.isnan(y)) or x == pytest.approx(y, rel=_RTOL, abs=1e-300), (key, x, y)
            else:
                assert ra[key] == rb[key], (key, ra[key], rb[key])


def _batched(row) -> bool:
    """A batched row has no per-call controller cost (the compiled loop does not time single calls)."""
    return math.isnan(row["cost_per_step_us"])


@pytest.mark.slow
def test_a_batched_sweep_gives_the_rows_of_the_runs_alone(tmp_path):
    sweep = parse_sweep(GRID)
    batched = run_sweep(sweep, tmp_path / "batched.csv", workers=1)
    alone = run_sweep(sweep, tmp_path / "alone.csv", workers=1, batch=False)
    assert len(batched) == 6
    _same_rows(batched, alone)
    assert "ok" in {r["status"] for r in batched} and "off_path" in {r["status"] for r in batched}
    # Equal to the last bit, as seen (the tolerance above is only a margin for another machine).
    for ra, rb in zip(batched, alone, strict=True):
        for key in METRICS:
            if key not in _TIMING:
                assert np.array_equal(ra[key], rb[key], equal_nan=True), key
    assert all(_batched(r) for r in batched) and not any(_batched(r) for r in alone)
    assert all(r["wall_time_s"] > 0 for r in batched)
    # The table on disk is the same too, in grid order.
    _same_rows(read_table(tmp_path / "batched.csv"), read_table(tmp_path / "alone.csv"))


@pytest.mark.slow
def test_a_mixed_sweep_batches_the_compiled_laws_and_runs_the_others_alone(tmp_path):
    sweep = parse_sweep(MIXED)
    batched = run_sweep(sweep, tmp_path / "batched.csv", workers=1)
    alone = run_sweep(sweep, tmp_path / "alone.csv", workers=1, batch=False)
    _same_rows(batched, alone)
    by_law = {(r["controller"], r["payload_mass"]): _batched(r) for r in batched}
    assert by_law == {
        ("stabilized", 0.0): True,
        ("stabilized", 2.0): True,
        ("computed_torque", 0.0): False,  # a baseline law: not a twist law
        ("computed_torque", 2.0): False,
        ("tracking, position", 0.0): False,  # a reduced task: Python on every step
        ("tracking, position", 2.0): False,
        ("geodesic", 0.0): True,
        ("geodesic", 2.0): True,
    }


@pytest.mark.slow
def test_batch_rows_equal_run_row_and_a_failing_batch_falls_back(monkeypatch):
    jobs = parse_sweep(MIXED).plan()
    alone = [run_row(job) for job in jobs]
    _same_rows(batch_rows(jobs), alone)

    def refuse(*args, **kwargs):
        raise RuntimeError("no batch today")

    monkeypatch.setattr(chasles.sim.batch, "simulate_batch", refuse)
    rows = batch_rows(jobs)
    _same_rows(rows, alone)
    assert not any(_batched(r) for r in rows)  # every run alone


@pytest.mark.slow
def test_runs_that_leave_their_joint_limits_stop_in_the_batch_as_alone(tmp_path):
    # Joint 6 starts 0.04 rad below its upper limit (4.643 rad) and the helix turns it upwards.
    text = GRID.replace('start = "qn"', "start = [0.0, 0.785398, -3.141593, 0.0, 0.785398, 4.6]").replace(
        "duration = 0.1", "duration = 0.2"
    )
    batched = run_sweep(parse_sweep(text), tmp_path / "b.csv", workers=1)
    alone = run_sweep(parse_sweep(text), tmp_path / "a.csv", workers=1, batch=False)
    _same_rows(batched, alone)
    assert {r["status"] for r in batched} == {"joint_limit"} and all(_batched(r) for r in batched)
    assert all("joint 5 ('wrist_3')" in r["message"] and 0.0 < r["duration"] < 0.2 for r in batched)


@pytest.mark.slow
def test_the_sweep_file_and_run_sweep_turn_batching_off(tmp_path):
    sweep = parse_sweep(GRID.replace("[sweep]", "[sweep]\nbatch = false"))
    assert sweep.batch is False and parse_sweep(GRID).batch is True
    assert len(sweep) == 6 and [i for i, _ in sweep.plan()] == [i for i, _ in parse_sweep(GRID).plan()]
    rows = run_sweep(sweep, tmp_path / "off.csv", workers=1)
    assert not any(_batched(r) for r in rows)
    assert all(_batched(r) for r in run_sweep(sweep, tmp_path / "on.csv", workers=1, batch=True))
    with pytest.raises(ScenarioError, match=r"sweep\.batch"):
        parse_sweep(GRID.replace("[sweep]", "[sweep]\nbatch = 'no'"))
    with pytest.raises(ScenarioError, match="batch must be"):
        run_sweep(parse_sweep(GRID), tmp_path / "bad.csv", workers=1, batch="no")


@pytest.mark.slow
def test_no_batch_on_the_command_line(tmp_path):
    path = tmp_path / "grid.toml"
    path.write_text(GRID)
    args = ["sweep", str(path), "--quiet", "--workers", "1"]
    assert main([*args, "--out", str(tmp_path / "cli"), "--no-batch"]) == 1  # 1: some runs are off the path
    assert not any(_batched(r) for r in read_table(tmp_path / "cli" / "sweep.csv"))
    assert main([*args, "--out", str(tmp_path / "cli_batched")]) == 1
    _same_rows(read_table(tmp_path / "cli_batched" / "sweep.csv"), read_table(tmp_path / "cli" / "sweep.csv"))


@pytest.mark.slow
def test_a_custom_runner_runs_every_job_alone(tmp_path):
    seen = []

    def runner(job):
        seen.append(job[0])
        return run_row(job)

    rows = run_sweep(parse_sweep(GRID), tmp_path / "t.csv", workers=1, runner=runner)
    assert len(seen) == 6 and not any(_batched(r) for r in rows)


def test_chunks_are_bounded_in_memory_and_spread_over_the_workers(monkeypatch):
    jobs = parse_sweep(GRID).plan()
    units = sweep_module._plan_units(jobs, True, 1)
    assert [k for k, _ in units] == ["batch"] and len(units[0][1]) == 6  # one robot, duration, period
    assert [len(w) for k, w in sweep_module._plan_units(jobs, True, 2)] == [3, 3]  # a chunk a worker
    assert all(k == "one" for k, _ in sweep_module._plan_units(jobs, False, 1))
    # 101 samples of 6 joints: 101 * (19 * 8 + 1) bytes a run; room for two runs a chunk.
    monkeypatch.setattr(sweep_module, "BATCH_MEMORY", 2 * 101 * (19 * 8 + 1))
    units = sweep_module._plan_units(jobs, True, 1)
    assert [len(w) for _, w in units] == [2, 2, 2]
    assert [job[0] for _, w in units for job in w] == [i for i, _ in jobs]  # grid order kept
    monkeypatch.setattr(sweep_module, "BATCH_MEMORY", 1)
    assert all(k == "one" for k, _ in sweep_module._plan_units(jobs, True, 1))


@pytest.mark.slow
def test_batched_chunks_on_worker_processes_and_mujoco_alone(tmp_path):
    pytest.importorskip("mujoco")
    text = MIXED.replace("payload_mass = [0.0, 2.0]", "payload_mass = [0.0, 2.0]\nengine = ['chasles', 'mujoco']")
    sweep = parse_sweep(text)
    local = run_sweep(sweep, tmp_path / "local.csv", workers=2)
    alone = run_sweep(sweep, tmp_path / "alone.csv", workers=1, batch=False)
    _same_rows(local, alone)
    for r in local:
        compiled = r["law"] in ("stabilized", "geodesic") and r["engine"] == "chasles"
        assert _batched(r) == compiled, (r["controller"], r["engine"])
