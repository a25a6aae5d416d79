"""``[[obstacle]]`` tables of a scenario file: parsed into Plane and Sphere objects, refused naming the key,
measured by ``min_clearance_m`` against the tool positions the plant recorded, shown by ``chasles inspect``
and drawn in the path figure."""

from __future__ import annotations

import json

import numpy as np
import pytest

from chasles.algorithms.obstacles import Plane, Sphere
from chasles.errors import ScenarioError
from chasles.output import export
from chasles.scenario import parse_scenario, run_scenario

PUMA = """
[robot]
model = "puma560"
start = "qn"
[path]
kind = "line"
direction = [0.0, 1.0, 0.0]
speed = 0.1
[[controller]]
law = "stabilized"
[simulation]
duration = 0.3
"""

OBSTACLES = """
[[obstacle]]
kind = "plane"
point = [0.0, 0.0, 0.1]
normal = [0.0, 0.0, 2.0]
links = ["tool", "elbow", {link = "wrist_3", point = [0.1, 0.0, 0.0]}]
radius = 0.02

[[obstacle]]
kind = "sphere"
center = [0.3, -0.5, 0.2]
radius = 0.1
links = ["tool", 4]
"""


def test_obstacle_tables_become_planes_and_spheres():
    scenario = parse_scenario(PUMA + OBSTACLES)
    plane, sphere = scenario.obstacles
    assert isinstance(plane, Plane) and isinstance(sphere, Sphere)
    np.testing.assert_array_equal(plane.normal, [0, 0, 1])  # normalised
    assert plane.links == ("tool", "elbow", ("wrist_3", (0.1, 0.0, 0.0)))
    assert plane.radius == 0.02 and sphere.radius == 0.1 and sphere.link_radius == 0.0
    assert sphere.links == ("tool", 4)
    assert all(run.obstacles == scenario.obstacles for run in scenario.runs())
    assert parse_scenario(PUMA).obstacles == ()


@pytest.mark.parametrize(
    "table, message",
    [
        ('kind = "cube"', r"obstacle\[0\].kind = 'cube': expected one of 'plane', 'sphere'"),
        ('kind = "plane"\nnormal = [0.0, 0.0, 1.0]\nlinks = ["tool"]', r"obstacle\[0\].point is missing"),
        (
            'kind = "plane"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 0.0]\nlinks = ["tool"]',
            r"obstacle\[0\].normal = \[0.0, 0.0, 0.0\]: expected a non-zero vector",
        ),
        (
            'kind = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = -1.0\nlinks = ["tool"]',
            r"obstacle\[0\].radius = -1.0: expected a number >= 0",
        ),
        (
            'kind = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.1\nlinks = []',
            r"obstacle\[0\].links = \[\]: expected a non-empty list of links",
        ),
        (
            'kind = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.1\nlinks = ["tool", "elbw"]',
            r"obstacle\[0\].links\[1\] = 'elbw': expected a link of 'Puma 560': one of 'waist'",
        ),
        (
            'kind = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.1\nlinks = [6]',
            r"obstacle\[0\].links\[0\] = 6: expected a link of 'Puma 560'.* an index 0-5",
        ),
        (
            'kind = "sphere"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.1\nlinks = [{link = "tool"}]',
            r"obstacle\[0\].links\[0\] = \{'link': 'tool'\}: expected a joint name",
        ),
        (
            'kind = "plane"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nlinks = ["tool"]\ncenter = [1.0, 2.0, 3.0]',
            r"unknown key obstacle\[0\].center",
        ),
    ],
)
def test_bad_obstacle_tables_are_refused_naming_the_key(table, message):
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(PUMA + "[[obstacle]]\n" + table + "\n")


def test_min_clearance_is_the_smallest_tool_height_above_a_plane():
    """The tool point against a plane: its clearance is the height of the tool the plant recorded."""
    text = PUMA + '[[obstacle]]\nkind = "plane"\npoint = [0.0, 0.0, 0.25]\nnormal = [0.0, 0.0, 1.0]\n'
    text += 'links = ["tool"]\nradius = 0.01\n'
    text += '[[obstacle]]\nkind = "sphere"\ncenter = [0.5, 0.0, 0.2]\nradius = 0.05\nlinks = ["tool"]\n'
    (run,) = run_scenario(parse_scenario(text))
    tool = run.result.poses[:, :3, 3]  # the plant's own forward kinematics at each sample
    expected = [np.min(tool[:, 2] - 0.25) - 0.01, np.min(np.linalg.norm(tool - [0.5, 0, 0.2], axis=1)) - 0.05]
    np.testing.assert_allclose(run.summary["min_clearance_m"], expected, rtol=0, atol=1e-12)
    document = export.metrics_document([run], "obstacles")
    export.validate_metrics(json.loads(json.dumps(document)))
    assert "min_clearance_m" not in run_scenario(parse_scenario(PUMA))[0].summary


def test_inspect_shows_the_obstacles_and_their_clearance_at_the_start(tmp_path, capsys):
    from chasles.cli import main

    path = tmp_path / "obstacles.toml"
    path.write_text(PUMA + OBSTACLES)
    assert main(["inspect", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    plane, sphere = info["obstacles"]
    assert plane["kind"] == "plane" and plane["normal"] == [0.0, 0.0, 1.0]
    assert plane["links"] == ["tool", "elbow", ["wrist_3", [0.1, 0.0, 0.0]]]
    assert sphere["kind"] == "sphere" and sphere["links"] == ["tool", 4]
    # the tool point at the start, from the robot's forward kinematics, bounds each clearance from above
    scenario = parse_scenario(PUMA + OBSTACLES)
    from chasles.scenario.build import build_robot

    tool = build_robot(scenario.robot).fk(np.array(scenario.robot.q0))[:3, 3]
    assert plane["clearance_at_start_m"] <= tool[2] - 0.1 - 0.02 + 1e-12
    assert sphere["clearance_at_start_m"] <= np.linalg.norm(tool - [0.3, -0.5, 0.2]) - 0.1 + 1e-12
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "obstacle[0]: plane through [0.0, 0.0, 0.1]" in out and "obstacle[1]: sphere at" in out


@pytest.mark.slow
def test_the_path_figure_draws_the_planes_and_spheres(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from chasles.output import plot
    from chasles.output.obstacle_plot import draw_obstacles

    plane = Plane([0.1, 0.2, 0.3], [1.0, 1.0, 1.0], ["tool"])
    sphere = Sphere([0.4, -0.1, 0.5], 0.2, ["tool"])
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    scene = np.random.default_rng(0).uniform(-0.5, 0.5, size=(50, 3))
    corners, ball = draw_obstacles(ax, [plane, sphere], scene, [0.01, None])
    np.testing.assert_allclose((corners - plane.point) @ plane.normal, 0, atol=1e-12)  # on the plane
    sides = np.linalg.norm(np.diff(np.vstack([corners, corners[:1]]), axis=0), axis=1)
    np.testing.assert_allclose(sides, np.ptp(scene, axis=0).max(), rtol=1e-12)  # a square the scene's size
    np.testing.assert_allclose(np.linalg.norm(ball - sphere.center, axis=-1), 0.2, rtol=1e-12)  # on the sphere
    labels = ax.get_legend_handles_labels()[1]
    assert labels == ["obstacle[0]: plane, smallest clearance 10 mm", "obstacle[1]: sphere"]
    plt.close(fig)
    (run,) = run_scenario(parse_scenario(PUMA + OBSTACLES))
    assert len(run.obstacles) == 2 and len(run.summary["min_clearance_m"]) == 2
    out = plot.path_figure([run], tmp_path / "path.png", meshes=False)
    assert out.stat().st_size > 10_000


@pytest.mark.slow
def test_the_report_draws_the_obstacles_and_lists_their_clearance(tmp_path):
    pytest.importorskip("plotly")
    from chasles.output import report

    (run,) = run_scenario(parse_scenario(PUMA + OBSTACLES))
    fig = report.path3d_figure([run], meshes=False)
    shapes = [t for t in fig.data if t.name and t.name.startswith("obstacle[")]
    assert [t.name.split(",")[0] for t in shapes] == ["obstacle[0]: plane", "obstacle[1]: sphere"]
    plane, sphere = run.obstacles
    corners = np.stack([shapes[0].x, shapes[0].y, shapes[0].z], axis=1)
    np.testing.assert_allclose((corners - plane.point) @ plane.normal, 0, atol=2e-6)  # rounded to 1 um
    ball = np.stack([shapes[1].x, shapes[1].y, shapes[1].z], axis=1)
    np.testing.assert_allclose(np.linalg.norm(ball - sphere.center, axis=1), sphere.radius, atol=2e-6)
    page = report.write_html(tmp_path / "report.html", [run], PUMA + OBSTACLES, "obstacles", meshes=False)
    text = page.read_text(encoding="utf-8")
    assert "Smallest clearance of the links, per obstacle" in text
    first, second = run.summary["min_clearance_m"]
    assert f"{first:.4g}, {second:.4g}" in text
