"""G-code as CAM writes it (G4, G43 H, G28, G80), read as RS274NGC text, and programs judged whole.

Every expected toolpath is computed by hand from the program: a G1 at F600 (mm/min) is 10 mm/s, a
G4 P0.5 holds the tool for 0.5 s, a G43 H1 with a 50 mm tool makes the tool point (the flange, what
chasles drives) stay 50 mm back along the tool's approach axis from the programmed tip (LinuxCNC's
tool length offset: machine Z = program Z + length with the approach axis along -Z).
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles.errors import ChaslesError, ScenarioError
from chasles.motion import gcode
from chasles.scenario import parse_scenario, run_scenario

I4 = np.eye(4)


def _ends(path):
    return [s.end_pose[:3, 3] for s in path.segments]


# ------------------------------------------------------------------ G4 dwell
@pytest.mark.parametrize("mode", ["blended", "stop_and_go"])
def test_g4_holds_the_tool_still_for_p_seconds_between_two_stops(mode):
    prog = "G21 G90 G17\nG1 X10 F600\nG4 P0.5\nG1 X20\nM30"
    path = gcode.parse(prog, frame=I4, mode=mode)
    kinds = [s.kind for s in path.segments]
    assert kinds == ["line", "dwell", "line"]
    d = path.segments[1]
    assert d.t1 - d.t0 == pytest.approx(0.5, abs=1e-12)  # P is seconds, not scaled by the feed
    assert d.label == "line 3: G4"
    for t in np.linspace(d.t0, d.t1, 7):
        np.testing.assert_allclose(path.pose(t)[:3, 3], [0.01, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(path.twist(t), np.zeros(6), atol=1e-12)
    # The tool comes to rest before the dwell and starts from rest after it (a stop on both sides).
    assert set(path.stops) >= {1, 2}
    np.testing.assert_allclose(path.twist(d.t0 - 1e-9), np.zeros(6), atol=1e-6)
    np.testing.assert_allclose(path.twist(d.t1 + 1e-9), np.zeros(6), atol=1e-6)
    # Each 10 mm line at 10 mm/s with its ramps lasts longer than 1 s; the whole program 0.5 s more.
    lines = [s.t1 - s.t0 for s in path.segments if s.kind == "line"]
    assert path.duration == pytest.approx(sum(lines) + 0.5, abs=1e-12)
    assert min(lines) > 1.0


def test_g4_is_not_scaled_by_the_speed_override_and_p0_is_no_dwell():
    slow = gcode.parse("G1 X10 F600\nG4 P2\nG1 X0", frame=I4, speed_override=0.5)
    assert [s.t1 - s.t0 for s in slow.segments if s.kind == "dwell"] == [pytest.approx(2.0)]
    none = gcode.parse("G1 X10 F600\nG4 P0\nG1 X0", frame=I4)
    assert [s.kind for s in none.segments] == ["line", "line"]


def test_g4_with_a_feed_move_on_its_line_dwells_first_then_moves():
    path = gcode.parse("G1 X10 F600\nG4 P0.25 G1 X20", frame=I4)
    assert [s.kind for s in path.segments] == ["line", "dwell", "line"]
    np.testing.assert_allclose(_ends(path)[-1], [0.02, 0, 0], atol=1e-12)


@pytest.mark.parametrize(
    ("prog", "match"),
    [
        ("G1 X1 F100\nG4", r"<string>:2: G4 without P"),
        ("G1 X1 F100\nG4 P-1", r"<string>:2: G4 P-1: the dwell time must be >= 0"),
        ("G1 X1 F100\nG3 X1 I-1 J0 G4 P2", r"<string>:2: G4 on an arc line"),
    ],
)
def test_bad_g4_lines_are_refused_naming_the_line(prog, match):
    with pytest.raises(gcode.GCodeError, match=match):
        gcode.parse(prog, frame=I4)


# ------------------------------------------------------------------ G43 H / G49
def test_g43_h_shifts_the_tool_point_back_along_the_tool_axis_and_g49_cancels():
    prog = "G21 G90\nG0 X0 Y0 Z0\nG43 H1\nG0 Z0\nG1 X10 F600\nG49\nG0 Z0\nM30"
    path = gcode.parse(prog, frame=I4, tool_lengths={1: 0.05})
    # G43 alone does not move the tool; the next Z0 puts the 50 mm tool's tip at Z0, its flange at Z 50 mm.
    np.testing.assert_allclose(_ends(path), [[0, 0, 0.05], [0.01, 0, 0.05], [0.01, 0, 0]], atol=1e-12)


def test_g43_follows_the_tool_axis_of_a_rotated_work_frame():
    # Work frame turned so that program -Z (the approach axis) is base +X: the offset moves the tool point along -X.
    F = np.eye(4)
    F[:3, :3] = [[0, 0, -1], [0, 1, 0], [1, 0, 0]]  # program Z along base -X
    F[:3, 3] = [0.4, 0.0, 0.3]
    path = gcode.parse("G0 X0 Y0 Z0\nG43 H2 Z0\nG1 Y10 F600", frame=F, tool_lengths={2: 0.1})
    np.testing.assert_allclose(_ends(path)[-2:], [[0.3, 0.0, 0.3], [0.3, 0.01, 0.3]], atol=1e-12)


def test_g43_without_h_uses_the_tool_m6_loaded_and_h0_cancels():
    prog = "T3 M6\nG0 X0 Y0 Z0\nG43 Z1\nG43 H0 Z2"
    path = gcode.parse(prog, frame=I4, tool_lengths={3: 0.02})
    # The first move (to the start) does not move and is dropped.
    np.testing.assert_allclose(_ends(path), [[0, 0, 0.001 + 0.02], [0, 0, 0.002]], atol=1e-12)


def test_g43_arcs_keep_their_centres_in_program_coordinates():
    # Absolute arc centres (G90.1) are tool-tip positions as well: a G17 circle keeps its radius, lifted 5 mm.
    prog = "G90.1\nG0 X10 Y0 Z0\nG43 H1 Z0\nG2 X10 Y0 I0 J0 F600"
    path = gcode.parse(prog, frame=I4, tool_lengths={1: 0.005})
    arc = path.segments[-1]
    assert arc.kind == "arc_translation"
    np.testing.assert_allclose(path.pose(0.5 * (arc.t0 + arc.t1))[:3, 3], [-0.01, 0.0, 0.005], atol=1e-9)


@pytest.mark.parametrize(
    ("prog", "lengths", "match"),
    [
        ("G0 X0\nG43 H2", {1: 0.05}, r"<string>:2: G43 H2: no length for tool 2 \(tool_lengths has 1\)"),
        ("G0 X0\nG43", None, r"<string>:2: G43 without H and no tool loaded"),
        ("G0 X0\nG49 H1", None, r"<string>:2: H on a G49 line"),
        ("G0 X0 H1", None, r"<string>:1: H \(tool length offset number\) belongs to a G43 line"),
        ("G0 X0\nG43 H1.5", {1: 0.05}, r"<string>:2: H1.5 must be a tool number"),
    ],
)
def test_bad_tool_length_lines_are_refused_naming_the_line(prog, lengths, match):
    with pytest.raises(gcode.GCodeError, match=match):
        gcode.parse(prog, frame=I4, tool_lengths=lengths)


def test_tool_lengths_are_checked():
    with pytest.raises(ChaslesError, match=r"tool_lengths: 'x' is not a tool number"):
        gcode.parse("G0 X1", frame=I4, tool_lengths={"x": 0.1})
    with pytest.raises(ChaslesError, match=r"tool_lengths\[1\] = inf"):
        gcode.parse("G0 X1", frame=I4, tool_lengths={1: float("inf")})


# ------------------------------------------------------------------ G28, G80
@pytest.mark.parametrize("word", ["G28", "G30", "G28.1"])
def test_g28_is_refused_saying_how_to_express_home_in_the_scenario(word):
    with pytest.raises(
        gcode.GCodeError,
        match=rf"<string>:2: unsupported word {word} \(return to home\).*"
        r"\[robot\] start.*\[path\] frame",
    ):
        gcode.parse(f"G0 X1\n{word} Z0", frame=I4)


def test_g80_with_axis_words_moves_with_the_motion_mode_in_force():
    # G80 cancels the (never started) canned cycle; X10 on its line is a G1 move from (0, 10) to (10, 10) mm.
    path = gcode.parse("G1 X0 Y10 F600\nG80 X10\nY0", frame=I4)
    assert [s.kind for s in path.segments] == ["line", "line", "line"]
    np.testing.assert_allclose(_ends(path), [[0, 0.01, 0], [0.01, 0.01, 0], [0.01, 0, 0]], atol=1e-12)
    rapid = gcode.parse("G0 Z5\nG80 Z2", frame=I4)
    np.testing.assert_allclose(_ends(rapid), [[0, 0, 0.005], [0, 0, 0.002]], atol=1e-12)


def test_g80_with_axis_words_after_an_arc_names_g80_not_a_missing_centre_alone():
    # The old reader said "G3 arc without a centre" for line 3.
    prog = "G1 X10 F600\nG3 X0 Y10 I-10 J0\nG80 X10"
    with pytest.raises(
        gcode.GCodeError, match=r"<string>:3: axis words on a G80 line move with the motion mode in force, G3"
    ) as info:
        gcode.parse(prog, frame=I4)
    assert info.value.word == "G80"


def test_g80_cancels_and_the_motion_code_on_its_line_is_executed():
    path = gcode.parse("G1 X10 F600\nG3 X0 Y10 I-10 J0\nG80 G1 X10", frame=I4)
    assert [s.kind for s in path.segments] == ["line", "arc_translation", "line"]
    np.testing.assert_allclose(_ends(path)[-1], [0.01, 0.01, 0.0], atol=1e-12)
    haas = gcode.parse("G00 G17 G40 G49 G80 G90\nG0 X5", frame=I4)  # a safe-start line as posts write it
    np.testing.assert_allclose(_ends(haas), [[0.005, 0, 0]], atol=1e-12)


# ------------------------------------------------------------------ text
def test_only_lf_crlf_and_cr_end_a_line():
    # \f, \v and U+2028 inside a comment are characters of the comment (splitlines() broke the line there).
    prog = "G0 X1 (a\fb)\r\nG0 Y1 (c\vd\u2028e)\rG0 Z1\nG0 Q1"
    with pytest.raises(gcode.GCodeError, match=r"<string>:4: unsupported word Q1"):
        gcode.parse(prog, frame=I4)
    path = gcode.parse(prog[: prog.rindex("\n")], frame=I4)
    np.testing.assert_allclose(_ends(path)[-1], [0.001, 0.001, 0.001], atol=1e-15)


@pytest.mark.parametrize("ch", ["\f", "\v", "\u2028", "\x1c"])
def test_other_control_characters_outside_comments_are_refused_naming_their_line(ch):
    with pytest.raises(gcode.GCodeError, match=r"<string>:2: cannot read"):
        gcode.parse(f"G0 X1\nG0{ch}Y1\nG0 Z1", frame=I4)


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    f = tmp_path / "bom.nc"
    f.write_bytes(b"\xef\xbb\xbfG21 G90\nG0 X1\n")
    np.testing.assert_allclose(_ends(gcode.load(f, frame=I4)), [[0.001, 0, 0]], atol=1e-15)
    np.testing.assert_allclose(_ends(gcode.parse("\ufeffG0 X2", frame=I4)), [[0.002, 0, 0]], atol=1e-15)


@pytest.mark.parametrize("digits", ["\u0661\u0662", "\uff11\uff12", "\u0967"])
def test_digits_are_ascii_only(digits):
    with pytest.raises(gcode.GCodeError, match=r"<string>:2: cannot read .*G-code is ASCII"):
        gcode.parse(f"G0 X1\nG0 X{digits}", frame=I4)


def test_a_latin1_byte_is_an_error_naming_its_line(tmp_path):
    f = tmp_path / "latin1.nc"
    f.write_bytes(b"G21\nG0 X1\n(op\xe9ration)\nG0 X2\n")
    with pytest.raises(gcode.GCodeError, match=r"latin1.nc:3: byte 0xE9 is not UTF-8"):
        gcode.load(f, frame=I4)


@pytest.mark.parametrize(
    ("word", "letter"),
    [
        ("X1" + "0" * 308, "X"),  # about 1e308: a ZeroDivisionError in the old reader
        ("X" + "9" * 400, "X"),  # inf as a float
        ("I" + "9" * 400, "I"),
        ("Y-2000000", "Y"),
    ],
)
def test_huge_words_are_refused_naming_the_line_and_word(word, letter):
    with pytest.raises(gcode.GCodeError, match=rf"<string>:2: {letter}.* is out of range") as info:
        gcode.parse(f"G1 X0 F100\nG2 {word} J1", frame=I4) if letter == "I" else gcode.parse(
            f"G1 X0 F100\nG1 {word}", frame=I4
        )
    assert info.value.line == 2 and info.value.word == letter


def test_an_infinite_feed_is_refused_naming_the_line():
    with pytest.raises(gcode.GCodeError, match=r"<string>:1: F9+.* is out of range"):
        gcode.parse("G1 X1 F" + "9" * 400, frame=I4)


# ------------------------------------------------------------------ memory, before any work
def test_a_program_of_too_many_lines_is_refused_before_it_is_read():
    text = "G1 X1 F100\n" + "G1 X0\nG1 X1\n" * (gcode.MAX_PROGRAM_LINES // 2)
    with pytest.raises(ChaslesError, match=r"the program has \d+ lines, more than chasles.gcode.MAX_PROGRAM_LINES"):
        gcode.parse(text, frame=I4)


def test_a_file_too_large_is_refused_before_it_is_read(tmp_path):
    f = tmp_path / "huge.nc"
    with open(f, "wb") as out:
        out.truncate(gcode.MAX_PROGRAM_BYTES + 1)  # sparse: nothing written, nothing read
    with pytest.raises(ChaslesError, match=r"huge.nc: \d+ bytes, more than chasles.gcode.MAX_PROGRAM_BYTES"):
        gcode.load(f, frame=I4)


# ------------------------------------------------------------------ programs judged whole
PROGRAM = "G21 G90 G17\nG1 X5 F600\nG1 X10 Y5\nM30\n"  # no G4: the old reader reads it


def _scenario(tmp_path, simulation="", extra=""):
    (tmp_path / "p.nc").write_text(PROGRAM)
    text = f"""
[robot]
model = "puma560"
start = "qn"
[path]
kind = "program"
file = "p.nc"
{extra}
[[controller]]
law = "tracking"
{simulation}
"""
    return parse_scenario(text, base_dir=tmp_path)


def test_a_program_runs_for_its_own_duration_unless_one_is_set(tmp_path):
    s = _scenario(tmp_path)
    path = gcode.load(tmp_path / "p.nc", frame="tool", start_pose=np.eye(4))
    # 5 mm and 5*sqrt(2) mm at 10 mm/s with ramps: the program's own duration.
    # ... rounded up to a whole control period (1 ms), so that the run covers it.
    assert path.duration <= s.simulation.duration < path.duration + 1e-3
    assert path.duration > 0.5 + 0.5 * np.sqrt(2)
    set_ = _scenario(tmp_path, "[simulation]\nduration = 3.0")
    assert set_.simulation.duration == 3.0


def test_a_cut_short_program_is_incomplete_with_how_much_ran(tmp_path):
    (run,) = run_scenario(_scenario(tmp_path, "[simulation]\nduration = 0.5"))
    assert run.status == "incomplete" and not run.ok
    T = run.summary["program_duration_s"]
    assert run.summary["program_time_s"] == pytest.approx(0.5, abs=1e-9)
    assert run.summary["program_fraction"] == pytest.approx(0.5 / T, rel=1e-6)
    assert run.summary["program_last_line"] == "line 2: G1"  # the first 5 mm take longer than 0.5 s
    assert "leave out simulation.duration" in run.message and "line 2: G1" in run.message
    (whole,) = run_scenario(_scenario(tmp_path))
    assert whole.status == "ok" and whole.summary["program_fraction"] == 1.0


@pytest.mark.slow
def test_a_cut_short_program_exits_1_on_the_command_line(tmp_path, capsys):
    from chasles.cli import main

    _scenario(tmp_path)
    (tmp_path / "s.toml").write_text(
        '[robot]\nmodel = "puma560"\nstart = "qn"\n[path]\nkind = "program"\nfile = "p.nc"\n'
        '[[controller]]\nlaw = "tracking"\n[simulation]\nduration = 0.5\n'
    )
    assert main(["run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "is not ok (incomplete): the program ran" in err


def test_gcode_tool_lengths_in_a_scenario(tmp_path):
    (tmp_path / "t.nc").write_text("G0 X0 Y0 Z0\nG43 H1 Z0\nG1 X5 F600\n")
    base = '[robot]\nmodel = "puma560"\nstart = "qn"\n[path]\nkind = "program"\nfile = "t.nc"\n'
    ctrl = '[[controller]]\nlaw = "tracking"\n'
    s = parse_scenario(base + "[gcode]\ntool_lengths = { 1 = 0.05 }\n" + ctrl, base_dir=tmp_path)
    assert dict(s.path.values)["tool_lengths"] == ((1, 0.05),)
    with pytest.raises(ScenarioError, match=r"path.file = .*G43 H1: no length for tool 1"):
        parse_scenario(base + ctrl, base_dir=tmp_path)
    with pytest.raises(ScenarioError, match=r"gcode.tool_lengths.x = 'x'"):
        parse_scenario(base + "[gcode]\ntool_lengths = { x = 0.05 }\n" + ctrl, base_dir=tmp_path)
    line = '[robot]\nmodel = "puma560"\nstart = "qn"\n[path]\nkind = "line"\ndirection = [1, 0, 0]\nspeed = 0.1\n'
    with pytest.raises(ScenarioError, match=r"gcode = .*it belongs to \[path\] kind = 'program'"):
        parse_scenario(line + "[gcode]\ntool_lengths = { 1 = 0.05 }\n" + ctrl, base_dir=tmp_path)
