"""Kinematics and dynamics of URDF robots against Pinocchio.

Robots: the UR5 and the Franka Panda of the package example-robot-data
(the Panda to its hand, with the two finger joints locked at zero: by
chasles with a warning, by Pinocchio with ``buildReducedModel``), and random
revolute/prismatic robots written by :func:`chasles.urdf.to_urdf`; when
``chasles.model.library.MODELS`` exists, every built-in model written the same way.

Conversions between the two libraries, on 20+ seeded random states each:

- base frame: Pinocchio's world frame is the frame of the URDF root link,
  which is chasles' default ``base_link``; gravity is ``(0, 0, -9.81)`` in
  both;
- configuration: a continuous joint has ``nq = 2`` in Pinocchio,
  ``(cos q, sin q)``; every other joint one coordinate. Velocities,
  accelerations and torques have one entry per joint in both, in chain order;
- Jacobian: ``getFrameJacobian(..., pin.WORLD)`` is the spatial Jacobian
  (twists in the world frame, linear part the velocity of the point at the
  world origin), in the order ``(v, omega)``; chasles' is ``(omega, v)``, so
  the rows are swapped. (``LOCAL_WORLD_ALIGNED`` would give the velocity of
  the frame's origin instead.)
- mass matrix: ``pin.crba`` fills the upper triangle only; it is symmetrised;
- armature: random values are set in both (``model.armature``; Pinocchio's
  crba, rnea and aba include it);
- friction: Pinocchio's rnea and aba ignore ``model.damping`` and
  ``model.friction``, so chasles is called with ``friction=False``.

Every quantity agrees to 1e-9 relative (Frobenius norm).
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from chasles import SerialRobot, SpatialInertia, se3
from chasles import dynamics as dyn
from chasles.model.robot import METHODS
from chasles.models import MODELS
from chasles.urdf import load_urdf, to_urdf

from .conftest import robots_dir

pin = pytest.importorskip("pinocchio")

RTOL = 1e-9
N_STATES = 20


def assert_close(actual, expected, what: str):
    actual, expected = np.asarray(actual), np.asarray(expected)
    err = np.linalg.norm(actual - expected)
    scale = np.linalg.norm(expected)
    assert err <= RTOL * max(scale, 1e-12), f"{what}: |chasles - pinocchio| = {err:.3g}, |pinocchio| = {scale:.3g}"


def pin_configuration(model, q: np.ndarray) -> np.ndarray:
    """chasles' q (one angle per joint) as Pinocchio's q (cos, sin for continuous joints)."""
    out = np.empty(model.nq)
    for joint in model.joints[1:]:
        angle = q[joint.idx_v]
        if joint.nq == 2:
            out[joint.idx_q : joint.idx_q + 2] = np.cos(angle), np.sin(angle)
        else:
            out[joint.idx_q] = angle
    return out


def random_state(robot: SerialRobot, rng):
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    q = rng.uniform(lo, hi)
    return q, rng.normal(size=robot.n), rng.normal(size=robot.n), rng.normal(size=robot.n) * 10


def compare_with_pinocchio(robot: SerialRobot, model, frame: str, rng, n_states: int = N_STATES):
    """Check FK, Jacobian, mass matrix, ID, gravity and FD on random states."""
    assert model.nv == robot.n
    model.armature[:] = robot.armature
    data = model.createData()
    fid = model.getFrameId(frame)
    assert fid < model.nframes, f"no frame {frame!r} in the pinocchio model"
    for _ in range(n_states):
        q, qd, qdd, tau = random_state(robot, rng)
        qp = pin_configuration(model, q)
        pin.framesForwardKinematics(model, data, qp)
        J = pin.computeFrameJacobian(model, data, qp, fid, pin.WORLD)
        M = pin.crba(model, data, qp)
        M = np.triu(M) + np.triu(M, 1).T
        # Both the compiled kernels (the default) and the numpy reference
        # against Pinocchio: neither is checked only against the other.
        for method in METHODS:
            assert_close(robot.fk(q, method=method), data.oMf[fid].homogeneous, f"tool pose ({method})")
            assert_close(robot.jacobian(q, method=method), np.vstack([J[3:], J[:3]]), f"spatial Jacobian ({method})")
            assert_close(dyn.mass_matrix(robot, q, method=method), M, f"mass matrix ({method})")
            assert_close(
                dyn.inverse_dynamics(robot, q, qd, qdd, friction=False, method=method),
                pin.rnea(model, data, qp, qd, qdd),
                f"rnea ({method})",
            )
            assert_close(
                dyn.forward_dynamics(robot, q, qd, tau, friction=False, method=method),
                pin.aba(model, data, qp, qd, tau),
                f"aba ({method})",
            )
        assert_close(dyn.gravity_torque(robot, q), pin.computeGeneralizedGravity(model, data, qp), "gravity")


# --------------------------------------------------------- example-robot-data
def test_ur5_matches_pinocchio():
    path = robots_dir() / "ur_description/urdf/ur5_robot.urdf"
    robot = load_urdf(path, tip_link="tool0")
    assert robot.joint_names == (
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    )
    rng = np.random.default_rng(5)
    robot = robot.replace(armature=rng.uniform(0.0, 0.5, robot.n))
    compare_with_pinocchio(robot, pin.buildModelFromUrdf(str(path)), "tool0", rng)


@pytest.mark.parametrize(
    ("urdf", "tip", "locked"),
    [
        ("panda_description/urdf/panda.urdf", "panda_hand", ["panda_finger_joint1", "panda_finger_joint2"]),
        ("z1_description/urdf/z1.urdf", "link06", ["jointGripper"]),
    ],
)
def test_arm_with_locked_gripper_matches_pinocchio(urdf, tip, locked):
    path = robots_dir() / urdf
    with pytest.warns(UserWarning, match="locked at zero") as record:
        robot = load_urdf(path, tip_link=tip)
    message = str(record[0].message)
    assert all(name in message for name in locked)
    full = pin.buildModelFromUrdf(str(path))
    model = pin.buildReducedModel(full, [full.getJointId(name) for name in locked], pin.neutral(full))
    assert robot.joint_names == tuple(model.names[1:])
    rng = np.random.default_rng(7)
    robot = robot.replace(armature=rng.uniform(0.0, 0.5, robot.n))
    compare_with_pinocchio(robot, model, tip, rng)


def test_panda_damping_is_read_as_viscous_friction():
    path = robots_dir() / "panda_description/urdf/panda.urdf"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        robot = load_urdf(path, tip_link="panda_hand")
    model = pin.buildModelFromUrdf(str(path))
    np.testing.assert_array_equal(robot.viscous, model.damping[: robot.n])
    np.testing.assert_array_equal(robot.coulomb, model.friction[: robot.n])
    np.testing.assert_array_equal(robot.lower, model.lowerPositionLimit[: robot.n])
    np.testing.assert_array_equal(robot.upper, model.upperPositionLimit[: robot.n])
    np.testing.assert_array_equal(robot.effort_limits, model.effortLimit[: robot.n])
    np.testing.assert_array_equal(robot.velocity_limits, model.velocityLimit[: robot.n])


@pytest.mark.parametrize("tip", ["link2", "tcp"])
def test_hand_beyond_tip_matches_pinocchio_merged_model(tip):
    """tests/data/hand.urdf: a hand on a fixed joint and a finger on a locked prismatic joint."""
    path = Path(__file__).parent / "data" / "hand.urdf"
    with pytest.warns(UserWarning, match="finger_joint"):
        robot = load_urdf(path, tip_link=tip)
    full = pin.buildModelFromUrdf(str(path))
    model = pin.buildReducedModel(full, [full.getJointId("finger_joint")], pin.neutral(full))
    rng = np.random.default_rng(3)
    compare_with_pinocchio(robot.replace(armature=[0.2, 0.1]), model, tip, rng)


# ------------------------------------------------------- robots from to_urdf
def random_robot(rng, n: int) -> SerialRobot:
    """A random revolute/prismatic robot with random inertias, limits, armature, friction."""
    kinds = ["prismatic" if rng.random() < 0.3 else "revolute" for _ in range(n)]
    kinds[0] = "revolute"
    screws = []
    for kind in kinds:
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        if kind == "prismatic":
            screws.append(np.concatenate([np.zeros(3), direction]))
        else:
            screws.append(se3.screw(direction, rng.normal(size=3) * 0.5))
    inertias = []
    for _ in range(n):
        # Ic = tr(S) I - S for a second moment S >= 0: always a valid rotational inertia.
        A = rng.normal(size=(3, 3)) * 0.1
        S = A @ A.T
        Ic = np.trace(S) * np.eye(3) - S
        inertias.append(SpatialInertia.from_mass_com_inertia(rng.uniform(0.5, 5), rng.normal(size=3) * 0.5, Ic))
    home = se3.exp(rng.normal(size=6))
    bounded = rng.random(n) < 0.5
    lower = np.where(bounded, -rng.uniform(0.5, 3, n), -np.inf)
    upper = np.where(bounded, rng.uniform(0.5, 3, n), np.inf)
    return SerialRobot.from_screws(
        screws,
        home,
        joint_types=kinds,
        inertias=inertias,
        armature=rng.uniform(0, 0.3, n),
        viscous=rng.uniform(0, 1, n),
        coulomb=rng.uniform(0, 1, n),
        lower=lower,
        upper=upper,
        velocity_limits=rng.uniform(1, 5, n),
        effort_limits=np.where(rng.random(n) < 0.5, rng.uniform(10, 100, n), np.inf),
        name="random",
    )


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
def test_random_robot_written_by_to_urdf_matches_pinocchio(seed, tmp_path):
    rng = np.random.default_rng(seed)
    robot = random_robot(rng, n=int(rng.integers(2, 8)))
    path = tmp_path / "random.urdf"
    to_urdf(robot, path)
    model = pin.buildModelFromUrdf(str(path))
    assert model.nv == robot.n
    np.testing.assert_array_equal(model.damping, robot.viscous)
    np.testing.assert_array_equal(model.friction, robot.coulomb)
    compare_with_pinocchio(robot, model, "tool", rng)


# ---------------------------------------------------------- built-in models
@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(MODELS))
def test_builtin_model_written_by_to_urdf_matches_pinocchio(name, tmp_path):
    entry = MODELS[name]
    robot = entry() if callable(entry) else entry
    if "helical" in robot.joint_types:
        pytest.skip(f"{name} has a helical joint, which URDF cannot describe")
    if not robot.has_dynamics:
        pytest.skip(f"{name} is a kinematic model (no link inertias)")
    path = tmp_path / f"{name}.urdf"
    to_urdf(robot, path)
    compare_with_pinocchio(robot, pin.buildModelFromUrdf(str(path)), "tool", np.random.default_rng(11))
