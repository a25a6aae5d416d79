"""The compiled control step of every twist law against the readable numpy path.

``method="compiled"`` runs a whole step in ``chasles._compiled.law_kernels``; the
``"numpy"`` method evaluates the same law with :mod:`chasles.model.robot`,
:mod:`chasles.dynamics` and :mod:`chasles.se3`. They must agree to round-off
on random states of several arms, every path timing, reduced tasks and
redundant arms, and say the same things (diagnostics, singularities, bad
input).
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import models, paths, simulate
from chasles.control import (
    AcceleratingGeodesicController,
    GeodesicController,
    Posture,
    ScrewTrackingController,
    SequenceController,
    StabilizedGeodesicController,
)
from chasles.control.adaptive import IntegralScrewTrackingController
from chasles.errors import SingularConfigurationError
from chasles.plants import RigidBodyPlant

PANDA_Q = np.array([0.1, -0.4, 0.2, -2.1, 0.1, 1.9, 0.7])


def _arms():
    puma = models.puma560()
    return {
        "puma560": (puma, np.array(puma.configurations["qn"], dtype=float)),
        "ur5": (models.ur5(), np.array([0.3, -1.2, 1.5, -1.9, -1.57, 0.4])),
        "panda": (models.panda(), PANDA_Q),
    }


ARMS = _arms()


def _paths(g0):
    p = g0[:3, 3]
    g1 = g0.copy()
    g1[:3, 3] += [0.05, -0.03, 0.04]
    return {
        "line": paths.line(g0, direction=[0.3, 0.2, -0.9], speed=0.1),
        "circle": paths.circle(g0, axis=[0, 0, 1], centre=p + [0.05, 0, 0], rate=0.6),
        "helix": paths.helix(g0, axis=[0.2, 0, 1], point=p + [0, 0.05, 0], pitch=0.03, rate=0.5),
        "accelerating": paths.accelerating(g0, [0.1, 0.2, 0.3, 0.02, -0.01, 0.03], 0.8),
        "quintic": paths.pose_to_pose(g0, g1, 1.5, timing="quintic"),
        "cubic": paths.pose_to_pose(g0, g1, 1.5, timing="cubic"),
        "trapezoid": paths.pose_to_pose(g0, g1, 1.5, timing="trapezoid"),
    }


def _laws(robot, path, **options):
    s = np.array(path.screw)
    return {
        "geodesic": lambda m: GeodesicController(robot, method=m, **options),
        "stabilized": lambda m: StabilizedGeodesicController(robot, s, 7.0, method=m, **options),
        "accelerating": lambda m: AcceleratingGeodesicController(robot, s, 0.7, 6.0, method=m, **options),
        "tracking": lambda m: ScrewTrackingController(robot, path, 90.0, 19.0, method=m, **options),
    }


def _compare(make, q0, rng, times, scale=0.15):
    """Fast and numpy torques on a sequence of random states; the largest relative difference."""
    fast, ref = make("compiled"), make("numpy")
    worst = 0.0
    for t in times:
        q = q0 + rng.uniform(-scale, scale, q0.shape)
        qd = rng.uniform(-0.6, 0.6, q0.shape)
        a, b = fast.torque(t, q, qd), ref.torque(t, q, qd)
        worst = max(worst, float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))))
    assert fast.diagnostics.steps == ref.diagnostics.steps == len(times)
    assert fast.diagnostics.sigma_min == pytest.approx(ref.diagnostics.sigma_min, rel=1e-9)
    assert fast.diagnostics.lowest_sigma_min == pytest.approx(ref.diagnostics.lowest_sigma_min, rel=1e-9)
    return worst


KINDS = ["line", "circle", "helix", "accelerating", "quintic", "cubic", "trapezoid"]


@pytest.mark.slow
@pytest.mark.parametrize("arm", sorted(ARMS))
@pytest.mark.parametrize("kind", KINDS)
def test_every_law_and_timing_equals_the_numpy_path(arm, kind):
    robot, q0 = ARMS[arm]
    path = _paths(robot.fk(q0))[kind]
    rng = np.random.default_rng([sorted(ARMS).index(arm), KINDS.index(kind)])
    times = [0.0, 0.2, 0.37, 0.75, 1.2, 1.5, 2.3]  # before, inside and after a timed motion
    for name, make in _laws(robot, path).items():
        if name != "tracking" and not path.is_constant_twist and kind != "accelerating":
            continue  # the geodesic laws follow constant twists
        assert _compare(make, q0, rng, times) < 1e-12, (arm, kind, name)


def test_a_path_without_a_closed_form_and_a_sequence_equal_the_numpy_path():
    robot, q0 = ARMS["puma560"]
    g0 = robot.fk(q0)
    helix = _paths(g0)["helix"]

    class Shifted:  # any object with pose, twist and twist_rate: evaluated in Python each step
        def pose(self, t):
            return helix.pose(t + 0.3)

        def twist(self, t):
            return helix.twist(t + 0.3)

        def twist_rate(self, t):
            return helix.twist_rate(t + 0.3)

    rng = np.random.default_rng(7)
    times = np.linspace(0.0, 1.0, 6)
    make = lambda m: ScrewTrackingController(robot, Shifted(), 90.0, 19.0, method=m)  # noqa: E731
    assert _compare(make, q0, rng, times) < 5e-14
    seq = paths.sequence(
        [paths.Line(by=[0.04, 0.0, 0.0], speed=0.05), paths.Line(by=[0.0, 0.03, 0.0], speed=0.05)],
        start_pose=g0,
        mode="stop_and_go",
    )
    times = np.linspace(0.0, seq.duration, 9)
    for law in ("stabilized", "tracking"):
        make = lambda m, law=law: SequenceController(robot, seq, segment_law=law, method=m)  # noqa: E731
        assert _compare(make, q0, rng, times) < 5e-14


@pytest.mark.slow
@pytest.mark.parametrize("task", ["position", "position+axis", ["omega_x", "omega_y", "v_x", "v_y", "v_z"]])
def test_reduced_tasks_and_null_spaces_equal_the_numpy_path(task):
    robot, q0 = ARMS["panda"]
    path = _paths(robot.fk(q0))["helix"]
    rng = np.random.default_rng(11)
    times = [0.0, 0.1, 0.4, 0.9]
    for null_space in ("posture", "none", lambda t, q, qd: 0.3 * np.sin(q) - 0.5 * qd):
        for name, make in _laws(robot, path, task=task, null_space=null_space).items():
            assert _compare(make, q0, rng, times) < 5e-14, (task, name)
    pseudo = _laws(robot, path, inverse="pseudo")["tracking"]
    assert _compare(pseudo, q0, rng, times) < 5e-14


def test_the_posture_is_taken_from_the_first_call_and_again_after_reset():
    robot, q0 = ARMS["panda"]
    ctrl = ScrewTrackingController(robot, _paths(robot.fk(q0))["helix"], 90.0, 19.0)
    ctrl.torque(0.0, q0, np.zeros(7))
    np.testing.assert_array_equal(ctrl.null_space.q_rest, q0)
    ctrl.torque(0.1, q0 + 0.1, np.zeros(7))
    np.testing.assert_array_equal(ctrl.null_space.q_rest, q0)
    ctrl.reset()
    ctrl.torque(0.0, q0 + 0.2, np.zeros(7))
    np.testing.assert_array_equal(ctrl.null_space.q_rest, q0 + 0.2)


def test_singular_configurations_raise_or_damp_as_the_numpy_path():
    robot, q0 = ARMS["puma560"]
    q = q0.copy()
    q[4] = 0.0  # wrist singularity: joint axes 4 and 6 align
    path = _paths(robot.fk(q0))["helix"]
    for method in ("compiled", "numpy"):
        ctrl = ScrewTrackingController(robot, path, 90.0, 19.0, method=method)
        with pytest.raises(SingularConfigurationError, match=r"near-singular at q = .* smallest singular value"):
            ctrl.torque(0.0, q, np.zeros(6))
        assert ctrl.diagnostics.steps == 0
    make = lambda m: ScrewTrackingController(robot, path, 90.0, 19.0, method=m, singularity="damped")  # noqa: E731
    fast, ref = make("compiled"), make("numpy")
    for dq in (0.0, 2e-4, 5e-4, 0.1):
        x = q.copy()
        x[4] = dq
        a, b = fast.torque(0.1, x, np.full(6, 0.1)), ref.torque(0.1, x, np.full(6, 0.1))
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    assert fast.diagnostics.damped_steps == ref.diagnostics.damped_steps == 3


def test_bad_input_is_refused_with_the_name_of_the_bad_value():
    robot, q0 = ARMS["puma560"]
    ctrl = StabilizedGeodesicController(robot, np.array([0, 0, 0.3, 0.1, 0, 0]), 5.0)
    ref = ctrl.torque(0.0, q0, np.zeros(6))
    np.testing.assert_array_equal(ctrl.torque(0.0, list(q0), [0.0] * 6), ref)  # lists are converted
    frozen = q0.copy()
    frozen.setflags(write=False)
    np.testing.assert_array_equal(ctrl.torque(0, frozen, np.zeros(6, dtype=np.float32)), ref)
    np.testing.assert_array_equal(ctrl.torque(0.0, q0, np.zeros(6)), ref)  # and float64 again, converted from now on
    bad = q0.copy()
    bad[2] = np.nan
    with pytest.raises(ValueError, match="q"):
        ctrl.torque(0.0, bad, np.zeros(6))
    with pytest.raises(ValueError, match="qd"):
        ctrl.torque(0.0, q0, [0, 0, np.inf, 0, 0, 0])
    with pytest.raises(ValueError, match=r"q must have shape .*got shape \(5,\)"):
        ctrl.torque(0.0, q0[:5], np.zeros(5))
    for method in ("compiled", "numpy"):
        law = StabilizedGeodesicController(robot, np.array([0, 0, 0.3, 0.1, 0, 0]), 5.0, method=method)
        with pytest.raises(ValueError, match="t must be finite, got nan"):
            law.torque(np.nan, q0, np.zeros(6))
    with pytest.raises(TypeError, match="q must be real, got a complex array"):
        ctrl.torque(0.0, q0 + 0j, np.zeros(6))
    assert ctrl.diagnostics.steps == 4


@pytest.mark.slow
@pytest.mark.parametrize(
    "options",
    [{}, {"integral_limit": 0.5}, {"integral_limit": 5.0, "torque_limits": [60, 60, 60, 10, 10, 10]}],
)
def test_the_integral_law_in_the_step_equals_the_numpy_path_over_a_run(options):
    robot, q0 = ARMS["puma560"]
    path = _paths(robot.fk(q0))["helix"]
    plant = RigidBodyPlant(models.with_payload(robot, 2.0, [0.0, 0.0, 0.05]))
    runs = {}
    for method in ("compiled", "numpy"):
        ctrl = IntegralScrewTrackingController(robot, path, 100.0, 20.0, ki=200.0, method=method, **options)
        res = simulate(plant, ctrl, q0, duration=0.4)
        runs[method] = (res, ctrl.integral, ctrl.windup_steps)
    (a, za, wa), (b, zb, wb) = runs["compiled"], runs["numpy"]
    assert a.status == b.status == "ok"
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(za, zb, rtol=0, atol=1e-14)
    assert wa == wb
    assert (wa > 0) == bool(options)  # the clamp and the freeze act in these runs
    ctrl = IntegralScrewTrackingController(robot, path, 100.0, 20.0)
    ctrl.torque(0.2, q0, np.zeros(6))
    with pytest.raises(ValueError, match="non-decreasing t"):
        ctrl.torque(0.1, q0, np.zeros(6))


def test_the_integral_law_on_a_redundant_arm_and_its_refusal_of_a_reduced_task():
    robot, q0 = ARMS["panda"]
    path = _paths(robot.fk(q0))["helix"]
    make = lambda m: IntegralScrewTrackingController(robot, path, 100.0, 20.0, ki=200.0, method=m)  # noqa: E731
    assert _compare(make, q0, np.random.default_rng(5), [0.0, 0.1, 0.25, 0.5]) < 5e-14
    with pytest.raises(ValueError, match=r"needs the full task; got task='position'"):
        IntegralScrewTrackingController(robot, path, 100.0, 20.0, task="position")


def test_a_copied_or_unpickled_controller_keeps_its_own_state():
    import copy
    import pickle

    robot, q0 = ARMS["panda"]
    g0 = robot.fk(q0)
    helix = _paths(g0)["helix"]
    seq = paths.sequence([paths.Line(by=[0.04, 0.0, 0.0], speed=0.05)], start_pose=g0, mode="stop_and_go")
    for make in (
        lambda: IntegralScrewTrackingController(robot, helix, 100.0, 20.0, ki=200.0),
        # a joint-limit push makes the posture a Python-side task (NULL_GIVEN); the sequence a Python-side path
        lambda: ScrewTrackingController(robot, seq, 90.0, 19.0, null_space=Posture(limit_gain=5.0)),
    ):
        ctrl = make()
        for k in range(3):
            ctrl.torque(0.01 * k, q0, np.full(7, 0.1))
        twins = [copy.deepcopy(ctrl), pickle.loads(pickle.dumps(ctrl))]
        want = ctrl.torque(0.05, q0 + 0.01, np.full(7, 0.2))
        for twin in twins:
            assert twin.diagnostics.steps == 3
            np.testing.assert_array_equal(twin.torque(0.05, q0 + 0.01, np.full(7, 0.2)), want)
            assert twin._law is not ctrl._law and twin.diagnostics.steps == 4
        assert ctrl.diagnostics.steps == 4  # the twins' calls did not count here


def test_a_six_joint_full_task_law_uses_the_square_step_which_refuses_any_other_law():
    """The six-joint full-task step (it does not compile the reduced task's solve) serves the puma's law, not
    the panda's or a reduced task's, and refuses a law packed for another case (-1, not a wrong torque)."""
    from chasles._compiled import law_kernels as lk

    puma, q0 = ARMS["puma560"]
    panda, p0 = ARMS["panda"]
    screw = np.array([0, 0, 0.3, 0.1, 0, 0])
    square = StabilizedGeodesicController(puma, screw, 5.0)
    square.torque(0.0, q0, np.zeros(6))
    assert square._step is lk.law_step_square_one
    for other, q in (
        (StabilizedGeodesicController(panda, screw, 5.0), p0),
        (GeodesicController(puma, task="position"), q0),
    ):
        other.torque(0.0, q, np.zeros(q.shape[0]))
        assert other._step is lk.law_step_one
        code = lk.law_step_square_one(other._links, other._home, other._law, 0.0, q, np.zeros(q.shape[0]),
                                      np.empty(q.shape[0]), np.zeros(lk.DIAG_WIDTH))  # fmt: skip
        assert code == -1


@pytest.mark.slow
def test_the_square_step_compiles_without_the_reduced_task_solve(tmp_path):
    """In a fresh numba cache, compiling the six-joint full-task step leaves ``_task_step`` uncompiled."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    code = (
        "from chasles._compiled import jit_cache, kernels, law_kernels\n"
        "jit_cache.compiled(law_kernels, 'law_step_square_one')\n"
        "print(len(kernels._task_step.signatures), len(kernels._square_step.signatures))\n"
    )
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=src, CHASLES_QUIET="1")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["0", "1"]
