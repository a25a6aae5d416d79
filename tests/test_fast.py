"""The compiled fast path equals the readable numpy reference to round-off.

Oracles: chasles.model.robot / chasles.dynamics (verified against Pinocchio and
Modern Robotics in their own tests), numpy's SVD and solve, and a numpy RK4
written here around the reference forward dynamics.
"""

from __future__ import annotations

import gc
import subprocess
import sys
import weakref

import numpy as np
import pytest

from chasles import dynamics
from chasles._compiled import api as fast

KINDS = ["RPHRHR", "R", "PH", "HRPRRPH"]
RTOL = 1e-12


def _with_friction(robot, rng):
    n = robot.n
    return robot.replace(
        armature=rng.uniform(0.0, 0.5, n), viscous=rng.uniform(0.0, 2.0, n), coulomb=rng.uniform(0.1, 1.0, n)
    )


def _close(actual, expected, rtol=RTOL):
    """Equal to ``rtol`` relative to the size of the expected values."""
    expected = np.asarray(expected)
    scale = max(1.0, float(np.max(np.abs(expected)))) if expected.size else 1.0
    np.testing.assert_allclose(actual, expected, rtol=0, atol=rtol * scale)


@pytest.fixture(params=KINDS)
def robot(request, rng, random_robot):
    return _with_friction(random_robot(rng, request.param), rng)


def _states(rng, n, batch=()):
    return rng.normal(size=batch + (n,)), rng.normal(size=batch + (n,)) * 2.0, rng.normal(size=batch + (n,)) * 3.0


# ------------------------------------------------------------- kinematics
@pytest.mark.slow
def test_kinematics_equal_reference(robot, rng):
    q, qd, _ = _states(rng, robot.n, (7,))
    for k in range(q.shape[0]):
        _close(fast.fk(robot, q[k]), robot.fk(q[k], method="numpy"))
        _close(fast.jacobian(robot, q[k]), robot.jacobian(q[k], method="numpy"))
        _close(fast.jacobian_rate_qd(robot, q[k], qd[k]), robot.jacobian_rate(q[k], qd[k]) @ qd[k])
    _close(fast.fk(robot, q), robot.fk(q, method="numpy"))
    _close(fast.jacobian(robot, q), robot.jacobian(q, method="numpy"))
    _close(fast.jacobian_rate_qd(robot, q, qd), np.einsum("bij,bj->bi", robot.jacobian_rate(q, qd), qd))


def test_small_angles_use_the_series_like_the_reference(rng, random_robot):
    robot = random_robot(rng, "RHRH")
    q = np.array([0.0, 1e-5, -3e-4, 9.99e-4])
    _close(fast.fk(robot, q), robot.fk(q, method="numpy"))
    _close(fast.jacobian(robot, q), robot.jacobian(q, method="numpy"))


# --------------------------------------------------------------- dynamics
def test_inverse_dynamics_equals_reference(robot, rng):
    q, qd, qdd = _states(rng, robot.n, (6,))
    gravity = rng.normal(size=3) * 5.0
    wrench = rng.normal(size=(6, 6)) * 4.0
    for k in range(q.shape[0]):
        for friction in (True, False):
            expected = dynamics.inverse_dynamics(
                robot, q[k], qd[k], qdd[k], gravity=gravity, wrench=wrench[k], friction=friction, method="numpy"
            )
            _close(
                fast.inverse_dynamics(robot, q[k], qd[k], qdd[k], gravity=gravity, wrench=wrench[k], friction=friction),
                expected,
            )
        _close(
            fast.inverse_dynamics(robot, q[k], qd[k], qdd[k]),
            dynamics.inverse_dynamics(robot, q[k], qd[k], qdd[k], method="numpy"),
        )
    _close(
        fast.inverse_dynamics(robot, q, qd, qdd, gravity=gravity, wrench=wrench),
        dynamics.inverse_dynamics(robot, q, qd, qdd, gravity=gravity, wrench=wrench, method="numpy"),
    )


def test_coulomb_friction_sign_at_rest(rng, random_robot):
    robot = _with_friction(random_robot(rng, "RRP"), rng)
    q = rng.normal(size=3)
    qd = np.array([0.0, -0.5, 0.5])
    expected = dynamics.inverse_dynamics(robot, q, qd, np.zeros(3), method="numpy")
    _close(fast.inverse_dynamics(robot, q, qd, np.zeros(3)), expected)
    gravity_only = dynamics.inverse_dynamics(robot, q, qd, np.zeros(3), friction=False, method="numpy")
    assert fast.inverse_dynamics(robot, q, qd, np.zeros(3))[0] == pytest.approx(gravity_only[0], rel=1e-12)


def test_mass_matrix_equals_reference(robot, rng):
    q = rng.normal(size=(5, robot.n))
    for k in range(q.shape[0]):
        _close(fast.mass_matrix(robot, q[k]), dynamics.mass_matrix(robot, q[k], method="numpy"))
    A = fast.mass_matrix(robot, q)
    _close(A, dynamics.mass_matrix(robot, q, method="numpy"))
    np.testing.assert_array_equal(A, np.swapaxes(A, -1, -2))


def test_forward_dynamics_equals_reference(robot, rng):
    q, qd, tau = _states(rng, robot.n, (5,))
    wrench = rng.normal(size=6)
    gravity = np.array([0.3, -1.0, -9.0])
    for k in range(q.shape[0]):
        expected = dynamics.forward_dynamics(robot, q[k], qd[k], tau[k], gravity=gravity, wrench=wrench, method="numpy")
        _close(fast.forward_dynamics(robot, q[k], qd[k], tau[k], gravity=gravity, wrench=wrench), expected, 1e-11)
    _close(
        fast.forward_dynamics(robot, q, qd, tau, friction=False),
        dynamics.forward_dynamics(robot, q, qd, tau, friction=False, method="numpy"),
        1e-11,
    )


def test_forward_inverts_inverse_dynamics(robot, rng):
    q, qd, qdd = _states(rng, robot.n)
    tau = fast.inverse_dynamics(robot, q, qd, qdd)
    _close(fast.forward_dynamics(robot, q, qd, tau), qdd, 1e-10)


# ------------------------------------------------------ batches and shapes
@pytest.mark.slow
def test_batched_equals_single_bit_for_bit(robot, rng):
    q, qd, qdd = _states(rng, robot.n, (2, 3))
    wrench = rng.normal(size=(2, 3, 6))
    batched = {
        "fk": fast.fk(robot, q),
        "jacobian": fast.jacobian(robot, q),
        "jdot": fast.jacobian_rate_qd(robot, q, qd),
        "id": fast.inverse_dynamics(robot, q, qd, qdd, wrench=wrench),
        "mass": fast.mass_matrix(robot, q),
        "fd": fast.forward_dynamics(robot, q, qd, qdd, wrench=wrench),
        "rk4": np.stack(fast.rk4_step(robot, q, qd, qdd, 1e-3, substeps=2)),
    }
    for i in range(2):
        for j in range(3):
            s = (i, j)
            np.testing.assert_array_equal(batched["fk"][s], fast.fk(robot, q[s]))
            np.testing.assert_array_equal(batched["jacobian"][s], fast.jacobian(robot, q[s]))
            np.testing.assert_array_equal(batched["jdot"][s], fast.jacobian_rate_qd(robot, q[s], qd[s]))
            np.testing.assert_array_equal(
                batched["id"][s], fast.inverse_dynamics(robot, q[s], qd[s], qdd[s], wrench=wrench[s])
            )
            np.testing.assert_array_equal(batched["mass"][s], fast.mass_matrix(robot, q[s]))
            np.testing.assert_array_equal(
                batched["fd"][s], fast.forward_dynamics(robot, q[s], qd[s], qdd[s], wrench=wrench[s])
            )
            np.testing.assert_array_equal(
                batched["rk4"][:, i, j], np.stack(fast.rk4_step(robot, q[s], qd[s], qdd[s], 1e-3, substeps=2))
            )


def test_broadcasting_and_shapes(robot, rng):
    n = robot.n
    q = rng.normal(size=(4, n))
    qd, qdd = rng.normal(size=(2, n))
    tau = fast.inverse_dynamics(robot, q, qd, qdd, wrench=rng.normal(size=6))
    assert tau.shape == (4, n)
    np.testing.assert_array_equal(
        fast.inverse_dynamics(robot, q, qd, qdd)[2], fast.inverse_dynamics(robot, q[2], qd, qdd)
    )
    assert fast.fk(robot, np.zeros((0, n))).shape == (0, 4, 4)
    assert fast.mass_matrix(robot, q[None]).shape == (1, 4, n, n)
    assert fast.jacobian(robot, q.tolist()).shape == (4, 6, n)
    # non-contiguous, read-only and integer inputs are accepted
    view = np.asarray(np.broadcast_to(q[:, ::-1], (4, n)))
    _close(fast.fk(robot, view), robot.fk(view, method="numpy"))
    readonly = q[0].copy()
    readonly.setflags(write=False)
    _close(fast.fk(robot, readonly), robot.fk(readonly, method="numpy"))
    _close(fast.fk(robot, np.ones(n, dtype=int)), robot.fk(np.ones(n), method="numpy"))


# --------------------------------------------------------- twist control
def _reference_twist_control(robot, q, qd, rate, damping=0.0, friction=True):
    J = robot.jacobian(q, method="numpy")
    rhs = rate - robot.jacobian_rate(q, qd) @ qd
    if damping == 0.0:
        qdd = np.linalg.solve(J, rhs)
    else:
        qdd = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), rhs)
    return dynamics.inverse_dynamics(robot, q, qd, qdd, friction=friction, method="numpy"), np.linalg.svd(
        J, compute_uv=False
    )[-1]


@pytest.mark.slow
@pytest.mark.parametrize("kinds", ["RRRRRR", "RPHRHR"])
def test_twist_control_equals_reference(kinds, rng, random_robot):
    robot = _with_friction(random_robot(rng, kinds), rng)
    q, qd, _ = _states(rng, 6, (20,))
    rate = rng.normal(size=(20, 6))
    tau, sigma = fast.twist_control_torque(robot, q, qd, rate)
    assert tau.shape == (20, 6) and sigma.shape == (20,)
    for k in range(20):
        expected, sigma_expected = _reference_twist_control(robot, q[k], qd[k], rate[k])
        cond = np.linalg.cond(robot.jacobian(q[k], method="numpy"))
        _close(tau[k], expected, RTOL * cond)
        # sigma_min from the eigenvalues of J'J while well conditioned: relative error ~ eps * cond^2
        assert sigma[k] == pytest.approx(sigma_expected, rel=1e-10)
        one_tau, one_sigma = fast.twist_control_torque(robot, q[k], qd[k], rate[k])
        np.testing.assert_array_equal(one_tau, tau[k])
        assert one_sigma.shape == () and float(one_sigma) == sigma[k]


def test_twist_control_damped_least_squares(rng, random_robot):
    robot = _with_friction(random_robot(rng, "RRRRRR"), rng)
    q, qd, _ = _states(rng, 6)
    rate = rng.normal(size=6)
    for damping in (1e-3, 0.1, 2.0):
        tau, sigma = fast.twist_control_torque(robot, q, qd, rate, damping=damping, friction=False)
        expected, sigma_expected = _reference_twist_control(robot, q, qd, rate, damping, friction=False)
        _close(tau, expected, 1e-11)
        assert float(sigma) == pytest.approx(sigma_expected, rel=1e-10)


def test_twist_control_gives_the_commanded_twist_rate(rng, random_robot):
    robot = _with_friction(random_robot(rng, "RRRRRR"), rng)
    q, qd, _ = _states(rng, 6)
    rate = rng.normal(size=6)
    tau, _ = fast.twist_control_torque(robot, q, qd, rate)
    qdd = dynamics.forward_dynamics(robot, q, qd, tau, method="numpy")
    _close(robot.jacobian(q, method="numpy") @ qdd + robot.jacobian_rate(q, qd) @ qd, rate, 1e-10)


def test_sigma_min_near_and_at_a_singularity(puma_like_with_inertias, puma_q0):
    robot = puma_like_with_inertias
    for q5 in (1e-2, 1e-4, 1e-7):  # wrist singularity at q5 = 0: Jacobi on J keeps relative accuracy
        q = puma_q0.copy()
        q[4] = q5
        _, sigma = fast.twist_control_torque(robot, q, np.zeros(6), np.zeros(6))
        expected = np.linalg.svd(robot.jacobian(q, method="numpy"), compute_uv=False)[-1]
        assert float(sigma) == pytest.approx(expected, rel=1e-8)
    q = puma_q0.copy()
    q[4] = 0.0
    tau, sigma = fast.twist_control_torque(robot, q, np.zeros(6), np.ones(6) * 0.1, damping=0.05)
    assert float(sigma) < 1e-12
    assert np.all(np.isfinite(tau))


def test_twist_control_full_task_needs_six_joints_or_more(rng, random_robot):
    robot = random_robot(rng, "RRRRR")
    with pytest.raises(ValueError, match="has 5 joints, fewer than the 6 rows"):
        fast.twist_control_torque(robot, np.zeros(5), np.zeros(5), np.zeros(6))


# -------------------------------------------------------------------- RK4
def _reference_rk4(robot, q, qd, tau, dt, substeps):
    h = dt / substeps

    def f(x, v):
        return v, dynamics.forward_dynamics(robot, x, v, tau, method="numpy")

    for _ in range(substeps):
        k1 = f(q, qd)
        k2 = f(q + h / 2 * k1[0], qd + h / 2 * k1[1])
        k3 = f(q + h / 2 * k2[0], qd + h / 2 * k2[1])
        k4 = f(q + h * k3[0], qd + h * k3[1])
        q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return q, qd


def test_rk4_step_equals_reference(robot, rng):
    q, qd, tau = _states(rng, robot.n)
    for dt, substeps in ((1e-3, 1), (0.01, 3)):
        q_new, qd_new = fast.rk4_step(robot, q, qd, tau, dt, substeps=substeps)
        q_ref, qd_ref = _reference_rk4(robot, q, qd, tau, dt, substeps)
        _close(q_new, q_ref, 1e-11)
        _close(qd_new, qd_ref, 1e-11)


# -------------------------------------------------------------- validation
def test_bad_input_raises_value_error_naming_it(rng, random_robot):
    robot = random_robot(rng, "RRR")
    z = np.zeros(3)
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 3\) for this 3-joint robot, got shape \(4,\)"):
        fast.fk(robot, np.zeros(4))
    with pytest.raises(ValueError, match="q must be finite"):
        fast.jacobian(robot, [0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="qd must be finite"):
        fast.inverse_dynamics(robot, z, [np.inf, 0, 0], z)
    with pytest.raises(ValueError, match="tau must be finite"):
        fast.forward_dynamics(robot, np.zeros((2, 3)), z, [[0, 0, np.nan]] * 2)
    with pytest.raises(ValueError, match="gravity must be finite"):
        fast.inverse_dynamics(robot, z, z, z, gravity=[0, 0, np.nan])
    with pytest.raises(ValueError, match=r"gravity must have shape \(3,\)"):
        fast.inverse_dynamics(robot, z, z, z, gravity=[0, -9.81])
    with pytest.raises(ValueError, match="wrench must be finite"):
        fast.inverse_dynamics(robot, z, z, z, wrench=[0, 0, 0, 0, 0, np.nan])
    with pytest.raises(ValueError, match=r"wrench must have shape \(\.\.\., 6\)"):
        fast.inverse_dynamics(robot, z, z, z, wrench=np.zeros(3))
    with pytest.raises(ValueError, match="do not broadcast"):
        fast.inverse_dynamics(robot, np.zeros((2, 3)), np.zeros((3, 3)), z)
    with pytest.raises(ValueError, match="qdd must be an array of numbers"):
        fast.inverse_dynamics(robot, z, z, "fast")
    with pytest.raises(TypeError, match=r"robot must be a chasles\.SerialRobot"):
        fast.fk("puma", z)
    with pytest.raises(ValueError, match="has no link inertias"):
        fast.mass_matrix(random_robot(rng, "RR", inertias=False), np.zeros(2))
    with pytest.raises(ValueError, match="dt must be a positive finite time step"):
        fast.rk4_step(robot, z, z, z, 0.0)
    with pytest.raises(ValueError, match="substeps must be an integer >= 1"):
        fast.rk4_step(robot, z, z, z, 1e-3, substeps=0)
    six = random_robot(rng, "RRRRRR")
    with pytest.raises(ValueError, match="damping must be finite and non-negative"):
        fast.twist_control_torque(six, np.zeros(6), np.zeros(6), np.zeros(6), damping=-1.0)
    with pytest.raises(ValueError, match="twist_rate must be finite"):
        fast.twist_control_torque(six, np.zeros(6), np.zeros(6), [np.nan] * 6)


@pytest.mark.slow
def test_packing_is_cached_on_the_robot_and_released(rng, random_robot):
    robot = random_robot(rng, "RR")
    q = np.array([0.2, -0.1])
    fast.fk(robot, q)
    assert not hasattr(fast, "_PACKED")  # no module-level state (#17)
    packed = robot._fast_packed
    moved = robot.replace(home_pose=np.eye(4))
    assert not hasattr(moved, "_fast_packed")  # a changed robot is packed afresh
    _close(fast.fk(moved, q), moved.fk(q, method="numpy"))
    _close(fast.fk(robot, q), robot.fk(q, method="numpy"))
    assert robot._fast_packed is packed
    ref = weakref.ref(robot)
    del robot, moved, packed
    gc.collect()
    assert ref() is None  # the cache does not keep the robot alive


def test_import_chasles_does_not_import_numba():
    code = "import sys, chasles, chasles._compiled.api; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# ------------------------------------------------------------ declared layouts
def _declared_layouts():
    from chasles._compiled import adaptive_kernels, adaptive_layout, batch_kernels, kernels, law_kernels, law_layout

    return [
        law_layout.LAW,
        adaptive_layout.HEADER,
        adaptive_layout.BODY,
        adaptive_layout.TAIL,
        kernels.LINK,
        kernels.WORK,
        kernels.VECS,
        kernels.SVD,
        kernels.TASK,
        law_kernels.SCRATCH,
        batch_kernels.SUMMARY,
        adaptive_kernels.SCRATCH,
    ]


@pytest.mark.parametrize("counts", [1, 6, 7, 13])
def test_declared_layouts_tile_their_arrays(counts):
    """Every declared field lies in its array, fields overlap only as variants of an overlay, and together they
    cover the array from its first slot to its width with no slot left out."""
    from chasles._compiled.layout import at

    for layout in _declared_layouts():
        c = (counts,) * len(layout.over)
        spans = [(f.span(*c), f.variant, f.name) for f in layout.fields]
        first = spans[0][0].start
        width = at(layout.width, *c)
        covered = set()
        for i, (a, va, na) in enumerate(spans):
            assert first <= a.start <= a.stop <= width, (layout.name, na)
            covered.update(a)
            for b, vb, nb in spans[i + 1 :]:
                if va and vb and va != vb:
                    continue  # two variants of an overlay share their slots
                assert a.stop <= b.start or b.stop <= a.start, (layout.name, na, nb)
        assert covered == set(range(first, width)), layout.name


def test_a_line_that_binds_the_wrong_name_fails():
    from chasles._compiled.layout import Layout
    from chasles.errors import ArgumentError

    layout = Layout("test")
    A = layout.field("A", 2)
    B = layout.field("C")  # noqa: F841 - bound to the wrong name
    with pytest.raises(ArgumentError, match="C is bound to None, not 2"):
        layout.check({"A": A, "B": 2})


def test_the_twist_law_packs_through_the_declared_names():
    from chasles import models, paths
    from chasles._compiled import law_kernels as lk
    from chasles.control import GeodesicController, ScrewTrackingController

    robot = models.puma560()
    q = np.array(robot.configurations["qn"], dtype=float)
    path = paths.line(robot.fk(q), direction=[0.3, 0.2, -0.9], speed=0.1)
    ctrl = ScrewTrackingController(robot, path, 90.0, 19.0)
    ctrl.torque(0.0, q, np.zeros(6))
    law = ctrl._law
    assert law.shape == (lk.law_width(6),)
    assert law[lk.KIND] == lk.SCREW_PATH
    assert (law[lk.KP], law[lk.KV]) == (90.0, 19.0)
    np.testing.assert_array_equal(law[lk.GRAVITY : lk.GRAVITY + 3], ctrl.gravity)
    assert law[lk.THRESHOLD] == ctrl.threshold
    assert law[lk.TIMING] == lk.TIMING_CODES[path.timing]
    np.testing.assert_array_equal(law[lk.SCREW : lk.SCREW + 6], path.screw)
    np.testing.assert_array_equal(law[lk.START : lk.START + 12], path.start_pose[:3].ravel())
    np.testing.assert_array_equal(law[lk.GD : lk.GD + 12], path.pose(0.0)[:3].ravel())  # written by the step
    assert law[lk.SQUARE] == 1.0
    geodesic = GeodesicController(robot)
    geodesic.torque(0.0, q, np.zeros(6))
    assert geodesic._law[lk.KIND] == lk.AFFINE


def test_the_adaptive_law_packs_through_the_declared_names():
    from chasles import models, paths
    from chasles._compiled import adaptive_layout as ak
    from chasles._compiled.layout import at
    from chasles.control.adaptive import AdaptiveScrewTrackingController

    robot = models.puma560()
    q = np.array(robot.configurations["qn"], dtype=float)
    path = paths.line(robot.fk(q), direction=[0.3, 0.2, -0.9], speed=0.1)
    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0)
    ctrl._pack()
    law = ctrl._law
    n, m, nb = 6, int(law[ak.A_M]), int(law[ak.A_NB])
    assert (law[ak.A_N], law[ak.A_LAM], law[ak.A_K]) == (n, ctrl.lam, ctrl.k)
    assert law.shape == (at(ak.WIDTH, n, m, nb),)
    assert law[ak.A_PATH] == 1.0
    np.testing.assert_array_equal(law[ak.P_SCREW : ak.P_SCREW + 6], path.screw)
    o_screws, o_theta = at(ak.O_SCREWS, n, m, nb), at(ak.O_THETA, n, m, nb)
    np.testing.assert_array_equal(law[o_screws : o_screws + 6 * n], ctrl._screws.ravel())
    np.testing.assert_array_equal(law[o_theta : o_theta + m], ctrl._theta0)
    ob = at(ak.O_BODIES, n, m, nb)
    body = ctrl._bodies[0]
    assert (law[ob + ak.B_START], law[ob + ak.B_LENGTH]) == (body.start, body.length)
    np.testing.assert_array_equal(law[ob + ak.B_L : ob + ak.B_L + 100], body.L.ravel())
