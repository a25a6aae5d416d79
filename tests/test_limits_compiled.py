"""The compiled active step of the limits (issue 25, item 2) against the Python-assembled one.

Oracle: :func:`chasles.control.limits.python_active_step`, the step as it was assembled in Python
around the compiled rows and QP (the mass matrix, the tool-frame rows, the relaxation levels), on
seeded states where the limits act: the torques agree to round-off and the logs are the same.
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import paths, simulate
from chasles.algorithms.obstacles import Plane, Sphere
from chasles.control import Limits, ScrewTrackingController
from chasles.control import limits as limits_module
from chasles.model.library import panda

from .conftest import PANDA_HELIX_SCENARIO

QR = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
OBSTACLES = (
    Plane([0.0, 0.0, 0.75], [0.0, 0.0, -1.0], ["panda_joint4"]),
    Sphere([0.6, 0.0, 0.3], 0.05, ["panda_joint6", "tool"], link_radius=0.04),
)


def _case(kind):
    """(robot, law factory, q0) of a run into the elbow's limit: Panda (with obstacles), or six joints relaxed."""
    if kind.startswith("panda"):
        robot, joint, rate = panda(), 2, 0.3
        q0 = QR.copy()
    else:
        robot, joint, rate = panda().locked({"panda_joint3": 0.0}), 2, -0.3
        q0 = np.delete(QR, 2)
    q0[joint] = robot.upper[joint] - np.radians(8.0)
    rest = q0.copy()
    rest[joint] = robot.upper[joint] - np.radians(3.0)
    g0 = robot.fk(q0)
    path = paths.helix(g0, axis=[0, 0, 1], point=g0[:3, 3] + [0.05, 0, 0], pitch=0.02, rate=rate)
    fields = {"position_margin": "robot", "velocity": "robot", "torque": "robot", "period": 1e-3}
    if kind == "panda obstacles":
        fields["obstacles"] = OBSTACLES
    if kind == "six weights":
        fields["relax"] = (1.0, 1.0, 1.0, 1e3, 1e3, 1e3)
    limits = Limits(**fields)
    return robot, lambda: ScrewTrackingController(robot, path, 100.0, 20.0, q_rest=rest, limits=limits), q0, path


def _replay(law, states):
    return np.array([law.torque(t, q, qd) for t, q, qd in states])


@pytest.mark.parametrize("kind", ["panda", "panda obstacles", "six order", "six weights"])
def test_compiled_active_step_matches_the_python_one(kind, monkeypatch):
    robot, make, q0, path = _case(kind)
    law = make()
    result = simulate(robot, law, q0, law.joint_velocity(q0, path.twist(0.0)), duration=1.5, control_period=1e-3)
    rng = np.random.default_rng(25)
    picks = np.sort(rng.choice(np.arange(result.t.shape[0] // 2, result.t.shape[0]), 40, replace=False))
    states = [
        (float(result.t[i]), result.q[i] + rng.normal(0.0, 1e-3, robot.n), result.qd[i] + rng.normal(0.0, 1e-2, robot.n))
        for i in picks
    ]  # fmt: skip
    from chasles.control import base

    taken = []
    compiled_step = limits_module.compiled_step

    def counted(law, t, q, qd, tau, qdd, h):
        out = compiled_step(law, t, q, qd, tau, qdd, h)
        taken.append(out is not None and out is not tau)  # the compiled call changed the step
        return out

    monkeypatch.setattr(base, "compiled_step", counted)
    fast_law = make()
    fast = _replay(fast_law, states)
    monkeypatch.setattr(base, "compiled_step", lambda *args: None)  # the law's step, then constrained_step
    parts_law = make()
    parts = _replay(parts_law, states)  # its compiled active step (active_step)
    monkeypatch.setattr(limits_module, "_compiled_active_step", lambda *args: None)  # and now the Python one
    slow_law = make()
    slow = _replay(slow_law, states)
    assert sum(taken) >= 20  # the compiled step did the work on most states
    scale = np.abs(slow).max()
    print(kind, sum(taken), len(taken), np.abs(fast - slow).max() / scale)
    np.testing.assert_allclose(fast, slow, rtol=0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(parts, slow, rtol=0.0, atol=1e-12 * scale)
    assert parts_law.limits_log.constraints == slow_law.limits_log.constraints
    a, b = fast_law.limits_log, slow_law.limits_log
    assert (a.steps, a.active_steps, a.relaxed_steps, a.conflict_steps) == (
        b.steps, b.active_steps, b.relaxed_steps, b.conflict_steps
    )  # fmt: skip
    assert a.constraints == b.constraints
    assert a.relaxed.keys() == b.relaxed.keys()
    for group in a.relaxed:
        assert a.relaxed[group] == pytest.approx(b.relaxed[group], rel=1e-9, abs=1e-12)
    if kind.startswith("six"):
        assert a.relaxed_steps > 0


def test_soft_weight_matches_the_limits_module():
    from chasles._compiled import limit_kernels

    assert limit_kernels.SOFT_WEIGHT == limits_module.SOFT_WEIGHT


SCENARIO = PANDA_HELIX_SCENARIO.replace("{controller}", 'law = "tracking"\nlimits = "robot"')


@pytest.mark.slow
def test_chasles_run_prints_the_precheck_note(tmp_path, capsys):
    """``chasles run`` says on stderr when the precheck finds that the task needs the limits."""
    from chasles import cli

    robot = panda()
    start = QR.copy()
    start[2] = robot.upper[2] - np.radians(8.0)
    scenario = tmp_path / "limits.toml"
    scenario.write_text(SCENARIO.format(start=np.round(start, 4).tolist()))
    assert cli.main(["run", str(scenario), "--out", str(tmp_path / "out")]) == 0
    assert "needs the limits to hold the task" in capsys.readouterr().err


def test_null_space_matches_scipy():
    """The compiled step's null space (Gram-Schmidt in loops) against scipy's SVD and numpy's least squares."""
    import scipy.linalg

    from chasles._compiled import small_qp

    rng = np.random.default_rng(34)
    for k in (0, 1, 3, 5, 6):
        E = rng.standard_normal((k, 7))
        if k == 5:
            E[4] = E[0] - 2.0 * E[2]  # a dependent row: rank 4
        e = E @ rng.standard_normal(7)
        xp, Z = small_qp.null_space(E, e)
        basis = scipy.linalg.null_space(E) if k else np.eye(7)
        assert Z.shape == basis.shape
        np.testing.assert_allclose(Z.T @ Z, np.eye(Z.shape[1]), atol=1e-14)
        np.testing.assert_allclose(E @ Z, 0.0, atol=1e-14)
        # the same space: the projector onto it is scipy's
        np.testing.assert_allclose(Z @ Z.T, basis @ basis.T, atol=1e-14)
        ref = np.linalg.lstsq(E, e, rcond=None)[0] if k else np.zeros(7)  # the least-norm solution
        np.testing.assert_allclose(xp, ref, atol=1e-14 * (1.0 + np.abs(ref).max()))


def test_limited_step_takes_lists_copies_and_refuses_a_bad_time():
    """The one-call step with limits: lists and an int time give the float arrays' torque (the step in
    parts converts them), a copied law the same torque, and a time that is not a number a ChaslesError."""
    import copy

    from chasles.errors import ChaslesError

    _, make, q0, path = _case("panda obstacles")
    law = make()
    qd0 = law.joint_velocity(q0, path.twist(0.0))
    first = law.torque(0, q0, qd0)
    again = make()
    np.testing.assert_array_equal(again.torque(0.0, list(q0), list(qd0)), first)
    np.testing.assert_array_equal(again.torque(1e-3, q0, qd0), law.torque(1e-3, q0, qd0))
    twin = copy.deepcopy(law)
    np.testing.assert_array_equal(twin.torque(2e-3, q0, qd0), law.torque(2e-3, q0, qd0))
    with pytest.raises(ChaslesError, match="t must be a real number"):
        law.torque("soon", q0, qd0)
