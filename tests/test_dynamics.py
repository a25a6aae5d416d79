"""chasles.dynamics against its own definitions by finite differences and against physics (energy).

The comparisons with independent libraries are in test_pinocchio.py (Pinocchio), test_mujoco_plant.py
(MuJoCo) and test_models.py (the Robotics Toolbox's published values); here the tensor ``B`` is checked
against finite differences of ``A``, ``dA/dt - 2C`` for skew-symmetry, and simulated motions for
conservation (or loss) of energy.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from chasles import dynamics, se3
from chasles.models import puma560, stanford_arm

KINDS = ["RRRRRR", "RPHRHR", "PRRPRR"]


@pytest.mark.parametrize("kinds", KINDS)
def test_mass_matrix_derivatives_by_finite_differences(random_robot, kinds):
    rng = np.random.default_rng(11)
    robot = random_robot(rng, kinds=kinds)
    q = rng.uniform(-1, 1, robot.n)
    h = 1e-6
    fd = np.array(
        [
            (dynamics.mass_matrix(robot, q + h * e) - dynamics.mass_matrix(robot, q - h * e)) / (2 * h)
            for e in np.eye(robot.n)
        ]
    )
    dA = dynamics.mass_matrix_derivatives(robot, q)
    scale = np.max(np.abs(dynamics.mass_matrix(robot, q)))
    np.testing.assert_allclose(dA, fd, atol=1e-7 * scale)


@pytest.mark.parametrize("kinds", KINDS)
def test_coriolis_tensor_is_christoffel_first_kind_of_A(random_robot, kinds):
    """B_ijk = (dA_ij/dq_k + dA_ik/dq_j - dA_jk/dq_i) / 2, with dA by finite differences; symmetric in j, k."""
    rng = np.random.default_rng(12)
    robot = random_robot(rng, kinds=kinds)
    q = rng.uniform(-1, 1, robot.n)
    h = 1e-6
    dA = np.array(
        [
            (dynamics.mass_matrix(robot, q + h * e) - dynamics.mass_matrix(robot, q - h * e)) / (2 * h)
            for e in np.eye(robot.n)
        ]
    )  # dA[k, i, j]
    expected = 0.5 * (np.einsum("kij->ijk", dA) + np.einsum("jik->ijk", dA) - np.einsum("ijk->ijk", dA))
    B = dynamics.coriolis_tensor(robot, q)
    scale = np.max(np.abs(dynamics.mass_matrix(robot, q)))
    np.testing.assert_allclose(B, expected, atol=1e-7 * scale)
    np.testing.assert_allclose(B, np.swapaxes(B, 1, 2), atol=1e-12 * scale)


@pytest.mark.parametrize("kinds", KINDS)
def test_coriolis_torque_equals_newton_euler(random_robot, kinds):
    rng = np.random.default_rng(13)
    robot = random_robot(rng, kinds=kinds)
    q, qd = rng.uniform(-1, 1, (2, robot.n))
    B = dynamics.coriolis_tensor(robot, q)
    rnea = dynamics.inverse_dynamics(robot, q, qd, np.zeros(robot.n), gravity=np.zeros(3), friction=False)
    np.testing.assert_allclose(np.einsum("ijk,j,k->i", B, qd, qd), rnea, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(dynamics.coriolis_matrix(robot, q, qd) @ qd, rnea, rtol=1e-10, atol=1e-10)


def test_dA_dt_minus_2C_is_skew(random_robot):
    rng = np.random.default_rng(14)
    robot = random_robot(rng, kinds="RPHRHR")
    q, qd = rng.uniform(-1, 1, (2, robot.n))
    # dA/dt along qd by a central difference of the mass matrix (not from
    # mass_matrix_derivatives, whose symmetric dA would make N skew for any C
    # with a matching symmetric part): the test fails if C is wrong.
    h = 1e-5
    Adot = (dynamics.mass_matrix(robot, q + h * qd) - dynamics.mass_matrix(robot, q - h * qd)) / (2 * h)
    N = Adot - 2 * dynamics.coriolis_matrix(robot, q, qd)
    np.testing.assert_allclose(N, -N.T, atol=1e-9 * np.max(np.abs(Adot)))  # achieved ~1e-10
    assert np.max(np.abs(N)) > 1e-3  # not trivially zero
    # And the central difference agrees with the analytic derivative used elsewhere.
    analytic = np.einsum("kij,k->ij", dynamics.mass_matrix_derivatives(robot, q), qd)
    np.testing.assert_allclose(analytic, Adot, atol=1e-9 * np.max(np.abs(Adot)))


def test_inverse_and_forward_dynamics_are_inverse(random_robot):
    rng = np.random.default_rng(15)
    robot = random_robot(rng, kinds="RPHRHR").replace(viscous=np.full(6, 0.3), coulomb=np.full(6, 0.2))
    q, qd, qdd = rng.uniform(-1, 1, (3, 6))
    wrench = rng.normal(size=6)
    tau = dynamics.inverse_dynamics(robot, q, qd, qdd, wrench=wrench)
    np.testing.assert_allclose(dynamics.forward_dynamics(robot, q, qd, tau, wrench=wrench), qdd, atol=1e-10)


def test_tool_wrench_enters_as_J_transpose(random_robot):
    rng = np.random.default_rng(16)
    robot = random_robot(rng, kinds="RRPRRR")
    q, qd, qdd = rng.uniform(-1, 1, (3, 6))
    w = rng.normal(size=6)
    delta = dynamics.inverse_dynamics(robot, q, qd, qdd, wrench=w) - dynamics.inverse_dynamics(robot, q, qd, qdd)
    np.testing.assert_allclose(delta, -robot.jacobian(q).T @ w, atol=1e-12)


@pytest.mark.slow
def test_batched_equals_single(random_robot):
    rng = np.random.default_rng(17)
    robot = random_robot(rng, kinds="RPHRHR").replace(viscous=np.full(6, 0.3), coulomb=np.full(6, 0.2))
    Q, QD, QDD = rng.uniform(-1, 1, (3, 5, 6))
    tau = dynamics.inverse_dynamics(robot, Q, QD, QDD)
    qdd = dynamics.forward_dynamics(robot, Q, QD, tau)
    A = dynamics.mass_matrix(robot, Q)
    for k in range(5):
        np.testing.assert_array_equal(tau[k], dynamics.inverse_dynamics(robot, Q[k], QD[k], QDD[k]))
        np.testing.assert_allclose(
            qdd[k], dynamics.forward_dynamics(robot, Q[k], QD[k], tau[k]), rtol=1e-14, atol=1e-13
        )
        np.testing.assert_array_equal(A[k], dynamics.mass_matrix(robot, Q[k]))


def _energy_run(robot, q0, qd0, T=1.0):
    def rhs(_t, x):
        return np.concatenate([x[6:], dynamics.forward_dynamics(robot, x[:6], x[6:], np.zeros(6), gravity=np.zeros(3))])

    sol = solve_ivp(
        rhs, (0, T), np.concatenate([q0, qd0]), method="DOP853", rtol=1e-11, atol=1e-12, t_eval=np.linspace(0, T, 21)
    )
    assert sol.success
    return np.array([dynamics.kinetic_energy(robot, x[:6], x[6:]) for x in sol.y.T])


@pytest.mark.parametrize("make", [puma560, stanford_arm])
def test_kinetic_energy_is_conserved_without_torque_friction_or_gravity(make):
    robot = make().replace(viscous=np.zeros(6), coulomb=np.zeros(6))
    rng = np.random.default_rng(18)
    E = _energy_run(robot, rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6))
    assert np.max(np.abs(E - E[0])) < 1e-8 * E[0]


def test_friction_dissipates_energy():
    robot = puma560()
    rng = np.random.default_rng(19)
    E = _energy_run(robot, rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), T=0.5)
    # dE/dt = -qd' (mu qd + coulomb tanh(qd / v)) <= 0; the arm comes to rest within the run.
    assert np.all(np.diff(E) <= 1e-12 * E[0])
    assert E[1] < 0.5 * E[0] and E[-1] < 1e-6 * E[0]


def test_gravity_torque_is_the_gradient_of_potential_energy():
    """C(q) = dU/dq with U = -sum_i m_i g . c_i(q), the links' centres of mass moved by link_poses."""
    robot = puma560()
    g = np.array([0.0, 0.0, -9.81])

    def potential(q):
        P = robot.link_poses(q)
        U = 0.0
        for N, Pi in zip(robot.inertias, P, strict=True):
            m = N[3, 3]
            c = se3.unskew(N[:3, 3:]) / m
            U -= m * g @ (Pi[:3, :3] @ c + Pi[:3, 3])
        return U

    q = np.array(robot.configurations["qn"]) + 0.1
    h = 1e-6
    grad = np.array([(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(6)])
    np.testing.assert_allclose(dynamics.gravity_torque(robot, q), grad, atol=1e-6)


def test_regularised_coulomb_friction():
    robot = puma560()
    v = robot.coulomb_velocity
    qd = np.array([0.5, -0.001, 0.0, 0.01, -2.0, 1e-5])
    expected = robot.viscous * qd + robot.coulomb * np.tanh(qd / v)
    np.testing.assert_allclose(dynamics.friction_torque(robot, qd), expected, rtol=1e-14)
    ideal = robot.replace(coulomb_velocity=np.zeros(6))
    np.testing.assert_allclose(dynamics.friction_torque(ideal, qd), robot.viscous * qd + robot.coulomb * np.sign(qd))


def test_bad_inputs_name_the_value():
    robot = puma560()
    with pytest.raises(ValueError, match=r"qd must have shape \(\.\.\., 6\)"):
        dynamics.inverse_dynamics(robot, np.zeros(6), np.zeros(5), np.zeros(6))
    with pytest.raises(ValueError, match="qdd must be finite"):
        dynamics.inverse_dynamics(robot, np.zeros(6), np.zeros(6), [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match=r"gravity must have shape \(3,\)"):
        dynamics.gravity_torque(robot, np.zeros(6), gravity=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="no link inertias"):
        dynamics.mass_matrix(robot.replace(inertias=None), np.zeros(6))
    with pytest.raises(ValueError, match="coulomb_velocity must be finite and non-negative"):
        robot.replace(coulomb_velocity=np.full(6, -1.0))


@pytest.mark.slow
@pytest.mark.parametrize("method", ["numpy", "compiled"])
def test_overflowing_rates_are_refused_naming_the_inputs(method):
    import warnings

    from chasles.errors import NonfiniteResultError

    robot = puma560()
    z, big = np.zeros(robot.n), np.full(robot.n, 1e300)
    calls = [
        lambda: dynamics.inverse_dynamics(robot, z, big, z, method=method),
        lambda: dynamics.forward_dynamics(robot, z, big, z, method=method),
        lambda: dynamics.regressor(robot, z, big, z, method=method),
        lambda: dynamics.payload_regressor(robot, z, big, z, method=method),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        for call in calls:
            with pytest.raises(NonfiniteResultError, match=r"the result overflows: .*qd = \[1e\+300"):
                call()
