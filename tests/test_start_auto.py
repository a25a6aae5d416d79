"""A start found for you, and a precheck that knows the controller's task (issue 27, items 2, 3 and 5).

The three precheck defects of the issue, each a test that fails on the old code:

- a 2-joint arm without a ``task`` crashed (``internal error``) instead of being refused with the key to set;
- a 5-joint arm with ``task = "position"`` was refused as singular although its position rows are regular;
- a redundant arm (Tiago) passed a precheck that solved another posture than the controller's, then the run
  hit a joint limit: the precheck's joint motion is now the law's own (checked against the run's joints).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from chasles.scenario import ScenarioError, parse_scenario, run_scenario
from chasles.scenario.build import build_robot
from chasles.scenario.precheck import controller_task, find_start, motion_trace, precheck_runs, scenario_motions

from .conftest import robots_dir

# A planar 2R arm in the base x-y plane: links of 0.4 m and 0.3 m along x, both joints about z.
TWO_R = """<?xml version="1.0"?>
<robot name="planar2r">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0.2 0 0"/><mass value="2.0"/>
    <inertia ixx="0.01" iyy="0.03" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.15 0 0"/><mass value="1.0"/>
    <inertia ixx="0.005" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <joint name="tipj" type="fixed"><parent link="l2"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
</robot>
"""


def _two_r(tmp_path, controller: str, start: str = "[0.3, 1.2]", tool: str = "") -> str:
    (tmp_path / "planar2r.urdf").write_text(TWO_R)
    return f"""
[robot]
urdf = "planar2r.urdf"
start = {start}
{tool}
[path]
kind = "circle"
centre = [-0.05, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
rate = 1.0
[[controller]]
{controller}
[simulation]
duration = 2.0
"""


def test_a_two_joint_arm_without_a_task_is_refused_at_load_naming_the_key(tmp_path):
    body = _two_r(tmp_path, 'law = "tracking"')
    with pytest.raises(ScenarioError, match=r"2-joint arm has no default task; set task = \['v_x', 'v_y'\]"):
        parse_scenario(body, base_dir=tmp_path)


@pytest.mark.slow
def test_a_two_joint_arm_with_a_planar_task_runs_ok(tmp_path):
    body = _two_r(tmp_path, 'law = "tracking"\ntask = ["v_x", "v_y"]')
    scenario = parse_scenario(body, base_dir=tmp_path)
    (run,) = run_scenario(scenario, precheck=True)
    assert run.status == "ok", run.message
    assert run.summary["controlled_position_peak_mm"] < 0.1


@pytest.mark.slow
def test_a_five_joint_arm_with_a_position_task_is_not_refused_as_singular():
    # The Puma with its wrist pitch locked at 0: wrist_1 and wrist_3 are coaxial, so the 6x5 J has rank 4
    # (sigma = 0) and the default "position+axis" rows too; the position rows are regular.
    def body(task):
        return f"""
[robot]
model = "puma560"
locked_joints = {{ wrist_2 = 0.0 }}
start = [0.0, 0.785398, -3.141593, 0.0, 0.0]
[path]
kind = "helix"
point = [0.0, -0.05, 0.0]
axis = [0.0, 0.0, 1.0]
pitch = 0.01
rate = 1.0
[[controller]]
law = "tracking"
{task}
[simulation]
duration = 1.0
"""

    with pytest.raises(ScenarioError, match=r"smallest singular value of the controlled rows of J is .* < 0.001"):
        parse_scenario(body(""))
    scenario = parse_scenario(body('task = "position"'))
    (run,) = run_scenario(scenario, precheck=True)
    assert run.status == "ok", run.message
    assert run.summary["controlled_position_peak_mm"] < 0.1


TIAGO = """
[robot]
urdf = "{urdf}"
base_link = "torso_lift_link"
tip_link = "arm_tool_link"
start = {start}
[path]
kind = "helix"
point = [0.0, -0.05, 0.0]
axis = [0.0, 0.0, 1.0]
pitch = 0.01
rate = 1.0
[[controller]]
law = "tracking"
[simulation]
duration = 3.0
"""
# A Tiago start from which the nearest-posture inverse kinematics stays 5 % inside every limit, but the
# law's own self-motion (inertia-weighted inverse, posture spring) takes arm_6_joint to its limit at ~1.5 s.
TIAGO_START = "[1.8786, 0.5292, 1.2321, 1.8323, -0.2861, 1.2207, 1.7869]"


@pytest.mark.slow
def test_tiago_precheck_refuses_the_start_whose_run_leaves_the_joint_limits():
    urdf = robots_dir() / "tiago_description/robots/tiago.urdf"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the head and hand joints, locked (once per process)
        scenario = parse_scenario(TIAGO.format(urdf=urdf, start=TIAGO_START))
    (run,) = run_scenario(scenario)
    assert run.status == "joint_limit" and "arm_6_joint" in run.message
    with pytest.raises(Exception, match=r"t = 1\.\d+ s: joint 5 \('arm_6_joint'\) at 1.414 is outside its limits"):
        precheck_runs(scenario.runs())


@pytest.mark.slow
def test_tiago_precheck_motion_is_the_runs_own():
    urdf = robots_dir() / "tiago_description/robots/tiago.urdf"
    start = "[1.8232, -0.4744, -1.0173, 1.4065, -0.4863, -1.1552, 1.75]"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        scenario = parse_scenario(TIAGO.format(urdf=urdf, start=start))
    precheck_runs(scenario.runs())
    (run,) = run_scenario(scenario)
    assert run.status not in ("joint_limit", "velocity_limit"), run.message
    model = build_robot(scenario.robot)
    q0 = np.array(scenario.robot.q0)
    ((path, rows, posture),) = scenario_motions(scenario.robot, scenario.path, scenario.controllers)(q0)
    assert (rows, posture) == ((0, 1, 2, 3, 4, 5), "dynamic")
    tr = motion_trace(model, path, q0, 3.0, 1e-3, rows, posture)
    q_run = np.array([np.interp(tr.times, run.result.t, run.result.q[:, j]) for j in range(model.n)]).T
    # measured 5e-4 rad (the run's own tracking error and the integration step)
    assert np.max(np.abs(q_run - tr.q)) < 5e-3


@pytest.mark.slow
def test_start_auto_finds_a_start_and_says_why(tmp_path):
    body = _two_r(tmp_path, 'law = "tracking"\ntask = ["v_x", "v_y"]', start='"auto"')
    scenario = parse_scenario(body, base_dir=tmp_path)
    note = scenario.robot.start_note
    assert note.startswith('robot.start = "auto": start = [') and "passes the precheck from it with margins" in note
    q0 = np.array(scenario.robot.q0)
    # the elbow bent: a 2R arm is singular at q2 = 0 (stretched) and q2 = pi (folded)
    assert 0.2 < abs(q0[1]) < np.pi - 0.2
    (run,) = run_scenario(scenario, precheck=True)
    assert run.status == "ok", run.message


@pytest.mark.slow
def test_start_auto_says_which_part_of_the_path_is_out_of_reach(tmp_path):
    body = (
        _two_r(tmp_path, 'law = "tracking"\ntask = ["v_x", "v_y"]', start='"auto"')
        .replace("centre = [-0.05, 0.0, 0.0]", "centre = [-2.0, 0.0, 0.0]")
        .replace("rate = 1.0", "rate = 0.5")
    )
    # 1 rad of a circle of radius 2 m: a chord of 4 sin(0.5) = 1.92 m, beyond the 2 x 0.7 m across the arm's reach
    pattern = r"no start found: none of \d+ candidate starts .* is t = [\d.]+ s of 2 s, where "
    with pytest.raises(ScenarioError, match=pattern) as e:
        parse_scenario(body, base_dir=tmp_path)
    assert "the path moves the tool up to 1.92 m from its start, the arm reaches about 0.7 m" in str(e.value)


@pytest.mark.slow
def test_find_start_prefers_the_given_start_and_the_named_configurations():
    body = """
[robot]
model = "puma560"
start = "qn"
[path]
kind = "helix"
point = [0.0, -0.05, 0.0]
axis = [0.0, 0.0, 1.0]
pitch = 0.01
rate = 1.0
[[controller]]
law = "stabilized"
[simulation]
duration = 1.0
"""
    scenario = parse_scenario(body)
    model = build_robot(scenario.robot)
    motions = scenario_motions(scenario.robot, scenario.path, scenario.controllers)
    qn = np.array(model.configurations["qn"])
    choice = find_start(model, motions, 1.0, 1e-3, given=qn)
    assert choice.origin == "the given start" and np.array_equal(choice.q0, qn)
    choice = find_start(model, motions, 1.0, 1e-3)
    assert choice.origin.startswith("named configuration") and choice.tried <= len(model.configurations)
    assert controller_task(scenario.controllers[0], 6) == ((0, 1, 2, 3, 4, 5), "dynamic")


def test_tool_offset_moves_the_tool_point_after_the_tip_link(tmp_path):
    # tool 0.1 m along the tip's x with a yaw of 90 degrees: at q = (0.3, 1.2) the tool point is
    # 0.4 (cos 0.3, sin 0.3) + 0.4 (cos 1.5, sin 1.5) and its x axis at 1.5 + pi/2
    tool = "tool = { xyz = [0.1, 0.0, 0.0], rpy = [0.0, 0.0, 1.5707963267948966] }"
    body = _two_r(tmp_path, 'law = "tracking"\ntask = ["v_x", "v_y"]', tool=f"{tool}")
    # 'tool' must sit inside [robot]: the helper puts it right after start
    scenario = parse_scenario(body, base_dir=tmp_path)
    g = build_robot(scenario.robot).fk(np.array([0.3, 1.2]))
    expected = 0.4 * np.array([np.cos(0.3), np.sin(0.3), 0]) + 0.4 * np.array([np.cos(1.5), np.sin(1.5), 0])
    np.testing.assert_allclose(g[:3, 3], expected, atol=1e-12)
    np.testing.assert_allclose(g[:3, 0], [np.cos(1.5 + np.pi / 2), np.sin(1.5 + np.pi / 2), 0], atol=1e-12)
    as_matrix = np.eye(4)
    as_matrix[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    as_matrix[0, 3] = 0.1
    body = _two_r(tmp_path, 'law = "tracking"\ntask = ["v_x", "v_y"]', tool=f"tool = {as_matrix.tolist()}")
    g2 = build_robot(parse_scenario(body, base_dir=tmp_path).robot).fk(np.array([0.3, 1.2]))
    np.testing.assert_allclose(g2, g, atol=1e-12)


@pytest.mark.parametrize(
    ("tool", "message"),
    [
        ("tool = { xyz = [0.1, 0.0] }", r"robot.tool.xyz = \[0.1, 0.0\]: expected three finite numbers"),
        ("tool = { offset = [0.1, 0.0, 0.0] }", r"robot.tool.offset .*expected \{ xyz = "),
        ("tool = [[2.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]", r"robot.tool = .*4x4 rigid transform"),
    ],
)
def test_a_bad_tool_is_refused_naming_it(tmp_path, tool, message):
    body = _two_r(tmp_path, 'law = "tracking"\ntask = ["v_x", "v_y"]', tool=tool)
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(body, base_dir=tmp_path)


@pytest.mark.slow
def test_inspect_a_scenario_finds_a_start_and_reports_the_path_conditioning(tmp_path, capsys):
    from chasles.cli import main

    body = _two_r(tmp_path, 'law = "tracking"\ntask = ["v_x", "v_y"]', start="[0.3, 0.0]")  # stretched: singular
    (tmp_path / "s.toml").write_text(body)
    assert main(["inspect", str(tmp_path / "s.toml")]) == 2
    assert "robot.start = [0.3, 0.0]: expected a non-singular configuration" in capsys.readouterr().err
    (tmp_path / "s.toml").write_text(body.replace("start = [0.3, 0.0]", "start = [0.3, 1.2]"))
    assert main(["inspect", str(tmp_path / "s.toml"), "--find-start", "--json"]) == 0
    import json

    info = json.loads(capsys.readouterr().out)
    assert info["start"] == [0.3, 1.2] and "(the given start, candidate 1)" in info["start_note"]
    # a 2R arm's position rows: sigma_min sigma_max = |det J| = l1 l2 |sin q2| <= 0.4 x 0.3, so sigma_min^2 <= 0.12;
    # and at least the 2 x threshold the search demanded
    assert 2e-3 <= info["sigma_min_path"] and info["sigma_min_path"] ** 2 <= 0.4 * 0.3
    assert 0.0 <= info["sigma_min_path_t"] <= 2.0


def test_inspect_names_the_command_line_flag_for_the_tip(capsys):
    from pathlib import Path

    from chasles.cli import main

    tree = Path(__file__).parent / "data" / "tree.urdf"
    assert main(["inspect", str(tree)]) == 2
    err = capsys.readouterr().err
    assert "--tip-link LINK" in err and "tip_link=" not in err


def test_the_locked_joints_warning_is_short():
    urdf = robots_dir() / "tiago_description/robots/tiago.urdf"
    from chasles.urdf import load_urdf

    with pytest.warns(UserWarning) as record:
        load_urdf(urdf, base_link="torso_lift_link", tip_link="arm_tool_link")
    (w,) = [w for w in record if "locked at zero" in str(w.message)]
    text = str(w.message)
    # 40 joints off the arm's chain: three named, the rest counted, one line
    assert text.startswith("tiago.urdf: joints ['head_1_joint', 'head_2_joint', 'hand_thumb_joint'] and 35 more")
    assert len(text) < 200
