"""The ``chasles`` command: the demo, scenario files, bad input, exit codes."""

from __future__ import annotations

import json
import re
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


@pytest.mark.slow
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
    assert len(data["runs"]) == 8  # 4 controllers x (exact model, 1 kg payload)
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
        # The unknown 1 kg payload puts every law but the adaptive one centimetres or more off the helix:
        # not ok, and said so.
        expected = "ok" if run["plant"] == "exact model" or run["controller"] == "adaptive tracking" else "off_path"
        assert run["status"] == expected, run
        assert ("peak position error" in run["message"]) == (expected == "off_path")
    html = (out / "report.html").read_text()
    assert "helix" in html and "[[controller]]" in html  # the scenario is in the page
    assert "stabilized geodesic" in html
    traj = np.load(out / "trajectory.npz")
    assert traj["run0_q"].shape == (4001, 6)
    # the printed table has every run
    for run in data["runs"]:
        assert run["label"] in proc.stdout


@pytest.mark.slow
def test_demo_numbers_are_the_library_metrics(demo_dir):
    """What the demo prints and stores equals a direct library call on the same scenario."""
    out, _ = demo_dir
    from importlib import resources

    text = resources.files("chasles").joinpath("scenario/data/demo.toml").read_text()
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


@pytest.mark.slow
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
    # and the adaptive law removes most of the offset screw tracking keeps (0.61 mm RMS, with the start transient)
    adaptive = runs["adaptive tracking / 1 kg payload"]
    assert adaptive["status"] == "ok" and adaptive["position_rms_mm"] < 2.0
    # on the exact model it holds as screw tracking: 0.0024 mm peak (0.14 mm with the PUMA's regularised
    # Coulomb friction compensated at the sampled rate instead of for the held period)
    assert runs["adaptive tracking / exact model"]["position_peak_mm"] < 0.01
    assert adaptive["position_rms_mm"] < runs["screw tracking / 1 kg payload"]["position_rms_mm"] / 10


SCENARIOS = sorted(p.name for p in EXAMPLES.glob("*.toml") if "[sweep]" not in p.read_text())


@pytest.mark.slow
@pytest.mark.parametrize("example", SCENARIOS)
def test_every_example_passes_the_precheck(example):
    from chasles.scenario.precheck import precheck_runs

    scenario = load_scenario(EXAMPLES / example)
    precheck_runs(scenario.runs(), scenario.source)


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


@pytest.mark.slow
def test_failed_run_exits_1_and_says_where(tmp_path, capsys):
    """A run that reaches the wrist singularity fails with exit code 1 and the time it happened."""
    # From qn, turning the tool about its approach axis's normal drives q5 to 0 (the wrist singularity).
    body = GOOD.replace(
        'kind = "line"\ndirection = [0.0, 1.0, 0.0]\nspeed = 0.1',
        'kind = "circle"\ncentre = [0.0, 0.0, 0.0]\naxis = [0.0, 1.0, 0.0]\nrate = 1.0',
    )
    body = body.replace("duration = 0.05", "duration = 1.5")
    path = _scenario(tmp_path, body)
    code = main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-precheck"])
    err = capsys.readouterr().err
    assert code == 1, err
    assert "singular" in err and "t = " in err
    # Without --no-precheck the path is refused before any simulation, naming the time, with exit 2.
    code = main(["run", str(path), "--out", str(tmp_path / "p"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    # q5 starts at pi/4 and turns at 1 rad/s: sigma_min(J) ~ |q5| falls below 1e-3 just before t = pi/4 s.
    m = re.search(r"precheck of the circle path .*t = (\d\.\d+) s: .*singular", err)
    assert m and np.pi / 4 - 0.01 < float(m.group(1)) < np.pi / 4, err
    assert "--no-precheck" in err and not (tmp_path / "p").exists()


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


@pytest.mark.slow
def test_version_and_help():
    proc = _chasles("--version")
    assert proc.returncode == 0 and proc.stdout.startswith("chasles ")
    proc = _chasles("--help")
    assert proc.returncode == 0
    for sub in ("demo", "run", "compare", "animate", "models", "inspect"):
        assert sub in proc.stdout
    proc = _chasles("run", "--help")
    assert "example:" in proc.stdout


@pytest.mark.slow
def test_compare_runs_every_law(tmp_path):
    out = tmp_path / "cmp"
    path = _scenario(tmp_path, GOOD.replace("duration = 0.05", "duration = 0.2"))
    proc = _chasles("compare", str(path), "--out", str(out), "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    labels = [r["label"] for r in json.loads(proc.stdout)["runs"]]
    assert len(labels) == 8 and "computed torque" in labels and "adaptive screw tracking" in labels


@pytest.mark.slow
def test_animate_writes_a_gif(tmp_path):
    pytest.importorskip("matplotlib")
    from PIL import Image

    path = _scenario(tmp_path, GOOD.replace("duration = 0.05", "duration = 0.3"))
    proc = _chasles("animate", str(path), "--out", str(tmp_path / "a"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    gif = Image.open(tmp_path / "a" / "animation.gif")
    assert gif.n_frames > 1


@pytest.mark.slow
def test_progress_is_off_when_not_a_terminal(tmp_path):
    path = _scenario(tmp_path, GOOD)
    proc = _chasles("run", str(path), "--out", str(tmp_path / "o"))
    assert proc.returncode == 0, proc.stderr
    assert "[#" not in proc.stderr


@pytest.mark.parametrize(
    "body, message",
    [
        (
            GOOD.replace("duration = 0.05", "duration = 4.0\ncontrol_rate = 1e9"),
            r"simulation\.control_rate = 1000000000\.0: expected at most simulation\.max_steps",
        ),
        (
            GOOD.replace('law = "stabilized"', 'law = "computed_torque"\nik_tol = -1.0'),
            r"controller\[0\]\.ik_tol = -1\.0: expected a positive number",
        ),
        (
            GOOD + "tolerance = {position_mm = -1.0}\n",
            r"simulation\.tolerance\.position_mm = -1\.0: expected a positive number",
        ),
        (GOOD + "tolerance = {speed = 1.0}\n", r"unknown key simulation\.tolerance\.speed"),
        (GOOD + "seed = -1\n", r"simulation\.seed = -1: expected a non-negative integer"),
        (GOOD + "max_steps = 0\n", r"simulation\.max_steps = 0: expected an integer >= 1"),
        (
            GOOD.replace("direction = [0.0, 1.0, 0.0]", "direction = [1e-300, 0.0, 0.0]"),
            r"path\.direction = \[1e-300, 0\.0, 0\.0\]: expected a non-zero vector",
        ),
        (GOOD + "noise = [[[[[[[[1.0]]]]]]]]\n", r"simulation\.noise = \[\[\[\["),
        ("x = " + "[" * 3000 + "]" * 3000 + "\n" + GOOD, r"nested too deeply"),
    ],
)
def test_more_bad_input_is_refused_naming_the_value(tmp_path, capsys, body, message):
    out = tmp_path / "out"
    code = main(["run", str(_scenario(tmp_path, body)), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert re.search(message, err), err
    assert err.count("\n") == 1 and not out.exists()


def test_out_that_is_a_file_is_refused_before_any_work(tmp_path, capsys):
    target = tmp_path / "taken"
    target.write_text("mine")
    assert main(["run", str(_scenario(tmp_path, GOOD)), "--out", str(target), "--quiet"]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err
    assert target.read_text() == "mine"


@pytest.mark.slow
def test_an_off_path_run_exits_1_and_is_marked(tmp_path, capsys):
    body = GOOD.replace("duration = 0.05", "duration = 0.3") + "tolerance = {position_mm = 1e-6}\n"
    code = main(["run", str(_scenario(tmp_path, body)), "--out", str(tmp_path / "o"), "--quiet"])
    captured = capsys.readouterr()
    assert code == 1
    assert "!off_path" in captured.out
    assert "peak position error" in captured.err and "> 1e-06 mm" in captured.err
    stored = json.loads((tmp_path / "o" / "metrics.json").read_text())["runs"][0]
    assert stored["status"] == "off_path" and stored["engine_status"] == "ok"


@pytest.mark.slow
def test_json_is_strict(tmp_path, capsys):
    from chasles.cli import strict_json

    data = {"a": float("nan"), "b": [np.inf, -np.inf, np.float32(1.5)], "c": np.int64(3), "d": np.array([1.0, np.nan])}
    assert (
        json.dumps(strict_json(data), allow_nan=False)
        == '{"a": null, "b": [null, null, 1.5], "c": 3, "d": [1.0, null]}'
    )
    body = GOOD.replace("duration = 0.05", "duration = 0.05\ncontrol_rate = 100.0")
    main(["run", str(_scenario(tmp_path, body)), "--out", str(tmp_path / "o"), "--json", "--quiet"])
    printed = capsys.readouterr().out

    def refuse(constant):
        raise AssertionError(f"non-strict JSON constant {constant}")

    assert json.loads(printed, parse_constant=refuse)["runs"]
    assert json.loads((tmp_path / "o" / "metrics.json").read_text(), parse_constant=refuse)["runs"]


def test_an_internal_error_says_it_is_a_bug(tmp_path, capsys, monkeypatch):
    import chasles.scenario.build

    def broken(spec, progress=None):
        raise KeyError("boom")

    monkeypatch.setattr(chasles.scenario.build, "execute", broken)
    code = main(["run", str(_scenario(tmp_path, GOOD)), "--out", str(tmp_path / "o"), "--quiet", "--no-precheck"])
    err = capsys.readouterr().err
    assert code == 1
    assert "internal error (a bug in chasles" in err and "--debug" in err and "KeyError" in err
    with pytest.raises(KeyError):
        main(["run", str(_scenario(tmp_path, GOOD)), "--out", str(tmp_path / "o"), "--debug", "--no-precheck"])


def test_json_into_a_closed_pipe_exits_quietly(tmp_path):
    exe = Path(sys.executable).with_name("chasles")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "chasles"]
    cmd += ["inspect", "puma560", "--json"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # the reader goes away at once, as `| head -0` would
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) in (0, 141)
    assert "Traceback" not in err and "BrokenPipe" not in err


@pytest.mark.slow
def test_warnings_are_one_line_each():
    # In a fresh interpreter: pytest records warnings itself. A command that warns prints one line.
    script = (
        "import sys, warnings\n"
        "import chasles.cli as cli\n"
        "def noisy(args):\n"
        "    warnings.warn('a warning\\nover   two lines', UserWarning, stacklevel=1)\n"
        "    return 0\n"
        "cli.cmd_models = noisy\n"
        "sys.exit(cli.main(['models']))\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == "chasles: warning: UserWarning: a warning over two lines\n"


@pytest.mark.slow
def test_run_writes_schema_valid_metrics_csv_and_ros_json(tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    from chasles.output import export

    path = _scenario(tmp_path, GOOD)
    out = tmp_path / "o"
    proc = _chasles("run", str(path), "--out", str(out), "--quiet", "--ros")
    assert proc.returncode == 0, proc.stderr
    document = json.loads((out / "metrics.json").read_text())
    jsonschema.Draft202012Validator(export.metrics_schema()).validate(document)
    (run,) = document["runs"]
    assert run["status"] == "ok" and run["engine_status"] == "ok" and run["plant_model"]
    # The CSV holds the same samples as the .npz, joint names in the header.
    table = export.read_trajectory_csv(out / "trajectory.csv")
    npz = np.load(out / "trajectory.npz")
    np.testing.assert_array_equal(table["t"], npz["run0_t"])
    np.testing.assert_array_equal(table["q"], npz["run0_q"])
    ros = json.loads((out / "ros_trajectory_0.json").read_text())
    assert len(ros["joint_names"]) == 6 and len(ros["points"]) == len(npz["run0_t"])
    np.testing.assert_allclose(ros["points"][-1]["positions"], npz["run0_q"][-1], rtol=0, atol=0)


@pytest.mark.slow
def test_animate_chooses_runs_and_refuses_an_unknown_one(tmp_path):
    pytest.importorskip("matplotlib")
    from PIL import Image

    body = GOOD.replace("duration = 0.05", "duration = 0.2") + '[[controller]]\nlaw = "tracking"\n'
    body = body.replace('[[controller]]\nlaw = "stabilized"', '[[controller]]\nlaw = "stabilized"\nlabel = "A"')
    path = _scenario(tmp_path, body.replace('law = "tracking"', 'law = "tracking"\nlabel = "B"'))
    bad = _chasles("animate", str(path), "--out", str(tmp_path / "x"), "--quiet", "--run", "C")
    assert bad.returncode == 2 and "--run 'C'" in bad.stderr and not (tmp_path / "x" / "animation.gif").exists()
    proc = _chasles("animate", str(path), "--out", str(tmp_path / "a"), "--quiet", "--run", "B", "--fps", "10")
    assert proc.returncode == 0, proc.stderr
    gif = Image.open(tmp_path / "a" / "animation.gif")
    assert gif.n_frames == pytest.approx(0.2 * 10 + 1, abs=1)  # real time at 10 fps


@pytest.mark.slow
def test_a_program_scenario_reports_each_segment(tmp_path):
    """An inline program: the table, a line on its worst segment and joins, and segments.csv (one row a segment)."""
    import csv

    body = """
[robot]
model = "puma560"
start = "qn"
friction = "viscous"
[path]
kind = "program"
segments = [{kind = "line", by = [0.0, 0.02, 0.0], speed = 0.05},
            {kind = "arc", axis = [1.0, 0.0, 0.0], point = [0.0, 0.0, -0.1], angle = 0.3, rate = 0.5},
            {kind = "line", by = [0.0, 0.0, 0.02], speed = 0.05}]
[[controller]]
law = "tracking"
kp = 400.0
kv = 40.0
[[controller]]
law = "segmented"
[simulation]
duration = 3.0
"""
    path = _scenario(tmp_path, body)
    proc = _chasles("run", str(path), "--out", str(tmp_path / "o"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"tracking: 3 segments; worst '.*' [\d.e-]+ mm; joins [\d.e-]+ mm", proc.stdout)
    rows = list(csv.DictReader((tmp_path / "o" / "segments.csv").open()))
    assert [r["run"] for r in rows] == ["tracking"] * 3 + ["segmented"] * 3
    assert [r["kind"] for r in rows[:3]] == ["line", "arc", "line"]
    # stop and go: the segments tile the program's time, each starting where the last ended
    assert float(rows[0]["t0"]) == 0.0 and rows[1]["t0"] == rows[0]["t1"] and rows[2]["t0"] == rows[1]["t1"]
    assert max(float(r["position_peak_mm"]) for r in rows) < 0.05


@pytest.mark.slow
def test_a_free_roll_program_leaves_the_roll_free_and_refuses_laws_that_hold_it(tmp_path):
    """G-code with orientation = "free-roll": tracking runs with the task position+axis; segmented is refused."""
    (tmp_path / "part.nc").write_text("G21 G90 G17\nG1 X3 F600\nG3 X3 Y0 I-3 J0 Z-1.5 P1\nG1 X0 Y0\n")
    body = """
[robot]
urdf = "{urdf}"
tip_link = "tool0"
start = [0.0, -1.2, 1.5, -1.9, -1.5708, 0.7]
friction = "none"
[path]
kind = "program"
file = "part.nc"
orientation = "free-roll"
[[controller]]
law = "tracking"
kp = 400.0
kv = 40.0
""".replace("{urdf}", str(EXAMPLES / "urdf" / "ur5_robot.urdf"))  # no duration: the program's own (2.5 s)
    path = _scenario(tmp_path, body)
    proc = _chasles("run", str(path), "--out", str(tmp_path / "o"), "--json", "--quiet")
    assert proc.returncode == 0, proc.stderr
    (run,) = json.loads(proc.stdout)["runs"]
    assert run["task"] == "omega_x, omega_y, v_x, v_y, v_z"  # the roll about the tool axis is free
    assert run["controlled_position_peak_mm"] < 0.05
    bad = _scenario(tmp_path, body.replace('law = "tracking"', 'law = "segmented"'))
    proc = _chasles("run", str(bad), "--out", str(tmp_path / "x"), "--quiet")
    assert proc.returncode == 2 and "controller[0].law = 'segmented'" in proc.stderr


@pytest.mark.slow
def test_the_progress_bar_moves_within_a_run_on_a_terminal(tmp_path):
    # stderr on a pseudo-terminal, as a user's: the bar counts simulated seconds, so a single long run moves it
    import fcntl
    import os
    import pty
    import struct
    import termios

    scenario = tmp_path / "one.toml"
    scenario.write_text(
        '[robot]\nmodel = "puma560"\nstart = "qn"\n[path]\nkind = "helix"\npoint = [0.0, 0.0, -0.1]\n'
        'axis = [1.0, 0.0, 0.0]\npitch = 0.02\nrate = 0.3\n[[controller]]\nlaw = "tracking"\n'
        "[simulation]\nduration = 10.0\n"
    )
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a 100-column terminal
    proc = subprocess.Popen(
        [sys.executable, "-m", "chasles", "run", str(scenario), "--out", str(tmp_path / "out")],
        stderr=follower, stdout=subprocess.PIPE,
    )  # fmt: skip
    os.close(follower)  # the child holds its own; reading ends (EIO) when it exits
    seen = b""
    while True:  # read as it writes: a full terminal buffer would block the child
        try:
            chunk = os.read(leader, 65536)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    os.close(leader)
    proc.stdout.read()
    proc.wait(timeout=600)
    assert proc.returncode == 0, seen[-2000:]
    counts = [float(x) for x in re.findall(rb"(\d+\.\d)/\d+\.\d s simulated", seen)]
    assert counts and any(0.0 < c < 10.0 for c in counts), seen[-2000:]  # a reading in the middle of a run
