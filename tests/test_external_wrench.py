"""The external-wrench contract: RigidBodyPlant(external_wrench=...), result.wrench, observe_wrench."""

import numpy as np
import pytest

import chasles
from chasles import models
from chasles.errors import ArgumentError, ArgumentTypeError
from chasles.plants import RigidBodyPlant


class _Hold:
    """Gravity and a joint PD about q0: a law that records the wrenches it is given."""

    def __init__(self, robot, q0):
        self.model, self.q0, self.seen = robot, np.asarray(q0, float), []

    def observe_wrench(self, w):
        self.seen.append(np.array(w))

    def torque(self, t, q, qd):
        return chasles.dynamics.gravity_torque(self.model, q) - 50.0 * (q - self.q0) - 10.0 * qd


def _frictionless(robot):
    n = robot.n
    return robot.replace(viscous=np.zeros(n), coulomb=np.zeros(n))


def test_a_given_wrench_acts_as_jacobian_transpose_torque(tmp_path):
    """The pushed plant's forward dynamics is ABA with tau + J^T w: Pinocchio's ABA and Jacobian."""
    pin = pytest.importorskip("pinocchio")
    robot = _frictionless(models.puma560())
    path = tmp_path / "puma.urdf"
    chasles.urdf.to_urdf(robot, path)
    model = pin.buildModelFromUrdf(str(path))
    model.armature[:] = robot.armature
    data = model.createData()
    fid = model.getFrameId("tool")
    rng = np.random.default_rng(24)
    for _ in range(5):
        q, qd, tau, w = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-5, 5, 6), rng.uniform(-3, 3, 6)
        plant = RigidBodyPlant(robot, external_wrench=lambda q, qd, w=w: w)
        J = pin.computeFrameJacobian(model, data, q, fid, pin.WORLD)  # rows (v, omega)
        w_pin = np.concatenate([w[3:], w[:3]])  # (force, moment)
        expected = pin.aba(model, data, q, qd, tau + J.T @ w_pin)
        np.testing.assert_allclose(plant.acceleration(q, qd, tau), expected, rtol=1e-9, atol=1e-9)


def test_a_spring_wall_is_measured_and_fed_to_the_law():
    """A state-dependent push: result.wrench holds w(q, qd) at each sample, the law sees the same values."""
    robot = models.puma560()
    q0 = np.array([0.1, -0.4, 0.3, 0.2, 0.5, -0.1])

    def wall(q, qd):
        z = robot.fk(q)[2, 3]
        force = np.array([0.0, 0.0, 2000.0 * max(0.0, 0.40 - z)])  # pushes the tool up below z = 0.40 m
        p = robot.fk(q)[:3, 3]
        return np.concatenate([np.cross(p, force), force])  # moment about the base origin

    law = _Hold(robot, q0)
    result = chasles.simulate(RigidBodyPlant(robot, external_wrench=wall), law, q0, duration=0.2)
    assert result.ok, result.message
    assert result.wrench is not None and result.wrench.shape == (len(result.t), 6)
    expected = np.array([wall(q, qd) for q, qd in zip(result.q, result.qd, strict=True)])
    np.testing.assert_allclose(result.wrench, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.array(law.seen), expected[: len(law.seen)], rtol=1e-12, atol=1e-12)
    assert len(law.seen) == len(result.t)


def test_a_plant_without_a_wrench_records_none():
    robot = models.puma560()
    q0 = np.zeros(6)
    result = chasles.simulate(robot, _Hold(robot, q0), q0, duration=0.01)
    assert result.wrench is None


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        ([1.0, 2.0], ArgumentError, "6 finite numbers"),
        ([0, 0, 0, 0, 0, np.nan], ArgumentError, "6 finite numbers"),
        ("push", ArgumentTypeError, "callable"),
        (object(), ArgumentTypeError, "callable"),
    ],
)
def test_a_bad_wrench_is_refused(value, error, match):
    with pytest.raises(error, match=match):
        RigidBodyPlant(models.puma560(), external_wrench=value)


def test_continuous_control_cannot_feed_a_wrench():
    robot = models.puma560()
    plant = RigidBodyPlant(robot, external_wrench=np.zeros(6))
    with pytest.raises(ArgumentError, match="sampled loop"):
        chasles.simulate(plant, _Hold(robot, np.zeros(6)), np.zeros(6), duration=0.01, control_period=None)
