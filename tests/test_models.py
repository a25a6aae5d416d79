"""Built-in robot models against their published DH tables and the Robotics Toolbox.

Oracles, all independent of chasles' product-of-exponentials code:

- a standalone DH forward kinematics written here from the published tables;
- a Lagrangian oracle built on it: the mass matrix
  ``sum_i m_i Jv_i' Jv_i + Jw_i' R_i I_i R_i' Jw_i`` and the gravity torque
  ``-sum_i m_i Jv_i' g``, with the link Jacobians by central differences of the
  DH chain and the inertial parameters re-typed here from the sources;
- numbers printed by the Robotics Toolbox for Python (roboticstoolbox-python
  1.5.0, spatialmath-python 1.1.x, numpy 2.4) for its ``Puma560`` model.
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import SerialRobot, dynamics
from chasles.model.inertia import check_inertia_matrix
from chasles.models import MODELS, available, by_name, puma560, puma560_akb, stanford_arm, ur5, with_payload

PI = np.pi
G = np.array([0.0, 0.0, -9.81])
PEDESTAL = 26.45 * 0.0254


# ----------------------------------------------------------- standalone DH
def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _tr(x, y, z):
    g = np.eye(4)
    g[:3, 3] = (x, y, z)
    return g


def dh_frames(table, q, modified=False, base=None):
    """Link frames of a DH chain. Rows (theta0, d, a, alpha, prismatic)."""
    frames, F = [], np.eye(4) if base is None else base
    for (theta0, d, a, alpha, prismatic), qi in zip(table, q, strict=True):
        theta, dd = (theta0, d + qi) if prismatic else (theta0 + qi, d)
        if modified:
            F = F @ _rx(alpha) @ _tr(a, 0, 0) @ _rz(theta) @ _tr(0, 0, dd)
        else:
            F = F @ _rz(theta) @ _tr(0, 0, dd) @ _tr(a, 0, 0) @ _rx(alpha)
        frames.append(F)
    return frames


def _skew_inv(W):
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def lagrangian_oracle(spec, q, h=1e-6):
    """Mass matrix and gravity torque from DH frames and link parameters."""
    n = len(q)
    frames = lambda x: dh_frames(spec["table"], x, spec.get("modified", False), spec.get("base", np.eye(4)))  # noqa: E731
    F0 = frames(q)
    A = np.diag(np.asarray(spec["armature"], float))
    tau = np.zeros(n)
    for i in range(n):
        Jv, Jw = np.zeros((3, n)), np.zeros((3, n))
        for j in range(n):
            dq = np.zeros(n)
            dq[j] = h
            Fp, Fm = frames(q + dq)[i], frames(q - dq)[i]
            Jv[:, j] = (Fp[:3, :3] @ spec["com"][i] + Fp[:3, 3] - Fm[:3, :3] @ spec["com"][i] - Fm[:3, 3]) / (2 * h)
            Jw[:, j] = _skew_inv((Fp[:3, :3] - Fm[:3, :3]) / (2 * h) @ F0[i][:3, :3].T)
        R = F0[i][:3, :3]
        Ixx, Iyy, Izz, Ixy, Iyz, Ixz = spec["inertia"][i]
        Ic = np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        m = spec["mass"][i]
        A += m * Jv.T @ Jv + Jw.T @ R @ Ic @ R.T @ Jw
        tau -= m * Jv.T @ G
    return A, tau


# ----------------------------------------------------- published tables
# Rows: (theta offset, d, a, alpha, prismatic). Inertia rows (Ixx, Iyy, Izz, Ixy, Iyz, Ixz).
GEAR = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
PUMA = {  # Corke & Armstrong-Helouvry 1994, as roboticstoolbox models/DH/Puma560.py (unmodified)
    "table": [
        (0, PEDESTAL, 0, PI / 2, False),
        (0, 0, 0.4318, 0, False),
        (0, 0.15005, 0.0203, -PI / 2, False),
        (0, 0.4318, 0, PI / 2, False),
        (0, 0, 0, -PI / 2, False),
        (0, 0, 0, 0, False),
    ],
    "mass": [0, 17.4, 4.8, 0.82, 0.34, 0.09],
    "com": np.array(
        [[0, 0, 0], [-0.3638, 0.006, 0.2275], [-0.0203, -0.0141, 0.070], [0, 0.019, 0], [0, 0, 0], [0, 0, 0.032]]
    ),
    "inertia": [
        [0, 0.35, 0, 0, 0, 0],
        [0.13, 0.524, 0.539, 0, 0, 0],
        [0.066, 0.086, 0.0125, 0, 0, 0],
        [1.8e-3, 1.3e-3, 1.8e-3, 0, 0, 0],
        [0.3e-3, 0.4e-3, 0.3e-3, 0, 0, 0],
        [0.15e-3, 0.15e-3, 0.04e-3, 0, 0, 0],
    ],
    "armature": GEAR**2 * np.array([200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6]),
}
AKB = {  # Armstrong, Khatib & Burdick 1986, as Robotics Toolbox for MATLAB mdl_puma560akb.m (unmodified)
    "table": [
        (0, 0, 0, 0, False),
        (0, 0.2435, 0, -PI / 2, False),
        (0, -0.0934, 0.4318, 0, False),
        (0, 0.4331, -0.0203, PI / 2, False),
        (0, 0, 0, -PI / 2, False),
        (0, 0, 0, PI / 2, False),
    ],
    "modified": True,
    "base": _tr(0, 0, PEDESTAL),
    "mass": [0, 17.4, 4.8, 0.82, 0.34, 0.09],
    "com": np.array([[0, 0, 0], [0.068, 0.006, -0.016], [0, -0.070, 0.014], [0, 0, -0.019], [0, 0, 0], [0, 0, 0.032]]),
    "inertia": [
        [0, 0, 0.35, 0, 0, 0],
        [0.13, 0.524, 0.539, 0, 0, 0],
        [0.066, 0.0125, 0.066, 0, 0, 0],
        [1.8e-3, 1.8e-3, 1.3e-3, 0, 0, 0],
        [0.3e-3, 0.3e-3, 0.4e-3, 0, 0, 0],
        [0.15e-3, 0.15e-3, 0.04e-3, 0, 0, 0],
    ],
    "armature": GEAR**2 * np.array([291e-6, 409e-6, 299e-6, 35e-6, 35e-6, 35e-6]),
}
AKB_OFFSET = np.array([PI, PI, PI, 0, 0, 0])  # theta_AKB = q + offset
AKB_TOOL = _rz(PI)


def _cyl(m, r, h, axis):
    d = np.full(3, m * (3 * r * r + h * h) / 12)
    d[axis] = m * r * r / 2
    return [*d, 0, 0, 0]


UR5_MASS = [3.7, 8.393, 2.33, 1.219, 1.219, 0.1879]
UR5 = {  # Universal Robots' DH & mass table (UR5 CB3); cylinders of ur_description physical_parameters.yaml
    "table": [
        (0, 0.089159, 0, PI / 2, False),
        (0, 0, -0.425, 0, False),
        (0, 0, -0.39225, 0, False),
        (0, 0.10915, 0, PI / 2, False),
        (0, 0.09465, 0, -PI / 2, False),
        (0, 0.0823, 0, 0, False),
    ],
    "mass": UR5_MASS,
    "com": np.array(
        [
            [0, -0.02561, 0.00193],
            [0.2125, 0, 0.11336],
            [0.15, 0, 0.0265],
            [0, -0.0018, 0.01634],
            [0, 0.0018, 0.01634],
            [0, 0, -0.001159],
        ]
    ),
    "inertia": [
        _cyl(3.7, 0.075, 0.178, 1),
        _cyl(8.393, 0.06, 0.425, 0),
        _cyl(2.33, 0.06, 0.39225, 0),
        _cyl(1.219, 0.06, 0.095, 1),
        _cyl(1.219, 0.06, 0.085, 1),
        _cyl(0.1879, 0.0375, 0.0305, 2),
    ],
    "armature": np.zeros(6),
}
STANFORD = {  # Robotics Toolbox for MATLAB mdl_stanford.m (Paul 1981), link-5 Izz raised to 0.0026
    "table": [
        (0, 0.412, 0, -PI / 2, False),
        (0, 0.154, 0, PI / 2, False),
        (-PI / 2, 0, 0, 0, True),
        (0, 0, 0, -PI / 2, False),
        (0, 0, 0, PI / 2, False),
        (0, 0.263, 0, 0, False),
    ],
    "mass": [9.29, 5.01, 4.25, 1.08, 0.630, 0.51],
    "com": np.array(
        [[0, 0.0175, -0.1105], [0, -1.054, 0], [0, 0, -6.447], [0, 0.092, -0.054], [0, 0.566, 0.003], [0, 0, 1.554]]
    ),
    "inertia": [
        [0.276, 0.255, 0.071, 0, 0, 0],
        [0.108, 0.018, 0.100, 0, 0, 0],
        [2.51, 2.51, 0.006, 0, 0, 0],
        [0.002, 0.001, 0.001, 0, 0, 0],
        [0.003, 0.0004, 0.0026, 0, 0, 0],
        [0.013, 0.013, 0.0003, 0, 0, 0],
    ],
    "armature": [0.953, 2.193, 0.782, 0.106, 0.097, 0.020],
}

# (model function, oracle spec, joint-space map q -> DH q, tool pose in the last DH frame)
CASES = {
    "puma560": (puma560, PUMA, lambda q: q, np.eye(4)),
    "puma560_akb": (puma560_akb, AKB, lambda q: q + AKB_OFFSET, AKB_TOOL),
    "ur5": (ur5, UR5, lambda q: q, np.eye(4)),
    "stanford_arm": (stanford_arm, STANFORD, lambda q: q, np.eye(4)),
}


def _random_q(robot, rng, k):
    lo = np.where(np.isfinite(robot.lower), robot.lower, -PI)
    hi = np.where(np.isfinite(robot.upper), robot.upper, PI)
    return rng.uniform(lo, hi, (k, robot.n))


# ---------------------------------------------------------------- kinematics
@pytest.mark.parametrize("name", sorted(CASES))
def test_fk_matches_published_dh_table(name):
    make, spec, to_dh, tool = CASES[name]
    robot = make()
    rng = np.random.default_rng(10)
    qs = [*robot.configurations.values(), *_random_q(robot, rng, 8)]
    for q in qs:
        expected = (
            dh_frames(spec["table"], to_dh(q), spec.get("modified", False), spec.get("base", np.eye(4)))[-1] @ tool
        )
        np.testing.assert_allclose(robot.fk(q), expected, atol=1e-12)


def test_puma560_fk_at_named_poses_published_values():
    robot = puma560()
    # Tool position, m: Robotics Toolbox 1.5.0 Puma560().fkine(q).t
    np.testing.assert_allclose(robot.fk(robot.configurations["qz"])[:3, 3], [0.4521, -0.15005, 1.10363], atol=1e-5)
    np.testing.assert_allclose(robot.fk(robot.configurations["qr"])[:3, 3], [0.0203, -0.15005, 1.53543], atol=1e-5)
    np.testing.assert_allclose(robot.fk(robot.configurations["qn"])[:3, 3], [0.5963031, -0.15005, 0.6574757], atol=1e-6)


def test_named_configurations_as_robotics_toolbox():
    robot = puma560()
    expected = {"qz": [0, 0, 0, 0, 0, 0], "qr": [0, PI / 2, -PI / 2, 0, 0, 0], "qs": [0, 0, -PI / 2, 0, 0, 0]}
    expected["qn"] = [0, PI / 4, -PI, 0, PI / 4, 0]
    assert set(robot.configurations) == set(expected)
    for key, q in expected.items():
        np.testing.assert_array_equal(robot.configurations[key], q)
        assert robot.within_limits(q)
    np.testing.assert_allclose(np.degrees(robot.lower), [-160, -45, -225, -110, -100, -266])
    np.testing.assert_allclose(np.degrees(robot.upper), [160, 225, 45, 170, 100, 266])


def test_akb_swaps_for_consensus_model():
    consensus, akb = puma560(), puma560_akb()
    rng = np.random.default_rng(11)
    for q in _random_q(consensus, rng, 20):
        a, b = consensus.fk(q), akb.fk(q)
        np.testing.assert_allclose(a[:3, :3], b[:3, :3], atol=1e-12)  # same tool axes for every q
        gap = np.linalg.norm(a[:3, 3] - b[:3, 3])
        assert 1e-4 < gap < 1.5e-3  # the two papers' measured lengths differ by about a millimetre
    assert set(akb.configurations) == set(consensus.configurations)
    np.testing.assert_array_equal(akb.lower, consensus.lower)
    np.testing.assert_array_equal(akb.upper, consensus.upper)
    # AKB's "ready" pose is [0 -pi/2 pi/2 0 0 0] in its own zeros: the arm points up in both.
    qr = consensus.configurations["qr"]
    assert akb.fk(qr)[2, 3] > PEDESTAL + 0.8


def test_ur5_limits_and_stanford_prismatic():
    robot = ur5()
    np.testing.assert_array_equal(robot.effort_limits, [150, 150, 150, 28, 28, 28])
    np.testing.assert_allclose(robot.upper, 2 * PI)
    np.testing.assert_allclose(robot.lower, -2 * PI)
    np.testing.assert_allclose(robot.velocity_limits, PI)
    stanford = stanford_arm()
    assert stanford.joint_types[2] == "prismatic"
    np.testing.assert_allclose([stanford.lower[2], stanford.upper[2]], [12 * 0.0254, 50 * 0.0254])
    q = np.array([0.1, -0.2, 0.5, 0.3, 0.2, 0.1])
    dq = np.array([0, 0, 0.1, 0, 0, 0])
    moved = stanford.fk(q + dq)[:3, 3] - stanford.fk(q)[:3, 3]
    assert np.linalg.norm(moved) == pytest.approx(0.1)  # a pure slide of 0.1 m


# ------------------------------------------------------------------ dynamics
# Robotics Toolbox for Python 1.5.0: p = roboticstoolbox.models.DH.Puma560();
# p.gravload(q) and p.inertia(q) for q = p.qz, p.qr, p.qn (N m; kg m^2).
RTB_GRAVLOAD = {
    "qz": [0.0, 37.48366665, 0.24892875, 0.0, 0.0, 0.0],
    "qr": [0.0, -0.77523525, 0.24892875, 0.0, 0.0, 0.0],
    "qn": [0.0, 31.63988037835712, 6.0351380230105125, 0.0, 0.0282528, 0.0],
}
RTB_INERTIA = {
    "qz": [
        [3.961126104267, -0.1626648105, -0.1389138105, 1.64e-3, -4.32144e-4, 4.0e-5],
        [-0.1626648105, 4.4566220955, 0.3727363235, 0.0, 1.885744e-3, 0.0],
        [-0.1389138105, 0.3727363235, 0.938652730438, 0.0, 1.885744e-3, 0.0],
        [1.64e-3, 0.0, 0.0, 0.19243062612368, 0.0, 4.0e-5],
        [-4.32144e-4, 1.885744e-3, 1.885744e-3, 0.0, 0.171348451657, 0.0],
        [4.0e-5, 0.0, 0.0, 4.0e-5, 0.0, 0.194104505668],
    ],
    "qr": [
        [2.337351052267, -0.829305154, -0.1389138105, 1.64e-3, -4.32144e-4, 4.0e-5],
        [-0.829305154, 5.2069480015, 0.7478992765, 0.0, 3.129328e-3, 0.0],
        [-0.1389138105, 0.7478992765, 0.938652730438, 0.0, 1.885744e-3, 0.0],
        [1.64e-3, 0.0, 0.0, 0.19243062612368, 0.0, 4.0e-5],
        [-4.32144e-4, 3.129328e-3, 1.885744e-3, 0.0, 0.171348451657, 0.0],
        [4.0e-5, 0.0, 0.0, 4.0e-5, 0.0, 0.194104505668],
    ],
    "qn": [
        [3.6593754121527899, -0.40436124604151863, 0.10061364777978392, -2.5169558280306028e-3, 0.0, 0.0],
        [-0.40436124604151863, 4.4137419336357899, 0.35089066495641474, 0.0, 2.3595130678948930e-3, 0.0],
        [0.10061364777978392, 0.35089066495641474, 0.93784157521503952, 0.0, 1.4801663885198014e-3, 0.0],
        [-2.5169558280306028e-3, 0.0, 0.0, 0.19253170612368001, 0.0, 2.8284271247461906e-5],
        [0.0, 2.3595130678948930e-3, 1.4801663885198014e-3, 0.0, 0.17134845165700002, 0.0],
        [0.0, 0.0, 0.0, 2.8284271247461906e-5, 0.0, 0.19410450566800005],
    ],
}


@pytest.mark.parametrize("pose", ["qz", "qr", "qn"])
def test_puma560_gravity_and_mass_matrix_match_robotics_toolbox(pose):
    robot = puma560()
    q = robot.configurations[pose]
    np.testing.assert_allclose(dynamics.gravity_torque(robot, q), RTB_GRAVLOAD[pose], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(dynamics.mass_matrix(robot, q), RTB_INERTIA[pose], rtol=1e-12, atol=1e-12)


def test_puma560_friction_matches_robotics_toolbox():
    robot = puma560()
    qd = np.array([0.5, -0.4, 0.3, -1.0, 1.5, -2.0])
    # Robotics Toolbox 1.5.0: p.friction(qd), p.friction(-qd), and
    # p.nofriction(coulomb=True, viscous=False).friction(qd) (viscous only).
    # The toolbox returns the friction torque acting on the joint (sign opposite to qd).
    rtb_qd = np.array(
        [-27.6322953839754, 11.45361245673, -8.28335939711166, 1.696660389697152, -1.3069315114031, 1.2368495065464]
    )
    rtb_minus = np.array(
        [30.1367393839754, -17.38343745673, 6.8332892971116586, -1.263252909697152, 1.6838080314031, -0.7353230665464]
    )
    rtb_viscous = np.array(
        [-2.9009108839754, 3.79874745673, -1.1941277971116597, 0.411645229697152, -0.6409245314031, 0.4316465065464]
    )
    np.testing.assert_allclose(robot.viscous * qd, -rtb_viscous, rtol=1e-12)
    # Symmetric Coulomb = mean of the two directions: our odd part equals the toolbox's.
    np.testing.assert_allclose(dynamics.friction_torque(robot, qd), -(rtb_qd - rtb_minus) / 2, rtol=1e-12)
    np.testing.assert_allclose(dynamics.friction_torque(robot, -qd), -dynamics.friction_torque(robot, qd))


def test_puma560_armature_is_reflected_motor_inertia():
    robot = puma560()
    np.testing.assert_allclose(robot.armature, GEAR**2 * [200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6])
    assert robot.armature[1] == pytest.approx(2.324814845)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_dynamics_match_lagrangian_oracle_from_published_parameters(name):
    make, spec, to_dh, _ = CASES[name]
    robot = make()
    rng = np.random.default_rng(12)
    for q in [*robot.configurations.values(), *_random_q(robot, rng, 3)]:
        A, tau = lagrangian_oracle(spec, to_dh(q))
        scale = np.max(np.abs(A))
        np.testing.assert_allclose(dynamics.mass_matrix(robot, q), A, atol=1e-7 * scale)
        np.testing.assert_allclose(dynamics.gravity_torque(robot, q), tau, atol=1e-7 * max(np.max(np.abs(tau)), 1.0))


def test_puma560_akb_gravity_matches_robotics_toolbox():
    robot = puma560_akb()
    # Robotics Toolbox 1.5.0: DHRobot of RevoluteMDH links from the mdl_puma560akb.m table
    # (base SE3(0, 0, 26.45 in), tool SE3.Rz(pi)), .gravload(q + [pi, pi, pi, 0, 0, 0]).
    expected = {
        "qz": [0.0, 37.4836667, 0.24892875, 0.0, 0.0, 0.0],
        "qr": [0.0, -0.77523525, 0.24892875, 0.0, 0.0, 0.0],
        "qn": [0.0, 31.4350044, 5.83026207, 0.0, 0.0282528, 0.0],
    }
    for pose, tau in expected.items():
        np.testing.assert_allclose(dynamics.gravity_torque(robot, robot.configurations[pose]), tau, atol=1e-6)
    assert not np.any(robot.viscous) and not np.any(robot.coulomb)


#: Moving-link masses of the models without a DH oracle in CASES, kg: fr3, franka_description's
#: fr3/inertials.yaml links 1-7 (as in its URDF).
PUBLISHED_MASSES = {
    "panda": [16.062132 + 0.73 + 0.03],  # franka_ros URDF links 1-7, hand, fingers
    "fr3": [2.9274653454, 2.9355370338, 2.2449013699, 2.6155955791, 2.3271207594, 1.8170376524, 0.6271432862],
}


@pytest.mark.parametrize("name", sorted(MODELS))
def test_physically_consistent(name):
    robot = by_name(name)
    assert robot.has_dynamics and robot.source
    for i, N in enumerate(robot.inertias):
        check_inertia_matrix(N, f"{name} link {i}")  # symmetric, positive mass, triangle inequality
    # the Panda has no DH case here (see tests/test_redundant.py): its URDF link masses, hand and fingers
    published = sum(CASES[name][1]["mass"]) if name in CASES else sum(PUBLISHED_MASSES[name])
    assert sum(N[3, 3] for N in robot.inertias) == pytest.approx(published, abs=2e-3)
    rng = np.random.default_rng(13)
    for q in _random_q(robot, rng, 5):
        assert np.all(np.linalg.eigvalsh(dynamics.mass_matrix(robot, q)) > 0)
    assert np.all(robot.armature >= 0) and np.all(robot.viscous >= 0) and np.all(robot.coulomb >= 0)


# ------------------------------------------------------------------- registry
def test_registry():
    names = [name for name, _ in available()]
    assert names == sorted(MODELS) == ["fr3", "panda", "puma560", "puma560_akb", "stanford_arm", "ur5"]
    assert all(isinstance(source, str) and source for _, source in available())
    assert isinstance(by_name("UR5"), SerialRobot)
    assert by_name("puma560-akb").name == "Puma 560 (AKB)"
    with pytest.raises(ValueError, match=r"unknown model 'kuka'.*panda, puma560, puma560_akb, stanford_arm, ur5"):
        by_name("kuka")


def test_models_are_fresh_immutable_robots():
    a, b = puma560(), puma560()
    assert a is not b
    with pytest.raises(ValueError):
        a.screws[0, 0] = 2.0


# -------------------------------------------------------------------- payload
def _point_jacobian(robot, q, p_tool, h=1e-6):
    """Linear-velocity Jacobian of a point fixed in the tool frame, by central differences."""
    J = np.zeros((3, robot.n))
    for j in range(robot.n):
        dq = np.zeros(robot.n)
        dq[j] = h
        J[:, j] = ((robot.fk(q + dq) @ [*p_tool, 1]) - (robot.fk(q - dq) @ [*p_tool, 1]))[:3] / (2 * h)
    return J


@pytest.mark.parametrize("make", [puma560, ur5, stanford_arm])
def test_point_payload_changes_gravity_by_minus_jt_mg(make):
    robot = make()
    mass, com = 2.5, np.array([0.02, -0.03, 0.12])
    loaded = with_payload(robot, mass, com)
    rng = np.random.default_rng(14)
    for q in _random_q(robot, rng, 4):
        Jp = _point_jacobian(robot, q, com)
        expected = -Jp.T @ (mass * G)
        change = dynamics.gravity_torque(loaded, q) - dynamics.gravity_torque(robot, q)
        np.testing.assert_allclose(change, expected, atol=1e-7)
        dA = dynamics.mass_matrix(loaded, q) - dynamics.mass_matrix(robot, q)
        np.testing.assert_allclose(dA, mass * Jp.T @ Jp, atol=1e-7)
    assert loaded.name == f"{robot.name} + 2.5 kg payload"
    np.testing.assert_array_equal(loaded.screws, robot.screws)


def test_payload_rotational_inertia_in_tool_axes():
    robot = ur5()
    inertia = np.diag([0.01, 0.02, 0.03])
    loaded = with_payload(robot, 1.0, [0, 0, 0], inertia)
    q = np.array([0.3, -1.0, 1.2, 0.4, -0.7, 0.9])
    # A body at the tool origin spinning about tool z: extra kinetic energy w' R I R' w / 2.
    R = robot.fk(q)[:3, :3]
    J = robot.joint_screws(q)
    qd = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    w = J[:3] @ qd
    extra = dynamics.kinetic_energy(loaded, q, qd) - dynamics.kinetic_energy(robot, q, qd)
    assert extra == pytest.approx(0.5 * w @ R @ inertia @ R.T @ w, rel=1e-12)
    assert extra == pytest.approx(0.5 * 0.03, rel=1e-12)  # wrist 3 turns about the tool z axis


def test_payload_errors():
    robot = puma560()
    with pytest.raises(ValueError, match=r"payload mass must be finite and >= 0 kg, at most 1e\+100, got -1"):
        with_payload(robot, -1.0, [0, 0, 0])
    with pytest.raises(ValueError, match=r"payload mass must be finite"):
        with_payload(robot, float("nan"), [0, 0, 0])
    with pytest.raises(ValueError, match=r"payload mass must be a number"):
        with_payload(robot, "heavy", [0, 0, 0])
    with pytest.raises(ValueError, match=r"payload com must be 3 finite numbers.*\[0.0, 0.1\]"):
        with_payload(robot, 1.0, [0.0, 0.1])
    with pytest.raises(ValueError, match=r"payload com must be 3 finite numbers"):
        with_payload(robot, 1.0, [0.0, np.inf, 0.0])
    with pytest.raises(ValueError, match=r"triangle inequality"):
        with_payload(robot, 1.0, [0, 0, 0], np.diag([0.01, 0.01, 0.05]))
    with pytest.raises(ValueError, match=r"mass 0 cannot have a non-zero rotational inertia"):
        with_payload(robot, 0.0, [0, 0, 0], np.eye(3))
    kinematic = SerialRobot.from_screws(robot.screws, robot.home_pose, name="bare")
    with pytest.raises(ValueError, match=r"'bare' has no link inertias"):
        with_payload(kinematic, 1.0, [0, 0, 0])
    same = with_payload(robot, 0.0, [0, 0, 0])
    np.testing.assert_array_equal(same.inertias, robot.inertias)
