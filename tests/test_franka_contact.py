"""The force laws on the Franka drive: the contact-wrench watchdog, and the laws fed the arm's wrench estimate.

The rehearsal arm reports an injected external wrench (its ``external_wrench`` hook) as a Franka arm does,
``O_F_ext_hat_K`` in libfranka's convention; the drive converts it back (:mod:`chasles.hardware.franka.wrench`),
feeds it to the law, records it and stops on the watchdog. The oracle is the injected wrench itself and
the geometry of the tool point (the model's forward kinematics), not a run of the watchdog.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from chasles import models
from chasles.cli import main
from chasles.errors import ArgumentError
from chasles.hardware.franka import driver as franka
from chasles.hardware.franka.rehearsal import _PlantArm

from .conftest import HoldRecordingWrench

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "drive" / "fr3_impedance_sim.toml"
QR = np.array(models.fr3().configurations["qr"])
BOX = [[-1.0, -1.0, -0.2], [1.0, 1.0, 1.5]]
_LOOSE = {"workspace": BOX, "deadline": 0.05, "max_consecutive_misses": 1000}


def _tool_point(model):
    from chasles._compiled import api as fast

    return fast.fk(model, QR.copy())[:3, 3]


def _run(wrench_at, duration=0.3, **limits):
    model = models.fr3()
    arm = _PlantArm(model, QR, pace=False, external_wrench=wrench_at)
    law = HoldRecordingWrench(model, QR, duration)
    res = franka.drive(law, arm=arm, duration=duration, q_start=QR, limits=franka.SafetyLimits(**_LOOSE, **limits))
    return res, law


def test_an_external_force_over_the_limit_stops_the_drive_with_the_limit_the_time_and_the_value():
    force = np.array([0.0, 15.0, -20.0])  # |f| = 25 N
    p = _tool_point(models.fr3())
    w = np.concatenate([np.cross(p, force), force])  # a force at the tool point

    res, law = _run(lambda t: w if t >= 0.1 else np.zeros(6), contact_force_max_N=20.0)
    assert res.status == "contact_force", res.message
    assert "25.000 N exceeds the contact_force_max_N limit 20 N" in res.message
    t_stop = float(res.message.split("t = ")[1].split(" s")[0])
    assert 0.1 <= t_stop <= 0.102 and "(law)" in res.message  # the first cycle of the force (the arm held still)
    # the data up to the stop is kept, with the wrench the law was fed: the injected one, back from libfranka's form
    assert 0.098 <= res.t[-1] < 0.1
    np.testing.assert_array_equal(res.wrench, 0.0)
    # the watchdog stops before the law of that cycle: it was fed the zero wrench of every recorded cycle
    assert len(law.seen) == len(res.t)
    np.testing.assert_array_equal(np.array(law.seen), 0.0)


def test_a_moment_about_the_tool_point_over_the_limit_stops_the_drive():
    res, _ = _run(np.array([0.0, 0.0, 6.0, 0.0, 0.0, 0.0]), contact_torque_max_Nm=5.0)
    assert res.status == "contact_torque", res.message
    assert "6.000 N m exceeds the contact_torque_max_Nm limit 5 N m" in res.message


def test_a_force_at_the_tool_point_is_no_moment_there_however_far_from_the_base():
    # 15 N at the tool point: 15 N x |p| (about 7.7 N m) about the base origin, zero about the tool point
    force = np.array([15.0, 0.0, 0.0])
    p = _tool_point(models.fr3())
    w = np.concatenate([np.cross(p, force), force])
    assert np.linalg.norm(w[:3]) > 5.0
    res, law = _run(w, duration=0.1, contact_force_max_N=20.0, contact_torque_max_Nm=5.0)
    assert res.status == "ok", res.message
    np.testing.assert_allclose(res.wrench, np.broadcast_to(w, res.wrench.shape), atol=1e-12)
    np.testing.assert_allclose(np.array(law.seen), np.broadcast_to(w, (len(law.seen), 6)), atol=1e-12)


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
@pytest.mark.parametrize("name", ["contact_force_max_N", "contact_torque_max_Nm"])
def test_bad_contact_limits_are_refused(name, value):
    with pytest.raises(ArgumentError, match=f"SafetyLimits.{name} must be a positive finite number"):
        franka.SafetyLimits(**{name: value})


def test_the_cli_refuses_a_bad_contact_limit_before_moving(tmp_path, capsys):
    scenario = tmp_path / "bad.toml"
    scenario.write_text(EXAMPLE.read_text().replace("contact_force_max_N = 20.0", "contact_force_max_N = -5.0"))
    code = main(["drive", "franka", str(scenario), "--dry-run", "--out", str(tmp_path / "out"), "--no-pictures"])
    assert code == 2
    assert "contact_force_max_N" in capsys.readouterr().err
    assert not (tmp_path / "out" / "trajectory.csv").exists()


def _short_example(tmp_path, duration=0.5):
    text = EXAMPLE.read_text().replace("duration = 3.0 ", f"duration = {duration} ")
    text += "deadline = 0.05\nmax_consecutive_misses = 1000\n"  # a loaded test machine: the loop's pace is not judged
    scenario = tmp_path / "impedance.toml"
    scenario.write_text(text)
    return scenario


@pytest.fixture
def fed(monkeypatch):
    """Every wrench the impedance law is fed (its ``observe_wrench``), in order."""
    from chasles.control.impedance import ScrewImpedanceController

    seen: list[np.ndarray] = []
    original = ScrewImpedanceController.observe_wrench

    def observe(self, w):
        seen.append(np.array(w, dtype=float))
        return original(self, w)

    monkeypatch.setattr(ScrewImpedanceController, "observe_wrench", observe)
    return seen


@pytest.mark.slow
def test_cli_dry_run_of_the_impedance_example_feeds_the_law_every_cycle_and_writes_the_wrench(tmp_path, fed):
    out = tmp_path / "out"
    code = main(["drive", "franka", str(_short_example(tmp_path)), "--dry-run", "--out", str(out), "--no-pictures"])
    assert code == 0
    data = np.load(out / "trajectory.npz")
    t, wrench = data["run0_t"], data["run0_wrench"]
    assert len(t) >= 500 and wrench.shape == (len(t), 6)
    # the warm-up calls come before the session and reset the law; then one wrench per recorded cycle
    assert len(fed) >= len(t)
    np.testing.assert_array_equal(np.array(fed[-len(t) :]), 0.0)  # the rehearsal arm touches nothing
    np.testing.assert_array_equal(wrench, 0.0)
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    for column in ("moment_x [N m]", "moment_y [N m]", "moment_z [N m]", "force_x [N]", "force_y [N]", "force_z [N]"):
        assert column in header


@pytest.mark.slow
def test_franka_sim_runs_the_impedance_example_fed_its_o_f_ext_hat_k(tmp_path, fed, franka_sim, capsys):
    """On franka-sim (which reports O_F_ext_hat_K as zeros: it estimates no contact) the impedance law runs the
    helix, is fed the converted estimate every cycle, and the files carry it."""
    pytest.importorskip("pylibfranka")
    out = tmp_path / "out"
    scenario = _short_example(tmp_path, duration=1.0)
    code = main(["drive", "franka", "--host", "127.0.0.1", str(scenario), "--out", str(out), "--no-pictures"])
    captured = capsys.readouterr()
    if code != 0 and "deadline" in captured.err + captured.out:
        pytest.skip(f"this machine missed the 1 ms loop's deadlines: {captured.err[-300:]}")
    assert code == 0, captured.err + captured.out
    data = np.load(out / "trajectory.npz")
    t, wrench = data["run0_t"], data["run0_wrench"]
    assert len(t) > 100 and wrench.shape == (len(t), 6)
    assert np.all(np.isfinite(wrench))  # a state without O_F_ext_hat_K would record NaN
    assert len(fed) >= len(t)
    np.testing.assert_allclose(np.array(fed[-len(t) :]), wrench, atol=1e-12)
    np.testing.assert_allclose(wrench, 0.0, atol=1e-9)  # franka-sim's zeros, converted


def _hybrid_drive(tmp_path, wrench_at):
    """The example's helix with the hybrid law, 1 N along the tool axis (ki 10 /s, |ki z| <= 2 N), unpaced."""
    from chasles.cli import _drive_setup

    law_keys = 'law = "hybrid"\nforce_directions = "force_z"\nforce = 1.0\nkf = 0.0\nki = 10.0\nintegral_limit = 2.0'
    scenario = tmp_path / "hybrid.toml"
    scenario.write_text(EXAMPLE.read_text().replace('law = "impedance"', law_keys))
    _, spec, model, path, law, limits, _ = _drive_setup(scenario, True)
    limits.update(deadline=0.05, max_consecutive_misses=1000)
    arm = _PlantArm(model, spec.robot.q0, pace=False, external_wrench=wrench_at and (lambda t: wrench_at(path, t)))
    res = franka.drive(law, arm=arm, duration=1.5, q_start=spec.robot.q0, limits=franka.SafetyLimits(**limits))
    # the tool's offset from the path's pose, in the path's frame (the screw frame), m
    offset = np.array(
        [path.pose(t)[:3, :3].T @ (g[:3, 3] - path.pose(t)[:3, 3]) for t, g in zip(res.t, res.poses, strict=True)]
    )
    late = res.t >= 0.5
    speed = np.polyfit(res.t[late], offset[late, 2], 1)[0]
    return res, speed


def _reaction(path, t):
    """The environment's reaction to the tool pressing 1 N along its axis: -1 N on that axis at the tool point."""
    g = path.pose(t)
    f = -g[:3, 2]
    return np.concatenate([np.cross(g[:3, 3], f), f])


@pytest.mark.slow
def test_the_hybrid_law_on_the_drive_pushes_out_of_contact_and_uses_the_arms_wrench(tmp_path):
    # Out of contact (the rehearsal arm's zero estimate) the damper balances the law's force along the axis:
    # the tool moves along it at F / d, F = 1 N (the integral holds out of contact), d = 300 N s/m.
    res, speed = _hybrid_drive(tmp_path, None)
    assert speed == pytest.approx(1.0 / 300.0, rel=5e-4)  # measured: 5e-5
    # 5 mm in the 1.5 s: within the tracking watchdog's 10 mm (it judges a hybrid law's whole pose)
    assert res.status == "ok", res.message
    # Fed the arm's estimate of the reaction to 1 N, the force error is zero: no integral, F = 1 N
    res, speed = _hybrid_drive(tmp_path, _reaction)
    assert res.status == "ok", res.message
    assert speed == pytest.approx(1.0 / 300.0, rel=5e-4)  # measured: 4.7e-5
