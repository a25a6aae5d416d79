"""The MuJoCo contact scenes: the wrench a plant measures against MuJoCo's own contact data and known
loads, the [scene] table, the contact metrics and verdicts, and screw tracking on a bolt 0.5 mm / 1 deg
off (the baseline a force law is compared against)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from chasles import SerialRobot, SpatialInertia
from chasles.errors import ArgumentError, ScenarioError
from chasles.model import library as models

mujoco = pytest.importorskip("mujoco")

from chasles.sim.plants import MujocoPlant  # noqa: E402
from chasles.sim.plants.scene_physics import twist_angle  # noqa: E402
from chasles.sim.plants.scenes import BoltScene, PlaneScene, tilted  # noqa: E402

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
UR5_DOWN = np.array([0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0])


def _slider(mass: float) -> SerialRobot:
    """One vertical slide carrying a point-like mass; the tool at the origin, z axis down."""
    link = SpatialInertia.from_mass_com_inertia(mass, [0, 0, 0], np.diag([1e-3, 1e-3, 1e-3]))
    home = np.diag([1.0, -1.0, -1.0, 1.0])  # tool z axis down, the tool point at the origin
    return SerialRobot.from_screws([np.array([0, 0, 0, 0, 0, 1.0])], home, inertias=[link])


def test_weight_resting_on_the_plane_is_the_measured_force():
    """A 2 kg slider rests on the plane under gravity: the surface carries its weight, m g up."""
    mass = 2.0
    plane = PlaneScene(point=(0.0, 0.0, -0.05), normal=(0, 0, 1), tip_radius=0.01)
    plant = MujocoPlant(_slider(mass), timestep=1e-3, substeps=4, scene=plane)
    plant.reset([-0.0495], [0.0])  # 0.5 mm above the surface
    for _ in range(600):
        plant.advance([0.0], 1e-3)
    w = plant.external_wrench()
    x = np.array([0.0, 0.0, plant.state()[0][0]])
    assert plant.measures_wrench
    np.testing.assert_allclose(w[3:], [0.0, 0.0, mass * 9.81], atol=1e-12, rtol=4e-9)  # measured 4e-10
    np.testing.assert_allclose(w[:3], np.cross(x, w[3:]), atol=1e-9)


def _pressing_ur5(depth: float) -> tuple[MujocoPlant, np.ndarray]:
    robot = models.by_name("ur5")
    g0 = robot.fk(UR5_DOWN)
    plane = PlaneScene(point=tuple(g0[:3, 3] + [0, 0, depth]), normal=(0, 0, 1), friction=0.5)
    return MujocoPlant(robot, timestep=1e-3, substeps=4, joint_limits=False, scene=plane), g0


def test_contact_wrench_maps_to_mujocos_constraint_torques():
    """J(q)^T w of the reported wrench (chasles' spatial Jacobian) is MuJoCo's own qfrc_constraint."""
    plant, _ = _pressing_ur5(depth=2e-4)  # the tip 0.2 mm into the surface
    rng = np.random.default_rng(3)
    plant.reset(UR5_DOWN, rng.normal(0, 0.05, 6))
    w = plant.external_wrench()
    assert w[5] > 1.0  # pressed: the surface pushes up
    mujoco.mj_forward(plant.model, plant.data)
    expected = plant.data.qfrc_constraint
    np.testing.assert_allclose(plant.robot.jacobian(UR5_DOWN).T @ w, expected, atol=4e-15 * np.abs(expected).max())


def test_known_pressed_force_is_measured():
    """Gravity compensated, the UR5 pushes 20 N down at the tool point onto the plane: the plane answers 20 N up."""
    plant, g0 = _pressing_ur5(depth=1e-4)
    x = g0[:3, 3]
    push = np.concatenate([np.cross(x, [0, 0, -20.0]), [0, 0, -20.0]])
    plant.reset(UR5_DOWN, np.zeros(6))
    for _ in range(400):
        q, qd = plant.state()
        damping = 0.2 * np.diag(plant.mass_matrix()) / 1e-3  # 0.2 of a joint's speed taken off per period
        tau = plant.bias_torque() + plant.robot.jacobian(q).T @ push - damping * qd
        plant.advance(tau, 1e-3)
    w = plant.external_wrench()
    # measured 2.3e-3 N: the friction rows' 50 ms time constant (scene_physics.FRICTION_TIMECONST) lets the
    # stuck tip creep (joints at 3e-5 rad/s), and the joint damper takes that much of the push
    np.testing.assert_allclose(w[3:], [0.0, 0.0, 20.0], atol=5e-3)


def _engaged_bolt(offset=(3e-4, 0.0, 0.0), tilt=0.5) -> tuple[MujocoPlant, BoltScene]:
    robot = models.by_name("ur5")
    g0 = robot.fk(UR5_DOWN)
    start = g0[:3, 3] + [0, 0, 5e-4]  # the nut 0.5 mm past the thread's start, 1 mm lead-in
    bolt = BoltScene(point=tuple(start), axis=(0, 0, -1), pitch=1.5e-3 / (2 * math.pi), length=3e-3, offset=offset,
                     tilt_deg=tilt)  # fmt: skip
    return MujocoPlant(robot, timestep=1e-3, substeps=4, joint_limits=False, scene=bolt), bolt


def test_thread_wrench_maps_to_mujocos_jacobian_of_the_applied_force():
    """The wrench reported and the force MuJoCo was given (xfrc_applied at the link's centre of mass) agree
    through MuJoCo's own Jacobian (mj_jac) and chasles' spatial Jacobian."""
    plant, _ = _engaged_bolt()
    rng = np.random.default_rng(5)
    plant.reset(UR5_DOWN, rng.normal(0, 0.02, 6))
    w = plant.external_wrench()
    assert plant.thread.engaged and np.linalg.norm(w[3:]) > 1.0
    m, d, body = plant.model, plant.data, plant._body
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jac(m, d, jacp, jacr, d.xipos[body], body)
    expected = jacp.T @ d.xfrc_applied[body, :3] + jacr.T @ d.xfrc_applied[body, 3:]
    np.testing.assert_allclose(plant.robot.jacobian(UR5_DOWN).T @ w, expected, atol=4e-15 * np.abs(expected).max())


def test_thread_radial_force_at_rest_is_the_stiffness_times_the_depth_into_the_lead_in():
    """At rest 0.5 mm into the thread, the 45 degree lead-in leaves clearance + 0.5 mm of room across the axis:
    0.8 mm off the axis the radial force is k_r (0.8 mm - room), by hand; 0.3 mm off (inside the room) it is 0."""
    plant, bolt = _engaged_bolt(offset=(8e-4, 0.0, 0.0), tilt=0.0)
    plant.reset(UR5_DOWN, np.zeros(6))
    w = plant.external_wrench()
    assert bolt.radial_room(5e-4) == pytest.approx(bolt.clearance + 5e-4, abs=1e-15)
    expected_x = bolt.radial_stiffness * (8e-4 - bolt.clearance - 5e-4)  # pushes the nut toward the axis (+x)
    np.testing.assert_allclose(w[3], expected_x, rtol=1e-9)
    assert abs(w[5]) < 1e-6 * expected_x  # no axial load at the phase where it engaged
    inside, _ = _engaged_bolt(offset=(3e-4, 0.0, 0.0), tilt=0.0)
    inside.reset(UR5_DOWN, np.zeros(6))
    assert inside.thread.engaged
    np.testing.assert_allclose(inside.external_wrench()[3:5], 0.0, atol=1e-9)


def test_bolt_engages_only_within_the_lead_ins_mouth():
    """The nut centre 1.2 mm off the axis (beyond clearance + 1 mm, where the lead-in begins) does not engage."""
    plant, bolt = _engaged_bolt(offset=(1.2e-3, 0.0, 0.0), tilt=0.0)
    assert bolt.capture_radius == pytest.approx(1e-3 + bolt.clearance)
    plant.reset(UR5_DOWN, np.zeros(6))
    assert not plant.thread.engaged
    np.testing.assert_allclose(plant.external_wrench(), 0.0)


def test_twist_angle_is_the_turn_about_the_axis():
    """A rotation about the axis by 0.3 rad, after a small swing: the twist is 0.3 rad (scipy's rotations)."""
    rng = np.random.default_rng(7)
    axis = tilted([0, 0, 1], 10.0)
    R0 = Rotation.from_rotvec(rng.normal(0, 1, 3)).as_matrix()
    R1 = Rotation.from_rotvec(0.3 * axis).as_matrix() @ R0
    assert twist_angle(R0, R1, axis) == pytest.approx(0.3, abs=1e-12)
    assert math.degrees(math.acos(tilted([0, 0, 1], 10.0) @ [0, 0, 1])) == pytest.approx(10.0)


def test_scenes_refuse_bad_values():
    with pytest.raises(ArgumentError, match=r"scene\.pitch"):
        BoltScene(pitch=0.0)
    with pytest.raises(ArgumentError, match=r"scene\.normal"):
        PlaneScene(normal=(0, 0, 0))
    with pytest.raises(ArgumentError, match=r"scene\.tip_radius"):
        PlaneScene(tip_radius=-1.0)


# ------------------------------------------------------------------ the [scene] table
def _scenario_text(scene: str, engine: str = "mujoco") -> str:
    text = (EXAMPLES / "bolt.toml").read_text()
    head = text[: text.index("[scene]")]
    tail = text[text.index("[[controller]]") :].replace('engine = "mujoco"', f'engine = "{engine}"')
    return head + scene + "\n" + tail


@pytest.mark.parametrize(
    "scene, engine, match",
    [
        ('[scene]\nkind = "bolt"\npitch = 0.001\nlength = 0.01\nwobble = 1', "mujoco", "unknown key scene.wobble"),
        ('[scene]\nkind = "nut"', "mujoco", "scene.kind"),
        ('[scene]\nkind = "bolt"\npitch = 0.0\nlength = 0.01', "mujoco", "scene.pitch"),
        ('[scene]\nkind = "bolt"\nlength = 0.01', "mujoco", "scene.pitch is missing"),
        ('[scene]\nkind = "plane"\nnormal = [0, 0, 0]', "mujoco", "scene.normal"),
        ('[scene]\nkind = "plane"', "chasles", "plant\\[0\\].engine"),
    ],
)
def test_scene_table_errors_name_the_key(scene, engine, match):
    from chasles.scenario.load import parse_scenario

    with pytest.raises(ScenarioError, match=match):
        parse_scenario(_scenario_text(scene, engine), "s.toml", EXAMPLES)


# ------------------------------------------------------------------ screw tracking on the bolt
def _tracking_run(scenario):
    """The example's screw-tracking run (the baseline; the hybrid law is the example's first controller)."""
    return next(spec for spec in scenario.runs() if spec.controller.label == "screw tracking")


@pytest.fixture(scope="module")
def bolt_run():
    from chasles.scenario import build
    from chasles.scenario.load import load_scenario
    from chasles.sim.closed_loop import simulate

    spec = _tracking_run(load_scenario(EXAMPLES / "bolt.toml"))
    prepared = build.prepare(spec)
    result = simulate(prepared.plant, prepared.controller, prepared.q0, prepared.qd0, **prepared.options)
    return prepared, result, build.finish(prepared, result)


@pytest.mark.slow
def test_screw_tracking_on_a_bolt_off_by_half_a_millimetre_loads_the_part(bolt_run):
    """The baseline: stiff screw tracking of the nominal helix runs the nut home on a bolt 0.5 mm and 1 deg
    away, and loads it: about 5 N across the axis, 2 N m of contact torque, 12 N of axial push."""
    prepared, result, run = bolt_run
    s = run.summary
    assert prepared.plant.scene.offset == (0.0005, 0.0, 0.0) and prepared.plant.scene.tilt_deg == 1.0
    assert run.status == "ok", run.message
    assert s["seated"] and 3.6 < s["seated_time_s"] < 4.1  # measured 3.86 s (2 rad/s)
    assert s["turns"] >= s["turns_to_seat"] == pytest.approx(1.0)
    assert 3.0 < s["lateral_force_peak_N"] < 8.0  # measured 4.96 N
    assert 1.0 < s["contact_torque_peak_Nm"] < 4.0  # measured 2.03 N m
    assert 8.0 < s["axial_force_rms_error_N"] < 16.0  # against 0 N: screw tracking sets no force (12.1 N)
    # the arm gave way to the bolt: its nut ended near the true axis, not on the nominal path
    assert s["axis_offset_peak_mm"] == pytest.approx(0.5, abs=0.01)  # it arrives where the path is
    assert s["axis_offset_final_mm"] < 0.1 and s["position_peak_mm"] > 0.4
    assert result.wrench.shape == (len(result.t), 6)


def test_a_wrench_limit_says_the_part_jammed(bolt_run):
    from chasles.sim.verdict import Tolerance, judge

    _, result, run = bolt_run
    jammed = judge(result, run.summary, run.robot, Tolerance(contact_torque_max_Nm=1.0))
    assert jammed.status == "jammed" and "before the nut seated" in jammed.message
    late = float(np.max(np.linalg.norm(result.wrench[:, 3:], axis=1)))  # the peak, after seating
    over = judge(result, run.summary, run.robot, Tolerance(contact_force_max_N=0.999 * late))
    assert over.status in ("jammed", "overloaded")
    assert judge(result, run.summary, run.robot, Tolerance(contact_force_max_N=1.001 * late)).status == "ok"


def test_wrench_columns_in_trajectory_csv(bolt_run, tmp_path):
    from chasles.output.export import read_trajectory_csv, write_runs_csv

    _, result, run = bolt_run
    out = write_runs_csv(tmp_path / "trajectory.csv", [replace(run)])
    table = read_trajectory_csv(out)
    names = [c for c in table if c.startswith(("moment_", "force_"))]
    assert names == ["moment_x", "moment_y", "moment_z", "force_x", "force_y", "force_z"]
    assert (
        (tmp_path / "trajectory.csv")
        .read_text()
        .splitlines()[0]
        .endswith("moment_z [N m],force_x [N],force_y [N],force_z [N]")
    )
    np.testing.assert_array_equal(np.asarray(table["force_z"], dtype=float), result.wrench[:, 5])


def test_screw_tracking_presses_on_a_plane_it_misplaces_within_the_friction_cone():
    """The helix onto a plane 2 mm from where the law thinks: the contact begins when the tool reaches the
    true surface (0.5 mm down at 1 mm/s), and the friction MuJoCo applies stays inside Coulomb's cone."""
    from chasles.scenario import build
    from chasles.scenario.load import load_scenario
    from chasles.sim.closed_loop import simulate

    p = build.prepare(_tracking_run(load_scenario(EXAMPLES / "plane.toml")))
    result = simulate(p.plant, p.controller, p.q0, p.qd0, **p.options)
    s = build.finish(p, result).summary
    assert s["first_contact_s"] == pytest.approx(0.5, abs=0.02)
    f = result.wrench[:, 3:]
    normal, lateral = f[:, 2], np.linalg.norm(f[:, :2], axis=1)
    touching = normal > 1.0
    assert touching.sum() > 500 and s["normal_force_mean_N"] > 5.0  # measured 9.3 N: pressed by the tracking law
    assert np.all(lateral[touching] <= p.plant.scene.friction * normal[touching] * (1 + 1e-6))
    assert 0 < s["tangential_error_peak_mm"] < 5.0 and s["tangential_error_rms_mm"] <= s["tangential_error_peak_mm"]


def test_a_plant_with_a_scene_pickles():
    import pickle

    plant, bolt = _engaged_bolt()
    copy = pickle.loads(pickle.dumps(plant))
    assert copy.scene == bolt and copy.measures_wrench
    np.testing.assert_array_equal(copy.state()[0], plant.state()[0])


def test_contact_metrics_validate_against_the_schema(bolt_run):
    jsonschema = pytest.importorskip("jsonschema")
    from chasles.output import export

    _, _, run = bolt_run
    document = export.metrics_document([run], "bolt")
    jsonschema.Draft202012Validator(export.metrics_schema()).validate(document)
    properties = export.metrics_schema()["$defs"]["run"]["properties"]
    contact = [k for k in document["runs"][0] if k.endswith(("_N", "_Nm")) or k in ("turns", "seated")]
    assert contact and all(k in properties for k in contact)


def test_wrench_figure_is_drawn(bolt_run, tmp_path):
    from chasles.output.contact_plot import wrench_figure

    _, _, run = bolt_run
    out = wrench_figure([run], tmp_path / "wrench.png")
    assert Path(out).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_tilt_turns_a_vertical_axis_toward_x():
    """1 deg on the axis (0, 0, -1): toward +x, by 1 deg (the angle and direction by hand)."""
    a = tilted([0, 0, -1], 1.0)
    np.testing.assert_allclose(a, [math.sin(math.radians(1.0)), 0.0, -math.cos(math.radians(1.0))], atol=1e-15)


class _PressDown:
    """Gravity compensated from MuJoCo's bias, 20 N down at the tool point, joint damping; records the wrenches."""

    def __init__(self, plant, x):
        self.plant, self.seen = plant, []
        self.push = np.concatenate([np.cross(x, [0, 0, -20.0]), [0, 0, -20.0]])

    def observe_wrench(self, w):
        self.seen.append(np.array(w))

    def torque(self, t, q, qd):
        damping = 0.2 * np.diag(self.plant.mass_matrix()) / 1e-3
        return self.plant.bias_torque() + self.plant.robot.jacobian(q).T @ self.push - damping * qd


def test_simulate_records_the_scene_wrench_and_feeds_it_to_the_law():
    """The contract of chasles.simulate with a MuJoCo scene: result.wrench and observe_wrench see the same
    wrench, which settles on the 20 N the law presses with."""
    import chasles

    plant, g0 = _pressing_ur5(depth=1e-4)
    law = _PressDown(plant, g0[:3, 3])
    result = chasles.simulate(plant, law, UR5_DOWN, duration=0.3)
    assert result.ok, result.message
    assert len(law.seen) == len(result.t) and result.wrench.shape == (len(result.t), 6)
    np.testing.assert_array_equal(np.array(law.seen), result.wrench)
    np.testing.assert_allclose(
        result.wrench[-1, 3:], [0.0, 0.0, 20.0], atol=5e-3
    )  # measured 2.3e-3 N (the creep above)


def test_sweep_run_ids_are_those_before_scenes_existed():
    """A sweep's table resumes by run id: without a scene or wrench limits the ids are those chasles gave
    before the scene and the wrench tolerances were added (eb1bbec5d8b82468 ... 0c384ab0d993ece4)."""
    from chasles.scenario.sweep import load_sweep

    plan = load_sweep(EXAMPLES / "sweep_small.toml").plan()
    assert (plan[0][0], plan[-1][0]) == ("eb1bbec5d8b82468", "0c384ab0d993ece4")


def test_scene_table_takes_the_threads_clearance():
    """``clearance`` (m) reaches the bolt; a negative one is refused, naming the key."""
    from chasles.errors import ScenarioError
    from chasles.scenario.scene_table import parse_scene

    table = {"kind": "bolt", "pitch": 2e-4, "length": 1e-3, "clearance": 5e-5}
    bolt = parse_scene(table, "test.toml")
    assert bolt.clearance == 5e-5 and bolt.radial_room(2e-3) == 5e-5 and bolt.radial_room(0.0) == 1e-3 + 5e-5
    with pytest.raises(ScenarioError, match=r"scene\.clearance"):
        parse_scene({**table, "clearance": -1e-5}, "test.toml")
