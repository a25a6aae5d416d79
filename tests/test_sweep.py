"""Sweeps: validation, one table whatever runs it, failed runs recorded, interrupted sweeps resumed.

- the same grid on local processes, in this process and on a Dask
  ``LocalCluster`` gives the same table (same run ids, statuses and metrics);
- a row equals the run :func:`chasles.scenario.run_scenario` makes of the
  same scenario (an independent path through the library);
- a run that raises is a row with status ``"error"``, a run that leaves its
  joint limits one with ``"joint_limit"``, and the others complete;
- an interrupted sweep keeps its rows and a rerun runs only the missing ones;
- a bad sweep file raises ``ScenarioError`` naming the key.
"""

from __future__ import annotations

import csv
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from chasles.cli import main
from chasles.errors import MissingExtraError
from chasles.output.plot import plot_sweep
from chasles.scenario import ScenarioError, parse_scenario, run_scenario
from chasles.scenario.sweep import COLUMNS, METRICS, load_sweep, parse_sweep, read_table, run_row, run_sweep


def main_sweep(path, out, workers=None, quiet=False):
    args = ["sweep", str(path), "--out", str(out)] + (["--quiet"] if quiet else [])
    return main(args + ([] if workers is None else ["--workers", str(workers)]))


def _ids(sweep):
    return [i for i, _ in sweep.plan()]


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
UR5_URDF = next(
    (
        p
        for root in map(Path, sys.path)
        for p in [root / "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"]
        if p.is_file()
    ),
    None,
)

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
duration = 0.2
"""

GRID = (
    BASE
    + """
[sweep]
controllers = [{law = "stabilized", gain = 10.0}, {law = "computed_torque"}]
payload_mass = [0.0, 2.0]
payload_com = [[0.0, 0.0, 0.05]]
control_rate = [500.0]
"""
)

# Columns that measure this machine, not the run.
_TIMING = {"wall_time_s", "cost_per_step_us"}


def _same_tables(a, b):
    assert [r["run_id"] for r in a] == [r["run_id"] for r in b]
    for ra, rb in zip(a, b, strict=True):
        for key in COLUMNS:
            if key in _TIMING:
                continue
            if key in METRICS:
                assert np.array_equal(ra[key], rb[key], equal_nan=True), (key, ra[key], rb[key])
            else:
                assert ra[key] == rb[key], (key, ra[key], rb[key])


def _csv_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ------------------------------------------------------------ the grid
def test_grid_expands_to_distinct_stable_run_ids():
    sweep = parse_sweep(GRID)
    specs = [s for _, s in sweep.plan()]
    assert len(specs) == len(sweep) == 4
    ids = _ids(sweep)
    assert len(set(ids)) == 4
    assert _ids(parse_sweep(GRID)) == ids  # same parameters, same ids
    # Grid order: controllers outermost, then payload.
    assert [(s.controller.law, s.plant.payload_mass) for s in specs] == [
        ("stabilized", 0.0),
        ("stabilized", 2.0),
        ("computed_torque", 0.0),
        ("computed_torque", 2.0),
    ]
    # A parameter that changes changes the id.
    other = _ids(parse_sweep(GRID.replace("payload_mass = [0.0, 2.0]", "payload_mass = [0.0, 2.5]")))
    assert other[0] == ids[0] and other[1] != ids[1]


@pytest.mark.slow
def test_run_id_of_a_urdf_robot_does_not_depend_on_where_the_file_is(tmp_path):
    if UR5_URDF is None:
        pytest.skip("example-robot-data is not installed")
    ids = []
    for sub in ("a", "b"):
        (tmp_path / sub).mkdir()
        shutil.copy(UR5_URDF, tmp_path / sub / "ur5.urdf")
        robot = 'urdf = "ur5.urdf"\ntip_link = "tool0"\nstart = [0.0, -1.9, 1.6, -1.3, -1.5708, 0.0]'
        text = BASE.replace('model = "puma560"\nstart = "qn"', robot)
        sweep = parse_sweep(text + "\n[sweep]\ncontrollers = [{law = 'stabilized'}]\n", base_dir=tmp_path / sub)
        ids.append(_ids(sweep))
        assert sweep.plan()[0][1].robot.label == "ur5"
    assert ids[0] == ids[1]
    # The file's content is part of the id.
    (tmp_path / "b" / "ur5.urdf").write_text(UR5_URDF.read_text().replace('name="tool0"', 'name="tool0" '))
    sweep = parse_sweep(text + "\n[sweep]\ncontrollers = [{law = 'stabilized'}]\n", base_dir=tmp_path / "b")
    assert _ids(sweep) != ids[0]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("rate", "engine", "steps"),
    [(1000.0, "chasles", "chasles RK4, 1 step of 1 ms"), (250.0, "mujoco", "MuJoCo RK4, 16 steps of 0.25 ms")],
)
def test_a_row_is_the_run_that_chasles_run_makes_to_the_last_digit(rate, engine, steps):
    """One spec, two commands, the same numbers: `chasles sweep` and `chasles run` share one builder."""
    if engine == "mujoco":
        pytest.importorskip("mujoco")
    text = GRID.replace("control_rate = [500.0]", f"control_rate = [{rate}]\nengine = ['{engine}']")
    job = parse_sweep(text).plan()[1]  # stabilized, 2 kg payload
    row = run_row(job)
    scenario = parse_scenario(
        BASE.replace("duration = 0.2", f"duration = 0.2\ncontrol_rate = {rate}")
        + f"""
[[controller]]
law = "stabilized"
gain = 10.0
[[plant]]
payload_mass = 2.0
payload_com = [0.0, 0.0, 0.05]
engine = "{engine}"
"""
    )
    (run,) = run_scenario(scenario)
    assert row["status"] == run.summary["status"] == "off_path"  # 2 kg unknown: centimetres off the helix
    assert row["plant"] == run.plant_description and row["plant"].startswith(steps)
    for key in METRICS:
        if key != "cost_per_step_us":
            assert row[key] == run.summary[key] or (np.isnan(row[key]) and np.isnan(run.summary[key])), key
    assert row["position_rms_mm"] > 1.0  # the unknown payload does show


@pytest.mark.slow
def test_local_processes_in_process_and_dask_give_the_same_table(tmp_path):
    distributed = pytest.importorskip("distributed")
    sweep = parse_sweep(GRID)
    local = run_sweep(sweep, tmp_path / "local.csv", workers=2)
    single = run_sweep(sweep, tmp_path / "single.csv", workers=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        on_dask = run_sweep(sweep, tmp_path / "dask.csv", scheduler=cluster.scheduler_address)
    assert [r["status"] for r in local] == ["ok", "off_path", "ok", "off_path"]
    _same_tables(local, single)
    _same_tables(local, on_dask)
    # The files hold the same rows, in grid order.
    _same_tables(read_table(tmp_path / "local.csv"), read_table(tmp_path / "dask.csv"))
    assert [r["run_id"] for r in read_table(tmp_path / "dask.csv")] == _ids(sweep)


def test_scheduler_without_dask_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(MissingExtraError, match=r"chasles\[sweep\]"):
        run_sweep(parse_sweep(GRID), tmp_path / "t.csv", scheduler="tcp://127.0.0.1:8786")


@pytest.mark.slow
@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_bad_workers(tmp_path, workers):
    with pytest.raises(ScenarioError, match="workers must be a positive integer"):
        run_sweep(parse_sweep(GRID), tmp_path / "t.csv", workers=workers)


# ------------------------------------------------------------ failures
_BOOM_LAW = "computed_torque"


def _runner_that_fails_once(job):
    spec = job[1]
    if spec.controller.law == _BOOM_LAW and spec.plant.payload_mass == 2.0:
        raise RuntimeError("injected failure: the plant caught fire")
    return run_row(job)


@pytest.mark.slow
def test_a_run_that_raises_is_a_row_and_the_rest_complete(tmp_path):
    rows = run_sweep(parse_sweep(GRID), tmp_path / "t.csv", workers=1, runner=_runner_that_fails_once)
    statuses = [(r["law"], r["payload_mass"], r["status"]) for r in rows]
    assert statuses == [
        ("stabilized", 0.0, "ok"),
        ("stabilized", 2.0, "off_path"),
        ("computed_torque", 0.0, "ok"),
        ("computed_torque", 2.0, "error"),
    ]
    bad = rows[3]
    assert bad["message"] == "RuntimeError: injected failure: the plant caught fire"
    assert all(math.isnan(bad[k]) for k in METRICS if k not in ("saturated_samples", "damped_steps"))
    assert all(np.isfinite(r["position_rms_mm"]) for r in rows[:3])


@pytest.mark.slow
def test_a_run_that_leaves_its_joint_limits_is_recorded(tmp_path):
    # Joint 6 starts 0.04 rad below its upper limit (4.643 rad) and the helix turns it upwards.
    near_limit = GRID.replace('start = "qn"', "start = [0.0, 0.785398, -3.141593, 0.0, 0.785398, 4.6]")
    (tmp_path / "near.toml").write_text(near_limit)
    assert (
        main(
            [
                "sweep",
                str(tmp_path / "near.toml"),
                "--out",
                str(tmp_path / "out"),
                "--workers",
                "1",
                "--quiet",
                "--no-precheck",
            ]
        )
        == 1
    )
    rows = read_table(tmp_path / "out" / "sweep.csv")
    assert len(rows) == 4
    assert {r["status"] for r in rows} == {"joint_limit"}
    for r in rows:
        assert "joint 5 ('wrist_3')" in r["message"]
        assert 0.0 < r["duration"] < 0.2


# ------------------------------------------------------------ resume
class _Interrupt:
    def __init__(self, after):
        self.after, self.seen = after, 0

    def __call__(self, done, total, row):
        self.seen += 1
        if self.seen == self.after:
            raise KeyboardInterrupt


@pytest.mark.slow
def test_an_interrupted_sweep_resumes_with_only_the_missing_runs(tmp_path):
    sweep = parse_sweep(GRID)
    out = tmp_path / "t.csv"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, out, workers=1, progress=_Interrupt(after=2))
    kept = [r["run_id"] for r in _csv_rows(out)]
    ids = _ids(sweep)
    assert kept == ids[:2]
    # A crash mid-write leaves a short last line: it is not a done row.
    with open(out, "a") as f:
        f.write(ids[2] + ",puma560,computed_torque")
    ran = []

    def counting(job):
        ran.append(job[0])
        return run_row(job)

    progress = []
    rows = run_sweep(sweep, out, workers=1, runner=counting, progress=lambda d, t, r: progress.append((d, t)))
    assert ran == ids[2:]
    assert progress == [(3, 4), (4, 4)]
    assert [r["run_id"] for r in rows] == ids
    _same_tables(rows, run_sweep(sweep, tmp_path / "fresh.csv", workers=2))
    # Run again: nothing left to do.
    ran.clear()
    again = run_sweep(sweep, out, workers=1, runner=counting)
    assert ran == []
    _same_tables(again, rows)
    # resume=False starts afresh.
    run_sweep(sweep, out, workers=1, runner=counting, resume=False)
    assert ran == ids


def test_a_table_of_other_columns_is_refused(tmp_path):
    out = tmp_path / "t.csv"
    out.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a sweep table"):
        run_sweep(parse_sweep(GRID), out, workers=1)


# ------------------------------------------------------------ bad files
@pytest.mark.slow
@pytest.mark.parametrize(
    ("sweep_table", "match"),
    [
        ("payload = [1.0]", r"unknown key sweep\.payload;"),
        ("payload_mass = 2.0", r"sweep\.payload_mass = 2\.0: expected a non-empty list"),
        ("payload_mass = []", r"sweep\.payload_mass = \[\]: expected a non-empty list"),
        ("payload_mass = [0.0, -1.0]", r"sweep\.payload_mass\[1\] = -1\.0: expected a number >= 0"),
        ("payload_mass = [1.0, 1.0]", r"sweep\.payload_mass lists 1\.0 more than once"),
        ("payload_com = [[0.0, 0.0]]", r"sweep\.payload_com\[0\] = \[0\.0, 0\.0\]: expected a list of 3"),
        ("parameters = ['model', 'nope']", r"sweep\.parameters\[1\] = 'nope': expected one of 'model', "),
        ("parameters = [3]", r"sweep\.parameters\[0\] = 3: expected one of 'model', "),
        ("control_rate = [1e9]", r"sweep\.control_rate\[0\] = 1000000000\.0: expected at most simulation\.max_steps"),
        ("friction_scale = [-1.0]", r"sweep\.friction_scale\[0\] = -1\.0: expected a number >= 0"),
        ("engine = ['bullet']", r"sweep\.engine\[0\] = 'bullet': expected one of 'chasles', 'mujoco'"),
        ("control_rate = [1000.0, 0.0]", r"sweep\.control_rate\[1\] = 0\.0: expected a positive number"),
        ("control_rate = [2.0]", r"sweep\.control_rate\[0\] = 2\.0: expected a rate whose period"),
        ("noise = [[-1.0, 0.0]]", r"sweep\.noise\[0\] = \[-1\.0, 0\.0\]: expected two standard deviations"),
        ("noise = [0.1]", r"sweep\.noise\[0\] = 0\.1: expected a list of 2"),
        (
            "torque_limits = ['robot', [1.0, 2.0]]",
            r"sweep\.torque_limits\[1\] = \[1\.0, 2\.0\]: expected 'robot', 'none' or a list of 6 positive",
        ),
        ("torque_limits = ['lots']", r"sweep\.torque_limits\[0\] = 'lots': expected 'robot', 'none'"),
        ("seed = [0, -1]", r"sweep\.seed\[1\] = -1: expected a non-negative integer"),
        ("controllers = [{law = 'nope'}]", r"sweep\.controllers\[0\]\.law = 'nope': expected one of"),
        ("controllers = [{law = 'stabilized', gain = -1.0}]", r"sweep\.controllers\[0\]\.gain = -1\.0: expected a"),
        ("controllers = [{law = 'stabilized', kp = 1.0}]", r"unknown key sweep\.controllers\[0\]\.kp"),
        ("controllers = [{law = 'stabilized'}, {law = 'stabilized'}]", r"sweep\.controllers\[\]\.label"),
    ],
)
def test_a_bad_sweep_table_names_the_key(sweep_table, match):
    text = BASE + "\n[sweep]\n" + ("" if "controllers" in sweep_table else "controllers = [{law = 'stabilized'}]\n")
    with pytest.raises(ScenarioError, match=match):
        parse_sweep(text + sweep_table + "\n", source="bad.toml")


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (BASE, r"the \[sweep\] table is missing"),
        (BASE + "\n[sweep]\npayload_mass = [0.0]\n", r"no \[\[controller\]\] given"),
        (BASE + "\n[sweep]\ncontrollers = []\n", r"sweep\.controllers = \[\]: expected a non-empty list"),
        ("sweep = 3\n" + BASE, r"sweep = 3: expected a table"),
        (
            BASE + "\n[[controller]]\nlaw = 'stabilized'\n[sweep]\ncontrollers = [{law = 'geodesic'}]\n",
            r"as \[\[controller\]\] or as sweep\.controllers, not both",
        ),
        (
            BASE + "\n[[plant]]\npayload_mass = 1.0\n[sweep]\ncontrollers = [{law = 'geodesic'}]\n",
            r"\[\[plant\]\] is not used in a sweep: sweep the plant with sweep\.payload_mass",
        ),
        (
            BASE.replace("puma560", "puma9000") + "\n[sweep]\ncontrollers = [{law = 'geodesic'}]\n",
            r"robot\.model = 'puma9000': expected one of",
        ),
        (BASE + "\n[sweep\n", r"not valid TOML"),
    ],
)
def test_a_bad_sweep_file_names_the_key(text, match):
    with pytest.raises(ScenarioError, match=match):
        parse_sweep(text, source="bad.toml")


def test_a_base_controller_list_is_a_one_axis_sweep():
    sweep = parse_sweep(BASE + "\n[[controller]]\nlaw = 'stabilized'\n[sweep]\npayload_mass = [0.0, 1.0]\n")
    assert [s.controller.law for _, s in sweep.plan()] == ["stabilized", "stabilized"]


@pytest.mark.slow
def test_main_sweep_exit_codes_and_outputs(tmp_path, capsys):
    assert main_sweep(tmp_path / "missing.toml", tmp_path / "out", quiet=True) == 2
    assert "no such sweep file" in capsys.readouterr().err
    (tmp_path / "bad.toml").write_text(BASE + "\n[sweep]\nengine = ['bullet']\ncontrollers = [{law = 'geodesic'}]\n")
    assert main_sweep(tmp_path / "bad.toml", tmp_path / "out", quiet=True) == 2
    assert "sweep.engine[0]" in capsys.readouterr().err
    (tmp_path / "good.toml").write_text(GRID.replace("payload_mass = [0.0, 2.0]", "payload_mass = [0.0]"))
    assert main_sweep(tmp_path / "good.toml", tmp_path / "out", workers=2) == 0
    out = capsys.readouterr().out
    assert "2 runs, 0 not ok" in out
    assert len(read_table(tmp_path / "out" / "sweep.csv")) == 2
    assert (tmp_path / "out" / "puma560_model.png").stat().st_size > 0


@pytest.mark.slow
def test_plot_sweep_one_png_per_robot_and_parameter_set(tmp_path):
    pytest.importorskip("matplotlib")
    row = dict.fromkeys(COLUMNS, "")
    rows = []
    for params in ("model", "puma560_akb"):
        for law in ("stabilized", "tracking"):
            for m in (0.0, 1.0, 2.0):
                r = {**row, "robot": "puma560", "parameters": params, "engine": "mujoco", "controller": law}
                r.update(payload_mass=m, control_rate=1000.0, status="ok" if m < 2 else "singular")
                r["position_rms_mm"] = 0.1 * (1 + m) * (2 if law == "stabilized" else 1)
                rows.append(r)
    written = plot_sweep(rows, tmp_path)
    assert sorted(p.name for p in written) == ["puma560_model.png", "puma560_puma560_akb.png"]
    assert all(p.stat().st_size > 1000 for p in written)
    with pytest.raises(ValueError, match="metric must be one of"):
        plot_sweep(rows, tmp_path, metric="speed")


def test_the_example_sweep_file_is_valid():
    sweep = load_sweep(EXAMPLES / "sweep_small.toml")
    assert len(sweep) == 24
    assert {s.plant.engine for _, s in sweep.plan()} == {"chasles", "mujoco"}


def test_the_robot_friction_option_reaches_model_and_plant():
    from chasles.scenario.build import build_plant, build_robot

    text = GRID.replace('start = "qn"', 'start = "qn"\nfriction = "none"')
    text = text.replace("control_rate = [500.0]", "control_rate = [500.0]\nparameters = ['model', 'puma560_akb']")
    for _, spec in parse_sweep(text).plan():
        model = build_robot(spec.robot)
        plant, description = build_plant(spec.plant, model, spec.simulation.control_period, spec.robot.friction)
        assert not np.any(model.viscous) and not np.any(model.coulomb)
        assert not np.any(plant.robot.viscous) and not np.any(plant.robot.coulomb)
        assert plant.substeps == 2  # 500 Hz: two plant steps of 1 ms
        assert description == "chasles RK4, 2 steps of 1 ms per control period"


@pytest.mark.slow
def test_an_unreachable_scheduler_writes_nothing(tmp_path, capsys):
    pytest.importorskip("distributed")
    (tmp_path / "g.toml").write_text(GRID)
    out = tmp_path / "out"
    args = ["sweep", str(tmp_path / "g.toml"), "--out", str(out), "--scheduler", "tcp://127.0.0.1:9", "--no-precheck"]
    assert main(args + ["--quiet"]) == 2  # bad input: refused before any work
    assert "cannot reach the Dask scheduler 'tcp://127.0.0.1:9'" in capsys.readouterr().err
    assert not out.exists()
