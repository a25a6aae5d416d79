"""The ``chasles`` command: the demo, scenario files, bad input, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from chasles import metrics
from chasles.cli import main
from chasles.scenario import ScenarioError, load_scenario, parse_scenario, run_scenario

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _chasles(*args, cwd=None):
    """Run the installed ``chasles`` command (the console script next to this Python)."""
    exe = Path(sys.executable).with_name("chasles")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "chasles"]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, cwd=cwd, timeout=600)


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "out"
    proc = _chasles("demo", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    return out, proc


def test_demo_writes_every_file(demo_dir):
    pytest.importorskip("matplotlib")
    import matplotlib.image as mpimg

    out, proc = demo_dir
    for name in ("path.png", "errors.png", "torques.png", "report.html", "metrics.json", "trajectory.npz"):
        assert (out / name).stat().st_size > 1000, name
    for name in ("path.png", "errors.png", "torques.png"):
        img = mpimg.imread(out / name)
        assert img.ndim == 3 and img.shape[0] >= 400 and img.shape[1] >= 600, (name, img.shape)
        assert float(np.std(img[..., :3])) > 0.01, f"{name} looks blank"
    data = json.loads((out / "metrics.json").read_text())
    assert len(data["runs"]) == 6  # 3 controllers x (exact model, 1 kg payload)
    keys = {
        "position_rms_mm",
        "position_peak_mm",
        "orientation_rms_deg",
        "twist_rms",
        "torque_rms",
        "torque_peak",
        "cost_per_step_us",
        "status",
    }
    for run in data["runs"]:
        assert keys <= set(run), run
        assert run["status"] == "ok", run
    html = (out / "report.html").read_text()
    assert "helix" in html and "[[controller]]" in html  # the scenario is in the page
    assert "stabilized geodesic" in html
    traj = np.load(out / "trajectory.npz")
    assert traj["run0_q"].shape == (4001, 6)
    # the printed table has every run
    for run in data["runs"]:
        assert run["label"] in proc.stdout


def test_demo_numbers_are_the_library_metrics(demo_dir):
    """What the demo prints and stores equals a direct library call on the same scenario."""
    out, _ = demo_dir
    from importlib import resources

    text = resources.files("chasles").joinpath("scenarios/demo.toml").read_text()
    runs = run_scenario(parse_scenario(text))
    stored = json.loads((out / "metrics.json").read_text())["runs"]
    assert [r["label"] for r in stored] == [r.label for r in runs]
    for row, run in zip(stored, runs, strict=True):
        direct = metrics.summary(run.result, run.path)
        for key in (
            "position_rms_mm",
            "position_peak_mm",
            "orientation_rms_deg",
            "twist_rms",
            "torque_rms",
            "torque_peak",
            "final_position_mm",
        ):
            assert row[key] == pytest.approx(direct[key], rel=1e-12, abs=1e-15), key


def test_demo_shows_what_the_payload_costs(demo_dir):
    """The exact model tracks to well under a millimetre; the unknown 1 kg payload does not."""
    out, _ = demo_dir
    runs = {r["label"]: r for r in json.loads((out / "metrics.json").read_text())["runs"]}
    for law in ("stabilized geodesic", "screw tracking", "computed torque"):
        exact, payload = runs[f"{law} / exact model"], runs[f"{law} / 1 kg payload"]
        assert exact["position_rms_mm"] < 1.0  # ZOH at 1 kHz against steep (regularised) Coulomb friction
        assert payload["position_rms_mm"] > 10 * exact["position_rms_mm"]
    # pose feedback pays under the model error
    assert (
        runs["screw tracking / 1 kg payload"]["position_rms_mm"]
        < runs["stabilized geodesic / 1 kg payload"]["position_rms_mm"]
    )


SCENARIOS = sorted(p.name for p in EXAMPLES.glob("*.toml") if "[sweep]" not in p.read_text())


@pytest.mark.parametrize("example", SCENARIOS)
def test_every_example_runs(example):
    scenario = load_scenario(EXAMPLES / example)
    runs = run_scenario(scenario)
    assert runs
    for run in runs:
        # #12: this baseline drives the UR5's shoulder past its 3.15 rad/s URDF limit
        # (it used to be reported "ok"); the run now ends with that status.
        expected = "velocity_limit" if (example, run.label) == ("ur5_urdf.toml", "computed_torque") else "ok"
        assert run.result.status == expected, (run.label, run.result.message)
        assert np.isfinite(run.summary["position_rms_mm"])


def test_run_json_matches_library(tmp_path):
    proc = _chasles("run", str(EXAMPLES / "line.toml"), "--out", str(tmp_path / "o"), "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    printed = json.loads(proc.stdout)["runs"]
    runs = run_scenario(load_scenario(EXAMPLES / "line.toml"))
    for row, run in zip(printed, runs, strict=True):
        assert row["twist_rms"] == pytest.approx(run.summary["twist_rms"], rel=1e-12)


def _scenario(tmp_path, body: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(body)
    return p


GOOD = """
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
duration = 0.05
"""


@pytest.mark.parametrize(
    "body, message",
    [
        ("[robot\nmodel=1", "not valid TOML"),
        (GOOD + "colour = 'red'\n", "unknown key simulation.colour"),
        (GOOD.replace('model = "puma560"', 'model = "puma9000"'), "robot.model = 'puma9000'"),
        (GOOD.replace("duration = 0.05", "duration = -1.0"), "simulation.duration = -1.0"),
        (GOOD.replace('model = "puma560"', 'urdf = "missing.urdf"'), "robot.urdf = 'missing.urdf'"),
        (GOOD.replace('start = "qn"', "start = [0.0, 5.0, 0.0, 0.0, 0.0, 0.0]"), "within"),
        (GOOD.replace('start = "qn"', 'start = "qz"'), "non-singular"),
        (GOOD.replace('law = "stabilized"', 'law = "magic"'), "controller[0].law = 'magic'"),
        (GOOD.replace("speed = 0.1", "speed = 'fast'"), "path.speed = 'fast'"),
    ],
)
def test_bad_scenarios_exit_2_and_write_nothing(tmp_path, capsys, body, message):
    path = _scenario(tmp_path, body)
    out = tmp_path / "out"
    code = main(["run", str(path), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()
    with pytest.raises(ScenarioError, match=r"s\.toml"):
        load_scenario(path)


def test_missing_scenario_file_exit_2(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "no such scenario file" in capsys.readouterr().err


def test_failed_run_exits_1_and_says_where(tmp_path, capsys):
    """A run that reaches the wrist singularity fails with exit code 1 and the time it happened."""
    # From qn, turning the tool about its approach axis's normal drives q5 to 0 (the wrist singularity).
    body = GOOD.replace(
        'kind = "line"\ndirection = [0.0, 1.0, 0.0]\nspeed = 0.1',
        'kind = "circle"\ncentre = [0.0, 0.0, 0.0]\naxis = [0.0, 1.0, 0.0]\nrate = 1.0',
    )
    body = body.replace("duration = 0.05", "duration = 1.5")
    code = main(["run", str(_scenario(tmp_path, body)), "--out", str(tmp_path / "o"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 1, err
    assert "singular" in err and "t = " in err


def test_models_and_inspect(capsys):
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    for name in ("puma560", "puma560_akb", "ur5", "stanford_arm"):
        assert name in out
    assert main(["inspect", "puma560", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert len(info["joints"]) == 6 and "sigma_min_home" in info
    assert main(["inspect", "nothing"]) == 2
    assert "nothing" in capsys.readouterr().err


def test_inspect_urdf(capsys):
    assert main(["inspect", str(EXAMPLES / "urdf" / "ur5_robot.urdf"), "--tip-link", "tool0"]) == 0
    assert "smallest singular value" in capsys.readouterr().out


def test_version_and_help():
    proc = _chasles("--version")
    assert proc.returncode == 0 and proc.stdout.startswith("chasles ")
    proc = _chasles("--help")
    assert proc.returncode == 0
    for sub in ("demo", "run", "compare", "animate", "models", "inspect"):
        assert sub in proc.stdout
    proc = _chasles("run", "--help")
    assert "example:" in proc.stdout


def test_compare_runs_every_law(tmp_path):
    out = tmp_path / "cmp"
    path = _scenario(tmp_path, GOOD.replace("duration = 0.05", "duration = 0.2"))
    proc = _chasles("compare", str(path), "--out", str(out), "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    labels = [r["label"] for r in json.loads(proc.stdout)["runs"]]
    assert len(labels) == 6 and "computed torque" in labels and "screw tracking" in labels


def test_animate_writes_a_gif(tmp_path):
    pytest.importorskip("matplotlib")
    from PIL import Image

    path = _scenario(tmp_path, GOOD.replace("duration = 0.05", "duration = 0.3"))
    proc = _chasles("animate", str(path), "--out", str(tmp_path / "a"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    gif = Image.open(tmp_path / "a" / "animation.gif")
    assert gif.n_frames > 1


def test_progress_is_off_when_not_a_terminal(tmp_path):
    path = _scenario(tmp_path, GOOD)
    proc = _chasles("run", str(path), "--out", str(tmp_path / "o"))
    assert proc.returncode == 0, proc.stderr
    assert "[#" not in proc.stderr
