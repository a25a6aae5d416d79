"""G-code programs as sequences of screw motions.

:func:`parse` (text) and :func:`load` (a file) read a milling-style G-code
program into a :class:`chasles.paths.SequencePath`, placed on the robot by a
*work frame*: the pose, in the robot's base frame, of the program's origin
and axes. The tool's orientation is given in program axes; by default its
approach axis (tool ``z``) points along the program's ``-Z``, tool ``x``
along ``+X``, as a spindle above the work.

Supported (everything else is a :class:`GCodeError` naming the line and the
word, never skipped):

- ``G0`` (straight line at ``rapid_speed``), ``G1`` (line at the feed),
  ``G2``/``G3`` (clockwise / counter-clockwise arcs seen from the positive end
  of the plane's normal) in ``G17`` (XY), ``G18`` (ZX) and ``G19`` (YZ), with
  ``I``/``J``/``K`` centre offsets or ``R`` radius (negative ``R``: the arc
  longer than half a turn), full circles (end = start, ``I``/``J``/``K``
  only), multi-turn arcs (``P`` = number of turns, as in LinuxCNC: ``P2`` is
  the arc plus one extra full turn), and a motion of the normal axis during
  an arc, which makes a helix of pitch ``dN / angle``;
- ``F`` feed in units per minute; ``G20``/``G21`` inch/mm; ``G90``/``G91``
  absolute/incremental; ``G90.1``/``G91.1`` absolute/incremental arc centres
  (incremental by default); ``G94`` (feed per minute, the only feed mode),
  ``G40``, ``G49``, ``G80`` (cancels: nothing to cancel) and ``G54`` (the work
  frame itself) are accepted;
- comments ``( ... )`` and ``;`` to the end of the line, ``%`` lines, line
  numbers ``N`` and program numbers ``O``; ``M`` words (spindle, coolant, tool
  change, stops), ``S`` and ``T`` are recorded in ``path.meta["records"]`` and
  do not move the tool; ``M2``/``M30`` end the program.

An arc whose start and end are at different distances from its centre is an
error when the difference exceeds ``arc_tolerance`` and also
``arc_relative_tolerance`` of the radius, or 0.5 mm in any case (LinuxCNC's
rule); within them the arc keeps the start radius (a screw motion has one
radius) and the next move starts where it ends.

How the tool turns on arcs (``orientation``)
---------------------------------------------
``"fixed"`` (the default)
    The tool keeps its orientation; on an arc its point moves on the circle or
    helix: a circular translation, what a milling machine does (its spindle
    does not turn with the arc) and possible for any number of turns. It is
    not a one-parameter subgroup of SE(3): screw tracking
    (``SequenceController(segment_law="tracking")``,
    :class:`~chasles.control.ScrewTrackingController`) and the baselines follow
    it; the geodesic laws refuse it.
``"screw"``
    The tool turns with the arc about the arc's axis: each arc is a true screw
    motion (the paper's case; the geodesic laws apply). A G17 arc then rolls
    the tool about its own axis by the arc's angle; ``roll_limits`` (e.g. from
    :func:`wrist_roll_limits`) refuses up front a program whose accumulated
    roll the wrist cannot hold. G18/G19 arcs tilt the tool.
``"free-roll"``
    As ``"fixed"``, with the roll about the tool axis declared free
    (``path.task == "position+axis"``): a controller holds the tool point and
    the tool axis and leaves the roll to the arm (the twist laws' ``task``
    option for arms with spare freedom). This module builds the path side; the
    laws honour it through that option.

``"fixed"`` is the default because it is what a G-code program means on the
machine it was written for and works for every program; ``"screw"`` is the
choice for screwing-like programs and short arcs.

Examples
--------
>>> import numpy as np
>>> from chasles import gcode
>>> program = '''
... G21 G90 G17 (mm, absolute, XY plane)
... G0 X10 Y0 Z5
... G1 Z0 F600
... G2 X10 Y0 I-10 J0 Z-3 P2 (two turns down 3 mm: a helix)
... G0 Z5
... M30'''
>>> path = gcode.parse(program, frame=np.eye(4))
>>> [s.kind for s in path.segments]
['line', 'line', 'arc_translation', 'line']
>>> round(path.segments[2].length * 1e3, 3)      # two turns of radius 10 mm, 3 mm down
125.7
"""

from __future__ import annotations

import math
import os
import re
from array import array
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import caps, se3
from .._compiled import program_layout as _pl
from ..errors import ArgumentError, ArgumentTypeError, ChaslesError
from .programs import (
    _DWELL,
    _KIND_CODE,
    Arc,
    Dwell,
    Pose,
    _check_segment_speed,
    _Labels,
    _motion_row,
    _roll_excess,
    _sequence_options,
    _spec_motion,
    _table_path,
)

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.programs import SequencePath

__all__ = [
    "MAX_PROGRAM_BYTES",
    "MAX_PROGRAM_LINES",
    "MAX_PROGRAM_MEMORY",
    "ORIENTATIONS",
    "WORD_BOUNDS",
    "GCodeError",
    "load",
    "parse",
    "work_frame",
    "wrist_roll_limits",
]

#: How the tool turns on arcs.
ORIENTATIONS = ("fixed", "screw", "free-roll")

_UNIT = {20: 0.0254, 21: 0.001}  # m per program unit
_NOOP_G = {40, 54, 94}
_UNSUPPORTED_G = {
    5: "spline",
    7: "lathe diameter mode",
    8: "lathe radius mode",
    9: "exact stop (choose mode='stop_and_go' instead)",
    10: "data setting",
    15: "polar coordinates",
    16: "polar coordinates",
    33: "spindle-synchronised motion",
    41: "cutter radius compensation",
    42: "cutter radius compensation",
    43.1: "dynamic tool length offset",
    43.2: "additional tool length offset",
    50: "scaling",
    51: "scaling",
    52: "local coordinate system",
    53: "machine coordinates",
    61: "exact path mode (choose mode='stop_and_go' instead)",
    64: "path blending mode (choose mode='blended' instead)",
    68: "coordinate rotation",
    69: "coordinate rotation",
    92: "coordinate system offset",
    93: "inverse time feed",
    95: "feed per revolution",
    96: "constant surface speed",
    97: "spindle speed mode",
    98: "canned cycle return level",
    99: "canned cycle return level",
}
_UNSUPPORTED_G.update({g: "canned cycle" for g in range(73, 90) if g != 80})
_UNSUPPORTED_G.update({g: "work offset (place the program with frame=)" for g in range(55, 60)})
_MAX_TOOL_LENGTH = 10.0  # m
# Peak memory of parse per line, bytes: tracemalloc measures about 940 (370 kept by the path) on the generated
# program of benchmarks/bench_gcode.py; rounded up (docs/guides/programs.md, G-code).
_BYTES_PER_LINE = 1000
_UNSUPPORTED_M = {97: "subprogram call", 98: "subprogram call", 99: "subprogram return"}
_AXIS = {"X": 0, "Y": 1, "Z": 2}
_CENTRE = {"I": 0, "J": 1, "K": 2}
# Plane -> (first in-plane axis, second, normal): right-handed, first x second = normal.
_PLANES = {17: (0, 1, 2), 18: (2, 0, 1), 19: (1, 2, 0)}
# RS274NGC: a word is a letter and a number; only spaces and tabs separate words, digits are ASCII.
_WORD = re.compile(r"[ \t]*([A-Za-z])[ \t]*([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+))")
# A line of words only (the number written so that it matches one way: no backtracking blow-up).
_WORDS = re.compile(r"(?:[ \t]*[A-Za-z][ \t]*[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+))*[ \t]*")
_ALLOWED = set("GMNOFSTXYZIJKRPH")
# Only these end a line (RS274NGC); str.splitlines() would also split at \f, \v, \x1c-\x1e, U+2028, ...
_LINE_BREAK = re.compile(r"\r\n|\r|\n")
#: Largest magnitude of a numeric word, in its own unit (program units, units/min, s, turns, ...).
WORD_BOUNDS = {"F": 1e7, "S": 1e7, "N": 1e9, "O": 1e9, "G": 1e3, "M": 1e3}
_WORD_BOUND = 1e6  # every other letter: 1 km in mm, 25 km in inches, 1e6 s or turns
#: Memory budget of one program while it is read and built, bytes (about 1 GB).
MAX_PROGRAM_MEMORY = 1_000_000_000
#: Most lines a program may have (:data:`MAX_PROGRAM_MEMORY` at about 1 kB a line while it is built, about 370
#: bytes a line kept by the path); a longer program is refused before it is read.
MAX_PROGRAM_LINES = MAX_PROGRAM_MEMORY // _BYTES_PER_LINE
#: Largest G-code file read, bytes (a line of a program is rarely longer than 60 bytes).
MAX_PROGRAM_BYTES = 64 * MAX_PROGRAM_LINES
_HOME = (
    "a program has no machine home in chasles. The tool starts "
    "where [robot] start puts it and the program's origin is [path] frame; to go home, program the move "
    "(e.g. G0 Z5 then G0 X0 Y0 in the work frame), or end the program with M30 and start the next run there"
)


class GCodeError(ChaslesError):
    """A G-code line that cannot be run; the message names the source, the line and the word.

    Parameters
    ----------
    message : str
        What is wrong.
    source : str
        The file name, or ``"<string>"``.
    line : int
        1-based line number in the source.
    word : str, optional
        The offending word (``"G41"``, ``"A"``, ...).

    Attributes
    ----------
    source : str
    line : int
    word : str or None
    """

    def __init__(self, message: str, source: str, line: int, word: str | None = None) -> None:
        super().__init__(f"{source}:{line}: {message}")
        self.source, self.line, self.word = source, int(line), word


def _strip_comments(text, source, lineno):
    if "(" not in text and ")" not in text:  # the common case
        return text.split(";", 1)[0]
    out, depth = [], 0
    for ch in text:
        if ch == "(":
            if depth:
                raise GCodeError("nested comment '(' inside '( ... )'", source, lineno)
            depth = 1
        elif ch == ")":
            if not depth:
                raise GCodeError("')' without '('", source, lineno)
            depth = 0
        elif ch == ";" and not depth:
            break
        elif not depth:
            out.append(ch)
    if depth:
        raise GCodeError("comment '(' not closed on its line", source, lineno)
    return "".join(out)


def _split_lines(text):
    """The program's lines, one at a time: RS274NGC ends a line at ``\\n``, ``\\r\\n`` or ``\\r`` only; a leading
    BOM is dropped."""
    pos = 1 if text.startswith("\ufeff") else 0
    for m in _LINE_BREAK.finditer(text, pos):
        yield text[pos : m.start()]
        pos = m.end()
    yield text[pos:]


def _count_lines(text) -> int:
    """How many lines :func:`_split_lines` gives, without splitting (a cheap bound before any work)."""
    return text.count("\n") + text.count("\r") - text.count("\r\n") + 1


def _words(text, source, lineno):
    words = _WORD.findall(text)
    if _WORDS.fullmatch(text) is None:
        # Something is not a word: find it.
        pos, text = 0, text.rstrip()
        while pos < len(text):
            m = _WORD.match(text, pos)
            if m is None:
                bad = text[pos:].strip(" \t")
                hint = "" if bad.isascii() else "; G-code is ASCII: letters, digits 0-9, '+', '-', '.', spaces, tabs"
                raise GCodeError(
                    f"cannot read {bad[:20]!r} (expected a letter and a number{hint})", source, lineno, bad[:1]
                )
            pos = m.end()
    return [(a.upper(), b) for a, b in words]


def _gcode_number(x):
    r = round(x * 10) / 10
    return int(r) if r == int(r) else r


def _number(letter, value, source, lineno) -> float:
    """A word's number as a float, finite and within :data:`WORD_BOUNDS`, or a GCodeError naming the word."""
    x = float(value)
    bound = WORD_BOUNDS.get(letter, _WORD_BOUND)
    if not abs(x) <= bound:
        raise GCodeError(
            f"{letter}{value[:24]} is out of range: expected |{letter}| <= {bound:g}", source, lineno, letter
        )
    return x


class _State:
    __slots__ = (
        "absolute",
        "arc_absolute",
        "feed",
        "motion",
        "offset",
        "plane",
        "pos",
        "selected",
        "tool",
        "tool_lengths",
        "tool_z",
        "unit",
    )

    def __init__(self, start, tool_z=(0.0, 0.0, -1.0), tool_lengths=None):
        self.motion = None
        self.plane = 17
        self.unit = 0.001
        self.absolute = True
        self.arc_absolute = False
        self.feed = None
        # The tool point chasles drives, program frame (m); a program position is the tool tip's,
        # ``offset`` (the tool length along the tool axis, G43) beyond it.
        self.pos = tuple(float(x) for x in start)
        self.offset = (0.0, 0.0, 0.0)
        self.tool_z = tuple(float(x) for x in tool_z)
        self.tool_lengths = dict(tool_lengths or {})
        self.selected = self.tool = None  # the tool a T word selects, and the one M6 loaded


def _read(text, source, start, records, tool_z=(0.0, 0.0, -1.0), tool_lengths=None):
    """The program's moves in program coordinates (m), one at a time (a generator); its records into ``records``."""
    st = _State(start, tool_z, tool_lengths)
    for lineno, raw in enumerate(_split_lines(text), start=1):
        line = raw.strip(" \t")
        if not line or line.startswith("%"):
            continue
        line = _strip_comments(line, source, lineno)
        if not line.strip(" \t"):
            continue
        gs, ms, vals, other = _sorted_words(_words(line, source, lineno), source, lineno)
        motion, cancel, dwell, tlo = _apply_g_words(st, gs, source, lineno)
        if other:  # after the G words, so that "G41 D1" names G41
            letter, value = other[0]
            what = "rotary or extra axis" if letter in "ABCUVW" else "unsupported word"
            raise GCodeError(f"{what} {letter}{value}", source, lineno, f"{letter}{value}")
        end = _record_m_s_t(st, ms, vals, records, source, lineno)
        if "F" in vals:
            if vals["F"] <= 0:
                raise GCodeError(f"feed F{vals['F']:g} must be positive", source, lineno, "F")
            st.feed = vals["F"] * st.unit / 60.0
        _tool_length(st, tlo, vals, source, lineno)
        if cancel and motion is None:
            _cancel(st, vals, source, lineno)
        if motion is not None:
            st.motion = motion
        if dwell:
            yield from _dwell(st, vals, source, lineno)
        move = _line_move(st, vals, source, lineno)
        if move is not None:
            st.pos = move[4]
            yield move
        if end:
            break


def _sorted_words(words, source, lineno):
    """A line's words as ``(G words, M words, {letter: value} of the others allowed, the words not allowed)``."""
    gs, ms, vals, other = [], [], {}, []
    for letter, value in words:
        if letter not in _ALLOWED:
            other.append((letter, value))
        elif letter == "G":
            gs.append((_gcode_number(_number(letter, value, source, lineno)), f"G{value}"))
        elif letter == "M":
            ms.append((_gcode_number(_number(letter, value, source, lineno)), f"M{value}"))
        elif letter in vals:
            raise GCodeError(f"word {letter} given twice", source, lineno, letter)
        else:
            x = float(value)
            if not abs(x) <= WORD_BOUNDS.get(letter, _WORD_BOUND):
                _number(letter, value, source, lineno)  # raises, naming the word
            vals[letter] = x
    return gs, ms, vals, other


def _g_group(st, g, word, source, lineno):
    """The modal group of a supported G word, after applying what it sets; a GCodeError for the others."""
    if g in (0, 1, 2, 3):
        return "motion"
    if g in (17, 18, 19):
        st.plane = g
        return "plane"
    if g in (20, 21):
        st.unit = _UNIT[g]
        return "units"
    if g in (90, 91):
        st.absolute = g == 90
        return "distance"
    if g in (90.1, 91.1):
        st.arc_absolute = g == 90.1
        return "arc distance"
    if g in (43, 49):
        return "tool length"
    if g in (4, 80):
        return f"G{g}"
    if g in (28, 30, 28.1, 30.1):
        raise GCodeError(f"unsupported word {word} (return to home): {_HOME}", source, lineno, word)
    if g in _NOOP_G:
        return f"G{g}"
    name = _UNSUPPORTED_G.get(int(g) if g == int(g) else g, "unsupported")
    raise GCodeError(f"unsupported word {word} ({name})", source, lineno, word)


def _apply_g_words(st, gs, source, lineno):
    """Set the modal state from a line's G words (one per modal group).

    Returns ``(motion, cancel, dwell, tool length)``: the line's motion code (0 to 3) or None, whether
    it has G80, whether it has G4, and its G43/G49 or None.
    """
    motion = tlo = None
    groups: dict[str, str] = {}
    for g, word in gs:
        group = _g_group(st, g, word, source, lineno)
        if group in groups:
            raise GCodeError(f"{groups[group]} and {word} on one line (same modal group)", source, lineno, word)
        groups[group] = word
        if group == "motion":
            motion = g
        elif group == "tool length":
            tlo = g
    return motion, "G80" in groups, "G4" in groups, tlo


def _cancel(st, vals, source, lineno) -> None:
    """G80 without another motion code: the canned cycle is cancelled, the motion mode in force stays.

    chasles runs no canned cycle (``G73``-``G89`` are refused), so the motion mode in force is the last
    ``G0``-``G3``, and axis words on the G80 line move with it (Fanuc: G80 is in a group of its own). An arc
    mode needs its centre on that line; without one the error names G80, not the arc.
    """
    arc = st.motion in (2, 3)
    if arc and any(k in vals for k in "XYZ") and not any(k in vals for k in "IJKR"):
        raise GCodeError(
            f"axis words on a G80 line move with the motion mode in force, G{st.motion}, an arc, and the line "
            f"has no centre (I, J, K or R); give the motion code on the line (e.g. G80 G1 X10)",
            source,
            lineno,
            "G80",
        )


def _tool_length(st, tlo, vals, source, lineno) -> None:
    """G43 (with H, or the tool M6 loaded) and G49: the tool length offset along the tool axis (LinuxCNC)."""
    if tlo is None:
        if "H" in vals:
            raise GCodeError("H (tool length offset number) belongs to a G43 line", source, lineno, "H")
        return
    if tlo == 49:
        if "H" in vals:
            raise GCodeError("H on a G49 line (G49 cancels the tool length offset)", source, lineno, "H")
        st.offset = (0.0, 0.0, 0.0)
        return
    h = vals.get("H", st.tool)
    if h is None:
        raise GCodeError("G43 without H and no tool loaded (T.. M6): give H", source, lineno, "G43")
    if h != int(h) or h < 0:
        raise GCodeError(f"H{h:g} must be a tool number (a whole number >= 0)", source, lineno, "H")
    h = int(h)
    if h == 0:
        st.offset = (0.0, 0.0, 0.0)
        return
    if h not in st.tool_lengths:
        given = ", ".join(str(k) for k in sorted(st.tool_lengths)) or "none"
        raise GCodeError(
            f"G43 H{h}: no length for tool {h} (tool_lengths has {given}); give it, e.g. "
            f"[gcode] tool_lengths = {{ {h} = 0.05 }} (m) in a scenario or tool_lengths={{{h}: 0.05}}",
            source,
            lineno,
            "H",
        )
    length = st.tool_lengths[h]
    st.offset = (length * st.tool_z[0], length * st.tool_z[1], length * st.tool_z[2])


def _dwell(st, vals, source, lineno) -> list:
    """The dwell of a G4 line (P seconds, LinuxCNC), as a move list (empty for P0); P is taken from ``vals``."""
    if "P" not in vals:
        raise GCodeError("G4 without P (the dwell time, s)", source, lineno, "G4")
    p = vals.pop("P")
    if p < 0:
        raise GCodeError(f"G4 P{p:g}: the dwell time must be >= 0 s", source, lineno, "P")
    if st.motion in (2, 3) and any(k in vals for k in "XYZIJKR"):
        raise GCodeError("G4 on an arc line: P would be both the dwell and the turns; split the line", source, lineno)
    tag = f"N{vals['N']:g} " if "N" in vals else ""
    return [("dwell", lineno, tag + "G4", st.pos, st.pos, p)] if p > 0 else []


def _record_m_s_t(st, ms, vals, records, source, lineno) -> bool:
    """Append a line's M, S and T words to ``records``; whether it ends the program (M2, M30)."""
    end = False
    if "T" in vals:
        st.selected = vals["T"]
    for m, word in ms:
        if m in _UNSUPPORTED_M:
            raise GCodeError(f"unsupported word {word} ({_UNSUPPORTED_M[m]})", source, lineno, word)
        records.append((lineno, word))
        end = end or m in (2, 30)
        if m == 6:
            st.tool = st.selected
    for letter in ("S", "T"):
        if letter in vals:
            records.append((lineno, f"{letter}{vals[letter]:g}"))
    return end


def _line_move(st, vals, source, lineno):
    """The move a line commands in the current modal state, or None: a tuple whose item 4 is its end (m)."""
    tag = f"N{vals['N']:g} " if "N" in vals else ""
    axes = [(k, vals[k]) for k in "XYZ" if k in vals]
    centre = {k: vals[k] for k in "IJK" if k in vals} if ("I" in vals or "J" in vals or "K" in vals) else {}
    has_arc_words = bool(centre) or "R" in vals
    if (axes or has_arc_words) and st.motion is None:
        raise GCodeError("axis words with no motion mode (G0, G1, G2 or G3) in effect", source, lineno)
    if ("P" in vals and not (axes or has_arc_words)) or ("P" in vals and st.motion not in (2, 3)):
        raise GCodeError("P (number of turns) belongs to a G2/G3 arc", source, lineno, "P")
    if has_arc_words and st.motion not in (2, 3):
        raise GCodeError(f"I/J/K/R words on a G{st.motion} line (arcs only)", source, lineno)
    if not (axes or (st.motion in (2, 3) and has_arc_words)):
        return None
    target: list[float] | tuple[float, ...]  # the list written, then its tuple
    target = list(st.pos)
    for k, v in axes:
        i = _AXIS[k]
        # An absolute position is the tool tip's: the tool point is the offset short of it.
        target[i] = v * st.unit - st.offset[i] if st.absolute else target[i] + v * st.unit
    target = tuple(target)
    if st.motion == 0:
        return ("rapid", lineno, tag + "G0", st.pos, target, None)
    if st.feed is None:
        raise GCodeError(f"no feed rate: give F before the first G{st.motion}", source, lineno, "F")
    if st.motion == 1:
        return ("feed", lineno, tag + "G1", st.pos, target, st.feed)
    arc = _arc(st, target, centre, vals, source, lineno)
    turns = vals.get("P", 1.0)
    if turns != int(turns) or turns < 1:
        raise GCodeError(f"P{turns:g} must be a whole number of turns >= 1", source, lineno, "P")
    move = ("arc", lineno, f"{tag}G{st.motion}", st.pos, target, st.feed, arc, st.plane, int(turns))
    return move + (any(st.offset),)


def _arc(st, target, centre, vals, source, lineno):
    a1, a2, n = _PLANES[st.plane]
    word = f"G{st.motion}"
    letters = "IJK"
    if any(k == letters[n] for k in centre):
        raise GCodeError(
            f"{letters[n]} is not a centre word in the G{st.plane} plane (use {letters[a1]}/{letters[a2]})",
            source,
            lineno,
            letters[n],
        )
    s0, s1 = st.pos[a1], st.pos[a2]
    e0, e1 = target[a1], target[a2]
    ccw = st.motion == 3
    if "R" in vals:
        if centre:
            raise GCodeError("both R and I/J/K on an arc", source, lineno, "R")
        R = vals["R"] * st.unit
        ch0, ch1 = e0 - s0, e1 - s1
        d = math.hypot(ch0, ch1)
        if d < 1e-12:
            raise GCodeError("an R arc cannot be a full circle (end = start): use I/J/K", source, lineno, "R")
        if R == 0 or abs(R) < 0.5 * d - 1e-9:
            raise GCodeError(
                f"radius R{vals['R']:g} is shorter than half the chord ({0.5 * d / st.unit:.6g})", source, lineno, "R"
            )
        h = math.sqrt(max(0.0, R * R - 0.25 * d * d))
        side = (1.0 if ccw else -1.0) * (1.0 if R > 0 else -1.0)
        # the chord turned +90 deg about the normal, (-ch1, ch0) / d
        c = (0.5 * (s0 + e0) + side * h * (-ch1 / d), 0.5 * (s1 + e1) + side * h * (ch0 / d))
    else:
        if not centre:
            raise GCodeError(f"{word} arc without a centre (I/J/K) or radius (R)", source, lineno, word)
        o0, o1 = centre.get(letters[a1], 0.0) * st.unit, centre.get(letters[a2], 0.0) * st.unit
        c = (o0 - st.offset[a1], o1 - st.offset[a2]) if st.arc_absolute else (s0 + o0, s1 + o1)
    r0 = math.hypot(s0 - c[0], s1 - c[1])
    r1 = math.hypot(e0 - c[0], e1 - c[1])
    if r0 < 1e-12:
        raise GCodeError("arc of zero radius (the start is at the centre)", source, lineno, word)
    return c, r0, r1, ccw


def _frame(frame, start_pose):
    if frame is None:
        return np.eye(4)
    if isinstance(frame, str):
        if frame != "tool":
            raise ArgumentError(f"frame must be a (4, 4) pose, 'tool' or a dict with origin/rpy, got {frame!r}")
        if start_pose is None:
            raise ArgumentError("frame='tool' places the program at start_pose: give start_pose (e.g. robot.fk(q0))")
        return work_frame(start_pose)
    if isinstance(frame, dict):
        bad = sorted(set(frame) - {"origin", "rpy"})
        if bad:
            raise ArgumentError(f"unknown frame key(s) {bad}; a frame dict has 'origin' (m) and 'rpy' (rad)")
        F = np.eye(4)
        r, p, y = se3.check_vector3(frame.get("rpy", (0.0, 0.0, 0.0)), "frame rpy")
        F[:3, :3] = (
            se3.exp(np.array([0, 0, y, 0, 0, 0.0]))[:3, :3]
            @ se3.exp(np.array([0, p, 0, 0, 0, 0.0]))[:3, :3]
            @ se3.exp(np.array([r, 0, 0, 0, 0, 0.0]))[:3, :3]
        )
        F[:3, 3] = se3.check_vector3(frame.get("origin", (0.0, 0.0, 0.0)), "frame origin")
        return F
    return np.array(se3.check_single_pose(frame, "frame"), dtype=float)


def work_frame(tool_pose: ArrayLike, origin: ArrayLike | None = None) -> np.ndarray:
    """The work frame that puts the program's origin at the tool and its ``-Z`` along the tool's approach axis.

    Parameters
    ----------
    tool_pose : array_like, shape (4, 4)
        A tool pose, base frame (e.g. ``robot.fk(q0)``).
    origin : array_like, shape (3,), optional
        The program origin, m, base frame (default: the tool point).

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        ``[[R diag(1, -1, -1), origin], [0, 1]]``: program ``X`` along tool ``x``,
        program ``Z`` against the tool's ``z``; with the default tool
        orientation of :func:`parse` the program starts with the tool as it is.
    """
    g = se3.check_pose(tool_pose, "tool_pose")
    f = np.eye(4)
    f[:3, :3] = g[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    f[:3, 3] = g[:3, 3] if origin is None else se3.check_vector3(origin, "origin")
    return f


def wrist_roll_limits(robot: SerialRobot, q0: ArrayLike, tool_axis: ArrayLike = (0.0, 0.0, 1.0)) -> tuple[float, float]:
    """How far the tool can roll about its own axis on the last joint, from ``q0``: ``(low, high)`` rad.

    Parameters
    ----------
    robot : SerialRobot
        The arm; its last joint must be revolute about the tool axis at ``q0``.
    q0 : array_like, shape (n,)
        Start configuration, rad.
    tool_axis : array_like, shape (3,)
        The tool axis in the tool frame (default ``z``).

    Returns
    -------
    low, high : float
        Roll about the tool axis the last joint's limits allow, rad (``low <= 0 <= high``
        when ``q0`` is inside them); pass as ``roll_limits`` to :func:`parse`.

    Raises
    ------
    ValueError
        If the last joint does not turn the tool about the tool axis.
    """
    q0 = robot.check_configuration(q0, "q0", bound=caps.JOINT_MAX_COORDINATE)
    J = robot.jacobian(q0)
    g = robot.fk(q0)
    a = g[:3, :3] @ np.asarray(tool_axis, dtype=float)
    a = a / np.linalg.norm(a)
    w = J[:3, -1]
    nw = float(np.linalg.norm(w))
    if nw < 1e-9 or abs(abs(float(w @ a)) / nw - 1.0) > 1e-6:
        raise ArgumentError(
            f"the last joint of {robot.name!r} does not turn the tool about its axis at q0 "
            "(roll limits need a last revolute joint along the tool axis)"
        )
    sign = 1.0 if w @ a > 0 else -1.0
    lo, hi = robot.lower[-1] - q0[-1], robot.upper[-1] - q0[-1]
    return (float(lo), float(hi)) if sign > 0 else (float(-hi), float(-lo))


def parse(
    text: str,
    *,
    frame: ArrayLike | str | dict[str, Any] | None = None,
    start_pose: ArrayLike | None = None,
    tool_orientation: ArrayLike | None = None,
    orientation: str = "fixed",
    mode: str = "blended",
    ramp: str = "smooth",
    rapid_speed: float = 0.1,
    reorient_rate: float = 0.5,
    speed_override: float = 1.0,
    max_speed: float = math.inf,
    max_acceleration: float = 0.5,
    max_angular_speed: float = math.inf,
    max_angular_acceleration: float = 5.0,
    blend: str | float = "auto",
    arc_tolerance: float = 5e-6,
    arc_relative_tolerance: float = 1e-3,
    roll_limits: Any = None,
    tool_lengths: dict[int, float] | None = None,
    source: str = "<string>",
) -> SequencePath:
    """A G-code program as a :class:`~chasles.paths.SequencePath` (see the module docstring).

    Parameters
    ----------
    text : str
        The program.
    frame : array_like, shape (4, 4), "tool" or dict, optional
        Work frame: pose of the program's origin and axes in the robot's base frame, m (default identity).
        ``"tool"``: :func:`work_frame` at ``start_pose`` (the program starts at its origin, the tool as it is).
        A dict ``{"origin": [x, y, z], "rpy": [roll, pitch, yaw]}`` (m; rad, fixed axes:
        ``R = Rz(yaw) Ry(pitch) Rx(roll)``), either key optional, as a scenario file writes it.
    start_pose : array_like, shape (4, 4), optional
        Tool pose at ``t = 0``, base frame (e.g. ``robot.fk(q0)``). Default: the program origin with the
        tool orientation. Its point is the program's current position before the first move; if its
        orientation differs from the tool orientation, the first move (a ``G0``/``G1``) turns the tool there
        as well (a pose-to-pose screw at ``reorient_rate``).
    tool_orientation : array_like, shape (3, 3), optional
        The tool frame's axes in program axes; default ``diag(1, -1, -1)``
        (approach axis along ``-Z``).
    orientation : {"fixed", "screw", "free-roll"}
        How the tool turns on arcs (see the module docstring).
    mode : {"blended", "stop_and_go"}
        How moves are joined (:func:`chasles.paths.sequence`): blended keeps
        the feed through the corners, stop and go stops at each one.
    ramp : {"smooth", "constant"}
        Acceleration ramps (:func:`chasles.paths.sequence`).
    rapid_speed : float
        Speed of ``G0`` moves, m/s (before ``speed_override``).
    reorient_rate : float
        Turning rate of the first move when it reorients the tool, rad/s.
    speed_override : float
        Factor on every feed and rapid speed (e.g. 0.2 to rehearse at 20 %), positive.
    max_speed : float
        Cap on the tool point's speed, m/s (after the override).
    max_acceleration : float
        Tangential acceleration of the tool point on ramps and blends, m/s^2.
    max_angular_speed : float
        Cap on the tool's turning rate, rad/s.
    max_angular_acceleration : float
        Angular acceleration on ramps and blends, rad/s^2.
    blend : "auto" or float
        Blend half-width, s (:func:`chasles.paths.sequence`).
    arc_tolerance : float
        Allowed difference of an arc's start and end radii, m (default 0.005 mm).
    arc_relative_tolerance : float
        The same relative to the radius (default 0.1 %); an arc is an error
        when its radii differ by more than both (or by more than 0.5 mm).
    roll_limits : (float, float), optional
        With ``orientation="screw"``: the lowest and highest roll of the tool
        about its axis the wrist allows, rad from the start (e.g.
        :func:`wrist_roll_limits`); a program that needs more is refused.
    tool_lengths : dict of int to float, optional
        Tool length offsets, m, by tool number: ``G43 Hn`` (or ``G43`` after ``Tn M6``) makes the program's
        positions a tool tip's, ``tool_lengths[n]`` beyond the tool point along the approach axis (LinuxCNC).
    source : str
        Name used in error messages.

    Returns
    -------
    SequencePath
        One segment per move, labelled ``"line 14: N140 G3"`` (source line, block number if any, motion
        word); ``meta`` holds ``source``, ``records`` (``(line, word)`` of M, S, T words), ``orientation``,
        ``lines`` (source line of each segment), ``frame``.

    Raises
    ------
    GCodeError
        For an unsupported or inconsistent line, naming it.
    ValueError
        For a bad option, or a program whose roll exceeds ``roll_limits``.
    """
    _check_program(text, orientation, source)
    lengths = _tool_lengths(tool_lengths)
    F = _frame(frame, start_pose)
    R_prog = _tool_rotation(tool_orientation)
    R_tool = F[:3, :3] @ R_prog
    override = _check_speeds(speed_override, rapid_speed, reorient_rate)
    tols = _arc_tolerances(arc_tolerance, arc_relative_tolerance)
    g0 = _start_pose(start_pose, R_tool, F)
    records: list[tuple[int, str]] = []
    moves = _read(text, source, F[:3, :3].T @ (g0[:3, 3] - F[:3, 3]), records, R_prog[:, 2], lengths)
    reorient = float(np.linalg.norm(se3.log(np.block([[g0[:3, :3].T @ R_tool, np.zeros((3, 1))], [0, 0, 0, 1]]))))
    speeds = (rapid_speed * override, override, reorient_rate)
    task = "position+axis" if orientation == "free-roll" else "pose"
    options = _sequence_options(
        mode, ramp, task, max_acceleration, max_angular_acceleration, max_speed, max_angular_speed, blend
    )
    build = _Build(F, R_tool, reorient, speeds, tols, orientation, source, options[2], options[3])
    rows, kinds, c0, end, labels = build.table(moves, g0)
    _check_moves(text, source, build.moves, build.still, reorient)
    meta = {"source": source, "records": records, "orientation": orientation, "frame": F, "moves": build.moves}
    path = _table_path(rows, kinds, c0, end, labels, (*options, mode, ramp), task, (0.0, 0.0, 1.0), meta)
    path.meta["lines"] = labels._lines.tolist()
    if roll_limits is not None and orientation == "screw":
        _check_roll(path, roll_limits, source)
    return path


def _check_program(text, orientation, source) -> None:
    """Refuse a program that is not a str, one with more lines than :data:`MAX_PROGRAM_LINES`, an unknown orientation."""
    if not isinstance(text, str):
        raise ArgumentTypeError(f"text must be a str (the program), got {type(text).__name__}")
    if orientation not in ORIENTATIONS:
        raise ArgumentError(f"orientation must be one of {ORIENTATIONS}, got {orientation!r}")
    lines = _count_lines(text)
    if lines > MAX_PROGRAM_LINES:
        raise ArgumentError(
            f"{source}: the program has {lines} lines, more than chasles.gcode.MAX_PROGRAM_LINES = "
            f"{MAX_PROGRAM_LINES} (about {_BYTES_PER_LINE * lines / 1e9:.2g} GB to build at {_BYTES_PER_LINE} "
            "bytes a line): split it into programs of fewer lines"
        )


def _tool_lengths(tool_lengths) -> dict:
    """``{tool number: length (m)}`` checked: whole numbers >= 1 (``"1"`` as a TOML key is read), finite lengths."""
    if tool_lengths is None:
        return {}
    if not isinstance(tool_lengths, dict):
        raise ArgumentTypeError(f"tool_lengths must be a dict {{tool number: length in m}}, got {tool_lengths!r}")
    out = {}
    for k, v in tool_lengths.items():
        key = str(k).strip()
        if isinstance(k, bool) or not (key.isascii() and key.isdigit()) or not 1 <= int(key) <= _WORD_BOUND:
            raise ArgumentError(f"tool_lengths: {k!r} is not a tool number (a whole number from 1 to {_WORD_BOUND:g})")
        x = se3.as_float(v, f"tool_lengths[{key}]")
        if not abs(x) <= _MAX_TOOL_LENGTH:
            raise ArgumentError(
                f"tool_lengths[{key}] = {v!r}: expected a length in m, |length| <= {_MAX_TOOL_LENGTH:g}"
            )
        out[int(key)] = x
    return out


def _guarded(build, mv, source, *args):
    """``build(*args)``, an arithmetic failure (an overflow, a division by zero) a GCodeError naming the move's line."""
    try:
        with np.errstate(over="raise", divide="raise"):
            return build(*args)
    except (ArithmeticError, FloatingPointError) as exc:
        raise GCodeError(f"{mv[2]}: cannot compute the move ({exc})", source, mv[1], mv[2]) from None


def _tool_rotation(tool_orientation) -> np.ndarray:
    """The tool frame's axes in program axes, (3, 3): ``diag(1, -1, -1)`` by default, else checked."""
    Rt = (
        np.diag([1.0, -1.0, -1.0])
        if tool_orientation is None
        else se3.as_real_array(tool_orientation, "tool_orientation")
    )
    if Rt.shape != (3, 3) or not np.allclose(Rt.T @ Rt, np.eye(3), atol=1e-9) or np.linalg.det(Rt) < 0:
        raise ArgumentError(f"tool_orientation must be a rotation matrix (3, 3), got {Rt.tolist()}")
    return Rt


def _check_speeds(speed_override, rapid_speed, reorient_rate) -> float:
    """The speed override as a float, after checking it and the rapid speed and reorientation rate."""
    override = se3.as_float(speed_override, "speed_override")
    if not (math.isfinite(override) and override > 0):
        raise ArgumentError(f"speed_override must be a positive factor, got {speed_override!r}")
    for name, v in (("rapid_speed", rapid_speed), ("reorient_rate", reorient_rate)):
        if not (math.isfinite(se3.as_float(v, name)) and float(v) > 0):
            raise ArgumentError(f"{name} must be positive and finite, got {v!r}")
    return override


def _arc_tolerances(arc_tolerance, arc_relative_tolerance) -> tuple[float, float]:
    """``(absolute m, relative)`` tolerance on an arc's radii, checked non-negative."""
    tol_abs = se3.as_float(arc_tolerance, "arc_tolerance")
    tol_rel = se3.as_float(arc_relative_tolerance, "arc_relative_tolerance")
    if not (tol_abs >= 0 and tol_rel >= 0):
        raise ArgumentError(f"arc tolerances must be non-negative, got {arc_tolerance!r}, {arc_relative_tolerance!r}")
    return tol_abs, tol_rel


def _start_pose(start_pose, R_tool, F) -> np.ndarray:
    """The tool pose at ``t = 0``: ``start_pose``, or the program origin with the tool orientation."""
    if start_pose is not None:
        return np.array(se3.check_pose(start_pose, "start_pose"), dtype=float)
    g0 = np.eye(4)
    g0[:3, :3] = R_tool
    g0[:3, 3] = F[:3, 3]
    return g0


class _Frame:
    """A work frame (4, 4) with its rotation's rows and its origin as floats (for the per-move arithmetic)."""

    def __init__(self, F):
        self.matrix = F
        self.rows = tuple(tuple(r) for r in F[:3, :3].tolist())
        self.origin = tuple(F[:3, 3].tolist())


def _segment(first, mv, F, R_tool, reorient, speeds, tols, orientation, source):
    """The segment of a move in the base frame: a spec, or a tuple for the lines and circular translations.

    ``F`` is the work frame (a :class:`_Frame`). A line is ``("line", to, speed, label)``, a circular
    translation ``("arc_translation", axis, point, angle, pitch, speed, label)``.

    ``speeds`` is ``(rapid speed with the override, the override, reorientation rate)``; the
    ``first`` move (the first that is not a dwell) turns the tool to ``R_tool`` when ``reorient``
    (rad) is not negligible. A dwell is not scaled by the speed override (LinuxCNC).
    """
    kind, lineno, word, start, target = mv[:5]
    label = f"line {lineno}: {word}"
    if kind == "dwell":
        return Dwell(duration=mv[5], label=label)
    rapid, override, reorient_rate = speeds
    speed = rapid if kind == "rapid" else mv[5] * override
    (r0, r1, r2), (p0, p1, p2) = F.rows, F.origin
    x, y, z = target
    to = (
        r0[0] * x + r0[1] * y + r0[2] * z + p0,
        r1[0] * x + r1[1] * y + r1[2] * z + p1,
        r2[0] * x + r2[1] * y + r2[2] * z + p2,
    )
    if first and reorient > 1e-9:
        if kind == "arc":
            raise GCodeError(
                "the first move is an arc but the tool is not yet in the tool orientation: start with G0/G1",
                source,
                lineno,
                word,
            )
        goal = np.eye(4)
        goal[:3, :3], goal[:3, 3] = R_tool, to
        return Pose(goal=goal, speed=speed, rate=reorient_rate, label=label)
    if kind in ("rapid", "feed"):
        return ("line", to, speed, label)
    c2, r0, r1, ccw = mv[6]
    a1, a2, n = _PLANES[mv[7]]
    if orientation == "screw" and mv[7] != 17 and mv[9]:
        raise GCodeError(
            f"{word} arc in G{mv[7]} with orientation='screw' tilts the tool, and a tool length offset (G43) "
            "is in effect: use orientation='fixed', or G49 before the arc",
            source,
            lineno,
            word,
        )
    tol_abs, tol_rel = tols
    if abs(r1 - r0) > 5e-4 or (abs(r1 - r0) > tol_abs and abs(r1 - r0) > tol_rel * r0):
        raise GCodeError(
            f"{word} arc: the start is {r0 * 1e3:.6g} mm from the centre, the end {r1 * 1e3:.6g} mm "
            f"(differ by {abs(r1 - r0) * 1e3:.3g} mm, beyond the tolerance)",
            source,
            lineno,
            word,
        )
    ang = _arc_angle(start, target, c2, a1, a2, ccw, mv[8])
    centre = np.array(start, dtype=float)
    centre[a1], centre[a2] = c2
    pitch = (target[n] - start[n]) / ang
    RF, pF = F.matrix[:3, :3], F.matrix[:3, 3]
    if orientation == "screw":
        return Arc(axis=RF[:, n], point=RF @ centre + pF, angle=ang, pitch=pitch, speed=speed, label=label)
    return ("arc_translation", RF[:, n], RF @ centre + pF, ang, pitch, speed, label)


# The row of a segment whose motion columns the builder writes: every column of program_layout in order.
_ROW_ORDER: tuple[str, ...]
_ROW_ORDER = ("T0", "RATE", "RAMP_UP", "RAMP_DOWN", "MOTION", "THETA", "ADVANCE", "BLEND", "SCREW", "START")
_ROW_ORDER += ("AXIS", "RADIAL", "BINORMAL", "LENGTH", "ANGLE")
if [f.name for f in _pl.ROW.fields] != list(_ROW_ORDER):  # pragma: no cover - a layout change must change _Build
    raise ImportError("chasles.gcode's segment rows do not follow chasles._compiled.program_layout")
_NO_TIMING = (0.0, 0.0, 0.0, 0.0)


class _Build:
    """The segment table of a program's moves, built move by move (one row a segment, plain floats).

    After :meth:`table`, ``moves`` counts the moves read and ``still`` says whether every one ended
    where it started.

    Lines and circular translations are written straight from their floats; the other moves (a dwell,
    the first move's reorientation, the arcs of ``orientation="screw"``) through their segment specs.
    """

    def __init__(self, F, R_tool, reorient, speeds, tols, orientation, source, vmax, wmax):
        self.args = (_Frame(F), R_tool, reorient, speeds, tols, orientation, source)
        self.source, self.vmax, self.wmax = source, vmax, wmax

    def table(self, moves, g0):
        """``(rows (n, ROW_WIDTH), kinds (n,), 1/T (n,), end pose (4, 4), labels)`` of the moves from ``g0``."""
        chunks, chunk, kinds, c0 = [], [], array("b"), array("d")
        lines, blocks, words = array("i"), array("d"), array("b")
        R, p = tuple(g0[:3, :3].ravel().tolist()), tuple(g0[:3, 3].tolist())
        mv: Any  # a move tuple (None before the first)
        first, mv, self.moves, self.still = True, None, 0, True
        try:
            with np.errstate(over="raise", divide="raise"):
                for i, mv in enumerate(moves):
                    self.moves += 1
                    self.still = self.still and _still(mv)
                    is_first = first and mv[0] != "dwell"
                    first = first and not is_first
                    seg = _segment(is_first, mv, *self.args)
                    out = self._fast(i, seg, R, p) if isinstance(seg, tuple) else self._spec(i, seg, R, p)
                    if out is None:
                        continue  # no motion
                    row, kind, T, R, p = out
                    chunk.append(row)
                    if len(chunk) == 1024:  # a few rows at a time into an array: no Python float kept per value
                        chunks.append(np.array(chunk, dtype=float))
                        chunk.clear()
                    kinds.append(kind)
                    c0.append(1.0 / T)
                    lines.append(mv[1])
                    tag, _, word = mv[2].rpartition(" ")
                    blocks.append(float(tag[1:]) if tag else math.nan)
                    words.append(int(word[1:]))
        except (ArithmeticError, FloatingPointError) as exc:
            if mv is None:  # the interpreter failed before it gave a move
                raise GCodeError(f"cannot read the program before its first move ({exc})", self.source, 1) from None
            raise GCodeError(f"{mv[2]}: cannot compute the move ({exc})", self.source, mv[1], mv[2]) from None
        end = np.eye(4)
        end[:3, :3], end[:3, 3] = np.reshape(R, (3, 3)), p
        chunks.append(np.array(chunk, dtype=float).reshape(-1, _pl.ROW_WIDTH))
        rows = np.concatenate(chunks) if len(chunks) > 1 else chunks[0]
        labels = _Labels(lines=np.frombuffer(lines, np.int32).copy(), blocks=np.frombuffer(blocks).copy(),
                         words=np.frombuffer(words, np.int8).copy())  # fmt: skip
        return rows, np.frombuffer(kinds, np.int8).copy(), np.frombuffer(c0).copy(), end, labels

    def _spec(self, i, spec, R, p):
        g = np.eye(4)
        g[:3, :3], g[:3, 3] = np.reshape(R, (3, 3)), p
        built = _spec_motion(i, spec, g, self.vmax, self.wmax)
        if built is None:
            return None
        m, T = built
        kind = _DWELL if isinstance(spec, Dwell) else _KIND_CODE["pose" if isinstance(spec, Pose) else "arc"]
        row = np.zeros(_pl.ROW_WIDTH)
        _motion_row(row, m, g)
        g_end = m.state(1.0)[0] @ g
        return tuple(row.tolist()), kind, T, tuple(g_end[:3, :3].ravel().tolist()), tuple(g_end[:3, 3].tolist())

    def _duration(self, i, label, length, speed):
        """The segment's duration at ``speed`` within the caps, its mean speed checked; ``None``: no motion."""
        if not math.isfinite(length):
            raise ArgumentError(f"segment {i} ({label}): the motion is too large (length {length:.3g} m, angle 0 rad)")
        if length <= _TINY:
            return None
        T = max(length / speed, length / self.vmax, 0.0 / self.wmax)
        _check_segment_speed(length, 0.0, T, f"segment {i} ({label})")
        return T

    def _fast(self, i, seg, R, p):
        """A line (``("line", to, speed, label)``) or a circular translation at pose ``(R, p)``: row and end."""
        start = (R[0], R[1], R[2], p[0], R[3], R[4], R[5], p[1], R[6], R[7], R[8], p[2])
        if seg[0] == "line":
            _, to, speed, label = seg
            d0, d1, d2 = to[0] - p[0], to[1] - p[1], to[2] - p[2]
            T = self._duration(i, label, math.sqrt(d0 * d0 + d1 * d1 + d2 * d2), speed)
            if T is None:
                return None
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            row: tuple[float, ...] = (*_NO_TIMING, _pl.SCREW_MOTION, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, d0, d1, d2, *start)
            row += (0.0,) * 9 + (length, 0.0)
            return row, _LINE, T, R, (p[0] + d0, p[1] + d1, p[2] + d2)
        _, axis, point, theta, pitch, speed, label = seg
        (x, y, z), (c0, c1, c2) = axis.tolist(), point.tolist()
        norm = math.sqrt(x * x + y * y + z * z)
        a0, a1, a2 = x / norm, y / norm, z / norm
        advance = pitch * theta
        r0, r1, r2 = p[0] - c0, p[1] - c1, p[2] - c2
        ar = a0 * r0 + a1 * r1 + a2 * r2
        q0, q1, q2 = r0 - a0 * ar, r1 - a1 * ar, r2 - a2 * ar  # radial
        b0, b1, b2 = a1 * q2 - a2 * q1, a2 * q0 - a0 * q2, a0 * q1 - a1 * q0  # binormal
        length = math.hypot(abs(theta) * math.sqrt(q0 * q0 + q1 * q1 + q2 * q2), advance)
        T = self._duration(i, label, length, speed)
        if T is None:
            return None
        k = advance / theta if theta else 0.0
        m0, m1, m2 = c1 * a2 - c2 * a1, c2 * a0 - c0 * a2, c0 * a1 - c1 * a0  # point x axis
        screw = (
            theta * a0,
            theta * a1,
            theta * a2,
            theta * (m0 + k * a0),
            theta * (m1 + k * a1),
            theta * (m2 + k * a2),
        )
        row = (*_NO_TIMING, _pl.CIRCULAR_TRANSLATION, theta, advance, 0.0, *screw, *start)
        row += (a0, a1, a2, q0, q1, q2, b0, b1, b2, length, 0.0)
        cs, sn = math.cos(theta), math.sin(theta)
        end = (
            p[0] + (cs * q0 + sn * b0 - q0 + advance * a0),
            p[1] + (cs * q1 + sn * b1 - q1 + advance * a1),
            p[2] + (cs * q2 + sn * b2 - q2 + advance * a2),
        )
        return row, _KIND_CODE["arc_translation"], T, R, end


_LINE = _KIND_CODE["line"]
_TINY = 1e-12  # m: a move this short does not move (chasles.paths.sequence drops it)


def _still(mv) -> bool:
    """Whether a move ends where it starts (an arc never does)."""
    a, b = mv[3], mv[4]
    return mv[0] != "arc" and abs(a[0] - b[0]) <= 1e-15 and abs(a[1] - b[1]) <= 1e-15 and abs(a[2] - b[2]) <= 1e-15


def _check_moves(text, source, moves, still, reorient) -> None:
    """Refuse a program without ``moves`` (a count), or whose every move ends where it starts (``still``),
    naming its last line."""
    last = _count_lines(text)
    if not moves:
        raise GCodeError("the program has no motion", source, last)
    if reorient <= 1e-9 and still:
        raise GCodeError("the program does not move the tool (every move ends where it starts)", source, last)


def _check_roll(path, roll_limits, source) -> None:
    """Refuse a path (``orientation="screw"``) that rolls the tool beyond ``roll_limits`` (rad)."""
    excess = _roll_excess(path, roll_limits)
    if excess is not None:
        raise ArgumentError(
            f"{source}: with orientation='screw' the program {excess}: use orientation='fixed' or 'free-roll'"
        )


def _arc_angle(start, target, c2, a1, a2, ccw, turns):
    """Signed angle about the plane's normal from start to end, plus the extra full turns."""
    s = (start[a1] - c2[0], start[a2] - c2[1])
    e = (target[a1] - c2[0], target[a2] - c2[1])
    d = math.atan2(e[1], e[0]) - math.atan2(s[1], s[0])
    full = 2.0 * math.pi
    same = math.hypot(e[0] - s[0], e[1] - s[1]) < 1e-12
    if ccw:
        ang = full if same else d % full
        if ang == 0.0:
            ang = full
    else:
        ang = -(full if same else (-d) % full)
        if ang == 0.0:
            ang = -full
    return ang + math.copysign(full * (turns - 1), ang)


def _check_path(path):
    """``os.fspath(path)``, or an ArgumentTypeError naming what ``path`` is."""
    try:
        return os.fspath(path)
    except TypeError:
        raise ArgumentTypeError(f"path must be a str or os.PathLike (a G-code file), got {path!r}") from None


def load(path: str | os.PathLike[str], **options: Any) -> SequencePath:
    """Read a G-code file into a :class:`~chasles.paths.SequencePath` (see :func:`parse`).

    Parameters
    ----------
    path : str or os.PathLike
        The program file (e.g. ``part.nc``), UTF-8 or ASCII text (a byte-order mark is allowed).
    **options
        The keyword options of :func:`parse` (``frame``, ``start_pose``,
        ``orientation``, ``speed_override``, ...).

    Returns
    -------
    SequencePath

    Raises
    ------
    GCodeError
        For an unsupported or inconsistent line, naming the file and line.
    FileNotFoundError
        If there is no such file.
    """
    p = Path(_check_path(path))
    options.setdefault("source", p.name)
    return parse(_read_text(p, options["source"]), **options)


def _read_text(p, source) -> str:
    """A G-code file's text: UTF-8 (a BOM allowed), at most :data:`MAX_PROGRAM_BYTES`; an error names the line."""
    size = p.stat().st_size
    if size > MAX_PROGRAM_BYTES:
        raise ArgumentError(
            f"{source}: {size} bytes, more than chasles.gcode.MAX_PROGRAM_BYTES = {MAX_PROGRAM_BYTES} "
            "(a program of more lines than it can build): split it"
        )
    data = p.read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = _count_lines(data[: exc.start].decode("utf-8", errors="replace"))
        raise GCodeError(
            f"byte 0x{data[exc.start]:02X} is not UTF-8 text (save the program as UTF-8 or ASCII)", source, line
        ) from None
