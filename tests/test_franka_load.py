"""The payload on a Franka arm (``setLoad``), in the rehearsal: ``chasles drive franka`` with ``[robot] payload``.

Oracles: the ``payload.json`` the test writes (a non-diagonal inertia), and the column-major order
spelled out index by index (``load_inertia[i + 3 j] = I[i, j]``), against what the rehearsal arm
received.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from chasles.errors import ArgumentError
from chasles.hardware.franka.load import arm_load
from chasles.hardware.franka.rehearsal import _PlantArm

ROOT = Path(__file__).resolve().parents[1]

#: A 0.9 kg payload, centre of mass off every axis, non-diagonal inertia about it (kg m^2).
MASS, COM = 0.9, [0.01, -0.02, 0.06]
INERTIA = np.array([[2.1e-3, 1.0e-4, -2.0e-4], [1.0e-4, 1.7e-3, 3.0e-4], [-2.0e-4, 3.0e-4, 1.2e-3]])


def _payload_file(folder: Path) -> Path:
    path = folder / "payload.json"
    record = {"mass": MASS, "com": COM, "inertia": INERTIA.tolist(), "inertia_identified": True}
    path.write_text(json.dumps(record))
    return path


def _column_major(matrix) -> list:
    return [float(matrix[i, j]) for j in range(3) for i in range(3)]  # i fastest: down each column


@pytest.mark.slow
def test_drive_dry_run_sets_the_payload_on_the_arm_before_moving(tmp_path, monkeypatch, capsys):
    from chasles.cli import main

    calls = []
    original_start = _PlantArm.start

    def set_load(self, mass, F_x_Cload, load_inertia):
        calls.append(("set_load", mass, list(F_x_Cload), list(load_inertia)))

    def start(self):
        calls.append(("start",))
        original_start(self)

    monkeypatch.setattr(_PlantArm, "set_load", set_load)
    monkeypatch.setattr(_PlantArm, "start", start)
    text = (ROOT / "examples" / "drive" / "fr3_helix_sim.toml").read_text()
    text = text.replace("[robot]\n", f'[robot]\npayload = "{_payload_file(tmp_path)}"\n', 1)
    text = text.replace("duration = 3.0 ", "duration = 0.3 ") + "deadline = 0.05\nmax_consecutive_misses = 1000\n"
    scenario = tmp_path / "loaded.toml"
    scenario.write_text(text)
    code = main(["drive", "franka", str(scenario), "--dry-run", "--out", str(tmp_path / "out"), "--no-pictures"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert [c[0] for c in calls] == ["set_load", "start"]  # the load first, then the session
    _, mass, com, inertia = calls[0]
    assert mass == pytest.approx(MASS) and com == pytest.approx(COM)
    assert inertia == pytest.approx(_column_major(INERTIA), abs=1e-15)
    assert "load set on the arm (setLoad): 0.9 kg" in out.out
    summary = json.loads((tmp_path / "out" / "metrics.json").read_text())["runs"][0]
    assert summary["arm_load"]["load_inertia"] == pytest.approx(_column_major(INERTIA), abs=1e-15)
    # [drive] set_load = false: the arm is not told (the model still carries the payload)
    calls.clear()
    scenario.write_text(text + "set_load = false\n")
    assert main(["drive", "franka", str(scenario), "--dry-run", "--out", str(tmp_path / "o2"), "--no-pictures"]) == 0
    assert [c[0] for c in calls] == ["start"]


def test_the_load_of_a_payload_json_record_and_its_refusals():
    record = {"mass": MASS, "F_x_Cload": COM, "load_inertia": _column_major(INERTIA)}
    assert arm_load(record) == {"mass": MASS, "F_x_Cload": COM, "load_inertia": _column_major(INERTIA)}
    with pytest.raises(ArgumentError, match=r"mass must be finite and >= 0 kg, got -1.0"):
        arm_load({**record, "mass": -1.0})
    with pytest.raises(ArgumentError, match=r"centre of mass must be 3 finite numbers"):
        arm_load({**record, "F_x_Cload": [0.0, np.nan, 0.0]})
    skew = INERTIA.copy()
    skew[0, 1] += 1e-3
    with pytest.raises(ArgumentError, match=r"inertia must be a finite symmetric 3x3"):
        arm_load({**record, "load_inertia": _column_major(skew)})
