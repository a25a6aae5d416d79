"""`chasles run` on every example equals the same runs built by hand from the public API.

The expected numbers are not a copy of an earlier run: each example's TOML is
read here with ``tomllib`` and turned into library calls written out in this
file (models / URDF, ``paths.*``, the controller classes, ``RigidBodyPlant``
with 1 ms sub-steps, ``simulate``, ``metrics.summary``), independently of
``chasles.scenario``/``chasles.scenario.build``/``chasles.scenario.laws``. The command's
``--json`` must agree to round-off, and its statuses must be the verdicts
computed here from the tolerances' documented defaults.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from chasles import control, gcode, ik, metrics, models, paths, se3
from chasles.cli import main
from chasles.control import gains
from chasles.control.task import task_rows
from chasles.plants import RigidBodyPlant
from chasles.sim.closed_loop import simulate
from chasles.urdf import load_urdf

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# A [scene] example runs in MuJoCo, which this rebuild (a rigid-body plant) is not: tests/test_scenes.py and
# tests/test_contact_scenes.py check those.
SCENARIOS = sorted(
    p.name for p in EXAMPLES.glob("*.toml") if "[sweep]" not in p.read_text() and "[scene]" not in p.read_text()
)
KEYS = ("position_rms_mm", "position_peak_mm", "orientation_rms_deg", "twist_rms", "torque_rms", "torque_peak")


def _by_hand(path: Path, auto_start=None) -> list[dict]:
    """The runs of the example at ``path``; ``auto_start``: the start ``start = "auto"`` chose (tested apart)."""
    data = tomllib.loads(path.read_text())
    rt = data["robot"]
    if "model" in rt:
        model = models.by_name(rt["model"])
    else:
        model = load_urdf(path.parent / rt["urdf"], tip_link=rt.get("tip_link"))
    if "locked_joints" in rt:
        model = model.locked(rt["locked_joints"])
    if rt.get("friction") == "none":
        model = model.replace(viscous=np.zeros(model.n), coulomb=np.zeros(model.n))
    start = rt.get("start", "qn")
    if start == "auto":  # chasles.scenario's search (tests/test_start_auto.py); the runs from it are checked here
        start = auto_start
    q0 = np.array(model.configurations[start] if isinstance(start, str) else start, dtype=float)
    g0 = model.fk(q0)
    p0 = g0[:3, 3]
    pt = data["path"]
    if pt["kind"] == "line":
        path_ = paths.line(g0, direction=pt["direction"], speed=pt["speed"])
    elif pt["kind"] == "circle":
        path_ = paths.circle(g0, centre=p0 + pt["centre"], axis=pt["axis"], rate=pt["rate"])
    elif pt["kind"] == "helix":
        path_ = paths.helix(g0, point=p0 + pt["point"], axis=pt["axis"], pitch=pt["pitch"], rate=pt["rate"])
    elif pt["kind"] == "program":
        options = ("speed_override", "max_speed", "max_acceleration", "orientation")
        path_ = gcode.load(
            path.parent / pt["file"], frame=pt["frame"], start_pose=g0, **{k: pt[k] for k in options if k in pt}
        )
    else:
        g1 = np.eye(4)
        g1[:3, :3] = se3.exp(np.r_[pt["rotation"], 0, 0, 0])[:3, :3] @ g0[:3, :3]
        g1[:3, 3] = p0 + pt["translation"]
        path_ = paths.pose_to_pose(g0, g1, pt["duration"], timing=pt.get("timing", "quintic"))
    sim = data.get("simulation", {})
    rate = sim.get("control_rate", 1000.0)
    # a program runs whole unless the scenario says how long: its duration rounded up to whole periods
    whole = math.ceil(path_.duration * rate - 1e-9) / rate if pt["kind"] == "program" else 4.0
    duration = sim.get("duration", whole)
    period = 1.0 / rate
    plants = data.get("plant", [{"label": "exact model"}])
    out = []
    for ct in data["controller"]:
        ct = {"gain": gains.GAIN, "kp": gains.KP, "kv": gains.KV, **ct}  # the documented default gains
        law = ct["law"]
        task = {"task": ct["task"]} if "task" in ct else {}
        if law == "stabilized":
            make = lambda ct=ct, task=task: control.StabilizedGeodesicController(  # noqa: E731
                model, path_.twist(0.0), gain=ct["gain"], **task
            )
        elif law == "tracking":
            make = lambda ct=ct, task=task: control.ScrewTrackingController(  # noqa: E731
                model, path_, kp=ct["kp"], kv=ct["kv"], **task
            )
        elif law == "inverse_dynamics":
            make = lambda ct=ct, task=task: control.InverseDynamicsController(  # noqa: E731
                model, path_, kp=ct["kp"], kv=ct["kv"], **task
            )
        elif law == "computed_torque":
            make = lambda task=task: control.ComputedTorqueController(model, path_, **task)  # noqa: E731
        else:
            make = lambda ct=ct: control.TaskSpaceInverseDynamicsController(model, path_, kp=ct["kp"], kv=ct["kv"])  # noqa: E731
        V0 = path_.twist(0.0)
        if pt["kind"] in ("pose_to_pose", "program"):
            qd0 = np.zeros(model.n)
        elif model.n == 6 and not task:
            qd0 = np.linalg.solve(model.jacobian(q0), V0)
        elif law in ("inverse_dynamics", "computed_torque"):  # the rates of the IK trajectory
            redundant = len(task_rows(task.get("task"), model.n)) < model.n
            qd0 = ik.joint_state(model, path_, 0.0, q0, task=task.get("task"), q_rest=q0 if redundant else None)[1]
        else:  # the twist law's own inverse: J# T V0
            qd0 = make().joint_velocity(q0, V0)
        for pl in plants:
            robot = model
            if pl.get("friction_scale", 1.0) != 1.0:
                s = pl["friction_scale"]
                robot = robot.replace(viscous=robot.viscous * s, coulomb=robot.coulomb * s)
            if pl.get("payload_mass", 0.0) > 0:
                robot = models.with_payload(robot, pl["payload_mass"], pl.get("payload_com", [0.0, 0.0, 0.0]))
            plant = RigidBodyPlant(robot, substeps=max(1, math.ceil(period / 1e-3 - 1e-9)))
            result = simulate(
                plant,
                make(),
                q0,
                qd0,
                duration=duration,
                control_period=period,
                torque_limits="robot",
                noise=tuple(sim["noise"]) if "noise" in sim else None,
                rng=sim.get("seed", 0),
            )
            s = metrics.summary(result, path_)
            pos, ori = s["position_peak_mm"], s["orientation_peak_deg"]
            if task:  # a reduced task is judged on its controlled directions
                e = metrics.task_error(result, path_, task["task"])
                pos, ori = float(np.max(e.position_controlled)), float(np.max(e.angle_controlled))
            # The documented default tolerances: 10 mm, 5 deg, 1 % saturated, sigma_min 1e-3, velocity limits.
            bad = result.status != "ok"
            bad |= pos > 10 or ori > 5 or s["saturated_fraction"] > 0.01
            bad |= s["sigma_min"] < 1e-3 or bool(np.any(np.abs(result.qd) > robot.velocity_limits))
            out.append({**s, "ok": not bad})
    return out


@pytest.mark.slow
@pytest.mark.parametrize("example", SCENARIOS)
def test_chasles_run_equals_the_runs_built_by_hand(example, tmp_path, capsys):
    code = main(["run", str(EXAMPLES / example), "--out", str(tmp_path / "o"), "--json", "--quiet", "--no-precheck"])
    document = json.loads(capsys.readouterr().out)
    printed = document["runs"]
    expected = _by_hand(EXAMPLES / example, auto_start=document["start"]["q0"])
    assert len(printed) == len(expected)
    for row, ref in zip(printed, expected, strict=True):
        for key in KEYS:
            assert row[key] == pytest.approx(ref[key], rel=1e-12, abs=1e-12), (row["label"], key)
        assert (row["status"] == "ok") == ref["ok"], (row["label"], row["status"], row["message"])
    assert code == (0 if all(r["ok"] for r in expected) else 1)
