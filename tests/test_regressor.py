"""The joint-torque regressor: ``inverse_dynamics = Y theta``, against Pinocchio and the A, C, gravity terms.

Oracles: chasles' recursive Newton-Euler (itself checked against Pinocchio in
test_pinocchio.py), the explicit mass matrix and Christoffel Coriolis matrix
of :mod:`chasles.dynamics`, :func:`chasles.model.library.with_payload`, and
Pinocchio's ``computeJointTorqueRegressor`` (parameters in each joint frame,
inertia about the joint origin, order ``m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz``).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from chasles import SerialRobot, SpatialInertia, models, se3
from chasles import dynamics as dyn
from chasles.errors import ArgumentError
from chasles.model import inertia
from chasles.urdf import load_urdf

from .conftest import robots_dir

N_STATES = 10


URDFS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
}


def urdf_robot(name: str) -> SerialRobot:
    rel, tip = URDFS[name]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # the Panda's locked finger joints
        return load_urdf(robots_dir() / rel, tip_link=tip)


def all_robots():
    out = [(name, fn) for name, fn in models.MODELS.items()]
    out += [(name, lambda name=name: urdf_robot(name)) for name in URDFS]
    return out


def with_friction(robot: SerialRobot, rng) -> SerialRobot:
    return robot.replace(
        armature=rng.uniform(0.0, 0.5, robot.n),
        viscous=rng.uniform(0.0, 3.0, robot.n),
        coulomb=rng.uniform(0.0, 2.0, robot.n),
        coulomb_velocity=rng.choice([0.0, 0.05], robot.n),
    )


def states(robot, rng, count=N_STATES):
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, robot.n), rng.normal(size=robot.n), rng.normal(size=robot.n) * 5


def close(actual, expected, rtol=1e-12):
    scale = max(1.0, float(np.max(np.abs(expected))))
    err = float(np.max(np.abs(np.asarray(actual) - expected)))
    assert err <= rtol * scale, f"max error {err:.3g} at scale {scale:.3g}"


@pytest.mark.slow
@pytest.mark.parametrize(("name", "build"), all_robots(), ids=[n for n, _ in all_robots()])
@pytest.mark.parametrize("method", ["numpy", "compiled"])
def test_regressor_times_parameters_is_inverse_dynamics(name, build, method):
    rng = np.random.default_rng(11)
    robot = with_friction(build(), rng)
    theta = robot.inertial_parameters()
    full = robot.inertial_parameters(armature=True, friction=True)
    assert theta.shape == (10 * robot.n,) and full.shape == (13 * robot.n,)
    for q, qd, qdd in states(robot, rng):
        Y = dyn.regressor(robot, q, qd, qdd, method=method)
        assert Y.shape == (robot.n, 10 * robot.n)
        rigid = dyn.inverse_dynamics(robot, q, qd, qdd, friction=False) - robot.armature * qdd
        close(Y @ theta, rigid)
        Yf = dyn.regressor(robot, q, qd, qdd, armature=True, friction=True, method=method)
        close(Yf @ full, dyn.inverse_dynamics(robot, q, qd, qdd))


@pytest.mark.parametrize(("name", "build"), all_robots(), ids=[n for n, _ in all_robots()])
def test_slotine_li_regressor_is_A_qdr_plus_C_qr_plus_gravity(name, build):
    rng = np.random.default_rng(12)
    robot = build()
    theta = robot.inertial_parameters(armature=True)
    for q, qd, qdr in states(robot, rng, 5):
        qr = rng.normal(size=robot.n)
        A = dyn.mass_matrix(robot, q)
        C = dyn.coriolis_matrix(robot, q, qd)
        expected = A @ qdr + C @ qr + dyn.gravity_torque(robot, q)
        for method in ("numpy", "compiled"):
            Y = dyn.slotine_li_regressor(robot, q, qd, qr, qdr, armature=True, method=method)
            close(Y @ theta, expected)


@pytest.mark.parametrize(("name", "build"), all_robots(), ids=[n for n, _ in all_robots()])
def test_payload_block_is_the_payload_dynamics_in_the_tool_frame(name, build):
    rng = np.random.default_rng(13)
    robot = build()
    mass, com = 2.5, np.array([0.02, -0.03, 0.08])
    Ic = np.diag([0.01, 0.02, 0.025])
    loaded = models.with_payload(robot, mass, com, Ic)
    theta_p = inertia.parameters_from_inertia(SpatialInertia.from_mass_com_inertia(mass, com, Ic).matrix)
    np.testing.assert_allclose(theta_p[:4], [mass, *(mass * com)], rtol=1e-15)
    for q, qd, qdd in states(robot, rng, 5):
        extra = dyn.inverse_dynamics(loaded, q, qd, qdd) - dyn.inverse_dynamics(robot, q, qd, qdd)
        for method in ("numpy", "compiled"):
            close(dyn.payload_regressor(robot, q, qd, qdd, method=method) @ theta_p, extra)
        qr = rng.normal(size=robot.n)
        sl = dyn.slotine_li_regressor(robot, q, qd, qr, qdd, payload=True)
        extra_sl = dyn.slotine_li_regressor(loaded, q, qd, qr, qdd) @ loaded.inertial_parameters()
        extra_sl -= dyn.slotine_li_regressor(robot, q, qd, qr, qdd) @ robot.inertial_parameters()
        close(sl @ theta_p, extra_sl)


def test_compiled_equals_numpy_to_round_off_on_stacks():
    rng = np.random.default_rng(14)
    robot = models.stanford_arm()  # with a prismatic joint
    q, qd, qr, qdr = rng.normal(size=(4, 7, robot.n))
    for payload in (False, True):
        a = dyn.slotine_li_regressor(robot, q, qd, qr, qdr, payload=payload, method="numpy")
        b = dyn.slotine_li_regressor(robot, q, qd, qr, qdr, payload=payload, method="compiled")
        assert a.shape == b.shape == (7, robot.n, 10 if payload else 10 * robot.n)
        close(b, a, rtol=1e-13)


def test_parameters_round_trip_and_order():
    body = SpatialInertia.from_mass_com_inertia(
        3.0, [0.1, 0.2, 0.3], [[0.04, 0.001, 0.002], [0.001, 0.05, 0.003], [0.002, 0.003, 0.06]]
    )
    theta = inertia.parameters_from_inertia(body.matrix)
    c = np.array([0.1, 0.2, 0.3])
    Io = body.rotational_inertia + 3.0 * (c @ c * np.eye(3) - np.outer(c, c))  # parallel axes
    expected = [3.0, 0.3, 0.6, 0.9, Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]]
    np.testing.assert_allclose(theta, expected, rtol=1e-14)
    np.testing.assert_allclose(inertia.inertia_from_parameters(theta), body.matrix, rtol=0, atol=1e-15)
    assert inertia.PARAMETER_NAMES[4:] == ("Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def test_coulomb_columns_use_the_requested_regularisation():
    robot = models.ur5()
    q = np.zeros(6)
    qd = np.array([0.02, -0.02, 0.0, 1.0, -1.0, 0.005])
    Y = dyn.regressor(robot, q, qd, q, friction=True, coulomb_velocity=0.01)
    np.testing.assert_allclose(np.diag(Y[:, 60:66]), qd, rtol=1e-15)
    np.testing.assert_allclose(np.diag(Y[:, 66:72]), np.tanh(qd / 0.01), rtol=1e-15)
    Ys = dyn.regressor(robot, q, qd, q, friction=True)  # the robot's: 0, the sign
    np.testing.assert_array_equal(np.diag(Ys[:, 66:72]), np.sign(qd))


def test_bad_input_raises_naming_it():
    robot = models.puma560()
    z = np.zeros(6)
    with pytest.raises(ValueError, match=r"qdd must have shape \(\.\.\., 6\)"):
        dyn.regressor(robot, z, z, np.zeros(5))
    with pytest.raises(ValueError, match="qr must be finite"):
        dyn.slotine_li_regressor(robot, z, z, np.full(6, np.nan), z)
    with pytest.raises(ArgumentError, match=r"method must be one of \('compiled', 'numpy'\), got 'pin'"):
        dyn.regressor(robot, z, z, z, method="pin")
    with pytest.raises(ArgumentError, match="method must be one of"):
        dyn.payload_regressor(robot, z, z, z, method="fast")  # the old spelling
    with pytest.raises(ValueError, match="coulomb_velocity must be >= 0"):
        dyn.regressor(robot, z, z, z, friction=True, coulomb_velocity=-1.0)
    with pytest.raises(ValueError, match="no link inertias"):
        dyn.regressor(robot.replace(inertias=None), z, z, z)
    with pytest.raises(ValueError, match="no link inertias"):
        robot.replace(inertias=None).inertial_parameters()
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 10\)"):
        inertia.inertia_from_parameters(np.zeros(9))


# ------------------------------------------------------------------ Pinocchio
def _to_base_map(T: np.ndarray) -> np.ndarray:
    """L with theta_base = L theta_frame, for a body frame at pose T (q = 0) in the base."""
    A = se3.Ad_inv(T)
    cols = [inertia.parameters_from_inertia(A.T @ inertia.inertia_from_parameters(e) @ A) for e in np.eye(10)]
    return np.array(cols).T


@pytest.mark.parametrize("name", list(URDFS))
def test_regressor_equals_pinocchio_after_reframing(name):
    pin = pytest.importorskip("pinocchio")
    path = robots_dir() / URDFS[name][0]
    robot = urdf_robot(name)
    model = pin.buildModelFromUrdf(str(path))
    locked = [j for j in range(1, model.njoints) if model.names[j] not in robot.joint_names]
    if locked:
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
    assert tuple(model.names[1:]) == robot.joint_names
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    L = np.zeros((10 * robot.n, 10 * robot.n))
    for i in range(robot.n):
        L[10 * i : 10 * i + 10, 10 * i : 10 * i + 10] = _to_base_map(data.oMi[i + 1].homogeneous)
    rng = np.random.default_rng(15)
    for q, qd, qdd in states(robot, rng, 5):
        qp = np.empty(model.nq)
        for joint in model.joints[1:]:
            a = q[joint.idx_v]
            qp[joint.idx_q : joint.idx_q + joint.nq] = (np.cos(a), np.sin(a)) if joint.nq == 2 else a
        Y_pin = pin.computeJointTorqueRegressor(model, data, qp, qd, qdd)
        close(dyn.regressor(robot, q, qd, qdd) @ L, Y_pin, rtol=1e-12)
        # and pin's own parameters reproduce chasles' torque
        theta_pin = np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)])
        close(Y_pin @ theta_pin, dyn.regressor(robot, q, qd, qdd) @ robot.inertial_parameters())
