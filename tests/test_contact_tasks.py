"""The contact laws on reduced tasks and arms with fewer than six joints (issue 24, item 1).

Oracle: Pinocchio's forward dynamics (ABA), frame Jacobian, its time variation, mass matrix (CRBA),
frame placement and SE(3) log; the closed loop in the task rows
``Lambda_T T (dV - dV_d) + D_T T u + K_T T x = w_ext,T`` is formed from those alone.
"""

import numpy as np
import pytest

import chasles
import chasles.plants
from chasles import models, paths
from chasles.control import HybridScrewController, ScrewImpedanceController
from chasles.errors import ArgumentError

from .conftest import PUMA_CIRCLE_SCENARIO, pinocchio_contact_samples

Q0 = np.array([0.1, -0.4, 0.3, 0.2, 0.5, -0.1])
K = np.diag([40.0, 60.0, 50.0, 1500.0, 2500.0, 2000.0])
D = np.diag([4.0, 5.0, 6.0, 150.0, 200.0, 250.0])
ROWS = {"position": [3, 4, 5], "position+axis": [0, 1, 3, 4, 5]}


def _arm(joints):
    """A frictionless Puma 560 (6 joints) or the same arm with its last joint locked (5 joints)."""
    robot = models.puma560()
    robot = robot.replace(viscous=np.zeros(robot.n), coulomb=np.zeros(robot.n))
    return robot if joints == 6 else robot.locked({5: Q0[5]})


def _task_terms(path, t, w, pin_terms, rows):
    """``Lambda_T^-1`` and, on the task's rows (tool axes), the error's acceleration, the error and its rate, and
    ``w_ext,T = Lambda_T J_T A^-1 J' w``. The error: the approach axis' tilt ``R' (a_d x a)`` (its rate
    ``R' (a x (da - da_d))``, acceleration ``R' (a x (dda - dda_d))``) and the tool point's offset ``R' (p - p_d)``
    (``R' (dp - dp_d)``, ``R' (ddp - ddp_d)``)."""
    J, A, g = pin_terms["J"], pin_terms["A"], pin_terms["g"]
    T = np.linalg.inv(chasles.se3.Ad(g))[rows]  # the tool-frame rows at the tool point
    Jt = T @ J
    inv_lambda = Jt @ np.linalg.solve(A, Jt.T)
    f_ext = np.linalg.solve(inv_lambda, Jt @ np.linalg.solve(A, J.T @ w))
    gd = path.pose(t)
    R, p, a, pd, ad = g[:3, :3], g[:3, 3], g[:3, 2], gd[:3, 3], gd[:3, 2]
    (w, v), (dw, dv) = np.split(pin_terms["V"], 2), np.split(pin_terms["dV"], 2)
    (wd, vd), (dwd, dvd) = np.split(path.twist(t), 2), np.split(path.twist_rate(t), 2)
    # the tool point and the approach axis (tool z), their rates and accelerations, from the twists
    dp, dpd, da, dad = v + np.cross(w, p), vd + np.cross(wd, pd), np.cross(w, a), np.cross(wd, ad)
    ddp, ddpd = dv + np.cross(dw, p) + np.cross(w, dp), dvd + np.cross(dwd, pd) + np.cross(wd, dpd)
    dda, ddad = np.cross(dw, a) + np.cross(w, da), np.cross(dwd, ad) + np.cross(wd, dad)
    error = np.concatenate([R.T @ np.cross(ad, a), R.T @ (p - pd)])
    rate = np.concatenate([R.T @ np.cross(a, da - dad), R.T @ (dp - dpd)])
    acceleration = np.concatenate([R.T @ np.cross(a, dda - ddad), R.T @ (ddp - ddpd)])
    return inv_lambda, acceleration[rows], error[rows], rate[rows], f_ext


def _path(robot):
    g0 = robot.fk(Q0[: robot.n])
    return paths.pose_to_pose(g0, g0 @ chasles.se3.exp([0.2, -0.1, 0.3, 0.05, 0.02, -0.04]), 2.0)


@pytest.mark.parametrize(
    ("joints", "task", "shaped"),
    [(6, "position", False), (6, "position", True), (5, "position+axis", False), (5, "position+axis", True)],
)
def test_impedance_on_a_reduced_task_obeys_its_task_equation(joints, task, shaped, tmp_path):
    """Lambda_T or M_T (T dV - T dV_d) + D_T u_T + K_T x_T = w_ext,T; the free rows of the wrench are zero."""
    robot = _arm(joints)
    path = _path(robot)
    M = np.diag([0.2] * 3 + [3.0] * 3)
    law = ScrewImpedanceController(robot, path, K, D, inertia=M if shaped else None, task=task)  # null space: posture
    rows = ROWS[task]
    free = [i for i in range(6) if i not in rows]
    rng = np.random.default_rng(241)
    for t, w, last, terms in pinocchio_contact_samples(robot, tmp_path, law, Q0[: robot.n], 4, rng):
        inv_lambda, dVT, xT, uT, f_ext = _task_terms(path, t, w, terms, rows)
        inertia = M[np.ix_(rows, rows)] if shaped else np.linalg.inv(inv_lambda)
        lhs = inertia @ dVT + D[np.ix_(rows, rows)] @ uT + K[np.ix_(rows, rows)] @ xT
        np.testing.assert_allclose(lhs, f_ext, rtol=0, atol=1e-11)  # 1.3e-12 measured
        body = chasles.se3.Ad(terms["g"]).T @ last["wrench"]  # the commanded wrench in the tool frame
        np.testing.assert_allclose(body[free], 0.0, rtol=0, atol=1e-12)  # 1.1e-13 measured


@pytest.mark.parametrize(("joints", "task"), [(6, "position"), (5, "position+axis")])
def test_hybrid_on_a_reduced_task_obeys_its_task_equation(joints, task, tmp_path):
    """Lambda_T (T dV - T dV_d) = F_c + w_ext,T, F_c = -P'K P' x_T - D_T u_T + P (F_d + kf e) at the first call."""
    robot = _arm(joints)
    path = _path(robot)
    law = HybridScrewController(robot, path, ["force_z", "force_x"], [10.0, -3.0], K, D, kf=0.5, task=task)
    rows = ROWS[task]
    force_rows = [rows.index(5), rows.index(3)]
    motion = [i for i in range(len(rows)) if i not in force_rows]
    Kt, Dt = K[np.ix_(rows, rows)], D[np.ix_(rows, rows)]
    rng = np.random.default_rng(242)
    for t, w, _, terms in pinocchio_contact_samples(robot, tmp_path, law, Q0[: robot.n], 3, rng):
        inv_lambda, dVT, xT, uT, f_ext = _task_terms(path, t, w, terms, rows)
        applied = -(chasles.se3.Ad(terms["g"]).T @ w)[[5, 3]]
        F = -Dt @ uT
        F[motion] -= Kt[np.ix_(motion, motion)] @ xT[motion]
        F[force_rows] += np.array([10.0, -3.0]) + 0.5 * (np.array([10.0, -3.0]) - applied)
        np.testing.assert_allclose(np.linalg.solve(inv_lambda, dVT), F + f_ext, rtol=0, atol=5e-12)  # 6.1e-13 measured


def test_a_five_joint_hybrid_law_presses_at_the_set_force_and_tracks_the_circle():
    """A spring wall 2 mm beyond a circle's plane, position+axis on five joints: 10 N, the tangential motion followed.

    Oracle: the wall's own force law (the law never sees the wall) and the path's geometry.
    """
    robot = models.puma560().locked({5: Q0[5]})
    q0 = Q0[:5]
    g0 = robot.fk(q0)
    normal, p0 = g0[:3, 2], g0[:3, 3]
    surface = p0 + 0.002 * normal

    def wall(q, qd):
        p = robot.fk(q)[:3, 3]
        force = -1e4 * max((p - surface) @ normal, 0.0) * normal
        return np.concatenate([np.cross(p, force), force])

    side = np.cross(normal, [1.0, 0.0, 0.0])
    path = paths.circle(g0, axis=normal, centre=p0 + 0.03 * side / np.linalg.norm(side), rate=1.0)
    law = HybridScrewController(robot, path, "force_z", 10.0, task="position+axis")
    plant = chasles.plants.RigidBodyPlant(robot, external_wrench=wall)
    result = chasles.simulate(plant, law, q0, law.joint_velocity(q0, path.twist(0)), 2.0)
    assert result.ok, result.message
    after = result.t > 1.0
    pressed = -result.wrench[after, 3:] @ normal
    assert np.sqrt(np.mean((pressed - 10.0) ** 2)) < 0.02  # 0.0028 N measured
    offsets = np.array([g[:3, 3] - path.pose(t)[:3, 3] for t, g in zip(result.t, result.poses, strict=True)])[after]
    assert np.abs(offsets - np.outer(offsets @ normal, normal)).max() < 5e-6  # 8.3e-7 m measured
    tilt = [np.arccos(min(1.0, g[:3, 2] @ path.pose(t)[:3, 2])) for t, g in zip(result.t, result.poses, strict=True)]
    assert max(np.array(tilt)[after]) < 2e-4  # 3.5e-5 rad measured
    assert (result.poses[-1][:3, 3] - surface) @ normal == pytest.approx(1e-3, rel=2e-4)  # 10 N / 1e4 N/m; 1.5e-5


@pytest.mark.parametrize(
    ("cls", "options"),
    [
        (ScrewImpedanceController, {}),
        (ScrewImpedanceController, {"inertia": (0.05, 5.0), "tank": True}),
        (HybridScrewController, {"tank": True}),
    ],
)
def test_a_reduced_task_gives_the_same_torque_by_every_method(cls, options):
    """The compiled twist step, numpy's and the tensor form agree on a reduced task (the Pinocchio tests hold each)."""
    robot = models.puma560()
    path = _path(robot)
    rng = np.random.default_rng(243)
    qd, w = rng.uniform(-0.5, 0.5, 6), rng.uniform(-5, 5, 6)
    torques = []
    for method in ("compiled", "numpy", "tensor"):
        law = cls(robot, path, task="position+axis", method=method, **options)
        law.observe_wrench(w)
        torques.append(law.torque(0.5, Q0, qd))
    np.testing.assert_allclose(torques[1], torques[0], rtol=0, atol=1e-13)  # 1.4e-14 N m measured
    np.testing.assert_allclose(torques[2], torques[0], rtol=0, atol=1e-13)  # 1.4e-14 N m measured


def test_a_force_direction_outside_the_task_is_refused():
    robot = _arm(5)
    with pytest.raises(ArgumentError, match=r"force_directions \['moment_z'\] are not in the task"):
        HybridScrewController(robot, _path(robot), ["force_z", "moment_z"], task="position+axis")


def test_a_five_joint_arm_refuses_the_full_task():
    robot = _arm(5)
    with pytest.raises(ArgumentError, match=r"task 'full' controls 6 directions.*only 5 joints"):
        ScrewImpedanceController(robot, _path(robot), task="full")


_SCENARIO = PUMA_CIRCLE_SCENARIO + "\n[[controller]]\n"


def test_the_scenario_keys_build_the_contact_laws_on_the_position_task():
    """``task = "position"`` reaches both laws; an impedance run on it is ok (the hybrid needs a measured wrench)."""
    from chasles.scenario import parse_scenario, run_scenario
    from chasles.scenario.laws import LAWS

    (spec,) = parse_scenario(_SCENARIO + 'law = "hybrid"\ntask = "position"\nforce = [5.0]\n').controllers
    assert spec.kwargs["task"] == "position"
    robot = models.puma560()
    law = LAWS["hybrid"].build(robot, _path(robot), {"task": "position", "force": 5.0})
    assert isinstance(law, HybridScrewController) and law.task_rows == (3, 4, 5)
    (run,) = run_scenario(parse_scenario(_SCENARIO + 'law = "impedance"\ntask = "position"\n'))
    assert run.status == "ok", run.message
