"""``[path] timing = "time-optimal"`` on a 7-joint and a 5-joint reduced-task scenario: each controller's path
is timed along the joint path its own law takes (:mod:`chasles.scenario.law_timing`).

Oracles: the robot's own joint speed limits on the run's sampled joint speeds, and Pinocchio's inverse
dynamics (``pin.rnea`` of the run's joint motion, accelerations by central differences) against the
effort limits, both times the ``[limits]`` scales, within 100.5 %. Six-joint full-task scenarios do not
take this route (tested as before in tests/test_time_optimal.py and tests/test_scenario_pin.py).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from chasles.errors import ScenarioError
from chasles.scenario import run_scenario, scenario_from_dict
from chasles.urdf import to_urdf

pin = pytest.importorskip("pinocchio")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SCALE = 0.9


def _rnea(robot, tmp, q, qd, qdd):
    """Pinocchio's inverse dynamics of a chasles robot (written to URDF, read back), N m, one row a sample."""
    path = tmp / "arm.urdf"
    to_urdf(robot, path)
    model = pin.buildModelFromUrdf(str(path))
    model.armature[:] = robot.armature
    data = model.createData()
    out = []
    for qk, vk, ak in zip(q, qd, qdd, strict=True):
        config = np.empty(model.nq)
        for joint in model.joints[1:]:
            a = qk[joint.idx_v]
            if joint.nq == 2:
                config[joint.idx_q : joint.idx_q + 2] = np.cos(a), np.sin(a)
            else:
                config[joint.idx_q] = a
        out.append(pin.rnea(model, data, config, vk, ak))
    return np.array(out)


def _scenario(name: str, **limits) -> dict:
    lim = {"velocity_scale": SCALE, "torque_scale": SCALE, **limits}
    if name == "panda":
        robot = {"model": "panda", "start": "qr", "friction": "none"}
        path = {"kind": "helix", "point": [0.05, 0.0, 0.0], "axis": [0, 0, 1], "pitch": 0.02, "rate": 1.0}
        path.update(timing="time-optimal", span=float(np.pi))
        controllers = [{"law": "tracking", "kp": 400.0, "kv": 40.0}]
    else:  # five joints: tool point and approach axis; an acceleration bound keeps the ramps in the loop's bandwidth
        robot = {"urdf": "urdf/so100.urdf", "locked_joints": {"gripper": 0.0}, "friction": "none"}
        robot["start"] = [-1.114, 1.556, -0.844, -1.053, 1.571]
        path = {"kind": "helix", "point": [0.02, 0.0, 0.0], "axis": [0, 0, 1], "pitch": 0.003, "rate": 0.5}
        path.update(timing="time-optimal", span=float(2 * np.pi))
        controllers = [{"law": "tracking", "task": "position+axis", "kp": 400.0, "kv": 40.0}]
        lim.setdefault("acceleration", [10.0] * 5)
    return {
        "title": name,
        "robot": robot,
        "path": path,
        "limits": lim,
        "controller": controllers,
        "simulation": {"duration": 3.0, "control_rate": 1000.0},
    }


def _load(data):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the SO-100's meshes
        return scenario_from_dict(data, source="law_timing.toml", base_dir=EXAMPLES)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda", "so100"])
def test_each_law_runs_within_the_limits_on_the_path_timed_along_its_joint_path(name, tmp_path):
    """The run is ok, faster than the path's own rate, and its joint speeds and Pinocchio's torques stay
    within 100.5 % of the scaled limits, a speed limit reached (>= 99 %).

    Measured: Panda 1.3357 s, joint speeds 1.0033 of the scaled limits, Pinocchio's torques 0.806, 0.048 mm;
    SO-100 0.6059 s, 1.0029, 0.015 (its 35 N m leave the torques free), acceleration 1.002 of its bound,
    0.030 mm.
    """
    scenario = _load(_scenario(name))
    (run,) = run_scenario(scenario, precheck=True)
    assert run.summary["status"] == "ok", run.message
    span = float(dict(scenario.path.values)["span"])
    own_rate = float(dict(scenario.path.values)["rate"])
    assert run.path.duration < span / own_rate  # re-timed, faster than the path's own rate
    res, robot = run.result, run.robot
    moving = res.t <= run.path.duration
    speed = np.max(np.abs(res.qd[moving]) / robot.velocity_limits)
    qdd = np.gradient(res.qd, res.t, axis=0)[1:-1]
    tau = _rnea(robot, tmp_path, res.q[1:-1], res.qd[1:-1], qdd)
    torque = np.max(np.abs(tau[moving[1:-1]]) / robot.effort_limits)
    print(f"{name}: duration {run.path.duration:.4f} s, speed {speed / SCALE:.4f}, torque {torque / SCALE:.4f}")
    print(f"  tool position peak {run.summary['position_peak_mm']:.4f} mm")
    assert 0.99 * SCALE <= speed <= 1.005 * SCALE, speed
    assert torque <= 1.005 * SCALE, torque
    if name == "so100":
        assert np.max(np.abs(qdd[moving[1:-1]])) <= 10.0 * 1.005  # [limits] acceleration, not scaled
    assert run.summary["position_peak_mm"] < 0.1


def test_rounds_that_do_not_settle_are_refused_naming_the_key(monkeypatch):
    """One round cannot show the joint path settled: the file is refused at load, naming path.timing."""
    from chasles.scenario import law_timing

    monkeypatch.setattr(law_timing, "ROUNDS", 1)
    monkeypatch.setattr(law_timing, "_TIMED", {})
    with pytest.raises(ScenarioError, match=r"path\.timing = 'time-optimal' for controller 'tracking'.*did not settle"):
        _load(_scenario("panda"))


SO100_FILE = """title = "SO-100 time-optimal"
[robot]
urdf = "{urdf}"
locked_joints = {{ gripper = 0.0 }}
start = [-1.114, 1.556, -0.844, -1.053, 1.571]
friction = "none"
[path]
kind = "helix"
point = [0.02, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
pitch = 0.003
rate = 0.5
timing = "time-optimal"
span = 6.283185307179586
[limits]
velocity_scale = 0.9
torque_scale = 0.9
acceleration = [10.0, 10.0, 10.0, 10.0, 10.0]
[[controller]]
law = "tracking"
task = "position+axis"
kp = 400.0
kv = 40.0
[simulation]
duration = 3.0
"""


@pytest.mark.slow
def test_inspect_and_run_show_the_law_timing(tmp_path, capsys):
    """``chasles inspect`` and ``chasles run`` print the controller's own timing: duration and binding limit."""
    from chasles.cli import main

    f = tmp_path / "so100.toml"
    f.write_text(SO100_FILE.format(urdf=(EXAMPLES / "urdf" / "so100.urdf").as_posix()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        assert main(["inspect", str(f)]) == 0
        inspected = capsys.readouterr().out
        assert main(["run", str(f), "--out", str(tmp_path / "out")]) == 0
        ran = capsys.readouterr().out
    assert "timing of 'tracking' (along its law's joint path, " in inspected
    assert "the limit that binds, share of the intervals: velocity" in inspected
    assert "tracking: timing time-optimal, " in ran and " ok " in ran
