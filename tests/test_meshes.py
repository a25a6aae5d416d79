"""Robot meshes (chasles.model.meshes): URDF visuals placed by chasles against Pinocchio's geometry placements.

Oracle: Pinocchio reads the same URDF with ``buildGeomFromUrdf`` (meshes
loaded by assimp, not trimesh), places each visual with
``updateGeometryPlacements`` at random ``q``; every vertex chasles places
with ``robot.link_poses(q)`` must coincide with one of Pinocchio's, and
vice versa. The meshes store float32 coordinates, so "coincide" is 1e-7 m
(float32 round-off at 1 m is 6e-8 m).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from chasles import models
from chasles.model import meshes
from chasles.urdf import load_urdf

from .conftest import robots_dir

VERTEX_TOL = 1e-7  # m


def pin_q(model, robot, q):
    import pinocchio as pin

    qp = pin.neutral(model)
    for i, name in enumerate(robot.joint_names):
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 2:
            qp[joint.idx_q : joint.idx_q + 2] = np.cos(q[i]), np.sin(q[i])
        else:
            qp[joint.idx_q] = q[i]
    return qp


@pytest.mark.slow
@pytest.mark.parametrize(
    ("urdf", "tip"),
    [
        ("ur_description/urdf/ur5_robot.urdf", "tool0"),
        ("panda_description/urdf/panda.urdf", "panda_hand"),
        ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    ],
)
def test_mesh_vertices_coincide_with_pinocchio_geometry_placements(urdf, tip):
    pin = pytest.importorskip("pinocchio")
    pytest.importorskip("trimesh")
    from scipy.spatial import cKDTree

    path = robots_dir() / urdf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the Panda's fingers are locked
        robot = load_urdf(path, tip_link=tip)
    parts = meshes.load_urdf_meshes(path, tip_link=tip, budget=None, robot=robot)
    assert parts.kind == "urdf"
    model = pin.buildModelFromUrdf(str(path))
    geom = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL, package_dirs=[str(robots_dir().parents[1])])
    data, gdata = model.createData(), pin.GeometryData(geom)
    assert len(geom.geometryObjects) == len(parts.parts)
    rng = np.random.default_rng(15)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        pin.forwardKinematics(model, data, pin_q(model, robot, q))
        pin.updateGeometryPlacements(model, data, geom, gdata)
        placed = parts.placed(robot, q)
        # Pinocchio names visual k of link L "L_k", in file order, as chasles keeps them.
        for k, (obj, (V, F, _), part) in enumerate(zip(geom.geometryObjects, placed, parts.parts, strict=True)):
            assert part.name.split(":")[0] == obj.name.rsplit("_", 1)[0]
            g = gdata.oMg[k].homogeneous
            np.testing.assert_array_equal(obj.meshScale, 1.0)  # scaled meshes are checked below
            W = np.asarray(obj.geometry.vertices()) @ g[:3, :3].T + g[:3, 3]
            assert len(V) == len(W) and F.max() < len(V)
            assert cKDTree(W).query(V)[0].max() < VERTEX_TOL, obj.name
            assert cKDTree(V).query(W)[0].max() < VERTEX_TOL, obj.name


@pytest.mark.slow
@pytest.mark.parametrize(
    ("urdf", "tip"),
    [
        ("panda_description/urdf/panda.urdf", "panda_hand"),
        ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector"),
    ],
)
def test_every_robot_keeps_to_the_budget(urdf, tip):
    pytest.importorskip("trimesh")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        parts = meshes.load_urdf_meshes(robots_dir() / urdf, tip_link=tip, budget=5000)
    assert 0.9 * 5000 <= parts.triangles <= 5000


@pytest.mark.slow
def test_decimation_keeps_to_the_budget_and_the_outline():
    pytest.importorskip("trimesh")
    path = robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    full = meshes.load_urdf_meshes(path, tip_link="tool0", budget=None)
    small = meshes.load_urdf_meshes(path, tip_link="tool0")
    assert full.triangles > 90000
    assert 0.9 * meshes.TRIANGLE_BUDGET <= small.triangles <= meshes.TRIANGLE_BUDGET
    for a, b in zip(full.parts, small.parts, strict=True):
        size = np.ptp(a.vertices, axis=0).max()
        # the decimated part keeps its bounding box to 5 % of its size (3.2 % achieved)
        np.testing.assert_allclose(b.vertices.min(0), a.vertices.min(0), atol=0.05 * size)
        np.testing.assert_allclose(b.vertices.max(0), a.vertices.max(0), atol=0.05 * size)


def test_package_map_and_relative_paths_resolve(tmp_path):
    (tmp_path / "pkgs/my_arm/meshes").mkdir(parents=True)
    (tmp_path / "robot").mkdir()
    urdf = tmp_path / "robot/arm.urdf"
    urdf.write_text("<robot name='x'/>")
    assert meshes.resolve_mesh_path("package://my_arm/meshes/a.stl", urdf, {"my_arm": tmp_path / "pkgs/my_arm"}) == (
        tmp_path / "pkgs/my_arm/meshes/a.stl"
    )
    assert meshes.resolve_mesh_path("../pkgs/b.stl", urdf) == tmp_path / "robot/../pkgs/b.stl"
    assert meshes.resolve_mesh_path("file:///abs/c.obj", urdf, allow_absolute=True) == Path("/abs/c.obj")


def test_missing_meshes_degrade_to_solids_with_one_warning(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text(
        """<robot name="two">
  <link name="base"><visual><geometry><mesh filename="package://nowhere/base.stl"/></geometry></visual></link>
  <link name="l1"><visual><geometry><mesh filename="meshes/l1.stl"/></geometry></visual></link>
  <link name="l2"><visual><origin xyz="0.1 0 0"/><geometry><box size="0.2 0.05 0.05"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>"""
    )
    robot = load_urdf(urdf, dynamics=False)
    with pytest.warns(UserWarning, match=r"2 mesh\(es\) could not be read.*base\.stl.*l1\.stl") as record:
        parts = meshes.load_urdf_meshes(urdf)
    assert len(record) == 1
    assert parts.kind == "mixed"
    assert {p.link for p in parts.parts} == {-1, 0, 1}
    # the box of l2 is placed by link 2's motion: its centre at home is (0.4, 0, 0); at q it is
    # the elbow (0.3 cos q1, 0.3 sin q1) plus 0.1 along the direction q1 + q2
    box = next(p for p in parts.parts if p.link == 1 and "box" in p.name)
    q = np.array([0.7, -1.1])
    V = parts.placed(robot, q)[parts.parts.index(box)][0]
    expected = 0.3 * np.array([np.cos(0.7), np.sin(0.7), 0]) + 0.1 * np.array([np.cos(-0.4), np.sin(-0.4), 0])
    np.testing.assert_allclose(V.mean(0), expected, atol=1e-12)


def test_link_solids_follow_the_joint_axes(rng):
    robot = models.by_name("puma560")
    parts = meshes.link_solids(robot)
    assert parts.kind == "solids" and {p.link for p in parts.parts} == set(range(-1, robot.n))
    q = rng.uniform(-2, 2, robot.n)
    J = robot.jacobian(q)
    placed = parts.placed(robot, q)
    for part, (V, _, _) in zip(parts.parts, placed, strict=True):
        if part.name.startswith("solid joint"):
            i = int(part.name.split()[-1]) - 1
            w, v = J[:3, i], J[3:, i]
            c = V[-2:].mean(0)  # the two cap centres: on the current axis of joint i
            np.testing.assert_allclose(np.cross(c, w), v, atol=1e-12)


@pytest.mark.slow
def test_robot_meshes_picks_urdf_meshes_or_solids():
    pytest.importorskip("trimesh")
    path = robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    assert meshes.robot_meshes(load_urdf(path, tip_link="tool0")).kind == "urdf"
    assert meshes.robot_meshes(models.by_name("ur5")).kind == "solids"
    with pytest.raises(ValueError, match="budget must be a positive"):
        meshes.load_urdf_meshes(path, tip_link="tool0", budget=0)
    with pytest.raises(TypeError, match="package_map must be a dict"):
        meshes.load_urdf_meshes(path, tip_link="tool0", package_map=["example-robot-data"])


def test_stl_and_obj_with_relative_paths_scale_and_origins_match_pinocchio(tmp_path):
    pin = pytest.importorskip("pinocchio")
    trimesh = pytest.importorskip("trimesh")
    import shutil

    from scipy.spatial import cKDTree

    (tmp_path / "meshes").mkdir()
    shutil.copy(robots_dir() / "ur_description/meshes/ur5/collision/forearm.stl", tmp_path / "meshes/forearm.stl")
    trimesh.creation.box(extents=[0.1, 0.04, 0.02]).export(tmp_path / "meshes/block.obj")
    urdf = tmp_path / "arm.urdf"
    inertial = (
        '<inertial><mass value="1"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3" ixy="0" ixz="0" iyz="0"/></inertial>'
    )
    urdf.write_text(
        f"""<robot name="meshy">
  <link name="base"/>
  <link name="l1">{inertial}
    <visual><origin xyz="0.1 0.02 -0.05" rpy="0.3 -0.7 1.1"/>
      <geometry><mesh filename="meshes/forearm.stl" scale="0.5 1.0 2.0"/></geometry></visual></link>
  <link name="l2">{inertial}
    <visual><origin xyz="0 0 0.2" rpy="1.2 0 0.4"/><geometry><mesh filename="meshes/block.obj"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.3" rpy="0.2 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/><origin xyz="0.4 0 0" rpy="0 0.5 0"/>
    <axis xyz="0 0 1"/></joint>
</robot>"""
    )
    robot = load_urdf(urdf)
    parts = meshes.load_urdf_meshes(urdf, budget=None, robot=robot)
    assert parts.kind == "urdf" and [p.link for p in parts.parts] == [0, 1]
    model = pin.buildModelFromUrdf(str(urdf))
    geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL, package_dirs=[str(tmp_path)])
    data, gdata = model.createData(), pin.GeometryData(geom)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, 2)
        pin.forwardKinematics(model, data, pin_q(model, robot, q))
        pin.updateGeometryPlacements(model, data, geom, gdata)
        for k, (V, _, _) in enumerate(parts.placed(robot, q)):
            obj = geom.geometryObjects[k]
            g = gdata.oMg[k].homogeneous
            W = np.asarray(obj.geometry.vertices()) @ g[:3, :3].T + g[:3, 3]  # the loader applied meshScale
            assert cKDTree(W).query(V)[0].max() < VERTEX_TOL and cKDTree(V).query(W)[0].max() < VERTEX_TOL
