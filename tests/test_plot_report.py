"""Pictures (chasles.output.plot) and the HTML report (chasles.output.report).

Two kinds of runs: analytic ones on a planar two-link arm (a known joint
motion turned into a SimulationResult, no controller) for speed and for
geometry with a trigonometric oracle, and one short closed-loop run of the
PUMA-like arm (0.2 s at 1 kHz) to show that real results go through.
The report is also opened in a headless Chromium when one is installed.
"""

from __future__ import annotations

import base64
import html
import io
import json
import re
import shutil
import subprocess
import warnings

import numpy as np
import pytest

pytest.importorskip("matplotlib")
PIL_Image = pytest.importorskip("PIL.Image")

from chasles import SerialRobot, metrics, paths, se3  # noqa: E402
from chasles.errors import ArgumentError, ArgumentTypeError, MissingExtraError  # noqa: E402
from chasles.output import plot, report  # noqa: E402
from chasles.sim.closed_loop import SimulationResult, simulate  # noqa: E402

from .conftest import PUMA_Q0, puma_like_robot  # noqa: E402

L1, L2 = 0.5, 0.4
RATE = 2.0  # rad/s of joint 1
SCENARIO = '[robot]\nname = "two_link"  # a <planar> arm & friends\n\n[path]\nkind = "circle"\n'


def two_link(effort_limits=(20.0, np.inf)) -> SerialRobot:
    """Planar 2R arm in the xy plane: joint axes along z through (0,0,0) and (L1,0,0)."""
    home = np.eye(4)
    home[0, 3] = L1 + L2
    return SerialRobot.from_screws(
        [se3.screw([0, 0, 1], [0, 0, 0]), se3.screw([0, 0, 1], [L1, 0, 0])],
        home,
        effort_limits=effort_limits,
        name="two_link",
    )


def planar_points(q1, q2):
    """Base, elbow and tool of the planar arm by trigonometry (the oracle for arm_points)."""
    elbow = np.array([L1 * np.cos(q1), L1 * np.sin(q1), 0.0])
    tool = elbow + [L2 * np.cos(q1 + q2), L2 * np.sin(q1 + q2), 0.0]
    return np.array([np.zeros(3), elbow, tool])


def analytic_result(robot, lag: float, wobble: float, duration=0.5, dt=1e-3, status="ok") -> SimulationResult:
    """A SimulationResult of a prescribed joint motion: joint 1 turning at RATE (lagging), joint 2 wobbling."""
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    decay = np.exp(-t / 0.1)
    q = np.stack([RATE * t - lag * (1 - decay), 0.6 + wobble * decay * np.sin(30 * t)], axis=1)
    qd = np.stack([RATE - lag * decay / 0.1, wobble * decay * (30 * np.cos(30 * t) - np.sin(30 * t) / 0.1)], axis=1)
    tau = np.stack([15 * np.sin(2 * np.pi * t) + 3 * lag, 2 * np.cos(2 * np.pi * t) + wobble], axis=1)
    J = robot.jacobian(q)
    return SimulationResult(
        t=t,
        q=q,
        qd=qd,
        tau=tau,
        poses=robot.fk(q),
        twists=np.einsum("mij,mj->mi", J, qd),
        sigma_min=np.linalg.svd(J, compute_uv=False)[:, -1],
        status=status,
        message="" if status == "ok" else f"t = {t[-1]:.4f} s: stopped for the test",
        saturated=np.zeros(len(t), bool),
        controller="Prescribed",
    )


def circle_path(robot):
    return paths.circle(robot.fk([0.0, 0.6]), centre=[0, 0, 0], axis=[0, 0, 1], rate=RATE)


@pytest.fixture(scope="module")
def runs():
    robot = two_link()
    path = circle_path(robot)
    out = []
    for label, lag, wobble, status in (("lagging", 0.05, 0.02, "ok"), ("wobbly", 0.01, 0.08, "joint_limit")):
        result = analytic_result(robot, lag, wobble, duration=0.5 if status == "ok" else 0.4, status=status)
        out.append(
            {"label": label, "result": result, "robot": robot, "path": path, "summary": metrics.summary(result, path)}
        )
    return out


@pytest.fixture(scope="module")
def puma_run():
    """0.2 s of the stabilised geodesic law on the PUMA-like arm (with inertias) along a helix, at 1 kHz."""
    from chasles.control import StabilizedGeodesicController

    robot = puma_like_robot(with_inertias=True)
    g0 = robot.fk(PUMA_Q0)
    path = paths.helix(g0, point=g0[:3, 3] + [0.1, 0, 0], axis=[0, 0, 1], pitch=0.05, rate=1.0)
    qd0 = np.linalg.solve(robot.jacobian(PUMA_Q0), path.twist(0.0))
    result = simulate(
        robot, StabilizedGeodesicController(robot, path.screw, gain=10.0, method="tensor"), PUMA_Q0, qd0, duration=0.2
    )
    assert result.ok and len(result.t) == 201
    return {"label": "stabilised geodesic", "result": result, "robot": robot, "path": path}


def png_size(data: bytes) -> tuple[int, int]:
    with PIL_Image.open(io.BytesIO(data)) as im:
        assert im.format == "PNG"
        return im.size


def pixel_std(image) -> float:
    return float(np.asarray(image.convert("L"), dtype=float).std())


def expected_size(name):
    w, h = plot.FIGURE_SIZES[name]
    return round(w * plot.DPI), round(h * plot.DPI)


# ----------------------------------------------------------------- geometry
def test_arm_points_match_planar_trigonometry():
    robot = two_link()
    rng = np.random.default_rng(7)
    q = rng.uniform(-np.pi, np.pi, (5, 2))
    pts = plot.arm_points(robot, q)
    assert pts.shape == (5, 4, 3)  # base, joint 1, joint 2, tool
    for k in range(5):
        oracle = planar_points(*q[k])
        np.testing.assert_allclose(pts[k, [0, 2, 3]], oracle, atol=1e-12)
        np.testing.assert_allclose(pts[k, 1], 0.0, atol=1e-12)  # joint 1 sits at the base


def test_arm_points_lie_on_the_current_joint_axes(rng):
    robot = puma_like_robot()
    q = rng.uniform(-2, 2, (4, 6))
    pts = plot.arm_points(robot, q)
    J = robot.jacobian(q)  # columns: current joint screws (omega, v), v = r x omega for a point r on the axis
    for k in range(4):
        for i in range(6):
            w, v = J[k, :3, i], J[k, 3:, i]
            p = pts[k, i + 1]
            # p is on the axis of the zero-pitch screw (w, v) exactly when v = p x w
            np.testing.assert_allclose(np.cross(p, w), v, atol=1e-12)
        np.testing.assert_allclose(pts[k, -1], robot.fk(q[k])[:3, 3], atol=1e-12)


def test_arm_points_prismatic_joint_slides_the_next_point():
    # R then P along x: the tool sits at (q2 + 0.3) along the rotated x axis.
    robot = SerialRobot.from_screws(
        [se3.screw([0, 0, 1], [0, 0, 0]), se3.translation([1, 0, 0])],
        np.array([[1, 0, 0, 0.3], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]),
    )
    q1, q2 = 0.7, 0.25
    pts = plot.arm_points(robot, [q1, q2])
    np.testing.assert_allclose(pts[-1], (0.3 + q2) * np.array([np.cos(q1), np.sin(q1), 0.0]), atol=1e-12)
    np.testing.assert_allclose(pts[2], pts[1], atol=1e-12)  # the prismatic joint reuses the previous point


def test_screw_axis_segment_for_a_helix_and_a_line():
    h = paths.helix(np.eye(4), point=[0.5, -0.2, 0], axis=[0, 0, 1], pitch=0.03, rate=1.0)
    curve = plot.commanded_positions(h, 0.0, 2 * np.pi, num=50)
    seg = plot.screw_axis_segment(h, curve)
    np.testing.assert_allclose(seg[:, :2], [[0.5, -0.2], [0.5, -0.2]], atol=1e-12)
    assert seg[0, 2] < curve[:, 2].min() and seg[1, 2] > curve[:, 2].max()
    start = np.eye(4)
    start[:3, 3] = [1.0, 2.0, 3.0]
    line = paths.line(start, direction=[0, 1, 0], speed=0.5)
    seg = plot.screw_axis_segment(line, plot.commanded_positions(line, 0.0, 1.0, num=5))
    np.testing.assert_allclose(seg[:, [0, 2]], [[1.0, 3.0], [1.0, 3.0]], atol=1e-12)
    assert seg[0, 1] < 2.0 and seg[1, 1] > 2.5


def test_as_runs_rejects_bad_input(runs):
    with pytest.raises(ArgumentError, match="at least one run"):
        plot.as_runs([])
    with pytest.raises(ArgumentError, match=r"runs\[0\] has no 'path'"):
        plot.as_runs([{k: v for k, v in runs[0].items() if k != "path"}])
    assert plot.as_runs(runs[0])[0].label == "lagging"


# ----------------------------------------------------------------- PNGs
@pytest.mark.slow
@pytest.mark.parametrize("name", ["path", "errors", "torques"])
def test_each_png_decodes_with_the_expected_size(tmp_path, runs, name):
    draw = {"path": plot.path_figure, "errors": plot.errors_figure, "torques": plot.torques_figure}[name]
    out = draw(runs, tmp_path / "sub" / f"{name}.png")
    assert out == tmp_path / "sub" / f"{name}.png"
    with PIL_Image.open(out) as im:
        assert im.format == "PNG"
        assert im.size == expected_size(name)
        assert pixel_std(im) > 10.0  # lines and text on white, not a blank canvas


@pytest.mark.slow
def test_pngs_go_to_file_objects_too(puma_run):
    for name, draw in (("path", plot.path_figure), ("errors", plot.errors_figure), ("torques", plot.torques_figure)):
        buf = io.BytesIO()
        assert draw([puma_run], buf) is buf
        assert png_size(buf.getvalue()) == expected_size(name)


@pytest.mark.slow
def test_torque_limits_are_drawn_where_finite(runs):
    reddish = []
    for limits in (None, [np.inf, np.inf]):
        buf = io.BytesIO()
        plot.torques_figure(runs[:1], buf, limits=limits)  # one (orange) run: the only red is the limit line
        rgb = np.asarray(PIL_Image.open(buf).convert("RGB"), dtype=int)
        reddish.append(int(np.sum((rgb[..., 0] > 150) & (rgb[..., 1] < 120) & (rgb[..., 2] < 120))))
    # The robot's finite 20 N m limit on joint 1 is drawn (two dashed lines and the legend entry); no limits, no red.
    assert reddish[0] > 300 and reddish[1] == 0
    with pytest.raises(ArgumentError, match="limits must hold 2 values"):
        plot.torques_figure(runs, io.BytesIO(), limits=[1.0, 2.0, 3.0])


@pytest.mark.slow
def test_errors_figure_draws_zero_error_runs(tmp_path):
    robot = two_link()
    path = circle_path(robot)
    exact = analytic_result(robot, lag=0.0, wobble=0.0)
    exact.twists[:] = np.array([path.twist(t) for t in exact.t])
    exact.poses[:] = path.poses(exact.t)
    out = plot.errors_figure([{"label": "exact", "result": exact, "robot": robot, "path": path}], tmp_path / "e.png")
    with PIL_Image.open(out) as im:
        assert im.size == expected_size("errors")


# ----------------------------------------------------------------- GIF
@pytest.mark.slow
def test_animation_gif_has_frames(tmp_path, runs):
    out = plot.animate(runs[0], tmp_path / "arm.gif", fps=20, frames=6, dpi=50)
    with PIL_Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == 6
        w, h = plot.FIGURE_SIZES["animation"]
        assert im.size == (round(w * 50), round(h * 50))
        first = np.asarray(im.convert("L"), dtype=float)
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("L"), dtype=float)
    assert np.abs(first - last).sum() > 0  # the arm moved
    with pytest.raises(ArgumentError, match=r"\.gif or \.mp4"):
        plot.animate(runs[0], tmp_path / "arm.avi")
    with pytest.raises(ArgumentError, match="frames must be at least 2"):
        plot.animate(runs[0], tmp_path / "arm.gif", frames=1)


def test_animation_mp4_without_ffmpeg_says_so(tmp_path, runs):
    from matplotlib.animation import FFMpegWriter

    if FFMpegWriter.isAvailable():
        pytest.skip("ffmpeg is installed: .mp4 can be written")
    with pytest.raises(MissingExtraError, match=r"\.mp4 needs ffmpeg"):
        plot.animate(runs[0], tmp_path / "arm.mp4")
    assert not (tmp_path / "arm.mp4").exists()


# ----------------------------------------------------------------- HTML
EXTERNAL = re.compile(
    r"<(?:script|link|img|iframe|source|video|audio)\b[^>]*\b(?:src|href)\s*=\s*[\"']?\s*(?:https?:)?//", re.I
)


def _script_json(page: str, element_id: str):
    m = re.search(rf'<script type="application/json" id="{element_id}">(.*?)</script>', page, re.S)
    assert m, f"no {element_id} in the page"
    return json.loads(m.group(1))


@pytest.fixture(scope="module")
def report_page(tmp_path_factory, runs):
    out = report.write_html(tmp_path_factory.mktemp("report") / "report.html", runs, SCENARIO, "Two-link test")
    return out, out.read_text(encoding="utf-8")


@pytest.mark.slow
def test_html_is_self_contained(report_page):
    _, page = report_page
    assert page.startswith("<!DOCTYPE html>")
    assert not EXTERNAL.search(page), EXTERNAL.search(page)
    assert "<script src" not in page and "<link" not in page
    assert "Plotly.newPlot" in page and len(page) > 3_000_000  # plotly.js is inlined, not fetched


def test_html_holds_the_scenario_title_and_metrics(report_page, runs):
    _, page = report_page
    pre = re.search(r'<pre id="chasles-scenario">(.*?)</pre>', page, re.S).group(1)
    assert html.unescape(pre) == SCENARIO
    assert "a &lt;planar&gt; arm &amp; friends" in page
    assert "<title>Two-link test</title>" in page
    data = _script_json(page, "chasles-metrics")
    assert [d["label"] for d in data] == ["lagging", "wobbly"]
    for d, run in zip(data, runs, strict=True):
        assert set(d["summary"]) == set(run["summary"])
        assert d["summary"]["position_rms_mm"] == pytest.approx(run["summary"]["position_rms_mm"], rel=1e-15)
        assert d["summary"]["status"] == run["result"].status
    table = re.search(r'<table id="chasles-metrics-table">.*?</table>', page, re.S).group(0)
    shown = set(report.METRIC_LABELS) & set(runs[0]["summary"])  # labelled rows the summaries have
    assert table.count("<tr>") == 1 + 1 + len(shown) + 1  # head, controller, metrics, message
    assert "stopped for the test" in table


def test_html_embeds_three_pngs(report_page):
    _, page = report_page
    found = dict(re.findall(r'<figure id="figure-(\w+)"><img alt="[^"]*" src="data:image/png;base64,([^"]+)"', page))
    assert sorted(found) == ["errors", "path", "torques"]
    for name, data in found.items():
        assert png_size(base64.b64decode(data)) == expected_size(name)


def test_html_plot_data_is_the_runs(report_page, runs):
    _, page = report_page
    fig = _script_json(page, "chasles-path3d-data")
    traces = {t["name"]: t for t in fig["data"]}
    assert {"commanded", "screw axis", "lagging", "wobbly [joint_limit: stopped at t = 0.400 s]"} <= set(traces)
    assert fig["layout"]["scene"]["aspectmode"] == "data"
    tool = traces["lagging"]
    xyz = np.stack([tool["x"], tool["y"], tool["z"]], axis=1)
    t = np.asarray(tool["customdata"])
    k = np.abs(t[:, None] - runs[0]["result"].t[None, :]).argmin(axis=1)
    assert np.all(np.diff(k) > 0) and k[-1] == len(runs[0]["result"].t) - 1
    np.testing.assert_allclose(xyz, runs[0]["result"].poses[k, :3, 3], atol=1e-6)
    cmd = traces["commanded"]
    np.testing.assert_allclose([cmd["x"][0], cmd["y"][0]], planar_points(0.0, 0.6)[2, :2], atol=1e-6)
    radius = np.hypot(cmd["x"], cmd["y"])
    np.testing.assert_allclose(radius, np.linalg.norm(planar_points(0.0, 0.6)[2]), atol=2e-6)


@pytest.mark.slow
def test_html_uses_given_images_and_rejects_bad_ones(tmp_path, runs):
    files = {}
    for name, draw in (("path", plot.path_figure), ("errors", plot.errors_figure), ("torques", plot.torques_figure)):
        files[name] = draw(runs, tmp_path / f"{name}.png")
    out = report.write_html(tmp_path / "r.html", runs, "x = 1", "given", images=files)
    page = out.read_text(encoding="utf-8")
    for name, f in files.items():
        encoded = base64.b64encode(f.read_bytes()).decode()
        assert f'<figure id="figure-{name}"><img alt="{name}.png" src="data:image/png;base64,{encoded}">' in page
    with pytest.raises(ArgumentError, match="is not a PNG"):
        report.write_html(tmp_path / "bad.html", runs, "x", "t", images={"path": b"GIF89a"})
    with pytest.raises(ArgumentError, match="images may have the keys"):
        report.write_html(tmp_path / "bad.html", runs, "x", "t", images={"movie": files["path"]})
    with pytest.raises(ArgumentTypeError, match="scenario_text must be a str"):
        report.write_html(tmp_path / "bad.html", runs, None, "t")
    assert not (tmp_path / "bad.html").exists()


@pytest.mark.slow
def test_html_from_a_closed_loop_run(tmp_path, puma_run):
    out = report.write_html(tmp_path / "puma.html", [puma_run], "[robot]\nname = 'puma_like'\n", "PUMA-like")
    page = out.read_text(encoding="utf-8")
    data = _script_json(page, "chasles-metrics")
    # summary was not given: computed from the library's metrics
    assert data[0]["summary"]["twist_rms"] == pytest.approx(
        metrics.summary(puma_run["result"], puma_run["path"])["twist_rms"]
    )
    fig = _script_json(page, "chasles-path3d-data")
    # The robot (no URDF: link solids) at the first sample; the flange's last vertex is the tool origin.
    robot_traces = [t for t in fig["data"] if t["type"] == "mesh3d"]
    assert {t["meta"]["chasles_link"] for t in robot_traces} == set(range(-1, 6))
    flange = robot_traces[-1]
    tool0 = puma_run["robot"].fk(puma_run["result"].q[0])[:3, 3]
    np.testing.assert_allclose([flange["x"][-1], flange["y"][-1], flange["z"][-1]], tool0, atol=1e-5)


# ----------------------------------------------------------------- headless browser
CHROMIUM = shutil.which("chromium")
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",  # software WebGL for the 3D view
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
]


def _chromium(tmp_path, *args):
    cmd = [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium is not installed (as root: apt-get update && apt-get install -y chromium)",
)
@pytest.mark.slow
def test_report_renders_in_headless_chromium(tmp_path, report_page):
    out, _ = report_page
    url = out.resolve().as_uri()
    shot = tmp_path / "screenshot.png"
    run = _chromium(tmp_path, f"--screenshot={shot}", "--window-size=1200,900", "--enable-logging=stderr", "--v=0", url)
    assert run.returncode == 0, run.stderr[-2000:]
    console = [line for line in run.stderr.splitlines() if "CONSOLE" in line]
    assert not [line for line in console if "Uncaught" in line or "Error" in line], console
    with PIL_Image.open(shot) as im:
        assert im.size == (1200, 900)
        assert pixel_std(im) > 10.0, "the screenshot is blank"
    dom = _chromium(tmp_path, "--virtual-time-budget=15000", "--dump-dom", url)
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert 'data-plot-status="ok"' in dom.stdout, re.findall(r"data-plot-status=\"[^\"]*\"", dom.stdout)
    assert 'data-js-errors="0"' in dom.stdout, re.findall(r"data-js-last-error=\"[^\"]*\"", dom.stdout)
    assert 'class="main-svg"' in dom.stdout  # plotly drew its layers into the 3D view


@pytest.mark.slow
def test_many_long_labelled_runs_of_one_motion_fit_each_figure(tmp_path):
    # Nine runs, each with its own copy of the path (as a scenario's laws hold them), long labels, and a run
    # that stopped on a failure (its last torque NaN): the legends once pushed the plots off the figure.
    robot = two_link()
    many = []
    for k in range(9):
        status = "velocity_limit" if k == 4 else "ok"
        result = analytic_result(robot, 0.01 * (k + 1), 0.02, status=status)
        if status != "ok":
            result.tau[-1] = np.nan
        label = f"law {k} / a plant whose label is long enough to take a whole legend column by itself [{status}]"
        many.append({"label": label, "result": result, "robot": robot, "path": circle_path(robot)})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "rtol or atol is not valid" from a NaN torque
        for name, draw in (
            ("path", plot.path_figure),
            ("errors", plot.errors_figure),
            ("torques", plot.torques_figure),
        ):
            out = draw(many, tmp_path / f"{name}.png")
            with PIL_Image.open(out) as im:
                assert im.size == expected_size(name)
                assert pixel_std(im) > 10.0


@pytest.mark.slow
def test_report_says_each_thing_once_and_no_ratio_without_velocity_limits(tmp_path):
    # Eight runs of one motion, each holding its own copy of the path (as a scenario's laws do), on an arm
    # without velocity limits (velocity_ratio NaN): the subtitle named the path eight times, the 3D legend
    # had eight "commanded frame" entries, and a ratio row of zeros was shown for a limit the arm lacks.
    robot = two_link()
    many = []
    for k in range(8):
        result = analytic_result(robot, 0.01 * (k + 1), 0.02)
        path = circle_path(robot)
        summary = {**metrics.summary(result, path), "velocity_ratio": float("nan")}
        many.append({"label": f"law {k}", "result": result, "robot": robot, "path": path, "summary": summary})
    page = report.write_html(tmp_path / "report.html", many, SCENARIO, "Eight runs").read_text(encoding="utf-8")
    head = page[: page.index('<table id="chasles-metrics-table">')]
    assert head.count(plot._describe_path(many[0]["path"])) == 1
    fig = _script_json(page, "chasles-path3d-data")
    shown = [t["name"] for t in fig["data"] if t.get("showlegend", True) and t["name"] == "commanded frame"]
    assert len(shown) == 1
    table = re.search(r'<table id="chasles-metrics-table">.*?</table>', page, re.S).group(0)
    assert "velocity_ratio" not in table and "Peak joint speed" not in table
