"""Exports (chasles.output.export): trajectory.csv round-trips, the ROS-shaped JSON, metrics.json against its schema."""

from __future__ import annotations

import csv
import json
from types import SimpleNamespace

import numpy as np
import pytest

from chasles import metrics, paths
from chasles.errors import ArgumentError
from chasles.output import export
from chasles.sim.closed_loop import simulate

from .conftest import PUMA_Q0, puma_like_robot


@pytest.fixture(scope="module")
def run():
    """0.1 s of the stabilised geodesic law on the PUMA-like arm along a helix, at 1 kHz."""
    from chasles.control import StabilizedGeodesicController

    robot = puma_like_robot(with_inertias=True)
    g0 = robot.fk(PUMA_Q0)
    path = paths.helix(g0, point=g0[:3, 3] + [0.1, 0, 0], axis=[0, 0, 1], pitch=0.05, rate=1.0)
    qd0 = np.linalg.solve(robot.jacobian(PUMA_Q0), path.twist(0.0))
    result = simulate(robot, StabilizedGeodesicController(robot, path.screw, gain=10.0), PUMA_Q0, qd0, duration=0.1)
    return SimpleNamespace(
        label="stabilised",
        controller="stabilised",
        plant="model",
        result=result,
        robot=robot,
        path=path,
        summary=metrics.summary(result, path),
    )


def quaternion_matrix(x, y, z, w):
    """Rotation of a unit quaternion (Hamilton), written out: the oracle for the quaternion columns."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_trajectory_csv_round_trips_to_the_result(tmp_path, run):
    out = export.write_trajectory_csv(tmp_path / "trajectory.csv", run.result, run.robot, run.path)
    with out.open(newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    names = run.robot.joint_names
    assert header[:2] == ["t [s]", f"q_{names[0]} [rad]"]
    assert f"qd_{names[-1]} [rad/s]" in header and f"tau_{names[2]} [N m]" in header
    assert header[-3:] == ["position_error [mm]", "orientation_error [deg]", "twist_error [rad/s, m/s]"]
    col = {h: body[:, k] for k, h in enumerate(header)}
    res = run.result
    np.testing.assert_array_equal(col["t [s]"], res.t)  # 17 significant digits: exact
    for i, j in enumerate(names):
        np.testing.assert_array_equal(col[f"q_{j} [rad]"], res.q[:, i])
        np.testing.assert_array_equal(col[f"qd_{j} [rad/s]"], res.qd[:, i])
        np.testing.assert_array_equal(col[f"tau_{j} [N m]"], res.tau[:, i])
    np.testing.assert_array_equal(np.stack([col[f"tool_{a} [m]"] for a in "xyz"], 1), res.poses[:, :3, 3])
    quat = np.stack([col[f"tool_q{a} [1]"] for a in "xyzw"], 1)
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-15)
    assert quat[0, 3] >= 0 and np.all(np.sum(quat[1:] * quat[:-1], axis=1) > 0)  # no sign jumps
    for k in range(0, len(res.t), 10):
        np.testing.assert_allclose(quaternion_matrix(*quat[k]), res.poses[k, :3, :3], atol=1e-15)
    np.testing.assert_array_equal(col["position_error [mm]"], metrics.position_error(res, run.path))
    back = export.read_trajectory_csv(out)
    np.testing.assert_array_equal(back["q"], res.q)
    np.testing.assert_array_equal(back["tau"], res.tau)
    assert back["joint_names"] == list(names) and back["units"]["tau_" + names[0]] == "N m"


def test_prismatic_joints_get_metres_and_newtons(tmp_path):
    from chasles import SerialRobot, se3
    from chasles.sim.closed_loop import SimulationResult

    robot = SerialRobot.from_screws([se3.screw([0, 0, 1], [0, 0, 0]), se3.translation([1, 0, 0])], np.eye(4))
    q = np.array([[0.1, 0.2], [0.2, 0.3]])
    result = SimulationResult(
        t=np.array([0.0, 0.5]),
        q=q,
        qd=np.ones_like(q),
        tau=np.zeros_like(q),
        poses=robot.fk(q),
        twists=np.zeros((2, 6)),
        sigma_min=np.ones(2),
        status="ok",
        message="",
        saturated=np.zeros(2, bool),
    )
    columns, _ = export.trajectory_columns(result, robot)
    j = robot.joint_names[1]
    assert {f"q_{j} [m]", f"qd_{j} [m/s]", f"tau_{j} [N]"} <= set(columns)
    with pytest.raises(ArgumentError, match="has 2 joints"):
        export.trajectory_columns(SimpleNamespace(q=np.zeros((2, 3))), robot)


def test_joint_trajectory_is_ros_shaped(tmp_path, run):
    out = export.write_joint_trajectory_json(tmp_path / "joint_trajectory.json", run.result, run.robot, every=7)
    doc = json.loads(out.read_text())
    assert doc["joint_names"] == list(run.robot.joint_names)
    res = run.result
    keep = np.r_[np.arange(0, len(res.t), 7), len(res.t) - 1] if (len(res.t) - 1) % 7 else np.arange(0, len(res.t), 7)
    assert len(doc["points"]) == len(keep)
    for k, p in zip(keep, doc["points"], strict=True):
        assert set(p) == {"positions", "velocities", "accelerations", "effort", "time_from_start"}
        stamp = p["time_from_start"]
        assert isinstance(stamp["sec"], int) and 0 <= stamp["nanosec"] < 10**9
        assert stamp["sec"] + 1e-9 * stamp["nanosec"] == pytest.approx(res.t[k] - res.t[0], abs=1e-9)
        np.testing.assert_array_equal(p["positions"], res.q[k])
        np.testing.assert_array_equal(p["effort"], res.tau[k])
    with pytest.raises(ArgumentError, match="every must be a positive integer"):
        export.joint_trajectory(res, run.robot, every=0)


def test_metrics_json_validates_against_its_schema(tmp_path, run):
    jsonschema = pytest.importorskip("jsonschema")
    broken = SimpleNamespace(**{**vars(run), "label": "no samples"})
    broken.summary = dict(run.summary, sigma_min=float("nan"), torque_peak=float("inf"), status="diverged")
    out = export.write_metrics_json(tmp_path / "metrics.json", [run, broken], "PUMA helix")
    doc = json.loads(out.read_text())  # strict JSON: json.loads would accept NaN, so check the text too
    assert "NaN" not in out.read_text() and "Infinity" not in out.read_text()
    export.validate_metrics(doc)
    assert doc["runs"][1]["sigma_min"] is None and doc["runs"][1]["status"] == "diverged"
    assert doc["runs"][0]["position_rms_mm"] == run.summary["position_rms_mm"]
    # the schema has teeth: a negative error, a missing status and a string error are refused
    for bad, message in (
        ({"position_rms_mm": -1.0}, "-1.0 is not valid"),
        ({"twist_peak": "small"}, "'small' is not valid"),
    ):
        wrong = json.loads(json.dumps(doc))
        wrong["runs"][0].update(bad)
        with pytest.raises(jsonschema.ValidationError, match=message):
            export.validate_metrics(wrong)
    wrong = json.loads(json.dumps(doc))
    del wrong["runs"][0]["status"]
    with pytest.raises(jsonschema.ValidationError, match="'status' is a required property"):
        export.validate_metrics(wrong)
    schema = export.metrics_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert set(run.summary) <= set(schema["$defs"]["run"]["properties"])  # every summary key is documented


def test_several_runs_in_one_csv(tmp_path, run):
    other = SimpleNamespace(**{**vars(run), "label": "second, with a comma"})
    out = export.write_runs_csv(tmp_path / "trajectory.csv", [run, other])
    back = export.read_trajectory_csv(out)
    m = len(run.result.t)
    assert list(back["run"]) == ["stabilised"] * m + ["second, with a comma"] * m
    np.testing.assert_array_equal(back["q"], np.concatenate([run.result.q, run.result.q]))
    np.testing.assert_array_equal(back["position_error"][:m], metrics.position_error(run.result, run.path))
    with pytest.raises(ArgumentError, match="at least one run"):
        export.write_runs_csv(tmp_path / "x.csv", [])
