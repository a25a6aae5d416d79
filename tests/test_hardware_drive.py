"""The Franka driver's safety, in the rehearsal (``dry_run``): refusals before moving, the watchdogs, the data kept.

Each test reproduces a fault an integrator found on franka-sim and in ``--dry-run`` (issue 28) against the
rehearsal arm, with the arm's writes recorded: what must end the run, with which status, and what the arm
was sent. The same faults against franka-sim are in tests/test_franka.py.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

from chasles import metrics, models, paths
from chasles.control import ScrewTrackingController
from chasles.errors import ArmConditionError, PrecheckError
from chasles.hardware.franka import driver as franka
from chasles.hardware.franka.limits import CYCLE
from chasles.hardware.franka.rehearsal import ArmFault, _PlantArm, _PlantState

ROOT = Path(__file__).resolve().parents[1]
QR = np.array(models.fr3().configurations["qr"])
_LOOSE_DEADLINE = {"deadline": 0.05, "max_consecutive_misses": 100}
Z7 = np.zeros(7)


def _fr3(armature=0.0):
    """The FR3 as a law sees it on a Franka arm: no friction (the arm compensates it)."""
    return models.fr3(armature=armature).replace(coulomb=Z7, viscous=Z7)


def _helix(model, radius=0.05, rate=0.5):
    g0 = model.fk(QR)
    helix = paths.helix(g0, point=g0[:3, 3] + [0.0, radius, 0.0], axis=[0, 0, 1], pitch=0.02, rate=rate)
    return franka.ramp_in(helix, 0.3)


class _Recorded(_PlantArm):
    """The rehearsal arm, unpaced, recording every command written (and whether it finished the motion)."""

    def __init__(self, robot, q0=QR, lost_after=None, late_after=None, fault_after=None):
        super().__init__(robot, q0, pace=False)
        self.writes, self.reads, self.started = [], 0, False
        self.lost_after, self.late_after, self.fault_after = lost_after, late_after, fault_after

    def start(self):
        self.started = True
        super().start()

    def read_once(self):
        self.reads += 1
        if self.lost_after is not None and self.reads > self.lost_after:
            raise ConnectionError("no state")
        if self.fault_after is not None and self.reads > self.fault_after:
            raise ArmFault("cartesian_reflex")
        state, period = super().read_once()
        if self.late_after is not None and self.reads == self.late_after:
            period = 0.05  # 50 cycles without a state
        return state, period

    def write(self, command, finished=False):
        self.writes.append((np.array(command, dtype=float), finished))
        super().write(command, finished)


def _pose_errors(res, path):
    position, orientation = metrics.pose_error(res, path)  # mm, deg
    return np.asarray(position), np.asarray(orientation)


@pytest.mark.slow
def test_unseen_armature_is_stopped_by_the_tracking_watchdog():
    # The arm has franka-sim's 0.195 kg m^2 motor armature; the law's model none (the model check compares
    # the link-side mass matrix, so it cannot see it). Before, the run went on far off the path.
    arm = _Recorded(_fr3(armature=0.195))
    law_model = _fr3()
    path = _helix(law_model)
    law = ScrewTrackingController(law_model, path, kp=3600.0, kv=120.0, friction=False)
    limits = franka.SafetyLimits(tracking_mm=2.0, tracking_deg=1.0, **_LOOSE_DEADLINE)
    res = franka.drive(law, arm=arm, duration=3.0, q_start=QR, limits=limits)
    assert res.status == "tracking", res.message
    assert "from the path (the tracking limits 2 mm / 1 deg)" in res.message
    position, orientation = _pose_errors(res, path)
    # every sample recorded is within the thresholds; the one that broke them stopped the run
    assert len(res.t) > 10 and np.max(position) <= 2.0 and np.max(orientation) <= 1.0
    assert res.t[-1] < 3.0
    # stopped the way libfranka expects: ramped to zero, the last command zero with motion_finished
    assert np.all(arm.writes[-1][0] == 0.0) and arm.writes[-1][1] is True


@pytest.mark.slow
def test_a_perfect_model_is_not_stopped_by_the_tracking_watchdog():
    arm = _Recorded(_fr3(armature=0.195))
    model = _fr3(armature=0.195)
    path = _helix(model)
    law = ScrewTrackingController(model, path, kp=3600.0, kv=120.0, friction=False)
    limits = franka.SafetyLimits(tracking_mm=0.01, tracking_deg=0.01, **_LOOSE_DEADLINE)
    res = franka.drive(law, arm=arm, duration=1.0, q_start=QR, limits=limits)
    assert res.status == "ok", res.message


def test_an_unreachable_helix_is_refused_before_anything_is_sent():
    model = _fr3()
    arm = _Recorded(model)
    law = ScrewTrackingController(model, _helix(model, radius=2.0), kp=3600.0, kv=120.0, friction=False)
    with pytest.raises(
        PrecheckError,
        match=r"drive refused before moving: the helix path from the start: t = .* (velocity limit|not reachable)",
    ):
        franka.drive(law, arm=arm, duration=3.0, q_start=QR, limits=franka.SafetyLimits(**_LOOSE_DEADLINE))
    assert not arm.started and arm.writes == []


@pytest.mark.slow
def test_a_path_faster_than_the_tool_speed_limit_is_refused():
    # the helix's tool speed at full rate, hand-computed: 5 cm * 0.5 rad/s = 25 mm/s about the axis and
    # 2 cm/rad * 0.5 rad/s = 10 mm/s along it, sqrt(25^2 + 10^2) = 26.93 mm/s
    from chasles.hardware.franka.precheck import precheck_drive

    model = _fr3()
    arm = _Recorded(model)
    path = _helix(model)
    law = ScrewTrackingController(model, path, kp=3600.0, kv=120.0, friction=False)
    with pytest.raises(PrecheckError, match=r"beyond the tool speed limit 0\.0268 m/s") as info:
        franka.drive(law, arm=arm, duration=3.0, q_start=QR, limits=franka.SafetyLimits(tool_speed=0.0268))
    import re

    speed = float(re.search(r"moves the tool at ([0-9.]+) m/s", str(info.value)).group(1))
    assert 0.0268 < speed <= 0.02693 + 1e-5
    assert not arm.started and arm.writes == []
    box = np.array([[-2.0, -2.0, -2.0], [2.0, 2.0, 2.0]])
    precheck_drive(model, path, QR, 3.0, franka.SafetyLimits(tool_speed=0.0270), None, box)  # no refusal


@pytest.mark.slow
def test_a_start_up_move_outside_the_workspace_box_is_refused():
    model = _fr3()
    q_away = QR + np.array([0.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    arm = _Recorded(model, q0=q_away)
    path = _helix(model)
    law = ScrewTrackingController(model, path, kp=3600.0, kv=120.0, friction=False)
    # a box around the path only: the move from 0.6 rad away on joint 1 swings the tool out of it
    pts = np.array([path.pose(t)[:3, 3] for t in np.linspace(0, 3, 301)])
    box = [pts.min(axis=0) - 0.02, pts.max(axis=0) + 0.02]
    with pytest.raises(PrecheckError, match=r"the move takes the tool to .* outside the workspace box"):
        franka.drive(law, arm=arm, duration=3.0, q_start=QR, limits=franka.SafetyLimits(workspace=box))
    assert not arm.started and arm.writes == []


@pytest.mark.slow
def test_tiny_torque_limits_clip_every_torque_sent():
    model = _fr3(armature=0.195)
    arm = _Recorded(model)
    path = _helix(model)
    law = ScrewTrackingController(model, path, kp=3600.0, kv=120.0, friction=False)
    limits = franka.SafetyLimits(saturation=np.full(7, 1e-3), **_LOOSE_DEADLINE)
    res = franka.drive(law, arm=arm, duration=1.0, q_start=QR, limits=limits)
    sent = np.array([c for c, _ in arm.writes])
    assert np.max(np.abs(sent)) <= 1e-3
    # recorded as sent (tau is the torque sent), and the clipped cycles count as saturated
    assert np.max(np.abs(res.tau)) <= 1e-3 and np.array_equal(res.tau, res.tau_sent)
    assert res.saturated.mean() > 0.5


def test_the_stricter_of_the_scenario_and_the_arm_limits_is_sent():
    lim = franka.SafetyLimits(saturation=[100.0, 1.0, 100.0, 1.0, 100.0, 1.0, 100.0])
    expected = np.minimum(models.fr3().effort_limits, [100.0, 1.0, 100.0, 1.0, 100.0, 1.0, 100.0])
    assert np.array_equal(lim.sent_limits(models.fr3()), expected)  # the FR3's limits: 87 / 12 N m
    with pytest.raises(ValueError, match=r"SafetyLimits\.saturation must be positive joint torques"):
        franka.SafetyLimits(saturation=[0.0] * 7)


@pytest.mark.slow
def test_a_lost_arm_is_reported_as_such_with_the_data_up_to_the_loss():
    model = _fr3(armature=0.195)
    arm = _Recorded(model, lost_after=300)
    law = ScrewTrackingController(model, _helix(model), kp=3600.0, kv=120.0, friction=False)
    res = franka.drive(law, arm=arm, duration=3.0, q_start=QR, limits=franka.SafetyLimits(**_LOOSE_DEADLINE))
    assert res.status == "arm_lost" and "the arm stopped answering" in res.message, res.message
    assert len(res.t) == 300 and res.t[-1] == pytest.approx(0.299)
    # libfranka ended the session: nothing more is written after the loss
    assert len(arm.writes) == 300


@pytest.mark.slow
def test_the_arms_own_error_mid_run_is_a_robot_error_with_the_data():
    model = _fr3(armature=0.195)
    arm = _Recorded(model, fault_after=150)
    law = ScrewTrackingController(model, _helix(model), kp=3600.0, kv=120.0, friction=False)
    res = franka.drive(law, arm=arm, duration=3.0, q_start=QR, limits=franka.SafetyLimits(**_LOOSE_DEADLINE))
    assert res.status == "robot_error" and "ArmFault: cartesian_reflex" in res.message, res.message
    assert len(res.t) == 150 and len(arm.writes) == 150


@pytest.mark.slow
def test_a_late_arm_is_stopped_by_the_communication_watchdog():
    model = _fr3(armature=0.195)
    arm = _Recorded(model, late_after=200)
    law = ScrewTrackingController(model, _helix(model), kp=3600.0, kv=120.0, friction=False)
    res = franka.drive(law, arm=arm, duration=3.0, q_start=QR, limits=franka.SafetyLimits(**_LOOSE_DEADLINE))
    assert res.status == "arm_lost", res.message
    assert "came 50.0 ms after the previous one (more than 20 cycles without a state)" in res.message
    assert len(res.t) == 199 and arm.writes[-1][1] is True


class _OutOfStep(_PlantArm):
    """An arm whose state stream is not in step with its physics, as franka-sim's when the host is loaded.

    Each state comes a period of 1 ms after the previous one, but the physics has advanced ``steps[k]``
    cycles under the last command written (0: the same state again), and the state is float32, as on the
    wire. ``times`` is the physics' own time at each state.
    """

    def __init__(self, robot, steps, frozen_after=None):
        super().__init__(robot, QR, pace=False)
        self.steps, self.k, self.times, self.frozen_after = list(steps), 0, [], frozen_after
        self._command = np.zeros(robot.n)

    def read_once(self):
        _, period = super().read_once()
        frozen = self.frozen_after is not None and self.k >= self.frozen_after
        for _ in range(0 if frozen else self.steps[self.k % len(self.steps)]):
            self.plant.advance(self._command, CYCLE)
            self._t += CYCLE
        self.k += 1
        q, dq = (np.asarray(x, dtype=np.float32).astype(float) for x in self.plant.state())
        self.times.append((self._t, q))
        return _PlantState(self.robot, q, dq, self._t, self._command), period

    def time_of(self, qs):
        """The physics' time at the states ``qs`` (in their order), s."""
        times, i = [], 0
        for q in qs:
            while not np.array_equal(self.times[i][1], q):
                i += 1
            times.append(self.times[i][0])
        return np.array(times)

    def write(self, command, finished=False):
        self._command = np.array(command, dtype=float)


@pytest.mark.slow
def test_a_state_stream_out_of_step_with_the_physics_keeps_the_law_on_the_physics_time():
    # franka-sim under load: states stamped 1 ms apart while its physics did 0 to 4 steps between them.
    # The law's time must be the physics' time (the arm's own clock here), and the helix held as in lockstep.
    model = _fr3(armature=0.195)
    steps = np.random.default_rng(7).choice([0, 1, 1, 1, 2, 3, 4], size=4000)
    results = {}
    for name, stream in (("lockstep", [1]), ("out of step", steps)):
        arm = _OutOfStep(model, stream)
        path = _helix(model)
        law = ScrewTrackingController(model, path, kp=3600.0, kv=120.0, friction=False)
        res = franka.drive(law, arm=arm, duration=1.5, q_start=QR, limits=franka.SafetyLimits(**_LOOSE_DEADLINE))
        assert res.status == "ok", res.message
        position, orientation = _pose_errors(res, path)
        keep = res.t >= 0.3
        results[name] = (res, float(np.max(position[keep])), float(np.max(orientation[keep])))
        # once the arm moves, the law's time advances as the physics' own clock (at rest the joints cannot tell
        # the time, and the arm's period is taken: the steps that passed unseen there stay an offset, 47 ms here)
        behind = arm.time_of(res.q) - res.t
        moving = res.t >= 0.1
        assert np.ptp(behind[moving]) < 1e-9 and 0.0 <= behind[-1] < 0.1, (name, behind[moving][[0, -1]])
    print({name: (r[1], r[2], r[0].cycle_stats()) for name, r in results.items()})
    lockstep, out = results["lockstep"], results["out of step"]
    assert lockstep[0].repeated_states == 0 and lockstep[0].unreported_cycles == 0
    # the repeats while moving (not the first few at rest) and the cycles that had no state of their own
    assert out[0].repeated_states > 100 and out[0].unreported_cycles > 500
    # measured: lockstep 1.8e-4 mm / 1.7e-4 deg; out of step 4.2e-4 mm / 4.4e-4 deg (the torque is held up
    # to 4 ms); with the law at the stamped time instead, out of step: 0.56 mm / 0.60 deg
    assert lockstep[1] < 1e-3 and lockstep[2] < 1e-3
    assert out[1] < 4e-3 and out[2] < 4e-3


def test_an_arm_in_step_gets_its_period_at_rest_and_through_sensor_noise():
    from chasles.hardware.franka.elapsed import ElapsedCycles

    rng = np.random.default_rng(3)
    at_rest, noisy = ElapsedCycles(), ElapsedCycles()
    # at rest the same state again is no repeat: the joints cannot tell the time, the period does
    assert [at_rest.between(QR, Z7, CYCLE) for _ in range(5)] == [1] * 5
    assert at_rest.between(QR, Z7, 3 * CYCLE) == 3 and at_rest.repeated == 0
    # an arm in step, one cycle per state, at 0.03 rad/s per joint, with 1e-6 rad and 1e-4 rad/s of noise
    speed = 0.03 * rng.choice([-1.0, 1.0], size=7)
    counts = [
        noisy.between(QR + speed * k * CYCLE + rng.normal(0, 1e-6, 7), speed + rng.normal(0, 1e-4, 7), CYCLE)
        for k in range(3000)
    ]
    assert set(counts) == {1} and noisy.unreported == 0 and noisy.repeated == 0


@pytest.mark.slow
def test_an_arm_repeating_its_state_is_stopped_by_the_communication_watchdog():
    model = _fr3(armature=0.195)
    arm = _OutOfStep(model, [1], frozen_after=500)
    law = ScrewTrackingController(model, _helix(model), kp=3600.0, kv=120.0, friction=False)
    res = franka.drive(law, arm=arm, duration=3.0, q_start=QR, limits=franka.SafetyLimits(**_LOOSE_DEADLINE))
    assert res.status == "arm_lost", res.message
    assert "repeated its previous state for 21.0 ms" in res.message, res.message
    assert "more than 20 cycles without a new state" in res.message
    assert res.repeated_states == 21 and res.t[-1] == pytest.approx(0.499, abs=1e-9)


class _RaisesAt:
    """Screw tracking that raises ``error`` at ``at`` s."""

    def __init__(self, law, error, at):
        self.law, self.error, self.at = law, error, at
        self.model, self.path = law.model, law.path

    def torque(self, t, q, qd):
        if t >= self.at:
            raise self.error
        return self.law.torque(t, q, qd)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("error", "status"),
    [(KeyboardInterrupt(), "interrupted"), (ZeroDivisionError("a bug"), "loop_error")],
    ids=["ctrl-c", "exception"],
)
def test_an_interrupt_or_an_exception_keeps_the_data_up_to_it(error, status):
    model = _fr3(armature=0.195)
    arm = _Recorded(model)
    law = _RaisesAt(ScrewTrackingController(model, _helix(model), kp=3600.0, kv=120.0, friction=False), error, 0.25)
    with pytest.raises(type(error)) as info:
        franka.drive(law, arm=arm, duration=3.0, q_start=QR, limits=franka.SafetyLimits(**_LOOSE_DEADLINE))
    res = info.value.drive_result
    assert res.status == status and res.t[-1] == pytest.approx(0.249) and len(res.t) == 250
    assert arm.writes[-1][1] is True and np.all(arm.writes[-1][0] == 0.0)


def test_an_arm_in_a_reflex_is_refused_with_the_remedy():
    class _Reflex(_Recorded):
        def not_ready(self, state):
            from chasles.hardware.franka.arm import _MODE_REMEDY

            return f"the arm is in mode Reflex, not Idle: {_MODE_REMEDY['Reflex']}"

    model = _fr3()
    arm = _Reflex(model)
    law = ScrewTrackingController(model, _helix(model), kp=3600.0, kv=120.0, friction=False)
    with pytest.raises(ArmConditionError, match="clear the error"):
        franka.drive(law, arm=arm, duration=1.0, q_start=QR)
    assert not arm.started


# ----------------------------------------------------------- the examples
@pytest.mark.slow
@pytest.mark.parametrize("name", ["fr3_helix.toml", "fr3_helix_sim.toml"])
def test_both_fr3_examples_dry_runs_hold_the_helix(name):
    # Before: fr3_helix.toml (armature 0, friction = false) ended 28.5 deg off the path, the rehearsal plant
    # carrying the URDF's Coulomb friction that the arm compensates itself.
    from chasles.cli import _drive_setup

    _, spec, model, path, law, limits, _ = _drive_setup(ROOT / "examples" / "drive" / name, True)
    arm = _PlantArm(model, spec.robot.q0, pace=False)
    limits.update(_LOOSE_DEADLINE)
    res = franka.drive(
        law, arm=arm, duration=spec.simulation.duration, q_start=spec.robot.q0, limits=franka.SafetyLimits(**limits)
    )
    assert res.status == "ok", res.message
    position, orientation = _pose_errors(res, path)
    keep = res.t >= 0.3  # after the ramp
    # measured: 2e-4 mm / 2e-4 deg (a perfect model at 1 kHz)
    assert np.max(position[keep]) < 2e-3 and np.max(orientation[keep]) < 2e-3


@pytest.mark.slow
def test_a_drive_stopped_before_its_first_cycle_writes_its_data_and_says_why(tmp_path, capsys):
    """No ramp: the helix's first torque jumps beyond the arm's 1000 N m/s, the drive stops at t = 0 with no
    sample. Before: the pictures of zero samples raised IndexError out of the command (exit 1, "internal error")."""
    from chasles.cli import main

    text = (ROOT / "examples" / "drive" / "fr3_helix.toml").read_text()
    scenario = tmp_path / "no_ramp.toml"
    scenario.write_text(text.replace("ramp = 0.3 ", "ramp = 0.0 ", 1))
    out = tmp_path / "out"
    code = main(["drive", "franka", str(scenario), "--dry-run", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and "internal error" not in err, err
    assert "torque_rate" in err and "1000 N m/s" in err, err
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["runs"][0]["status"] == "torque_rate"
    assert (out / "trajectory.csv").exists() and not (out / "path.png").exists()


# -------------------------------------------------------------------- CLI
def _default_sigint():
    """In the child: SIGINT as a terminal delivers it, even where the tests run in a background job (which
    starts every child with SIGINT ignored, and a program keeps an ignored SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _cli_options() -> dict:
    """The ``subprocess.Popen`` keywords of a ``chasles`` child: its output piped, quiet, SIGINT as a terminal's."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), CHASLES_QUIET="1")
    return {
        "stdout": subprocess.PIPE,
        "stderr": subprocess.PIPE,
        "text": True,
        "env": env,
        "preexec_fn": _default_sigint,
    }


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_cli_dry_run_interrupted_mid_motion_writes_the_data_and_exits_130(tmp_path, sig, drive_under_way):
    text = (ROOT / "examples" / "drive" / "fr3_helix_sim.toml").read_text()
    text = text.replace("duration = 3.0 ", "duration = 90.0 ").replace("rate = 0.5 ", "rate = 0.02 ")
    text += "deadline = 0.05\nmax_consecutive_misses = 1000\n"
    scenario = tmp_path / "long.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    # the signal once the law has run 5 s of its 90 (a fixed 40 s sleep ended in the start-up on a loaded machine)
    args = ["drive", "franka", str(scenario), "--dry-run", "--out", str(out), "--no-pictures"]
    proc = drive_under_way(args, after=5.0, **_cli_options())
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    run = json.loads((out / "metrics.json").read_text())["runs"][0]
    assert run["status"] == "interrupted" and "interrupted by SIG" in run["message"], run
    data = np.load(out / "trajectory.npz")
    assert 1000 < len(data["run0_t"]) < 90000 and "torque sent to the arm" in str(data["tau_recorded"])
    assert "internal error" not in stderr


# ------------------------------------------------- conditions of the arm
class _Mode:
    def __init__(self, name):
        self.name = name


class _ModeState:
    def __init__(self, name):
        self.robot_mode = _Mode(name)


@pytest.mark.parametrize(
    ("mode", "remedy"),
    [
        ("Other", "brakes are closed or FCI is not active: open the brakes"),
        ("Reflex", "clear the error"),
        ("UserStopped", "the user stop is pressed: release it"),
        ("Idle", None),
    ],
)
def test_the_arms_mode_names_the_remedy(mode, remedy):
    from chasles.hardware.franka.arm import _PylibfrankaArm

    arm = object.__new__(_PylibfrankaArm)  # no connection: only the mode is read
    arm.host = "172.16.0.2"
    text = arm.not_ready(_ModeState(mode))
    if remedy is None:
        assert text is None
    else:
        assert f"the arm at '172.16.0.2' is in mode {mode}, not Idle: " in text and remedy in text


def test_cli_no_connection_is_a_condition_with_the_remedy(tmp_path, capsys):
    pytest.importorskip("pylibfranka", reason='pylibfranka is missing: pip install "chasles[franka]"')
    from chasles.cli import main

    scenario = ROOT / "examples" / "drive" / "fr3_helix_sim.toml"
    # nothing listens on 127.0.0.2 (franka-sim binds 127.0.0.1 only)
    code = main(["drive", "franka", "--host", "127.0.0.2", str(scenario), "--out", str(tmp_path), "--no-pictures"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "no connection to the arm at '127.0.0.2'" in err and "FCI is active in Desk" in err
    assert "internal error" not in err and not (tmp_path / "metrics.json").exists()


@pytest.mark.slow
def test_cli_scenario_torque_limits_clip_the_torque_sent(tmp_path, capsys):
    # before, [simulation] torque_limits was ignored by the driver: with 0.001 N m it still sent 20 N m
    from chasles.cli import main

    text = (ROOT / "examples" / "drive" / "fr3_helix_sim.toml").read_text()
    text = text.replace(
        "duration = 3.0 ", "duration = 0.5\ntorque_limits = [0.001, 0.001, 0.001, 0.001, 0.001, 0.001, 0.001]"
    )
    text += "deadline = 0.05\nmax_consecutive_misses = 1000\n"
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    code = main(["drive", "franka", str(scenario), "--dry-run", "--out", str(out), "--no-pictures"])
    err = capsys.readouterr().err
    data = np.load(out / "trajectory.npz")
    assert len(data["run0_t"]) > 10 and np.max(np.abs(data["run0_tau"])) <= 1e-3
    # the law cannot follow the helix on 1 mN m: the tracking watchdog or the verdict says so, exit 1
    assert code == 1 and "drive run is not ok" in err, err


# ------------------------------------------------------ monitors, one by one
class _Pose:
    """A path that holds one pose."""

    def __init__(self, g):
        self.g = g

    def pose(self, t):
        return self.g


def _cycle(tool, t=0.5):
    from chasles.hardware.franka.monitors import Cycle

    c = Cycle()
    c.law_phase, c.t, c.tool = True, t, tool
    return c


def _rot_z(deg):
    a = np.radians(deg)
    g = np.eye(4)
    g[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    return g


@pytest.mark.slow
@pytest.mark.parametrize(
    ("rows", "offset_mm", "turn_deg", "stops"),
    [
        ((0, 1, 2, 3, 4, 5), 0.0, 5.1, True),  # hand-made: 5.1 deg about z > 5 deg
        ((0, 1, 2, 3, 4, 5), 0.0, 4.9, False),
        ((0, 1, 2, 3, 4, 5), 10.1, 0.0, True),  # 10.1 mm > 10 mm
        ((0, 1, 2, 3, 4, 5), 9.9, 0.0, False),
        ((3, 4, 5), 0.0, 90.0, False),  # a position task leaves the orientation free
        ((3, 4, 5), 10.1, 0.0, True),
        ((0, 1, 3, 4, 5), 0.0, 90.0, False),  # position + axis: not all three rotations, orientation not judged
    ],
)
def test_the_tracking_watchdog_judges_what_the_law_controls(rows, offset_mm, turn_deg, stops):
    from chasles.hardware.franka.monitors import Monitors, Tracking

    gd = np.eye(4)
    gd[:3, 3] = [0.3, 0.1, 0.5]
    tool = gd @ _rot_z(turn_deg)
    tool[0, 3] += offset_mm * 1e-3
    monitors = Monitors.of(
        _fr3(), franka.SafetyLimits(), _fr3().effort_limits, np.array([[-1.0] * 3, [1.0] * 3]), _Pose(gd), rows
    )
    tracking = [m for m in monitors.tool if isinstance(m, Tracking)]
    assert len(tracking) == 1
    stop = tracking[0].check(_cycle(tool))
    assert (stop is not None) == stops
    if stops:
        assert stop.status == "tracking"
    # never during the start-up move
    c = _cycle(tool)
    c.law_phase = False
    assert tracking[0].check(c) is None
