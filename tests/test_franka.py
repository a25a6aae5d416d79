"""chasles on a Franka arm through pylibfranka, against franka-sim on 127.0.0.1.

The simulator is started and stopped through ``tools/franka_sim.sh`` (its own
venv; ``.ci/run`` installs it). Without it these tests skip, naming the command.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

# End to end with real processes and a simulator: slow (run by CI; skip with -m 'not slow').
pytestmark = pytest.mark.slow

pylibfranka = pytest.importorskip("pylibfranka", reason='pylibfranka is missing: pip install "chasles[franka]"')

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "tools" / "franka_sim.sh"
HOST = "127.0.0.1"


def _sim(command: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SCRIPT), command], capture_output=True, text=True, timeout=600)


def test_arm_sits_still_when_idle(franka_sim):
    # With no controller running, franka-sim holds the arm with its own
    # position servo; the armature of the offline model is what keeps that
    # servo stable (without it the wrist drifted 2 rad in 3 s).
    robot = pylibfranka.Robot(HOST, pylibfranka.RealtimeConfig.kIgnore)
    first = robot.read_once()
    q0 = np.array(first.q)
    peak_speed = 0.0
    start = time.monotonic()
    while time.monotonic() - start < 2.0:
        state = robot.read_once()
        peak_speed = max(peak_speed, float(np.max(np.abs(state.dq))))
    drift = float(np.max(np.abs(np.array(state.q) - q0)))
    assert drift < 1e-9, f"idle arm drifted {drift:.3g} rad"
    assert peak_speed < 1e-9, f"idle arm moved at {peak_speed:.3g} rad/s"


# ----------------------------------------------------------------- driving
from chasles import metrics, models, paths  # noqa: E402
from chasles.control import ScrewTrackingController  # noqa: E402
from chasles.errors import PrecheckError  # noqa: E402
from chasles.hardware.franka import driver as franka  # noqa: E402

#: franka-sim's MuJoCo model carries this motor armature (tools/franka_sim_mjcf.py).
SIM_ARMATURE = 0.195
QR = np.array(models.fr3().configurations["qr"])
BOX = [[-1.0, -1.0, -0.2], [1.0, 1.0, 1.5]]
#: franka-sim warns below this real-time factor (RTF_WARN_THRESHOLD); a run below
#: it lost physics steps to the machine's load, not to the controller.
REAL_TIME = 0.95


def _read_state():
    """``(q, dq)`` read from the arm by a connection that is closed on return (the arm serves one client)."""
    robot = pylibfranka.Robot(HOST, pylibfranka.RealtimeConfig.kIgnore)
    state = robot.read_once()
    return np.array(state.q), np.array(state.dq)


#: The joint speed, rad/s, below which :func:`_settled_state` takes the arm as at rest.
SETTLED_SPEED = 1e-6


def _settled_state(timeout: float = 60.0):
    """``(q, dq)`` once the simulator's hold servo has brought the arm to rest (after an earlier test)."""
    end = time.monotonic() + timeout
    q, dq = _read_state()
    while np.max(np.abs(dq)) > SETTLED_SPEED and time.monotonic() < end:
        time.sleep(0.2)
        q, dq = _read_state()
    return q, dq


def _log_since(log: Path, offset: int) -> str:
    with open(log, encoding="utf-8", errors="replace") as f:
        f.seek(offset)
        return f.read()


def _log_once(log: Path, offset: int, line: str, timeout: float = 60.0) -> str:
    """The simulator's log since ``offset`` once it holds ``line`` (or after ``timeout`` s, a hang): the server
    logs in its own process, later than a fixed sleep on a loaded machine."""
    end = time.monotonic() + timeout
    text = _log_since(log, offset)
    while line not in text and time.monotonic() < end:
        time.sleep(0.1)
        text = _log_since(log, offset)
    return text


def _at_rest(speed: float, timeout: float = 60.0) -> float:
    """The arm's largest joint speed, rad/s, once below ``speed`` (or after ``timeout`` s): the hold servo's
    settling takes the simulator's physics time, which a loaded machine stretches in wall time."""
    end = time.monotonic() + timeout
    dq = _read_state()[1]
    while np.max(np.abs(dq)) >= speed and time.monotonic() < end:
        time.sleep(0.1)
        dq = _read_state()[1]
    return float(np.max(np.abs(dq)))


def _violations(text: str) -> list[str]:
    return [line for line in text.splitlines() if "motion limit violated" in line or "reflex" in line.lower()]


def _helix_controller():
    model = models.fr3(armature=SIM_ARMATURE)
    g0 = model.fk(QR)
    helix = paths.helix(g0, point=g0[:3, 3] + [0.0, 0.05, 0.0], axis=[0, 0, 1], pitch=0.02, rate=0.5)
    path = franka.ramp_in(helix, 0.3)
    return ScrewTrackingController(model, path, kp=3600.0, kv=120.0, friction=False), path


def test_helix_with_screw_tracking_on_the_fr3(franka_sim):
    runs = []
    for _ in range(3):
        offset = franka_sim.stat().st_size
        law, path = _helix_controller()
        res = franka.drive(law, HOST, duration=3.0, q_start=QR, realtime=False)
        log = _log_since(franka_sim, offset)
        stats = res.cycle_stats()
        keep = res.t >= 0.3  # after the ramp
        position, orientation = metrics.pose_error(res, path)
        stats["tracking"] = (
            (round(float(np.max(position[keep])), 3), round(float(np.max(orientation[keep])), 3))
            if keep.any()
            else None
        )
        stats["status"] = res.status
        runs.append(stats)
        print("franka-sim helix:", res.status, stats)
        # a run stopped by missed deadlines, or by a late state (franka-sim's stream stalls ~30 ms on a loaded
        # host, over the arm's 20 cycles), was stopped by the machine's scheduling, not by the law
        late = res.status == "arm_lost" and "the arm or the link is late" in res.message  # the stream watchdog
        stats["message"] = res.message
        if res.status != "deadline" and not late:
            break
    else:
        pytest.skip(f"this machine missed the 1 ms loop's deadlines or stalled its state stream in three runs: {runs}")
    assert res.status == "ok", res.message
    # the law ran its 3 s of the simulator's physics time, the last state within one gap between states of it
    assert 3.0 - np.max(np.diff(res.t)) - 1e-9 <= res.t[-1] <= 3.0 + 0.5e-3, (res.t[-1], np.max(np.diff(res.t)))
    # the tool from the arm's reported joint angles, issue 28's 0.1 mm / 0.1 deg, at any load: the law's time
    # is the simulator's physics time (chasles.hardware.franka.elapsed), which its state stream does not
    # keep when loaded. Measured at 0.57-0.71 x real time (262-598 repeated states, 1,940-3,645 physics steps
    # without a state of their own): 0.063 mm / 0.028 deg, what the simulator's 0.2 N m joint friction the
    # law does not cancel leaves (offline in the same MuJoCo model, without it: 8e-4 mm); with the law at
    # the stamped time before: 0.42-0.64 mm at 0.47-0.49 x, 0.10-0.22 mm at 0.96-0.99 x.
    assert np.max(position[keep]) < 0.1, f"{np.max(position[keep]):.3f} mm at {stats['realtime_factor']:.3f} x"
    assert np.max(orientation[keep]) < 0.1, f"{np.max(orientation[keep]):.3f} deg at {stats['realtime_factor']:.3f} x"
    assert not _violations(log), _violations(log)
    # ... and the pose the arm itself reports (O_T_EE, link7, moved to the flange)
    desired = path.poses(res.t)
    reported = np.linalg.norm(res.reported_poses[:, :3, 3] - desired[:, :3, 3], axis=1)
    assert np.max(reported[keep]) < 1e-3
    assert res.model_check.frame == "link7" and not res.model_check.gravity_reported


def test_model_check_refuses_a_wrong_model_and_the_arm_stays_still(franka_sim):
    wrong = models.with_payload(models.fr3(armature=SIM_ARMATURE), 1.0, [0.0, 0.0, 0.05])
    before, _ = _settled_state()
    settled_at = time.monotonic()
    law = franka.JointMove(wrong, before, before, 1.0)
    offset = franka_sim.stat().st_size
    with pytest.raises(franka.ModelMismatchError, match=r"gravity .* N m \(\d+\.\d+%\)") as info:
        franka.drive(law, HOST, duration=1.0, realtime=False, limits=franka.SafetyLimits(workspace=BOX))
    assert info.value.check.gravity_error > 0.3  # 1 kg 5 cm past the flange
    # No torque was sent: the simulator never received a Move, so it never left its idle hold ...
    log = _log_since(franka_sim, offset)
    assert "Received Move command" not in log, log
    # ... and the arm is as still as that hold keeps it. The state arrives in float32, so an angle may tick
    # by a float32 step (3e-8 rad at 0.47 rad) while the hold settles after an earlier run: two steps, the
    # 1e-9 rad of test_arm_sits_still_when_idle, and what the hold may still move it at the speed taken as
    # settled (a loaded CI machine: 8e-9 rad on joints near 0 during the refused drive). A torque from a
    # model 1 kg off moves the arm by about 1e-3 rad in 0.1 s (0.3 N m on about 0.5 kg m^2).
    after = _read_state()[0]
    elapsed = time.monotonic() - settled_at
    bound = 2 * np.spacing(np.abs(before).astype(np.float32)) + 1e-9 + SETTLED_SPEED * elapsed
    assert np.all(np.abs(after - before) <= bound), (after - before, elapsed)


class _Step:
    """Holds, then adds a torque step on one joint (the torque-rate test)."""

    def __init__(self, model, q, joint, size, at=0.2):
        self.model, self.base = model, franka.JointMove(model, q, q, 10.0)
        self.joint, self.size, self.at = joint, size, at

    def torque(self, t, q, qd):
        tau = self.base.torque(t, q, qd)
        if t >= self.at:
            tau[self.joint] += self.size
        return tau


class _Slow:
    """Holds, but takes 1.5 ms per call from ``at`` on (the deadline test)."""

    def __init__(self, model, q, at=0.2):
        self.model, self.base, self.at = model, franka.JointMove(model, q, q, 10.0), at

    def torque(self, t, q, qd):
        if t >= self.at:
            end = time.perf_counter() + 1.5e-3
            while time.perf_counter() < end:
                pass
        return self.base.torque(t, q, qd)


# franka-sim on a loaded 2-core host misses its 1 ms pace and stalls its state stream (measured up to 29 ms):
# deadlines and the communication watchdog loose enough for that (a real arm keeps the defaults).
_LOOSE_DEADLINE = {"deadline": 0.05, "max_consecutive_misses": 100, "max_missing_states": 100}


@pytest.mark.parametrize(
    ("make", "limits", "status"),
    [
        (lambda m: _Step(m, QR, 0, 10.0), {}, "torque_rate"),
        (
            lambda m: franka.JointMove(m, QR, QR + [0.4, 0, 0, 0, 0, 0, 0], 1.0),
            {"velocity_fraction": 0.1},
            "joint_velocity",
        ),
        (
            lambda m: franka.JointMove(m, QR, QR + [0.4, 0, 0, 0, 0, 0, 0], 1.0),
            {"workspace": [[0.25, -0.05, 0.4], [0.4, 0.05, 0.6]]},
            "workspace",
        ),
        (lambda m: _Slow(m, QR), {"deadline": 0.8e-3, "max_consecutive_misses": 3}, "deadline"),
    ],
    ids=["torque_rate", "joint_velocity", "workspace", "deadline"],
)
def test_each_limit_stops_the_arm_cleanly(franka_sim, make, limits, status):
    model = models.fr3(armature=SIM_ARMATURE)
    for _ in range(3):
        offset = franka_sim.stat().st_size
        res = franka.drive(
            make(model),
            HOST,
            duration=2.0,
            q_start=QR,
            realtime=False,
            # Each limit alone: the others' compute deadline is generous so that a loaded machine cannot trip it
            # first (the deadline case keeps the default 0.8 ms, 3 in a row).
            limits=franka.SafetyLimits(**{"workspace": BOX, **_LOOSE_DEADLINE, **limits}),
        )
        # The deadline case's 0.8 ms holds for the start-up move too, where a loaded machine can miss it before
        # the law's slow calls begin: that stop is the machine's scheduling, not the law's (as in the helix test).
        if not (res.status == "deadline" and "(start-up move)" in res.message):
            break
        _log_once(franka_sim, offset, "Motion finished")
    else:
        pytest.skip(f"this machine missed the 0.8 ms deadline in the start-up move in three runs: {res.message}")
    assert res.status == status, res.message
    assert res.t[-1] < 2.0
    # clean: the simulator saw the motion end normally and logged no violation;
    # afterwards the arm is held still
    log = _log_once(franka_sim, offset, "Motion finished")
    assert not _violations(log), _violations(log)
    assert "Motion finished" in log
    # the simulator's hold servo brings a moving arm to rest (a few 1e-4 rad/s
    # left after 0.5 s of its physics, from 0.26 rad/s)
    assert _at_rest(1e-3) < 1e-3


def test_cli_drive_franka_on_the_simulator(franka_sim, tmp_path, capsys):
    import json

    from chasles.cli import main

    offset = franka_sim.stat().st_size
    scenario = ROOT / "examples" / "drive" / "fr3_helix_sim.toml"
    code = main(["drive", "franka", "--host", HOST, str(scenario), "--out", str(tmp_path), "--no-pictures"])
    printed = capsys.readouterr()
    assert "real time: " in printed.out and "model check: mass matrix max error" in printed.out
    run = json.loads((tmp_path / "metrics.json").read_text())["runs"][0]
    assert {"cycle_p50_us", "cycle_p99_us", "cycle_worst_us", "cycle_deadline_misses"} <= set(run)
    factor = run["cycle_realtime_factor"]  # None: the law never started (the run stopped in its start-up move)
    if factor is not None and factor >= REAL_TIME and run["status"] != "deadline":  # else: see the helix test
        # Below real time franka-sim applies late commands in bursts, two in one of its steps, and then
        # logs twice the (limited) rate of each: the simulator's log is judged at real time only.
        assert not _violations(_log_since(franka_sim, offset))
        assert code == 0, printed.err
        # 3 s of the simulator's physics time, the last state within a gap between states of it (up to 15 ms)
        assert run["status"] == "ok" and run["duration"] == pytest.approx(3.0, abs=0.02)
    else:
        why = (run["status"], run.get("message"), printed.err)
        assert code in (0, 1) and (code == 0) == (run["status"] == "ok"), why
        assert factor is not None or run["status"] != "ok", why


# ------------------------------------------- issue 28: the faults, on franka-sim
def _helix_law(model, radius=0.05):
    g0 = model.fk(QR)
    helix = paths.helix(g0, point=g0[:3, 3] + [0.0, radius, 0.0], axis=[0, 0, 1], pitch=0.02, rate=0.5)
    path = franka.ramp_in(helix, 0.3)
    return ScrewTrackingController(model, path, kp=3600.0, kv=120.0, friction=False), path


def test_unseen_armature_is_stopped_by_the_tracking_watchdog_on_the_simulator(franka_sim):
    # franka-sim's joints carry 0.195 kg m^2 of motor armature; a law without it ran 3 s at 45.8 deg off the path.
    # First the arm is parked at qr with the right model (a start-up move with the wrong one ends 0.1 rad off,
    # and the watchdog then stops the law at its first cycle, with no sample to look at).
    # The parking drive's pace is not what is tested: the loose deadline and stream watchdog of the other runs
    # here (with the defaults, a loaded machine stopped it with "deadline" before the law under test ran).
    park = franka.JointMove(models.fr3(armature=SIM_ARMATURE), _settled_state()[0], QR, 1.0)
    parked = franka.drive(
        park, HOST, duration=2.0, realtime=False, limits=franka.SafetyLimits(workspace=BOX, **_LOOSE_DEADLINE)
    )
    assert parked.status == "ok", parked.message
    law, path = _helix_law(models.fr3())
    offset = franka_sim.stat().st_size
    limits = franka.SafetyLimits(workspace=BOX, tracking_mm=10.0, tracking_deg=5.0, **_LOOSE_DEADLINE)
    res = franka.drive(law, HOST, duration=3.0, q_start=QR, realtime=False, limits=limits)
    assert res.status == "tracking", res.message
    position, orientation = metrics.pose_error(res, path)
    assert len(res.t) > 100 and np.max(position) <= 10.0 and np.max(orientation) <= 5.0 and res.t[-1] < 3.0
    log = _log_once(franka_sim, offset, "Motion finished")
    assert "Motion finished" in log and not _violations(log), _violations(log)


def test_unreachable_helix_is_refused_and_the_arm_does_not_move(franka_sim):
    law, _ = _helix_law(models.fr3(armature=SIM_ARMATURE), radius=2.0)
    offset = franka_sim.stat().st_size
    with pytest.raises(PrecheckError, match="drive refused before moving: the helix path from the start"):
        franka.drive(law, HOST, duration=3.0, q_start=QR, realtime=False, limits=franka.SafetyLimits(workspace=BOX))
    assert "Received Move command" not in _log_since(franka_sim, offset)


def test_tiny_torque_limits_are_never_exceeded_on_the_simulator(franka_sim):
    law, _ = _helix_law(models.fr3(armature=SIM_ARMATURE))
    limits = franka.SafetyLimits(workspace=BOX, saturation=np.full(7, 1e-3), **_LOOSE_DEADLINE)
    res = franka.drive(law, HOST, duration=0.5, q_start=QR, realtime=False, limits=limits)
    # the torque the simulator reports it was commanded (tau_J_d), every cycle, and what was sent
    assert len(res.t) > 100 and np.max(np.abs(res.tau_reported)) <= 1e-3 + 1e-9
    assert np.max(np.abs(res.tau_sent)) <= 1e-3


class _KillsTheSimulator:
    """Screw tracking that kills franka-sim (SIGKILL) at ``at`` s of the law."""

    def __init__(self, law, pid, at):
        self.law, self.pid, self.at, self.killed = law, pid, at, False
        self.model, self.path = law.model, law.path

    def reset(self):
        self.law.reset()

    def torque(self, t, q, qd):
        if t >= self.at and not self.killed:
            os.kill(self.pid, 9)
            self.killed = True
        return self.law.torque(t, q, qd)


def _wait_gone(pid: int, timeout: float = 10.0) -> None:
    """Until process ``pid`` has exited (a SIGKILL is delivered asynchronously)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)


def test_simulator_killed_mid_run_is_reported_as_a_lost_arm(franka_sim):
    pid = int((franka_sim.parent / "server.pid").read_text())
    law, _ = _helix_law(models.fr3(armature=SIM_ARMATURE))
    try:
        res = franka.drive(
            _KillsTheSimulator(law, pid, 0.5),
            HOST,
            duration=3.0,
            q_start=QR,
            realtime=False,
            limits=franka.SafetyLimits(workspace=BOX, **_LOOSE_DEADLINE),
        )
    finally:
        _wait_gone(pid)
        assert _sim("start").returncode == 0
    assert res.status == "arm_lost", res.message
    assert "the arm stopped answering" in res.message or "without a state" in res.message
    assert 0.45 < res.t[-1] < 0.7, res.t[-1]


def test_realtime_on_this_kernel_is_a_condition_with_the_remedy(franka_sim, tmp_path, capsys):
    from chasles.cli import main

    if Path("/sys/kernel/realtime").exists():
        pytest.skip("this kernel has real-time capabilities")
    scenario = tmp_path / "rt.toml"
    scenario.write_text(
        (ROOT / "examples" / "drive" / "fr3_helix_sim.toml").read_text().replace("realtime = false", "realtime = true")
    )
    code = main(["drive", "franka", "--host", HOST, str(scenario), "--out", str(tmp_path / "out"), "--no-pictures"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "no real-time capabilities" in err and "PREEMPT_RT" in err and "internal error" not in err


def test_cli_sigint_mid_motion_on_the_simulator_writes_the_data_and_exits_130(franka_sim, tmp_path, drive_under_way):
    import json
    import signal

    text = (ROOT / "examples" / "drive" / "fr3_helix_sim.toml").read_text()
    text = text.replace("duration = 3.0 ", "duration = 90.0 ").replace("rate = 0.5 ", "rate = 0.02 ")
    text += "deadline = 0.05\nmax_consecutive_misses = 1000\n"
    scenario = tmp_path / "long.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), CHASLES_QUIET="1")
    offset = franka_sim.stat().st_size
    # SIGINT once the law has run 5 s of the simulator's time (a fixed 40 s sleep can end in the start-up move on
    # a loaded machine: the precheck, the kernels' compilation and the move outlast it)
    proc = drive_under_way(
        ["drive", "franka", "--host", HOST, str(scenario), "--out", str(out), "--no-pictures"],
        after=5.0,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        # SIGINT as a terminal delivers it, also where the tests run in a background job (SIGINT ignored)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    run = json.loads((out / "metrics.json").read_text())["runs"][0]
    assert run["status"] == "interrupted" and "interrupted by SIGINT" in run["message"], run
    assert len(np.load(out / "trajectory.npz")["run0_t"]) > 1000
    log = _log_once(franka_sim, offset, "Motion finished")
    assert "Motion finished" in log and not _violations(log)
