"""Verdicts and prechecks from the user's side: "ok" means the run did what was asked.

Each case is a scenario a user could write; the expected verdict follows
from physics or the robot's data sheet, not from an earlier run: an unknown
50 kg payload cannot be carried along the path, torque limits of 1 N m
saturate, the UR5's URDF limits its elbow to 3.15 rad/s, the PUMA's wrist is
singular at q5 = 0 (reached at t = pi/4 s from qn at 1 rad/s).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from chasles.cli import main
from chasles.errors import PrecheckError
from chasles.scenario import laws, parse_scenario, run_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

PUMA = """
[robot]
model = "puma560"
start = "qn"
[path]
kind = "line"
direction = [0.0, 1.0, 0.0]
speed = 0.1
[[controller]]
law = "stabilized"
[simulation]
duration = 0.3
"""


def _run(text, **kw):
    return run_scenario(parse_scenario(text, base_dir=EXAMPLES), **kw)


def test_a_50_kg_unknown_payload_is_off_path_with_the_error_named():
    (run,) = _run(PUMA + "[[plant]]\npayload_mass = 50.0\n")
    assert run.result.status == "ok"  # the engine finished...
    assert run.status == "off_path"  # ...but the tool is far from the line
    m = re.search(r"peak position error ([\d.e+]+) mm > 10 mm", run.message)
    assert m and float(m.group(1)) == pytest.approx(run.summary["position_peak_mm"], rel=1e-3)
    assert float(m.group(1)) > 10


def test_torque_limits_that_clip_most_samples_are_saturated():
    text = PUMA.replace("duration = 0.3", "duration = 0.3\ntorque_limits = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]")
    (run,) = _run(text)
    assert run.summary["saturated_samples"] == int(np.sum(run.result.saturated)) > 0.5 * len(run.result.t)
    assert run.status in ("saturated", "off_path", "joint_limit")
    assert "saturated" in run.message


def test_a_velocity_limit_from_the_urdf_is_checked():
    # The UR5 URDF limits every joint to 3.15 rad/s (pi); a circle of 10 cm at 40 rad/s needs several times that.
    text = (
        (EXAMPLES / "ur5_urdf.toml")
        .read_text()
        .replace("rate = 1.0", "rate = 40.0")
        .replace("duration = 3.0", "duration = 0.2")
    )
    with pytest.raises(
        PrecheckError, match=r"joint \d \('\w+'\) must move at -?[\d.]+ rad/s, beyond its velocity limit 3\.15"
    ):
        _run(text, precheck=True)
    runs = _run(text)
    for run in runs:
        assert run.summary["velocity_ratio"] > 1
        assert re.search(
            r"velocity_limit: t = [\d.]+ s: joint \d \('\w+'\) at -?[\d.]+ rad/s exceeds its velocity limit 3\.\d+ rad/s",
            run.message,
        )
        assert run.status != "ok"


def test_a_run_through_the_wrist_singularity_counts_damped_steps():
    body = PUMA.replace(
        'kind = "line"\ndirection = [0.0, 1.0, 0.0]\nspeed = 0.1',
        'kind = "circle"\ncentre = [0.0, 0.0, 0.0]\naxis = [0.0, 1.0, 0.0]\nrate = 1.0',
    )
    body = body.replace('law = "stabilized"', 'law = "stabilized"\nsingularity = "damped"').replace(
        "duration = 0.3", "duration = 1.0"
    )
    (run,) = _run(body)
    assert run.summary["damped_steps"] > 0
    assert run.status == "singular"
    assert run.summary["sigma_min"] < 1e-3
    # Raising instead of damping ends the run at the singularity; its errors are those up to it, not 0.
    (stopped,) = _run(body.replace('singularity = "damped"', 'singularity = "raise"'))
    assert stopped.result.status == "singular" and stopped.status == "singular"
    assert np.pi / 4 - 0.02 < stopped.summary["duration"] < np.pi / 4
    assert stopped.summary["position_peak_mm"] > 0


def test_tolerances_are_the_scenarios_to_set():
    (strict,) = _run(PUMA + "tolerance = {position_mm = 1e-6, orientation_deg = 1e-6}\n")
    (loose,) = _run(PUMA)
    assert strict.status == "off_path" and loose.status == "ok"
    assert strict.summary["position_peak_mm"] == loose.summary["position_peak_mm"]


@pytest.mark.slow
def test_every_law_of_the_registry_builds_and_runs_with_its_defaults():
    for law in laws.LAWS.values():
        text = PUMA.replace('law = "stabilized"', f'law = "{law.name}"')
        if law.own_path:
            text = text.replace(
                'kind = "line"\ndirection = [0.0, 1.0, 0.0]\nspeed = 0.1',
                'kind = "helix"\npoint = [0.0, 0.0, -0.1]\naxis = [1.0, 0.0, 0.0]\npitch = 0.02\nrate = 1.0',
            )
        if law.path_kinds == ("program",):  # inline screw motions, positions relative to the tool
            text = text.replace(
                'kind = "line"\ndirection = [0.0, 1.0, 0.0]\nspeed = 0.1',
                'kind = "program"\nsegments = [{kind = "line", by = [0.0, 0.01, 0.0], speed = 0.1}, '
                '{kind = "arc", axis = [1.0, 0.0, 0.0], point = [0.0, 0.0, -0.1], angle = 0.1, rate = 1.0}]',
            )
        scenario = parse_scenario(text)
        assert scenario.controllers[0].kwargs == {k: f.default for k, f in law.options.items()}
        (run,) = run_scenario(scenario)
        assert run.result.controller == law.controller.split(":")[1]


@pytest.mark.slow
def test_compare_uses_the_registry(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(PUMA.replace("duration = 0.3", "duration = 0.1"))
    main(["compare", str(path), "--out", str(tmp_path / "o"), "--json", "--quiet"])
    import json

    labels = [r["label"] for r in json.loads(capsys.readouterr().out)["runs"]]
    assert labels == [x.title for x in laws.compare_laws("helix", timed=False)]
    # not the program-only laws, not the contact laws (they want a plant that measures the wrench)
    anywhere = [x for x in laws.LAWS.values() if not x.path_kinds and not x.contact]
    assert "accelerating" not in labels and len(labels) == len(anywhere) - 1


def test_the_guide_law_table_is_the_registry():
    # the table of laws is in the command-line guide (it was the README's)
    guide = (Path(__file__).resolve().parents[1] / "docs" / "guides" / "cli.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `(\w+)` \| `(\w+)` \| (\w+) \| (.*) \|$", guide, re.M)
    assert [r[0] for r in rows] == list(laws.LAWS)
    for name, cls, follows, options in rows:
        law = laws.LAWS[name]
        assert cls == law.controller.split(":")[1] and follows == law.follows
        written = ", ".join(
            f"`{k} = {f.default!r}`" if f.default is not None else f"`{k}`" for k, f in law.options.items()
        )
        assert options == written, name
