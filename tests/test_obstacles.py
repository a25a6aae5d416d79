"""Obstacles (planes, spheres) and the clearance rows of the links, against independent computations.

- positions: the points of each link are carried by Pinocchio's joint placements (the robot written to
  URDF by :func:`chasles.urdf.to_urdf`, read by ``pin.buildModelFromUrdf``), not by chasles' own
  kinematics; the clearance is then computed by hand: a plane's signed distance of each end, a sphere's
  distance to the segment as the bounded least-squares problem ``min |a + t (b - a) - c|``, ``0 <= t <= 1``
  (``scipy.optimize.lsq_linear``);
- rates: ``J`` and ``dJ_qd`` against central finite differences of ``d`` along
  ``q(t) = q + qd t + qdd t^2 / 2`` (``d'(0) = J qd``, ``d''(0) = J qdd + dJ_qd``);
- the compiled rows (``method="compiled"``, the kernel on :func:`pack_obstacles`' table) against these
  Python rows to 1e-12, and the batched :func:`clearances` against them;
- seeded random states on the PUMA 560 and the 7-joint Panda.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from chasles.algorithms.obstacles import (
    Plane,
    Sphere,
    clearance_labels,
    clearance_rows,
    clearances,
    joint_origins,
    link_geometry,
    pack_obstacles,
)
from chasles.errors import ArgumentError, ArgumentTypeError
from chasles.models import MODELS
from chasles.urdf import to_urdf

ROBOTS = ("puma560", "panda")


def obstacles_for(robot, rng):
    """A plane and a sphere against every link, the tool and a point on a middle link."""
    links = list(robot.joint_names) + ["tool", (robot.n // 2, rng.normal(size=3) * 0.2)]
    plane = Plane(rng.normal(size=3) * 0.3, rng.normal(size=3), links, radius=0.04)
    sphere = Sphere(rng.normal(size=3) * 0.3, 0.1, links, link_radius=0.02)
    return [plane, sphere]


def random_state(robot, rng):
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return rng.uniform(lo, hi), rng.normal(size=robot.n), rng.normal(size=robot.n)


@pytest.mark.parametrize("name", ROBOTS)
def test_clearance_matches_pinocchio_placements(name, tmp_path):
    pin = pytest.importorskip("pinocchio")
    robot = MODELS[name]()
    path = tmp_path / f"{name}.urdf"
    to_urdf(robot, path)
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    assert model.nq == robot.n, "every joint of these robots is limited (one coordinate in Pinocchio)"
    pin.forwardKinematics(model, data, np.zeros(robot.n))
    home = [data.oMi[i + 1].copy() for i in range(robot.n)]
    rng = np.random.default_rng(25)
    obstacles = obstacles_for(robot, rng)
    pairs = link_geometry(robot, obstacles)
    for _ in range(10):
        q, qd, _ = random_state(robot, rng)
        pin.forwardKinematics(model, data, q)

        def carried(body, x, _data=data):
            return (_data.oMi[body + 1] * home[body].inverse()).act(np.asarray(x, float))

        expected = []
        for k, body, a, b, _ in pairs:
            ob = obstacles[k]
            ends = [carried(body, a)] + ([] if b is None else [carried(body, b)])
            if isinstance(ob, Plane):
                expected += [ob.normal @ (x - ob.point) - ob.radius for x in ends]
                continue
            if len(ends) == 1:
                dist = np.linalg.norm(ends[0] - ob.center)
            else:
                seg = (ends[1] - ends[0])[:, None]
                t = lsq_linear(seg, ob.center - ends[0], bounds=(0.0, 1.0), method="bvls").x[0]
                dist = np.linalg.norm(ends[0] + t * seg[:, 0] - ob.center)
            expected.append(dist - ob.radius - ob.link_radius)
        d, _, _ = clearance_rows(robot, q, qd, obstacles)
        np.testing.assert_allclose(d, expected, rtol=0, atol=1e-12)


def clearance_along(robot, obstacles, q, qd, qdd, t):
    return clearance_rows(robot, q + qd * t + qdd * t * t / 2, qd + qdd * t, obstacles)[0]


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_rates_match_finite_differences(name):
    robot = MODELS[name]()
    rng = np.random.default_rng(7)
    obstacles = obstacles_for(robot, rng)
    h1, h2 = 1e-5, 1e-4  # steps of the first and second differences
    worst_first, worst_second = 0.0, 0.0
    for _ in range(15):
        q, qd, qdd = random_state(robot, rng)
        d, J, bias = clearance_rows(robot, q, qd, obstacles)
        dm, dp = (clearance_along(robot, obstacles, q, qd, qdd, t) for t in (-h1, h1))
        first = (dp - dm) / (2 * h1)
        dm, dp = (clearance_along(robot, obstacles, q, qd, qdd, t) for t in (-h2, h2))
        second = (dp - 2 * d + dm) / (h2 * h2)
        worst_first = max(worst_first, np.max(np.abs(first - J @ qd)))
        worst_second = max(worst_second, np.max(np.abs(second - (J @ qdd + bias))))
    # measured: 1.2e-9 and 4.1e-7 (the differences' own error); no sphere row meets a segment's end here
    assert worst_first < 1e-8, worst_first
    assert worst_second < 4e-6, worst_second


def test_capsule_against_a_plane_by_hand():
    """PUMA at home: the upper arm (shoulder joint's link) runs along x at the shoulder's height."""
    robot = MODELS["puma560"]()
    o = joint_origins(robot)
    plane = Plane([0, 0, 0.5], [0, 0, 3.0], ["shoulder", "tool"], radius=0.1)
    d, J, bias = clearance_rows(robot, np.zeros(6), np.zeros(6), plane)
    np.testing.assert_allclose(plane.normal, [0, 0, 1])
    np.testing.assert_allclose(d, [o[1, 2] - 0.6, o[2, 2] - 0.6, o[6, 2] - 0.6], atol=1e-12)
    np.testing.assert_allclose(bias, 0, atol=1e-12)
    assert J.shape == (3, 6)
    assert clearance_labels(robot, plane) == [(0, "shoulder", 0), (0, "shoulder", 1), (0, "tool", None)]


def test_point_on_the_tool_and_a_sphere_by_hand():
    robot = MODELS["panda"]()
    tip = robot.home_pose @ np.array([0, 0, 0.1, 1.0])
    sphere = Sphere([0.3, 0.0, 0.5], 0.05, [("tool", tip[:3])], link_radius=0.01)
    q = np.zeros(7)
    d, _, _ = clearance_rows(robot, q, np.zeros(7), sphere)
    np.testing.assert_allclose(d, [np.linalg.norm(tip[:3] - [0.3, 0, 0.5]) - 0.06], atol=1e-12)


def test_bad_obstacles_are_refused():
    with pytest.raises(ArgumentError, match=r"Plane.normal must be a nonzero"):
        Plane([0, 0, 0], [0, 0, 0], ["tool"])
    with pytest.raises(ArgumentError, match=r"Plane.radius must be >= 0"):
        Plane([0, 0, 0], [0, 0, 1], ["tool"], radius=-1)
    with pytest.raises(ArgumentError, match=r"Sphere.center must be finite"):
        Sphere([0, np.nan, 0], 0.1, ["tool"])
    with pytest.raises(ArgumentError, match=r"Sphere.links is empty"):
        Sphere([0, 0, 0], 0.1, [])
    with pytest.raises(ArgumentTypeError, match=r"Plane.links must be a list"):
        Plane([0, 0, 0], [0, 0, 1], "tool")
    with pytest.raises(ArgumentTypeError, match=r"Plane.links\[1\] must be a joint name"):
        Plane([0, 0, 0], [0, 0, 1], ["tool", 1.5])
    robot = MODELS["puma560"]()
    with pytest.raises(ArgumentError, match=r"obstacles\[0\].links\[0\]: no link 'elbw' in"):
        clearance_rows(robot, np.zeros(6), np.zeros(6), [Plane([0, 0, 0], [0, 0, 1], ["elbw"])])
    with pytest.raises(ArgumentError, match=r"link index 6 is out of range"):
        clearance_rows(robot, np.zeros(6), np.zeros(6), [Sphere([0, 0, 0], 0.1, [6])])


@pytest.mark.parametrize("name", ROBOTS)
def test_compiled_rows_equal_the_python_rows(name):
    robot = MODELS[name]()
    rng = np.random.default_rng(3)
    obstacles = obstacles_for(robot, rng)
    table = pack_obstacles(robot, obstacles)
    assert table.shape[0] == len(clearance_labels(robot, obstacles))
    qs = []
    for _ in range(20):
        q, qd, _ = random_state(robot, rng)
        qs.append(q)
        expected = clearance_rows(robot, q, qd, obstacles)
        actual = clearance_rows(robot, q, qd, obstacles, method="compiled")
        for a, e, what in zip(actual, expected, ("d", "J", "dJ_qd"), strict=True):
            np.testing.assert_allclose(a, e, rtol=0, atol=1e-12, err_msg=what)
    stacked = clearances(robot, np.array(qs), obstacles)
    rows = np.array([clearance_rows(robot, q, np.zeros(robot.n), obstacles)[0] for q in qs])
    np.testing.assert_allclose(stacked, rows, rtol=0, atol=1e-12)
