"""The FR3 model and chasles.hardware.franka's loop, safety and checks, without an arm.

The model is checked against Pinocchio loading the same URDF (an independent
parser and dynamics); the loop runs in its dry-run mode against chasles'
RigidBodyPlant (unpaced, so these tests are quick). The same loop against
franka-sim is in test_franka.py.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from chasles import metrics, models, paths, se3
from chasles._compiled import api as fast
from chasles.errors import ChaslesError, SingularConfigurationError
from chasles.hardware.franka import driver as franka
from chasles.hardware.franka.rehearsal import _PlantArm

pin = pytest.importorskip("pinocchio")

RTOL = 1e-9
BOX = [[-1.0, -1.0, -0.2], [1.0, 1.0, 1.5]]


def _close(actual, expected, what):
    err = np.max(np.abs(np.asarray(actual) - np.asarray(expected)))
    scale = np.max(np.abs(expected))
    assert err <= RTOL * max(scale, 1.0), f"{what}: |chasles - pinocchio| = {err:.3g}"


def test_fr3_matches_pinocchio_on_the_same_urdf():
    robot = models.fr3()
    model = pin.buildModelFromUrdf(str(models.fr3.__globals__["FR3_URDF"]))
    data = model.createData()
    flange = model.getFrameId("link8")
    link7 = model.getFrameId("link7")
    rng = np.random.default_rng(13)
    for _ in range(10):
        q = rng.uniform(robot.lower, robot.upper)
        qd, qdd = rng.normal(size=7), rng.normal(size=7)
        pin.framesForwardKinematics(model, data, q)
        _close(robot.fk(q), data.oMf[flange].homogeneous, "flange pose")
        # the flange is link7 moved 0.107 m along its own z
        shift = np.eye(4)
        shift[2, 3] = 0.107
        _close(robot.fk(q), data.oMf[link7].homogeneous @ shift, "link7 to flange")
        J = pin.computeFrameJacobian(model, data, q, flange, pin.WORLD)
        _close(robot.jacobian(q), np.vstack([J[3:], J[:3]]), "spatial Jacobian")
        M = pin.crba(model, data, q)
        _close(fast.mass_matrix(robot, q), np.triu(M) + np.triu(M, 1).T, "mass matrix")
        _close(fast.inverse_dynamics(robot, q, qd, qdd, friction=False), pin.rnea(model, data, q, qd, qdd), "rnea")
    assert robot.n == 7 and robot.joint_names == tuple(f"joint{i}" for i in range(1, 8))
    np.testing.assert_array_equal(robot.effort_limits, [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_array_equal(robot.coulomb, np.full(7, 0.2))


def test_fr3_armature_adds_to_the_diagonal():
    q = np.array(models.fr3().configurations["qr"])
    plain = fast.mass_matrix(models.fr3(), q.copy())
    heavy = fast.mass_matrix(models.fr3(armature=0.195), q.copy())
    np.testing.assert_allclose(heavy - plain, 0.195 * np.eye(7), atol=1e-12)
    with pytest.raises(ValueError, match="armature"):
        models.fr3(armature=-1.0)


# ---------------------------------------------------------------- helpers
def _hold(model, q, duration=1.0):
    return franka.JointMove(model, q, q, duration)


#: Limits for runs that are not about the compute deadline: a generous one, so that a loaded machine
#: (a CI runner sharing its cores) cannot stop them first; the deadline case sets its own.
_LOOSE_DEADLINE = {"deadline": 0.05, "max_consecutive_misses": 100}


def _dry(controller, q0, **kw):
    kw.setdefault("limits", franka.SafetyLimits(workspace=BOX, **_LOOSE_DEADLINE))
    return franka.drive(controller, dry_run=True, pace=False, q_start=q0, **kw)


class _Step:
    """Holds, then adds a torque step on one joint at ``at`` s (the torque-rate test)."""

    def __init__(self, model, q, joint, size, at=0.1):
        self.model, self.base = model, _hold(model, q, 10.0)
        self.joint, self.size, self.at = joint, size, at

    def torque(self, t, q, qd):
        tau = self.base.torque(t, q, qd)
        if t >= self.at:
            tau[self.joint] += self.size
        return tau


class _Slow:
    """Holds, but takes ``delay`` s per call from ``at`` on (the deadline test)."""

    def __init__(self, model, q, delay, at=0.05):
        self.model, self.base, self.delay, self.at = model, _hold(model, q, 10.0), delay, at

    def torque(self, t, q, qd):
        if t >= self.at:
            end = time.perf_counter() + self.delay
            while time.perf_counter() < end:
                pass
        return self.base.torque(t, q, qd)


QR = np.array(models.fr3().configurations["qr"])


def _exact_fr3():
    """The FR3 as a law sees it on a Franka arm, which compensates its own friction: a model the plant matches.

    The torque a Franka arm is sent is "without gravity and friction"
    (libfranka's ``Torques``); the rehearsal arm, like the arm, has neither.
    """
    z = np.zeros(7)
    return models.fr3(armature=0.195).replace(coulomb=z, viscous=z)


# ------------------------------------------------------------------ tests
@pytest.mark.slow
def test_dry_run_joint_move_follows_its_closed_loop():
    model = _exact_fr3()
    q1 = QR + np.array([0.2, -0.1, 0.1, 0.2, -0.2, 0.1, 0.3])
    move = franka.JointMove(model, QR, q1, 1.0)
    res = _dry(move, QR, duration=1.2)
    assert res.status == "ok", res.message
    ref = np.array([move.reference(t)[0] for t in res.t])
    # perfect model, 1 ms zero-order hold: e'' + 40 e' + 400 e = 0 driven by the
    # hold's one-step lag only
    assert np.max(np.abs(res.q - ref)) < 1e-3
    assert np.max(np.abs(res.q[-1] - q1)) < 2e-4
    stats = res.cycle_stats()
    assert stats["cycles"] == len(res.t) == 1201
    assert stats["p50_us"] <= stats["p99_us"] <= stats["worst_us"]


@pytest.mark.slow
def test_dry_run_screw_tracking_on_the_fr3_and_metrics_work():
    from chasles.control import ScrewTrackingController

    model = _exact_fr3()
    g0 = model.fk(QR)
    helix = paths.helix(g0, point=g0[:3, 3] + [0.0, 0.05, 0.0], axis=[0, 0, 1], pitch=0.02, rate=0.5)
    path = franka.ramp_in(helix, 0.3)
    law = ScrewTrackingController(model, path, kp=1600.0, kv=80.0)
    res = _dry(law, QR, duration=1.0, limits=franka.SafetyLimits(**_LOOSE_DEADLINE))
    assert res.status == "ok", res.message
    summary = metrics.summary(res, path, settle=0.2)
    # a perfect model at 1 kHz: the zero-order hold leaves about 4e-4 mm and 5e-4 deg
    assert summary["position_peak_mm"] < 2e-3 and summary["orientation_peak_deg"] < 2e-3
    # the poses the "arm" reports, moved to the tool frame, are the model's
    np.testing.assert_allclose(res.reported_poses, res.poses, atol=1e-12)


def test_ramp_in_starts_at_rest_and_matches_finite_differences():
    g0 = models.fr3().fk(QR)
    helix = paths.helix(g0, point=g0[:3, 3] + [0.0, 0.05, 0.0], axis=[0, 0, 1], pitch=0.02, rate=0.5)
    path = franka.ramp_in(helix, 0.4)
    np.testing.assert_allclose(path.twist(0.0), 0.0, atol=0)
    np.testing.assert_allclose(path.twist_rate(0.0), 0.0, atol=0)
    np.testing.assert_allclose(path.pose(1.0), helix.pose(0.8), atol=1e-12)
    h = 1e-6
    for t in (0.1, 0.25, 0.39, 0.7):
        dg = (path.pose(t + h) - path.pose(t - h)) / (2 * h)
        V = se3.vee(dg @ se3.inverse(path.pose(t))) if hasattr(se3, "vee") else None
        if V is None:
            hat = dg @ se3.inverse(path.pose(t))
            V = np.array([hat[2, 1], hat[0, 2], hat[1, 0], *hat[:3, 3]])
        np.testing.assert_allclose(path.twist(t), V, atol=1e-7)
        dV = (path.twist(t + h) - path.twist(t - h)) / (2 * h)
        np.testing.assert_allclose(path.twist_rate(t), dV, atol=1e-6)
    with pytest.raises(ValueError, match="ramp must be a positive"):
        franka.ramp_in(helix, 0.0)


@pytest.mark.slow
def test_start_up_move_then_the_law():
    model = _exact_fr3()
    start = QR + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    law = _hold(model, start, 0.5)
    arm = _PlantArm(model, QR, pace=False)
    res = franka.drive(
        law,
        arm=arm,
        duration=0.5,
        q_start=start,
        startup_speed=0.5,
        limits=franka.SafetyLimits(workspace=BOX, **_LOOSE_DEADLINE),
    )
    assert res.status == "ok", res.message
    assert res.startup["duration"] >= 1.875 * 0.3 / 0.5
    assert res.startup["final_error"] < 1e-3
    assert np.max(np.abs(res.q[0] - start)) < 1e-3


def test_start_refused_when_not_near_and_refuse_is_asked():
    model = models.fr3(armature=0.195)
    arm = _PlantArm(model, QR, pace=False)
    with pytest.raises(franka.StartupError, match=r"0\.3000 rad from the start configuration"):
        franka.drive(
            _hold(model, QR + 0.3),
            arm=arm,
            duration=0.5,
            q_start=QR + 0.3,
            startup="refuse",
            limits=franka.SafetyLimits(workspace=BOX),
        )


def test_model_check_refuses_a_wrong_model_with_the_figures():
    true = models.fr3(armature=0.195)
    wrong = models.with_payload(true, 1.5, [0.0, 0.0, 0.05])
    arm = _PlantArm(true, QR, pace=False)
    q_before = arm.plant.state()[0]
    with pytest.raises(franka.ModelMismatchError, match=r"gravity .* N m \(\d+\.\d+%\)") as info:
        franka.drive(_hold(wrong, QR), arm=arm, duration=0.5, limits=franka.SafetyLimits(workspace=BOX))
    check = info.value.check
    assert not check.ok and check.gravity_error / check.gravity_scale > 0.02
    # nothing was sent: the plant never advanced
    np.testing.assert_array_equal(arm.plant.state()[0], q_before)
    assert arm._t == 0.0


@pytest.mark.slow
@pytest.mark.parametrize(
    ("make", "limits", "status", "match"),
    [
        (lambda m: _Step(m, QR, 0, 10.0), {}, "torque_rate", r"lags it by \d+\.\d+ N m"),
        (lambda m: _Step(m, QR, 5, 20.0), {"rate_lag": 50.0}, "torque_limit", r"joint 6 torque .* exceeds 12\.000"),
        (
            lambda m: franka.JointMove(m, QR, QR + [0.4, 0, 0, 0, 0, 0, 0], 1.0),
            {"velocity_fraction": 0.1},
            "joint_velocity",
            r"joint 1 at .* rad/s exceeds 0\.2620",
        ),
        (
            lambda m: franka.JointMove(m, QR, QR + [0.4, 0, 0, 0, 0, 0, 0], 1.0),
            {"workspace": [[0.25, -0.05, 0.4], [0.4, 0.05, 0.6]]},
            "workspace",
            r"left the workspace box",
        ),
        (
            lambda m: franka.JointMove(m, QR, QR + [0.4, 0, 0, 0, 0, 0, 0], 1.0),
            {"tool_speed": 0.05},
            "tool_speed",
            r"tool speed .* exceeds 0\.05 m/s",
        ),
        (
            lambda m: franka.JointMove(m, QR, QR + [0, 0, 0, -0.68, 0, 0, 0], 3.0),
            {"position_margin": 0.05},
            "joint_position",
            r"joint 4 at .* within 0\.05 rad of its limits",
        ),
        (
            lambda m: _Slow(m, QR, 1.5e-3),
            {"deadline": 0.8e-3, "max_consecutive_misses": 3},  # the defaults
            "deadline",
            r"3 cycles in a row took longer than the 800 us deadline",
        ),
    ],
)
def test_each_limit_stops_the_run_cleanly(make, limits, status, match):
    model = models.fr3(armature=0.195)
    limits = {"workspace": BOX, **_LOOSE_DEADLINE, **limits}
    arm = _PlantArm(model, QR, pace=False)
    writes = []
    write = arm.write
    arm.write = lambda command, finished=False: (writes.append((np.array(command), finished)), write(command, finished))
    res = franka.drive(make(model), arm=arm, duration=3.0, limits=franka.SafetyLimits(**limits))
    assert res.status == status, res.message
    assert re_search(match, res.message)
    assert res.t[-1] < 3.0
    # clean stop: the extra torque ramps to zero within the rate limit, and the
    # last command is zero with motion_finished
    sent = np.array([c for c, _ in writes])
    assert np.max(np.abs(np.diff(sent, axis=0))) <= franka.RATE_MARGIN * 1000.0 * 1e-3 + 1e-12
    assert writes[-1][1] is True and not any(f for _, f in writes[:-1])
    np.testing.assert_array_equal(writes[-1][0], 0.0)


class _Failing:
    """Holds, then from ``at`` on raises ``error`` (or returns it, when it is not an exception)."""

    def __init__(self, model, q, error, at=0.05):
        self.model, self.base, self.error, self.at = model, _hold(model, q, 10.0), error, at

    def torque(self, t, q, qd):
        tau = self.base.torque(t, q, qd)
        if t >= self.at:
            if isinstance(self.error, BaseException):
                raise self.error
            tau[2] = self.error
        return tau


@pytest.mark.parametrize(
    ("error", "status", "match"),
    [
        (
            SingularConfigurationError("the Jacobian is singular here", 1e-5),
            "singular",
            r"\(law\): the Jacobian is singular",
        ),
        (ChaslesError("the law gave up"), "controller_error", r"\(law\): the law gave up"),
        (np.nan, "nonfinite", r"\(law\): the controller returned \[.*nan"),
    ],
    ids=["singular", "controller_error", "nonfinite"],
)
def test_a_failing_law_stops_the_run_cleanly_with_its_status(error, status, match):
    # a law's error is classified by its class: SingularConfigurationError is "singular", any other
    # ChaslesError "controller_error"; a NaN torque is "nonfinite"
    model = models.fr3(armature=0.195)
    arm = _PlantArm(model, QR, pace=False)
    writes = []
    write = arm.write
    arm.write = lambda command, finished=False: (writes.append(finished), write(command, finished))
    res = franka.drive(
        _Failing(model, QR, error), arm=arm, duration=1.0, limits=franka.SafetyLimits(workspace=BOX, **_LOOSE_DEADLINE)
    )
    assert res.status == status and re_search(match, res.message), res.message
    assert res.t[-1] < 0.05 + 1e-9 and writes[-1] is True


def test_ctrl_c_stops_the_arm_cleanly_and_propagates():
    import gc

    model = models.fr3(armature=0.195)
    arm = _PlantArm(model, QR, pace=False)
    writes, closed = [], []
    write, close = arm.write, arm.close
    arm.write = lambda command, finished=False: (writes.append((np.array(command), finished)), write(command, finished))
    arm.close = lambda: (closed.append(True), close())
    # a 2 N m step on joint 1 at 0.1 s (ramped in at the rate limit), then Ctrl-C at 0.2 s
    law = _Step(model, QR, 0, 2.0)
    law.base = _Failing(model, QR, KeyboardInterrupt(), at=0.2)
    with pytest.raises(KeyboardInterrupt):
        franka.drive(law, arm=arm, duration=1.0, limits=franka.SafetyLimits(workspace=BOX, **_LOOSE_DEADLINE))
    # the stop ramps the step out at the rate limit, the last command is zero
    # with motion_finished, and the arm is released with the garbage collector running again
    sent = np.array([c for c, _ in writes])
    assert np.max(np.abs(sent[-1])) == 0.0 and np.max(np.abs(sent[:, 0])) > 1.9
    assert np.max(np.abs(np.diff(sent, axis=0))) <= franka.RATE_MARGIN * 1000.0 * 1e-3 + 1e-12
    assert writes[-1][1] is True and not any(f for _, f in writes[:-1])
    assert closed == [True] and gc.isenabled()


def re_search(pattern, text):
    import re

    return re.search(pattern, text) is not None


def test_bad_arguments_are_refused_before_anything_moves():
    model = models.fr3()
    law = _hold(model, QR)
    with pytest.raises(ValueError, match="give a duration"):
        franka.drive(law, dry_run=True, q_start=QR)
    with pytest.raises(ValueError, match="explicit SafetyLimits\\(workspace"):
        franka.drive(law, dry_run=True, q_start=QR, duration=1.0)
    with pytest.raises(ValueError, match="startup must be 'move' or 'refuse'"):
        franka.drive(law, dry_run=True, q_start=QR, duration=1.0, startup="jump")
    with pytest.raises(ValueError, match=r"SafetyLimits\.torque_rate must be a positive"):
        franka.SafetyLimits(torque_rate=0.0)
    with pytest.raises(ValueError, match=r"SafetyLimits\.workspace must be"):
        franka.SafetyLimits(workspace=[[0, 0, 0], [0, 1, 1]])
    with pytest.raises(ValueError, match="give the arm's host"):
        franka.drive(law, duration=1.0, limits=franka.SafetyLimits(workspace=BOX))
    g0 = model.fk(QR)
    far = paths.line(
        g0 @ np.diag([1, 1, 1, 1.0]) + np.array([[0, 0, 0, 0.1], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]),
        direction=[1, 0, 0],
        speed=0.01,
    )
    from chasles.control import ScrewTrackingController

    with pytest.raises(franka.StartupError, match=r"100\.00 mm .* from the path's start pose"):
        franka.drive(ScrewTrackingController(model, far, kp=100, kv=20), dry_run=True, q_start=QR, duration=1.0)


# -------------------------------------------------------------------- CLI
@pytest.mark.slow
def test_cli_drive_dry_run_writes_the_run_outputs(tmp_path, capsys):
    import json
    from pathlib import Path

    from chasles.cli import main

    text = (Path(__file__).resolve().parents[1] / "examples" / "drive" / "fr3_helix_sim.toml").read_text()
    text = text.replace("duration = 3.0 ", "duration = 0.5 ")
    # the shared 2-core machine misses 1 ms deadlines; this checks the plumbing
    text += "deadline = 0.05\nmax_consecutive_misses = 1000\n"
    scenario = tmp_path / "fr3.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    code = main(["drive", "franka", str(scenario), "--dry-run", "--out", str(out), "--no-pictures"])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "real time: 501 cycles, compute p50" in printed and "model check: mass matrix max error 0" in printed
    run = json.loads((out / "metrics.json").read_text())["runs"][0]
    assert run["status"] == "ok" and run["cycle_cycles"] == 501 and run["duration"] == pytest.approx(0.5)
    # the rehearsal arm compensates its friction as a Franka arm does: a perfect model at 1 kHz, 2.1e-4 mm
    # and 2.3e-4 deg (0.14 mm when the plant carried the friction that friction = false does not cancel)
    assert run["position_peak_mm"] < 2e-3 and run["orientation_peak_deg"] < 2e-3
    assert np.load(out / "trajectory.npz")["run0_q"].shape == (501, 7)


def test_cli_drive_refuses_bad_input(tmp_path, capsys):
    from chasles.cli import main

    scenario = tmp_path / "bad.toml"
    scenario.write_text(
        '[robot]\nmodel = "fr3"\n[path]\nkind = "line"\ndirection = [1, 0, 0]\nspeed = 0.01\n'
        '[[controller]]\nlaw = "tracking"\nkp = 100.0\nkv = 20.0\n[drive]\nspeed_limit = 1\n'
    )
    assert main(["drive", "franka", str(scenario), "--out", str(tmp_path)]) == 2
    assert "give the arm's address with --host" in capsys.readouterr().err
    assert main(["drive", "franka", str(scenario), "--dry-run", "--out", str(tmp_path)]) == 2
    assert "unknown key drive.speed_limit" in capsys.readouterr().err
