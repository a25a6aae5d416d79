"""Data others can read: a run as CSV, as a ROS ``JointTrajectory``-shaped JSON, and metrics as validated JSON.

- :func:`write_trajectory_csv` writes ``trajectory.csv`` of one run
  (:func:`write_runs_csv` of several, with a first column ``run``): one row per
  sample; columns time, ``q``, ``qd`` and ``tau`` of each joint (named as
  ``robot.joint_names``), the tool pose as position and unit quaternion, and
  the tracking errors when the commanded path is given. Every column name
  carries its unit, e.g. ``q_elbow_joint [rad]``; :func:`read_trajectory_csv`
  reads it back.
- :func:`joint_trajectory` is the executed motion shaped like a ROS
  ``trajectory_msgs/JointTrajectory`` message (``joint_names``, ``points``
  with ``positions``, ``velocities``, ``effort`` and
  ``time_from_start: {sec, nanosec}``), ready for ``json.dump``.
- :func:`metrics_document` is the content of ``metrics.json``, with
  non-finite numbers as ``null`` (JSON has no NaN), and
  :func:`validate_metrics` checks a document against the JSON schema
  :data:`METRICS_SCHEMA` (``chasles/output/schemas/metrics.schema.json``, which
  documents every key and its unit); validation needs ``jsonschema``.

Conventions: SI units (rad, m, s, N m); angles of prismatic joints are m and
their efforts N; quaternions are ``(qx, qy, qz, qw)``, Hamilton, scalar last
as in ROS, with the sign chosen so that consecutive samples have a positive
dot product (no jumps) and the first has ``qw >= 0``.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._docstrings import fill
from ..errors import ArgumentError

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath
    from chasles.sim.closed_loop import SimulationResult

__all__ = [
    "METRICS_SCHEMA",
    "joint_trajectory",
    "metrics_document",
    "metrics_schema",
    "read_trajectory_csv",
    "trajectory_columns",
    "validate_metrics",
    "write_joint_trajectory_json",
    "write_metrics_json",
    "write_runs_csv",
    "write_trajectory_csv",
]

#: Where the JSON schema of ``metrics.json`` is kept (inside the package).
METRICS_SCHEMA = "output/schemas/metrics.schema.json"


def _output_file(out_path) -> Path:
    """``out_path`` (str or os.PathLike) as a :class:`~pathlib.Path`, its folder created: where a writer writes."""
    out = Path(os.fspath(out_path))
    out.parent.mkdir(parents=True, exist_ok=True)
    return out


def _quaternions(R) -> np.ndarray:
    """Unit quaternions ``(x, y, z, w)`` of rotations (m, 3, 3), signs continuous along the samples."""
    from scipy.spatial.transform import Rotation

    Q = Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat()
    if len(Q):
        if Q[0, 3] < 0:
            Q[0] = -Q[0]
        for k in range(1, len(Q)):
            if Q[k] @ Q[k - 1] < 0:
                Q[k] = -Q[k]
    return Q


def _units(robot) -> tuple[list[str], list[str]]:
    kinds = list(getattr(robot, "joint_types", ["revolute"] * robot.n))
    q_units = ["m" if k == "prismatic" else "rad" for k in kinds]
    tau_units = ["N" if k == "prismatic" else "N m" for k in kinds]
    return q_units, tau_units


def trajectory_columns(
    result: SimulationResult, robot: SerialRobot, path: ScrewPath | None = None
) -> tuple[list[str], np.ndarray]:
    """The columns of ``trajectory.csv``: names with units, and the values.

    Parameters
    ----------
    result : SimulationResult
        The run (``t``, ``q``, ``qd``, ``tau``, ``poses``, ``sigma_min``).
    robot : SerialRobot
        The robot that ran (joint names and types).
    path : chasles.paths.ScrewPath, optional
        The commanded motion; adds the position (mm), orientation (deg) and
        twist errors (:mod:`chasles.metrics`).

    Returns
    -------
    names : list of str
        ``"t [s]"``, ``"q_<joint> [rad]"`` (``[m]`` prismatic) for each
        joint, then ``qd_<joint> [rad/s]``, ``tau_<joint> [N m]`` (``[N]``),
        ``tool_x [m]``, ``tool_y``, ``tool_z``, ``tool_qx [1]``, ``tool_qy``,
        ``tool_qz``, ``tool_qw``, ``sigma_min [1]``, with ``path``
        ``position_error [mm]``, ``orientation_error [deg]``,
        ``twist_error [rad/s, m/s]``, and when the plant measured a wrench
        (``result.wrench``) ``moment_x [N m]``, ``moment_y``, ``moment_z``
        (about the base origin), ``force_x [N]``, ``force_y``, ``force_z``:
        the external wrench on the tool, base frame.
    values : numpy.ndarray, shape (m, len(names))
        One row per sample.

    Raises
    ------
    chasles.errors.ArgumentError
        If the result's joint count differs from the robot's.
    """
    n = robot.n
    q = np.asarray(result.q, dtype=float)
    if q.ndim != 2 or q.shape[1] != n:
        raise ArgumentError(f"the result has joint arrays of shape {q.shape}; the robot {robot.name!r} has {n} joints")
    names = [str(j) for j in robot.joint_names]
    q_units, tau_units = _units(robot)
    rate_units = [u + "/s" for u in q_units]
    columns = ["t [s]"]
    columns += [f"q_{j} [{u}]" for j, u in zip(names, q_units, strict=True)]
    columns += [f"qd_{j} [{u}]" for j, u in zip(names, rate_units, strict=True)]
    columns += [f"tau_{j} [{u}]" for j, u in zip(names, tau_units, strict=True)]
    columns += ["tool_x [m]", "tool_y [m]", "tool_z [m]", "tool_qx [1]", "tool_qy [1]", "tool_qz [1]", "tool_qw [1]"]
    columns += ["sigma_min [1]"]
    poses = np.asarray(result.poses, dtype=float)
    parts = [
        np.asarray(result.t, dtype=float)[:, None],
        q,
        np.asarray(result.qd, dtype=float),
        np.asarray(result.tau, dtype=float),
        poses[:, :3, 3],
        _quaternions(poses[:, :3, :3]),
        np.asarray(result.sigma_min, dtype=float)[:, None],
    ]
    if path is not None:
        from ..sim import metrics

        columns += ["position_error [mm]", "orientation_error [deg]", "twist_error [rad/s, m/s]"]
        parts += [
            metrics.position_error(result, path)[:, None],
            metrics.orientation_error(result, path)[:, None],
            metrics.twist_error(result, path)[:, None],
        ]
    wrench = getattr(result, "wrench", None)
    if wrench is not None:
        columns += [f"moment_{a} [N m]" for a in "xyz"] + [f"force_{a} [N]" for a in "xyz"]
        parts.append(np.asarray(wrench, dtype=float).reshape(-1, 6))
    return columns, np.concatenate(parts, axis=1)


@fill
def write_trajectory_csv(
    out_path: str | os.PathLike[str], result: SimulationResult, robot: SerialRobot, path: ScrewPath | None = None
) -> Path:
    """Write ``trajectory.csv`` (:func:`trajectory_columns`), numbers to 17 significant digits (exact).

    Parameters
    ----------
    out_path : str or os.PathLike
        The CSV file; its folder is created.
    %(result_robot)s
    path : chasles.paths.ScrewPath, optional
        The commanded motion, for the error columns.

    %(returns_out_path)s
    """
    columns, values = trajectory_columns(result, robot, path)
    out = _output_file(out_path)
    with out.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(columns)
        for row in values:
            w.writerow([repr(float(x)) for x in row])
    return out


@fill
def write_runs_csv(out_path: str | os.PathLike[str], runs: Sequence[Any]) -> Path:
    """Write several runs into one ``trajectory.csv``: a first column ``run`` (the label), then
    :func:`trajectory_columns` of each run, its rows one after the other.

    Parameters
    ----------
    out_path : str or os.PathLike
        The CSV file; its folder is created.
    runs : sequence
        Objects or dicts with ``label``, ``result``, ``robot`` and optionally
        ``path`` (the error columns need it on every run), all with the same
        joint names.

    %(returns_out_path)s

    Raises
    ------
    chasles.errors.ArgumentError
        If ``runs`` is empty or the runs' columns differ (other joints).
    """
    items = [r if isinstance(r, dict) else vars(r) if hasattr(r, "__dict__") else r._asdict() for r in runs]
    if not items:
        raise ArgumentError("runs must hold at least one run")
    with_path = all(it.get("path") is not None for it in items)
    tables = [trajectory_columns(it["result"], it["robot"], it["path"] if with_path else None) for it in items]
    columns = tables[0][0]
    for it, (cols, _) in zip(items, tables, strict=True):
        if cols != columns:
            raise ArgumentError(f"run {it['label']!r} has columns {cols}, the first run {columns}: other joints")
    out = _output_file(out_path)
    with out.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["run", *columns])
        for it, (_, values) in zip(items, tables, strict=True):
            for row in values:
                w.writerow([str(it["label"]), *(repr(float(x)) for x in row)])
    return out


def read_trajectory_csv(path: str | os.PathLike[str]) -> dict:
    """Read a ``trajectory.csv`` back.

    Parameters
    ----------
    path : str or os.PathLike
        A file written by :func:`write_trajectory_csv`.

    Returns
    -------
    dict
        ``"columns"`` (list of str, with units), ``"units"`` (column name
        without unit -> unit), and for each column name without its unit
        its values, numpy.ndarray (m,); plus ``"t"`` (m,), ``"q"``,
        ``"qd"``, ``"tau"`` (m, n), ``"joint_names"``, ``"position"``
        (m, 3) and ``"quaternion"`` (m, 4), ``(x, y, z, w)``; for a file of
        :func:`write_runs_csv` also ``"run"`` (m,), the label of each row.

    Raises
    ------
    chasles.errors.ArgumentError
        If the file is empty (no header).
    """
    with Path(os.fspath(path)).open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise ArgumentError(f"{path} is empty; expected a trajectory.csv header")
    columns = rows[0]
    out: dict = {"columns": columns, "units": {}}
    if columns and columns[0] == "run":  # several runs (write_runs_csv): the labels, then the numbers
        out["run"] = np.array([row[0] for row in rows[1:]], dtype=str)
        columns, rows = columns[1:], [columns[1:]] + [row[1:] for row in rows[1:]]
    values = np.array([[float(x) for x in row] for row in rows[1:]], dtype=float).reshape(-1, len(columns))
    for name, col in zip(columns, values.T, strict=True):
        key, _, unit = name.partition(" [")
        out[key] = col
        out["units"][key] = unit.rstrip("]")
    keys = [c.partition(" [")[0] for c in columns]
    joints = [k[2:] for k in keys if k.startswith("q_")]
    out["joint_names"] = joints
    out["t"] = out["t"]
    for prefix in ("q", "qd", "tau"):
        out[prefix] = np.stack([out[f"{prefix}_{j}"] for j in joints], axis=1) if joints else np.zeros((len(values), 0))
    out["position"] = np.stack([out["tool_x"], out["tool_y"], out["tool_z"]], axis=1)
    out["quaternion"] = np.stack([out["tool_qx"], out["tool_qy"], out["tool_qz"], out["tool_qw"]], axis=1)
    return out


def joint_trajectory(result: SimulationResult, robot: SerialRobot, frame_id: str = "base_link", every: int = 1) -> dict:
    """The executed joint motion as a ROS ``trajectory_msgs/JointTrajectory``-shaped dict.

    Parameters
    ----------
    result : SimulationResult
        The run.
    robot : SerialRobot
        The robot that ran (joint names).
    frame_id : str
        ``header.frame_id``.
    every : int
        Keep one sample in ``every`` (the last one always), positive.

    Returns
    -------
    dict
        ``{"header": {"frame_id"}, "joint_names": [...], "points": [{"positions",
        "velocities", "accelerations": [], "effort", "time_from_start":
        {"sec", "nanosec"}}, ...]}``; times from the run's first sample,
        SI units (rad, rad/s, N m; m, m/s, N for prismatic joints).
    """
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ArgumentError(f"every must be a positive integer, got {every!r}")
    if np.shape(result.q)[-1] != robot.n:
        raise ArgumentError(
            f"the result has joint arrays of shape {np.shape(result.q)}; the robot has {robot.n} joints"
        )
    t = np.asarray(result.t, dtype=float)
    keep = np.unique(np.r_[np.arange(0, len(t), int(every)), len(t) - 1]) if len(t) else np.arange(0)
    points = []
    for k in keep:
        dt = float(t[k] - t[0])
        sec = math.floor(dt)
        nanosec = round((dt - sec) * 1e9)
        if nanosec >= 1_000_000_000:
            sec, nanosec = sec + 1, nanosec - 1_000_000_000
        points.append(
            {
                "positions": [float(x) for x in result.q[k]],
                "velocities": [float(x) for x in result.qd[k]],
                "accelerations": [],
                "effort": [float(x) for x in result.tau[k]],
                "time_from_start": {"sec": int(sec), "nanosec": int(nanosec)},
            }
        )
    return {"header": {"frame_id": str(frame_id)}, "joint_names": [str(j) for j in robot.joint_names], "points": points}


@fill
def write_joint_trajectory_json(
    out_path: str | os.PathLike[str], result: SimulationResult, robot: SerialRobot, **options: Any
) -> Path:
    """Write :func:`joint_trajectory` as JSON.

    Parameters
    ----------
    out_path : str or os.PathLike
        The JSON file; its folder is created.
    %(result_robot)s
    **options
        ``frame_id``, ``every`` of :func:`joint_trajectory`.

    %(returns_out_path)s
    """
    doc = joint_trajectory(result, robot, **options)
    out = _output_file(out_path)
    out.write_text(json.dumps(doc, allow_nan=False) + "\n", encoding="utf-8")
    return out


def _finite_or_null(x):
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, dict):
        return {str(k): _finite_or_null(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_finite_or_null(v) for v in x]
    return str(x)


def metrics_document(runs: Sequence[Any], title: str, start: dict[str, Any] | None = None) -> dict:
    """The content of ``metrics.json`` for scenario runs.

    Parameters
    ----------
    runs : sequence
        Objects with ``label``, ``result`` and ``summary`` (and optionally
        ``controller``, ``plant``), e.g. :class:`chasles.scenario.Run`.
    title : str
        The scenario's title.
    start : dict, optional
        ``{"q0": [...], "note": str}``: the start configuration the runs
        began from (rad, m) and how it was chosen (``start = "auto"``).

    Returns
    -------
    dict
        ``{"title", "chasles_version", "start", "runs": [{"label", "controller",
        "plant", "plant_model", "message", "engine_status", **summary}]}``, non-finite numbers as ``None``;
        it validates against :data:`METRICS_SCHEMA`.
    """
    from .._version import __version__

    out = []
    for r in runs:
        entry = {"label": str(r.label)}
        for key, name in (("controller", "controller"), ("plant", "plant"), ("plant_description", "plant_model")):
            if getattr(r, key, None) is not None:
                entry[name] = str(getattr(r, key))
        # The verdict's message when the run has one (chasles.scenario.Run), else the engine's.
        message = getattr(r, "message", None)
        entry["message"] = str(message if message is not None else getattr(r.result, "message", "") or "")
        entry["engine_status"] = str(getattr(r.result, "status", "ok"))
        entry.update(_finite_or_null(dict(r.summary)))
        out.append(entry)
    doc: dict[str, Any] = {"title": str(title), "chasles_version": __version__}
    if start is not None:
        doc["start"] = {"q0": [float(x) for x in start["q0"]], "note": str(start.get("note", ""))}
    return {**doc, "runs": out}


def metrics_schema() -> dict:
    """The JSON schema of ``metrics.json`` (draft 2020-12).

    Returns
    -------
    dict
        The parsed schema file :data:`METRICS_SCHEMA`.
    """
    return json.loads(resources.files("chasles").joinpath(METRICS_SCHEMA).read_text(encoding="utf-8"))


def validate_metrics(document: dict[str, Any]) -> None:
    """Check a ``metrics.json`` document against its schema.

    Parameters
    ----------
    document : dict
        E.g. :func:`metrics_document`, or ``json.load`` of the file.

    Returns
    -------
    None

    Raises
    ------
    jsonschema.ValidationError
        (a ``ValueError`` is not raised: the validator's own error, which
        names the failing key path), if the document does not conform.
    ImportError
        If ``jsonschema`` is not installed.
    """
    import jsonschema

    jsonschema.Draft202012Validator(metrics_schema()).validate(document)


@fill
def write_metrics_json(out_path: str | os.PathLike[str], runs: Sequence[Any], title: str) -> Path:
    """Write ``metrics.json`` (:func:`metrics_document`), strict JSON (no NaN).

    Parameters
    ----------
    out_path : str or os.PathLike
        The JSON file; its folder is created.
    runs : sequence
        As for :func:`metrics_document`.
    title : str
        The scenario's title.

    %(returns_out_path)s
    """
    out = _output_file(out_path)
    out.write_text(json.dumps(metrics_document(runs, title), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return out
