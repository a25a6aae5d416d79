"""What the pictures show (chasles.output.plot, chasles.output.report): the robot, the tool frame, the commanded screw, honest tables.

Oracles: trigonometry of a planar two-link arm, the robot's forward
kinematics (the tool origin is where the drawn flange and the moving tool
frame must be), and a headless Chromium measuring the page's layout.
"""

from __future__ import annotations

import dataclasses
import io
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

pytest.importorskip("matplotlib")
pytest.importorskip("plotly")

from chasles import metrics, paths
from chasles.errors import ArgumentError, ArgumentTypeError
from chasles.output import plot, report
from chasles.sim.closed_loop import SimulationResult

from .conftest import PUMA_Q0, puma_like_robot


def prescribed_run(robot, path, q, label, status="ok", dt=1e-3):
    """A SimulationResult of a prescribed joint motion q (m, n), no controller."""
    t = np.arange(len(q)) * dt
    qd = np.gradient(q, dt, axis=0)
    J = robot.jacobian(q)
    result = SimulationResult(
        t=t,
        q=q,
        qd=qd,
        tau=np.tile(np.arange(1.0, robot.n + 1), (len(t), 1)) * np.sin(t)[:, None],
        poses=robot.fk(q),
        twists=np.einsum("mij,mj->mi", J, qd),
        sigma_min=np.linalg.svd(J, compute_uv=False)[:, -1],
        status=status,
        message="" if status == "ok" else "stopped for the test",
        saturated=np.zeros(len(t), bool),
        controller="Prescribed",
    )
    return {"label": label, "result": result, "robot": robot, "path": path, "summary": metrics.summary(result, path)}


@pytest.fixture(scope="module")
def puma_runs():
    """Three PUMA-like runs along a circle: exact (ok), 1 mrad off (ok) and one that drifts away (not ok)."""
    robot = puma_like_robot(with_inertias=True)
    g0 = robot.fk(PUMA_Q0)
    path = paths.circle(g0, centre=[0, 0, 0], axis=[0, 0, 1], rate=0.5)  # joint 1 turning at 0.5 rad/s
    t = np.arange(0, 0.6, 1e-3)
    q_circle = PUMA_Q0 + np.outer(t, [0.5, 0, 0, 0, 0, 0])
    runs = [
        prescribed_run(robot, path, q_circle, "exact"),
        prescribed_run(robot, path, q_circle + 1e-3, "off"),
        prescribed_run(robot, path, q_circle + np.outer(t / t[-1], [0, 0.6, -0.6, 0, 0, 0]), "drifting", "diverged"),
    ]
    return runs


# ----------------------------------------------------------------- geometry of the pictures
def test_triads_are_the_tool_axes():
    from chasles import SerialRobot, se3

    home = np.eye(4)
    home[0, 3] = 0.9
    robot = SerialRobot.from_screws([se3.screw([0, 0, 1], [0, 0, 0]), se3.screw([0, 0, 1], [0.5, 0, 0])], home)
    q1, q2 = 0.4, -1.3
    seg = plot.triad_segments(robot.fk([q1, q2])[None], 0.1)
    assert seg.shape == (3, 1, 2, 3)
    a = q1 + q2
    tool = np.array([0.5 * np.cos(q1) + 0.4 * np.cos(a), 0.5 * np.sin(q1) + 0.4 * np.sin(a), 0.0])
    np.testing.assert_allclose(seg[:, 0, 0], np.tile(tool, (3, 1)), atol=1e-12)
    np.testing.assert_allclose(seg[0, 0, 1] - tool, 0.1 * np.array([np.cos(a), np.sin(a), 0]), atol=1e-12)
    np.testing.assert_allclose(seg[1, 0, 1] - tool, 0.1 * np.array([-np.sin(a), np.cos(a), 0]), atol=1e-12)
    np.testing.assert_allclose(seg[2, 0, 1] - tool, [0, 0, 0.1], atol=1e-12)


def test_close_up_clips_the_run_that_left_the_commanded_path(puma_runs):
    runs = plot.as_runs(puma_runs)
    box, notes = plot._near_and_far(runs, plot._commanded(runs))
    assert "diverged" in notes["drifting"] and "diverged" not in notes.get("off", "")
    peak = float(np.max(metrics.position_error(runs[2].result, runs[2].path)))
    assert peak > 100 and f"peak {peak:.0f} mm" in notes["drifting"]
    for r in runs[:2]:
        p = r.result.poses[:, :3, 3]
        assert np.all((p >= box[0]) & (p <= box[1]))


def test_tool_paths_on_top_of_each_other_are_called_out(puma_runs):
    twin = dict(puma_runs[0], label="twin")
    runs = plot.as_runs([puma_runs[0], twin, *puma_runs[1:]])
    _, notes = plot._near_and_far(runs, plot._commanded(runs))
    assert notes["twin"] == " \u2014 identical to exact" and "diverged" in notes["drifting"]
    # "off" (1 mrad on every joint) is 1.5 mm from "exact", more than 0.4 % of the close-up's size: apart
    gap = np.max(np.linalg.norm(runs[2].result.poses[:, :3, 3] - runs[0].result.poses[:, :3, 3], axis=1))
    box, _ = plot._near_and_far(runs, plot._commanded(runs))
    assert gap > 0.004 * np.max(box[1] - box[0]) and "off" not in notes
    shifted = dict(puma_runs[1], label="close")
    shifted["result"] = dataclasses.replace(puma_runs[0]["result"], poses=puma_runs[0]["result"].poses.copy())
    shifted["result"].poses[:, 2, 3] += 0.001  # 1 mm up: within 0.4 % of the 0.29 m close-up
    runs = plot.as_runs([puma_runs[0], shifted])
    assert plot._near_and_far(runs, plot._commanded(runs))[1] == {"close": " \u2014 on top of exact"}


def test_identical_lines_are_found():
    t = np.linspace(0, 1, 50)
    y = np.sin(t)
    series = [(t, y), (t, y + 1e-3), (t, y.copy()), (t, y + 1e-3), (t, y + 1e-5)]
    assert plot.identical_to(series, list("abcde")) == {"c": ("a", True), "d": ("b", True)}
    assert plot.identical_to(series, list("abcde"), atol=2e-5) == {
        "c": ("a", True),
        "d": ("b", True),
        "e": ("a", False),
    }


@pytest.mark.slow
def test_path_figure_draws_meshes_and_rejects_bad_options(puma_runs, tmp_path):
    buf = io.BytesIO()
    plot.path_figure(puma_runs, buf, triad_every=100)
    assert buf.getvalue().startswith(b"\x89PNG")
    sticks = io.BytesIO()
    plot.path_figure(puma_runs, sticks, meshes=False, triad_every=False)
    assert sticks.getvalue().startswith(b"\x89PNG") and sticks.getvalue() != buf.getvalue()
    with pytest.raises(ArgumentTypeError, match=r"meshes must be None, False or a chasles\.meshes\.RobotMeshes"):
        plot.path_figure(puma_runs, tmp_path / "x.png", meshes="yes")
    with pytest.raises(ArgumentError, match="triad_every must be a positive number of samples"):
        plot.path_figure(puma_runs, tmp_path / "x.png", triad_every=0)


# ----------------------------------------------------------------- the table
def _table_cells(page):
    table = re.search(r'<table id="chasles-metrics-table">(.*?)</table>', page, re.S).group(1)
    rows = re.findall(r"<tr>(.*?)</tr>", table, re.S)
    return [re.findall(r"<t[dh]([^>]*)>(.*?)</t[dh]>", row, re.S) for row in rows]


@pytest.mark.slow
def test_best_value_is_shaded_among_ok_runs_only(tmp_path, puma_runs):
    drifting = puma_runs[2]["summary"]
    # make the run that failed the best on torque: it must still not be shaded
    assert puma_runs[2]["result"].status != "ok"
    fake = [dict(r) for r in puma_runs]
    fake[2]["summary"] = dict(drifting, torque_peak=0.0, torque_rms=0.0)
    page = report.write_html(tmp_path / "r.html", fake, "x", "t", meshes=False).read_text(encoding="utf-8")
    rows = _table_cells(page)
    shaded = {k: [i for i, (attrs, _) in enumerate(r) if "best" in attrs] for k, r in enumerate(rows)}
    assert any(shaded.values())
    for cells in shaded.values():
        assert 4 not in cells  # columns: metric, unit, exact, off, drifting
    by_label = {re.sub("<.*?>", "", r[0][1]): r for r in rows}
    # among the ok runs, the exact one is best on position error
    assert "best" in by_label["Position error, RMS"][2][0]
    assert "best" not in by_label["Position error, RMS"][3][0]


# ----------------------------------------------------------------- the page in a browser
CHROMIUM = shutil.which("chromium")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]

# Test probe: measures the table and, once the 3D view is drawn, moves the time slider to its end.
PROBE = """<script>
window.addEventListener("load", function () {
  var table = document.getElementById("chasles-metrics-table");
  var head = table.querySelectorAll("thead th"), last = head[head.length - 1], first = head[0];
  var box = table.parentElement, vw = document.documentElement.clientWidth;
  var r = last.getBoundingClientRect(), b = box.getBoundingClientRect();
  var inView = r.left >= 0 && r.right <= vw + 0.5;
  var scrolls = getComputedStyle(box).overflowX === "auto" && box.scrollWidth > box.clientWidth && b.right <= vw + 0.5;
  box.scrollLeft = box.scrollWidth;
  var r2 = last.getBoundingClientRect(), f2 = first.getBoundingClientRect();
  var afterScroll = r2.right <= b.right + 0.5 && r2.left >= b.left;
  var probe = {vw: vw, lastRight: r.right, inView: inView, scrolls: scrolls, afterScroll: afterScroll,
               stickyLeft: f2.left - b.left};
  document.body.setAttribute("data-probe-table", JSON.stringify(probe));
  var tries = 0;
  var wait = setInterval(function () {
    tries += 1;
    if (document.body.getAttribute("data-plot-status") !== "ok" && tries < 200) { return; }
    clearInterval(wait);
    var gd = document.getElementById("chasles-path3d"), slider = document.getElementById("chasles-time");
    var choose = document.getElementById("chasles-run");
    choose.value = "1";  // the second run, then its last frame
    choose.dispatchEvent(new Event("change"));
    slider.value = slider.max;
    slider.dispatchEvent(new Event("input"));
    var meshes = gd.data.filter(function (t) { return t.type === "mesh3d"; });
    var flange = meshes[meshes.length - 1], tool = gd.data.filter(function (t) { return t.name === "tool now"; })[0];
    document.body.setAttribute("data-probe-plot", JSON.stringify({
      meshes: meshes.length, canvases: gd.querySelectorAll("canvas").length,
      flange: [flange.x[flange.x.length - 1], flange.y[flange.y.length - 1], flange.z[flange.z.length - 1]],
      tool: [tool.x[0], tool.y[0], tool.z[0]], slider: Number(slider.value), runs: choose.options.length}));
  }, 50);
});
</script></body>"""


@pytest.fixture(scope="module")
def wide_page(tmp_path_factory, puma_runs):
    """A report of nine runs with long labels: wider than 1280 px."""
    many = []
    for k in range(9):
        run = dict(puma_runs[k % 2])
        run["label"] = f"a rather long controller label number {k + 1}"
        many.append(run)
    out = report.write_html(tmp_path_factory.mktemp("wide") / "report.html", many, "x = 1", "Wide")
    page = out.read_text(encoding="utf-8").replace("</body>", PROBE)
    out.write_text(page, encoding="utf-8")
    return out, many


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install -y chromium)")
@pytest.mark.parametrize("width", [1280, 1920])
def test_page_in_headless_chromium_shows_the_whole_table_and_the_robot(tmp_path, wide_page, width):
    out, runs = wide_page
    cmd = [
        CHROMIUM,
        *FLAGS,
        f"--user-data-dir={tmp_path / 'profile'}",
        f"--window-size={width},1000",
        "--virtual-time-budget=20000",
        "--enable-logging=stderr",
        "--v=0",
        "--dump-dom",
        out.resolve().as_uri(),
    ]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=False)
    assert run.returncode == 0, run.stderr[-2000:]
    dom = run.stdout
    console = [line for line in run.stderr.splitlines() if "CONSOLE" in line]
    assert not [line for line in console if "Uncaught" in line or "rror" in line], console
    assert 'data-js-errors="0"' in dom, re.findall(r'data-js-last-error="[^"]*"', dom)
    assert 'data-plot-status="ok"' in dom
    table = json.loads(re.search(r"data-probe-table=\"([^\"]*)\"", dom).group(1).replace("&quot;", '"'))
    assert table["vw"] == width
    # the last column is in the viewport, or inside a scroll container that brings it into view
    assert table["inView"] or (table["scrolls"] and table["afterScroll"]), table
    assert abs(table["stickyLeft"]) < 1.0, table  # the first column stays put when scrolled
    probe = json.loads(re.search(r"data-probe-plot=\"([^\"]*)\"", dom).group(1).replace("&quot;", '"'))
    assert probe["meshes"] >= 7 and probe["canvases"] >= 1
    # the second run at the slider's end: the robot's flange and the tool frame are at its last tool origin
    assert probe["runs"] == len(runs)
    last = runs[1]["result"]
    tool = runs[1]["robot"].fk(last.q[-1])[:3, 3]
    np.testing.assert_allclose(probe["flange"], tool, atol=2e-5)
    np.testing.assert_allclose(probe["tool"], last.poses[-1, :3, 3], atol=2e-6)


# ----------------------------------------------------------------- animation
def _gif_seconds(path):
    from PIL import Image

    with Image.open(path) as im:
        total = 0
        for k in range(im.n_frames):
            im.seek(k)
            total += im.info["duration"]
        return im.n_frames, total / 1000.0


@pytest.mark.slow
@pytest.mark.parametrize(("fps", "speed"), [(20, 1.0), (30, 1.0), (25, 2.0)])
def test_animation_lasts_the_run_divided_by_speed(tmp_path, puma_runs, fps, speed):
    run = puma_runs[0]
    duration = float(run["result"].t[-1] - run["result"].t[0])  # 0.599 s
    out = plot.animate(run, tmp_path / "a.gif", fps=fps, speed=speed, dpi=30, meshes=False)
    frames, seconds = _gif_seconds(out)
    assert frames >= 2
    # N frames of 1/fps: the run's duration plus less than a frame (GIF rounds to the centisecond)
    assert -0.005 <= seconds - duration / speed <= 1.0 / fps, (seconds, duration / speed)


@pytest.mark.skipif(shutil.which("ffprobe") is None, reason="ffmpeg is not installed")
def test_mp4_lasts_the_run(tmp_path, puma_runs):
    out = plot.animate(puma_runs[0], tmp_path / "a.mp4", fps=25, dpi=30, meshes=False)
    probe = subprocess.run(
        ["ffprobe", "-v", "error", "-show_entries", "format=duration", "-of", "csv=p=0", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    duration = float(puma_runs[0]["result"].t[-1])
    assert abs(float(probe.stdout) - duration) <= 1.0 / 25


@pytest.mark.slow
def test_animation_of_chosen_runs_side_by_side_and_overlaid(tmp_path, puma_runs):
    from PIL import Image

    side = plot.animate(puma_runs, tmp_path / "side.gif", fps=5, dpi=30, select=["exact", "drifting"])
    over = plot.animate(puma_runs, tmp_path / "over.gif", fps=5, dpi=30, select=1, layout="overlay", size=(320, 240))
    w, h = plot.FIGURE_SIZES["animation"]
    with Image.open(side) as im:
        assert im.size == (round(2 * w * 30), round(h * 30))
    with Image.open(over) as im:
        assert im.size == (320, 240)
    with pytest.raises(ArgumentError, match=r"no run 'nobody'; the runs are \['exact', 'off', 'drifting'\]"):
        plot.animate(puma_runs, tmp_path / "x.gif", select="nobody")
    with pytest.raises(ArgumentError, match="speed must be a positive number"):
        plot.animate(puma_runs, tmp_path / "x.gif", speed=0)
    with pytest.raises(ArgumentError, match=r"size must be \(width, height\) in pixels"):
        plot.animate(puma_runs, tmp_path / "x.gif", size=(320,))
    with pytest.raises(ArgumentError, match="layout must be 'side' or 'overlay'"):
        plot.animate(puma_runs, tmp_path / "x.gif", layout="grid")


def test_gif_frame_durations_do_not_drift():
    d = plot.gif_durations(90, 30)  # 33.3 ms frames, stored in centiseconds
    assert all(x % 10 == 0 for x in d)
    assert np.max(np.abs(np.cumsum(d) / 1000.0 - np.arange(1, 91) / 30)) <= 0.005
    times = plot.frame_times(0.0, 1.0, 30, 1.0)
    assert len(times) == 31 and times[-1] == 1.0
    np.testing.assert_allclose(np.diff(times), 1 / 30, rtol=1e-12)
    times = plot.frame_times(0.0, 0.599, 20, 1.0)  # 12 frames, the last one shows 0.599 s
    np.testing.assert_allclose(times, np.r_[np.arange(11) * 0.05, 0.599], rtol=1e-12)
