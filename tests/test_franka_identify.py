"""Payload identification on a Franka arm through the driver: the rehearsal (always) and franka-sim (when installed).

Oracles: the payload the test draws and puts in the rehearsal arm's physics (chasles' rigid-body plant of the
FR3 with the payload, under gravity, the arm compensating only the model's weight as a Franka does, its
``tau_J`` the link-side torque), independently of the estimator; the joint, velocity limits of the model
for the excitation the arm was sent; on franka-sim, the unloaded arm (its MuJoCo model has no payload: the
estimate must find none) and the simulator's own log (no reflex, no motion limit violated).
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import pytest

from chasles import identify, models
from chasles._compiled import api as fast
from chasles.errors import PrecheckError
from chasles.hardware.franka.identification import excite, measured_run
from chasles.hardware.franka.limits import CYCLE, SafetyLimits
from chasles.hardware.franka.rehearsal import _PlantArm, _PlantState
from chasles.sim.plants import RigidBodyPlant

ROOT = Path(__file__).resolve().parents[1]
#: franka-sim's motor armature (tools/franka_sim_mjcf.py), also the rehearsal's.
ARMATURE = 0.195
FR3_ACCELERATION = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
TORQUE_NOISE = 0.05  # N m RMS on the measured joint torques
#: This machine's scheduling is not a real-time kernel's: the deadline watchdog is loosened in the rehearsal, and
#: the state-stream watchdog on franka-sim (its stream stalls up to ~30 ms on a loaded host, over the default 20).
LOOSE = {
    "deadline": 0.05,
    "max_consecutive_misses": 10**6,
    "max_missing_states": 100,
    "tool_speed": 1.5,
    "tracking_mm": 20.0,
}


def _model():
    return models.fr3(armature=ARMATURE).replace(coulomb=np.zeros(7), viscous=np.zeros(7))


def _excitation(model, velocity_fraction=0.8):
    return identify.excitation(
        model,
        model.configurations["qr"],
        duration=6.0,
        harmonics=4,
        periods=2,
        amplitude=0.4,
        limits={"acceleration": FR3_ACCELERATION, "velocity": velocity_fraction * model.velocity_limits},
    )


class _LoadedArm(_PlantArm):
    """The rehearsal arm with a payload its model does not know: gravity in the physics, the arm adding the model's.

    A Franka arm adds the weight of the links (and of the load it was told about) to the torque it is sent;
    the payload's weight is left to the law. ``tau_J`` is what its link-side torque sensors read: the torque
    sent plus the model's weight (:class:`_PlantState`).
    """

    def __init__(self, model, payload, q0):
        super().__init__(model, q0, pace=False)
        self.plant = RigidBodyPlant(models.with_payload(model, *payload))
        self.plant.reset(np.array(q0, dtype=float), np.zeros(model.n))
        self.started = False

    def start(self):
        self.started = True
        super().start()

    def write(self, command, finished=False):
        q = np.array(self.plant.state()[0])
        z = np.zeros(self.robot.n)
        weight = fast.inverse_dynamics(self.robot, q, z, z, friction=False)
        self.plant.advance(np.asarray(command, dtype=float) + weight, CYCLE)
        self._last = np.array(command, dtype=float)
        self._t += CYCLE


@pytest.mark.slow
def test_the_rehearsal_arm_identifies_the_payload_from_its_reported_states():
    model = _model()
    rng = np.random.default_rng(3)
    m, c = 1.1, np.array([0.015, -0.02, 0.05])
    Ic = np.diag([4e-3, 3e-3, 2e-3])
    arm = _LoadedArm(model, (m, c, Ic), model.configurations["qr"])
    motion = _excitation(model)
    result, tau_j, weighed = excite(model, motion, arm=arm, limits=SafetyLimits(**LOOSE))
    assert result.status == "ok", result.message
    assert arm.load == (0.0, [0.0, 0.0, 0.0], [0.0] * 9)  # told it carries no load before the model check
    assert weighed  # tau_J at rest is the arm's weight: the estimate is made with gravity
    # The arm followed the excitation inside its limits (the drive's watchdogs were on).
    assert np.all(result.q >= model.lower) and np.all(result.q <= model.upper)
    assert np.all(np.abs(result.qd) <= 0.8 * model.velocity_limits)
    run = measured_run(result, tau_j)
    noisy = dataclasses.replace(run, tau=run.tau + rng.normal(0.0, TORQUE_NOISE, run.tau.shape))
    estimate = identify.payload(model, noisy, friction="none")
    assert abs(estimate.mass - m) <= 0.01 * m, estimate.mass
    assert np.linalg.norm(estimate.com - c) <= 2e-3, estimate.com
    assert abs(estimate.mass - m) <= 3 * estimate.mass_std
    assert np.all(estimate.pseudo_inertia_eigenvalues >= -1e-12 * estimate.pseudo_inertia_eigenvalues.max())


class _OutOfStepArm(_PlantArm):
    """franka-sim under load, with a payload: its state stream not in step with its physics.

    Each state comes a period of 1 ms after the previous one, but the physics (the model with the payload,
    gravity cancelled as franka-sim's ``gravcomp`` does) has advanced ``steps[k]`` cycles under the last
    command written (0: the same state again); the state is float32, as on the wire, and its ``tau_J`` is
    the torque the physics applied (franka-sim's). ``times`` is the physics' own time at each state.
    """

    def __init__(self, model, payload, q0, steps):
        super().__init__(model, q0, pace=False)
        loaded = models.with_payload(model, *payload).replace(coulomb=np.zeros(7), viscous=np.zeros(7))
        self.plant = RigidBodyPlant(loaded, gravity=np.zeros(3))
        self.plant.reset(np.array(q0, dtype=float), np.zeros(model.n))
        self.steps, self.k, self.times = list(steps), 0, []
        self._command = np.zeros(model.n)

    def read_once(self):
        _, period = super().read_once()
        for _ in range(self.steps[self.k % len(self.steps)] if period > 0 else 0):
            self.plant.advance(self._command, CYCLE)
            self._t += CYCLE
        self.k += 1
        q, dq = (np.asarray(x, dtype=np.float32).astype(float) for x in self.plant.state())
        self.times.append(self._t)
        state = _PlantState(self.robot, q, dq, self._t, self._command)
        state.tau_J = list(self._command)
        return state, period

    def write(self, command, finished=False):
        self._command = np.array(command, dtype=float)


@pytest.mark.slow
def test_a_state_stream_out_of_step_with_the_physics_identifies_the_payload_as_in_lockstep():
    # franka-sim under load: 0 to 4 physics steps between states stamped 1 ms apart. The samples fitted are on
    # the physics' time (the loop's), none repeated, interpolated onto its 1 ms grid: the estimate is the
    # lockstep one. Oracle: the payload drawn and put in the arm's physics.
    model = _model()
    m, c = 1.1, np.array([0.015, -0.02, 0.05])
    Ic = np.array([[4e-3, 4e-4, -3e-4], [4e-4, 3e-3, 2e-4], [-3e-4, 2e-4, 2e-3]])
    motion = _excitation(model)
    steps = np.random.default_rng(7).choice([0, 1, 1, 1, 2, 3, 4], size=5000)
    errors = {}
    for name, stream in (("lockstep", [1]), ("out of step", steps)):
        arm = _OutOfStepArm(model, (m, c, Ic), model.configurations["qr"], stream)
        result, tau_j, _ = excite(model, motion, arm=arm, limits=SafetyLimits(**LOOSE))
        assert result.status == "ok", result.message
        gaps = np.diff(result.t) / CYCLE
        assert np.all(np.abs(gaps - np.round(gaps)) < 1e-6) and np.all(gaps >= 1 - 1e-6)  # whole cycles, no repeat
        run = measured_run(result, tau_j)
        estimate = identify.payload(model, run, friction="none", gravity=np.zeros(3))
        errors[name] = (estimate.mass - m, float(np.linalg.norm(estimate.com - c)), estimate.mass_std)
        if name == "out of step":
            assert result.repeated_states > 100 and result.unreported_cycles > 500
    print(errors)
    for name, (dm, dc, std) in errors.items():
        assert abs(dm) <= 0.01 * m and dc <= 2e-3 and abs(dm) <= 3 * std, (name, dm, dc, std)


@pytest.mark.slow
def test_an_excitation_beyond_the_drive_limits_is_refused_before_the_arm_moves():
    model = _model()
    arm = _LoadedArm(model, (0.5, np.zeros(3), np.zeros((3, 3))), model.configurations["qr"])
    motion = _excitation(model)  # designed inside 0.8 of the velocity limits
    with pytest.raises(PrecheckError, match=r"identification refused before moving: .* joint \d velocity"):
        excite(model, motion, arm=arm, limits=SafetyLimits(**{**LOOSE, "velocity_fraction": 0.3}))
    assert not arm.started


@pytest.mark.slow
def test_cli_identify_on_the_rehearsal_arm_writes_the_payload_of_the_unloaded_arm(tmp_path, capsys):
    from chasles.cli import main

    text = (ROOT / "examples" / "drive" / "identify_fr3.toml").read_text()
    text = text.replace("duration = 15.0 ", "duration = 6.0 ").replace("periods = 3", "periods = 2")
    scenario = tmp_path / "identify.toml"
    scenario.write_text(text + "deadline = 0.05\nmax_consecutive_misses = 1000000\n")
    out = tmp_path / "out"
    code = main(["identify", str(scenario), "--robot", "franka", "--dry-run", "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    record = json.loads((out / "payload.json").read_text())
    # The rehearsal arm is the model itself: no payload; 3 standard deviations and 5 g bound it.
    assert abs(record["mass"]) <= max(3 * record["mass_std"], 0.005), record["mass"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] and metrics["plant"].startswith("dry run")
    assert main(["identify", str(scenario), "--dry-run", "--out", str(out)]) == 2  # --dry-run needs --robot franka
    assert "--robot franka" in capsys.readouterr().err


# ------------------------------------------------------------------ franka-sim
HOST = "127.0.0.1"  # franka-sim (the franka_sim fixture of conftest.py)


@pytest.mark.slow
def test_identification_on_franka_sim_runs_as_a_drive_and_finds_the_unloaded_arm(franka_sim):
    """franka-sim has no payload (its MJCF model is the bare FR3; ``setLoad`` changes only the reported state).

    Its ``tau_J`` is the torque commanded and its physics cancel gravity (``gravcomp``): the estimate is made
    without gravity, from the inertial torques alone, and must find no mass. On a loaded machine its state
    stream is not in step with its physics (states repeated, or several physics steps apart, each stamped
    1 ms later): the loop keeps the law's time and the recorded samples on the physics' time
    (:mod:`chasles.hardware.franka.elapsed`), does not record a repeated state, and the estimate is made
    from the samples interpolated onto the 1 ms grid of that time.
    """
    model = models.fr3(armature=ARMATURE)
    motion = _excitation(model)
    offset = franka_sim.stat().st_size
    # franka-sim's state stream stalls for up to ~20 ms under load while its physics runs on under the last
    # command: the tracking error the next state shows asks for a torque step the rate limit spreads over a few
    # cycles (a lag of 6.1 N m measured; the fit uses the torque applied, tau_J, so a lag does not bias it)
    limits = SafetyLimits(**{**LOOSE, "rate_lag": 30.0})
    result, tau_j, weighed = excite(model, motion, HOST, realtime=False, limits=limits)
    with open(franka_sim, encoding="utf-8", errors="replace") as f:
        f.seek(offset)
        log = f.read()
    stats = result.cycle_stats()
    print({k: stats.get(k) for k in ("realtime_factor", "repeated_states", "unreported_cycles")}, len(result.t))
    # The drive's precheck let it through, its watchdogs watched it to the end: the simulator saw no reflex, no
    # violation, and every reported state is inside the limits.
    assert result.status == "ok", result.message
    assert not [line for line in log.splitlines() if "limit violated" in line or "reflex" in line.lower()]
    assert np.all(result.q >= model.lower) and np.all(result.q <= model.upper)
    assert np.all(np.abs(result.qd) <= 0.8 * model.velocity_limits)
    assert not weighed  # franka-sim reports tau_J without the arm's weight
    # The recorded samples are on the physics' time: whole cycles apart, none twice, over the whole excitation.
    gaps = np.diff(result.t) / CYCLE
    assert np.all(np.abs(gaps - np.round(gaps)) < 1e-6) and np.all(gaps >= 1 - 1e-6)
    assert result.t[-1] == pytest.approx(motion.duration + 0.5, abs=2 * CYCLE)
    run = measured_run(result, tau_j)
    estimate = identify.payload(model, run, friction="identify", gravity=np.zeros(3))
    print(estimate.mass, estimate.mass_std, estimate.com)
    # measured under load (0.8-0.99 x real time, 18-463 repeated states, 20-40 % of the samples 2-18 cycles
    # apart), six runs: 0.0009-0.0020 kg, standard deviation 0.0008-0.0019 kg
    assert abs(estimate.mass) <= max(3 * estimate.mass_std, 0.01), (estimate.mass, estimate.mass_std)
    assert estimate.mass_std <= 0.01
    assert np.all(estimate.pseudo_inertia_eigenvalues >= -1e-12 * estimate.pseudo_inertia_eigenvalues.max())


@pytest.mark.slow
def test_franka_sim_accepts_the_load_and_reports_it(franka_sim):
    from chasles.hardware.franka.arm import _PylibfrankaArm
    from chasles.hardware.franka.load import set_load

    inertia = np.array([[2.0e-4, 1.0e-5, -2.0e-5], [1.0e-5, 1.5e-4, 3.0e-5], [-2.0e-5, 3.0e-5, 1.0e-4]])
    arm = _PylibfrankaArm(HOST, realtime=False)
    try:
        sent = set_load(arm, {"mass": 0.05, "F_x_Cload": [0.0, 0.01, 0.04], "load_inertia": inertia.flatten(order="F")})
        end = time.monotonic() + 30.0  # the states streamed after the command carry the load (a hang: 30 s)
        state = arm.read_state()
        while state.m_load <= 0 and time.monotonic() < end:  # not a count of states: the simulator takes
            # the command in its own thread, which a loaded host may run late
            state = arm.read_state()
    finally:
        arm.close()
    assert state.m_load == pytest.approx(0.05)
    assert list(state.F_x_Cload) == pytest.approx([0.0, 0.01, 0.04])
    assert list(state.I_load) == pytest.approx([inertia[i, j] for j in range(3) for i in range(3)])  # column-major
    assert sent["load_inertia"] == pytest.approx(list(state.I_load))


@pytest.mark.slow
def test_cli_identify_on_the_rehearsal_arm_interrupted_writes_the_samples_so_far_and_exits_130(
    tmp_path, capsys, monkeypatch
):
    from chasles.cli import main
    from chasles.hardware.franka import rehearsal

    text = (ROOT / "examples" / "drive" / "identify_fr3.toml").read_text()
    scenario = tmp_path / "identify.toml"
    scenario.write_text(text + "deadline = 0.05\nmax_consecutive_misses = 1000000\n")
    read_once, calls = rehearsal._PlantArm.read_once, []

    def interrupted(self):  # Ctrl-C 8 s into the session (the start-up move, then the excitation)
        calls.append(1)
        if len(calls) == 8000:
            raise KeyboardInterrupt
        return read_once(self)

    monkeypatch.setattr(rehearsal._PlantArm, "read_once", interrupted)
    out = tmp_path / "out"
    code = main(["identify", str(scenario), "--robot", "franka", "--dry-run", "--out", str(out), "--no-pictures"])
    assert code == 130, capsys.readouterr().err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["complete"] and metrics["status"] == "interrupted", metrics
    assert "interrupted by" in metrics["message"]
    record = json.loads((out / "payload.json").read_text())
    # the rehearsal arm is the model: no payload in the part of the excitation that ran
    assert abs(record["mass"]) <= max(3 * record["mass_std"], 0.005), record["mass"]


def test_measured_run_puts_the_samples_on_the_grid_of_their_time_and_leaves_repeats_out():
    # Samples 1 to 4 cycles apart on the physics' time, some repeated with a later stamp (a repeat at rest the
    # joints could not date): the run on the 1 ms grid is the motion itself (oracle: q = sin, tau = cos) to the
    # linear interpolation's error, the repeats left out.
    import types

    rng = np.random.default_rng(5)
    cycles = np.cumsum(rng.choice([1, 1, 2, 3, 4], size=800))
    t = np.concatenate([[0.0], CYCLE * cycles])
    q = np.sin(np.outer(t, np.arange(1, 8)))
    repeats = np.sort(rng.choice(np.arange(1, len(t) - 1), size=40, replace=False))
    order = np.sort(np.concatenate([np.arange(len(t)), repeats]))
    stamped = t[order] + CYCLE * np.isin(np.arange(len(order)), np.searchsorted(order, repeats) + 1)
    m = len(order)
    result = types.SimpleNamespace(
        t=stamped,
        q=q[order],
        qd=q[order] + 1.0,
        poses=np.zeros((m, 4, 4)),
        twists=np.zeros((m, 6)),
        sigma_min=np.zeros(m),
        status="ok",
        message="",
        controller="c",
        plant="p",
    )
    run = measured_run(result, np.cos(np.outer(t, np.arange(1, 8)))[order])
    assert run.t[1] - run.t[0] == pytest.approx(CYCLE) and run.t[-1] == pytest.approx(t[-1])
    truth = np.sin(np.outer(run.t, np.arange(1, 8)))
    # linear interpolation over gaps of up to 4 ms of sin(7 t): at most (7 * 0.004)^2 / 8 = 1e-4
    assert np.max(np.abs(run.q - truth)) <= 1.1e-4
    assert np.max(np.abs(run.tau - np.cos(np.outer(run.t, np.arange(1, 8))))) <= 1.1e-4
