"""``chasles identify``'s outputs: written through the one run writer, and its report page.

Oracles: the files themselves (``payload.json`` read back with :mod:`json`, the page's embedded
record and its table parsed with :mod:`html.parser`), an earlier identification's files left whole
by a failed or killed one, and the hidden staging folder of the run writer.
"""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
from html.parser import HTMLParser

import numpy as np
import pytest

from chasles.output import writer
from chasles.scenario.build import bare_robot
from chasles.scenario.identification import identify_scenario
from chasles.scenario.load import parse_scenario

# Two whole identifications (about 30 s on the 2-core machine) feed every test here.
pytestmark = pytest.mark.slow

_SCENARIO = """
title = "FR3: a short identification"

[robot]
model = "fr3"
start = "qr"

[path]
kind = "line"
direction = [0.0, 0.0, 1.0]
speed = 0.02

[[controller]]
law = "tracking"

[[plant]]
payload_mass = MASS
payload_com = [0.02, 0.0, 0.05]

[identify]
duration = 4.0
harmonics = 4
periods = 2
acceleration = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
torque_noise = 0.05
"""


def _identified(mass: float):
    scenario = parse_scenario(_SCENARIO.replace("MASS", repr(mass)), source="<test>")
    return scenario, identify_scenario(scenario)


@pytest.fixture(scope="module")
def two():
    pytest.importorskip("matplotlib")
    return _identified(0.8), _identified(1.3)


def _write(out, identified, pictures=True):
    scenario, found = identified
    return writer.write_identification_outputs(
        out, scenario, found, bare_robot(scenario.robot), found.limits, pictures=pictures
    )


def test_the_outputs_are_staged_and_marked_complete_last(tmp_path, two):
    written = _write(tmp_path, two[0])
    assert [p.name for p in written] == ["metrics.json", "payload.json", "identify.png", "report.html"]
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["complete"] is True and metrics["command"] == "identify"
    assert metrics["files"] == ["metrics.json", "payload.json", "identify.png", "report.html"]
    payload = json.loads((tmp_path / "payload.json").read_text())
    assert metrics["payload"] == payload
    assert payload["mass"] == pytest.approx(0.8, rel=0.01)  # the plant's payload
    assert not list(tmp_path.glob(".chasles-partial-*"))
    # A second identification without pictures: the first one's picture and page are stale, removed.
    _write(tmp_path, two[1], pictures=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json", "payload.json"]
    assert json.loads((tmp_path / "payload.json").read_text())["mass"] == pytest.approx(1.3, rel=0.01)


def test_a_failed_identification_leaves_the_earlier_outputs_whole(tmp_path, two, monkeypatch):
    _write(tmp_path, two[0])
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("chasles.output.identify_report.write_identification_html", broken)
    with pytest.raises(writer.OutputError, match=r"cannot write report\.html"):
        _write(tmp_path, two[1])
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before  # the 0.8 kg run, whole
    assert json.loads((tmp_path / "payload.json").read_text())["mass"] == pytest.approx(0.8, rel=0.01)


_KILLED = """
import os, pickle, signal, sys
from chasles.output import identify_report, writer
from chasles.scenario.build import bare_robot

scenario, found = pickle.load(open(sys.argv[1], "rb"))
identify_report.write_identification_html = lambda *a, **k: os.kill(os.getpid(), signal.SIGKILL)
writer.write_identification_outputs(sys.argv[2], scenario, found, bare_robot(scenario.robot), found.limits)
"""


def test_a_killed_identification_leaves_no_folder_marked_complete(tmp_path, two):
    saved = tmp_path / "identified.pkl"
    saved.write_bytes(pickle.dumps(two[1]))
    for earlier in (False, True):
        out = tmp_path / f"out-{earlier}"
        if earlier:
            _write(out, two[0])
        child = subprocess.run([sys.executable, "-c", _KILLED, str(saved), str(out)], capture_output=True, timeout=300)
        assert child.returncode == -9, child.stderr.decode()
        staged = list(out.glob(".chasles-partial-*"))
        assert len(staged) == 1 and (staged[0] / "payload.json").is_file()  # killed while staging
        if earlier:  # the earlier identification, whole and still marked complete
            assert json.loads((out / "payload.json").read_text())["mass"] == pytest.approx(0.8, rel=0.01)
            assert json.loads((out / "metrics.json").read_text())["complete"] is True
        else:  # nothing in place, nothing marked complete
            assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == []
        _write(out, two[1], pictures=False)  # the next run removes the dead run's staging folder
        assert not list(out.glob(".chasles-partial-*"))


class _Page(HTMLParser):
    """The page's estimate table rows and its embedded payload record."""

    def __init__(self):
        super().__init__()
        self.rows, self.record, self._cell, self._in = [], None, None, None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "script" and attrs.get("id") == "chasles-payload":
            self._in = "payload"
        elif tag == "tr":
            self.rows.append([])
        elif tag in ("td", "th"):
            self._cell = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.rows[-1].append(self._cell)
            self._cell = None
        if tag == "script":
            self._in = None

    def handle_data(self, data):
        if self._in == "payload":
            self.record = json.loads(data)
        elif self._cell is not None:
            self._cell += data


def test_the_report_names_the_numbers_of_payload_json(tmp_path, two):
    _write(tmp_path, two[1])
    page = _Page()
    text = (tmp_path / "report.html").read_text()
    page.feed(text)
    record = json.loads((tmp_path / "payload.json").read_text())
    assert page.record == record
    table = {row[0]: row[1:] for row in page.rows if row}

    def shown(x):
        return float(x)

    assert shown(table["mass"][0]) == pytest.approx(record["mass"], rel=1e-5)
    assert shown(table["mass"][1]) == pytest.approx(record["mass_std"], rel=1e-5)
    for k, axis in enumerate("xyz"):
        assert shown(table[f"centre of mass {axis}"][0]) == pytest.approx(record["com"][k], rel=1e-5)
        assert shown(table[f"centre of mass {axis}"][1]) == pytest.approx(record["com_std"][k], rel=1e-5)
    assert shown(table["condition number (scaled regressor)"][0]) == pytest.approx(record["condition_number"], rel=1e-3)
    for j, rms in enumerate(record["residual_rms"]):
        assert shown(table[f"residual RMS, joint {j + 1}"][0]) == pytest.approx(rms, rel=1e-3)
    if record["inertia_identified"]:
        assert shown(table["inertia Ixy (about the com)"][0]) == pytest.approx(record["inertia"][0][1], rel=1e-5)
    else:
        assert "not identified" in table["inertia about the com"][0]
    assert f"mass {record['franka_set_load']['mass']:.6g} kg" in text
    # Three figures' worth of pictures: the excitation against its limits and the fit with its residuals.
    assert text.count("data:image/png;base64,") == 2
    assert 'id="figure-limits"' in text and 'id="figure-fit"' in text


def test_the_excitation_stays_within_the_limits_the_page_draws(two):
    _, found = two[0]
    run = found.result
    assert np.all(np.abs(run.qd) <= found.limits["velocity"])
    assert np.all(np.abs(run.tau) <= found.limits["torque"])
