"""Bad input through the real command line: every malformed value is refused at parse time, exit 2, naming the key.

Each case writes a scenario (or sweep) file with one bad value and runs
``chasles run`` (``chasles sweep``) in-process: the exit code is 2, stderr is
one line that names the file, the key, the value and what was expected, with
no "internal error" and no warning (warnings are turned into errors here, so
a numpy ``RuntimeWarning`` before the refusal fails the case). The values are
those the other tests already use (tests/fuzz_cases.py: 0, -0, 1e-320,
+-1e308, +-inf, NaN, huge integers, bools, strings, lists and tables where a
number belongs; tests/test_cli.py and tests/test_sweep.py), path parameters at
and just beyond their caps (:mod:`chasles.caps`; at the cap the parser and the
path's builder accept, a float beyond it is refused), overflowing numbers and
wrong types in every table. A few cases run ``chasles`` as a subprocess to
show that stderr holds the one line and no ``Warning``.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from chasles import caps
from chasles.cli import main
from chasles.errors import ScenarioError
from chasles.scenario import build
from chasles.scenario.load import load_scenario
from chasles.scenario.sweep import load_sweep


# ------------------------------------------------------------------ files
def _value(v) -> str:
    """``v`` as a TOML value."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + "}"


def _is_tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _toml(data: dict) -> str:
    """A scenario as TOML: top-level values, then ``[table]`` and ``[[array of tables]]``."""
    lines = [f"{k} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict) and not _is_tables(v)]
    for k, v in data.items():
        for table in [v] if isinstance(v, dict) else v if _is_tables(v) else []:
            lines.append(f"[{k}]" if isinstance(v, dict) else f"[[{k}]]")
            lines += [f"{kk} = {_value(x)}" for kk, x in table.items()]
    return "\n".join(lines) + "\n"


ROBOT = {"model": "puma560", "start": "qn"}
SIMULATION = {"duration": 0.05, "control_rate": 1000.0}
PATHS = {
    "line": {"kind": "line", "direction": [0.0, 1.0, 0.0], "speed": 0.1},
    "circle": {"kind": "circle", "centre": [0.0, 0.0, -0.1], "axis": [1.0, 0.0, 0.0], "rate": 1.0},
    "helix": {"kind": "helix", "point": [0.0, 0.0, -0.1], "axis": [1.0, 0.0, 0.0], "pitch": 0.02, "rate": 1.0},
    "pose_to_pose": {
        "kind": "pose_to_pose",
        "translation": [0.0, 0.01, 0.0],
        "rotation": [0.0, 0.0, 0.1],
        "duration": 1.0,
    },
    "program": {"kind": "program", "segments": [{"kind": "line", "by": [0.0, 0.01, 0.0], "speed": 0.05}]},
}


def _scenario(kind: str = "helix", law: str | None = None) -> dict:
    law = law or ("stabilized" if kind in ("line", "circle", "helix") else "tracking")
    path = json.loads(json.dumps(PATHS[kind]))
    return {"robot": dict(ROBOT), "path": path, "controller": [{"law": law}], "simulation": dict(SIMULATION)}


def _set(data: dict, where: tuple, value) -> dict:
    """``data`` with the value at ``where`` (keys and list indices) replaced or added."""
    node = data
    for key in where[:-1]:
        if isinstance(key, str) and key not in node:
            node[key] = [{}] if key == "plant" else {}
        node = node[key]
    node[where[-1]] = value
    return data


def _run(tmp_path, data: dict, command: str = "run") -> tuple[int, str]:
    """``chasles <command> FILE`` in-process, with warnings as errors; (exit code, stderr)."""
    path = tmp_path / "bad.toml"
    path.write_text(_toml(data))
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy RuntimeWarning before the refusal is a failure
        code = main([command, str(path), "--out", str(out), "--quiet"])
    assert not out.exists(), "a refused file wrote output"
    return code, path


def _refused(tmp_path, capsys, data, key: str, command: str = "run") -> str:
    code, path = _run(tmp_path, data, command)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "internal error" not in err and "Warning" not in err and "Traceback" not in err, err
    assert err.count("\n") == 1, err
    assert f"{path}: " in err and key in err and ("expected" in err or "unknown key" in err), err
    return err


# ------------------------------------------------------------------ values
INF, NAN = math.inf, math.nan
#: Where a number belongs: what tests/fuzz_cases.py draws, none of which is a number in range.
NOT_A_NUMBER = ["x", "", True, False, [], [1.0], {"a": 1.0}, [[1.0, 2.0], [3.0]]]
OVERFLOWING = [1e300, -1e300, 1e308, -1e308, INF, -INF, NAN, 10**400]
#: Where a list of three numbers belongs.
NOT_A_3_VECTOR = [
    1.0,
    "x",
    True,
    {"a": 1.0},
    [],
    [1.0, 2.0],
    [1.0, 2.0, 3.0, 4.0],
    [[1.0], [2.0], [3.0]],
    [True, 0.0, 0.0],
    ["1", 0.0, 0.0],
    [1e300, 0.0, 0.0],
    [0.0, 0.0, -1e308],
    [INF, 0.0, 0.0],
    [NAN, 0.0, 0.0],
    [10**400, 0.0, 0.0],
]
NOT_A_2_VECTOR = [x for x in NOT_A_3_VECTOR if not (isinstance(x, list) and len(x) == 2)] + [[1.0, 2.0, 3.0]]
TOLERANCE_BAD = [*NOT_A_NUMBER, INF, -INF, NAN, 10**400, 0, -0.0, -1.0]  # a loose tolerance is no overflow
POSITIVE_BAD = [*NOT_A_NUMBER, *OVERFLOWING, 0, 0.0, -0.0, -1.0]
FLOORED_BAD = [*POSITIVE_BAD, 1e-320, 1e-300]  # keys with a floor (a rate, a speed, an acceleration, a gain)
NONNEGATIVE_BAD = [*NOT_A_NUMBER, *OVERFLOWING, -1.0, -1e-320]

_LINE = {"kind": "line", "by": [0.0, 0.01, 0.0], "speed": 0.05}
_ARC = {"kind": "arc", "axis": [1.0, 0.0, 0.0], "point": [0.0, 0.0, -0.1], "angle": 0.3, "rate": 0.5}
#: (scenario, where in the data, the key as the message names it, bad values).
SCENARIO_CASES = [
    ("line", ("path", "speed"), "path.speed", FLOORED_BAD),
    ("line", ("path", "direction"), "path.direction", [*NOT_A_3_VECTOR, [0.0, 0.0, 0.0], [1e-300, 0.0, 0.0]]),
    ("circle", ("path", "rate"), "path.rate", FLOORED_BAD),
    ("circle", ("path", "centre"), "path.centre", NOT_A_3_VECTOR),
    ("circle", ("path", "axis"), "path.axis", [*NOT_A_3_VECTOR, [0.0, 0.0, 0.0]]),
    ("helix", ("path", "rate"), "path.rate", FLOORED_BAD),
    ("helix", ("path", "pitch"), "path.pitch", [*NOT_A_NUMBER, *OVERFLOWING, 1e6, -1e4]),
    ("helix", ("path", "point"), "path.point", NOT_A_3_VECTOR),
    ("helix", ("path", "axis"), "path.axis", NOT_A_3_VECTOR),
    ("helix", ("path", "kind"), "path.kind", [1, True, "spiral", [], {"a": 1}]),
    ("pose_to_pose", ("path", "duration"), "path.duration", [*POSITIVE_BAD, 1e-320, 1e-9, 2e4]),
    ("pose_to_pose", ("path", "translation"), "path.translation", NOT_A_3_VECTOR),
    ("pose_to_pose", ("path", "rotation"), "path.rotation", [*NOT_A_3_VECTOR, [0.0, 0.0, 4.0]]),
    ("pose_to_pose", ("path", "timing"), "path.timing", [1, True, "linear", []]),
    ("program", ("path", "segments", 0, "speed"), "path.segments[0].speed", FLOORED_BAD),
    ("program", ("path", "segments", 0, "by"), "path.segments[0].by", NOT_A_3_VECTOR),
    ("program", ("path", "segments", 0, "duration"), "path.segments[0].duration", POSITIVE_BAD),
    ("program", ("path", "segments", 0, "kind"), "path.segments[0].kind", [1, "spline", True]),
    ("program", ("path", "segments", 0, "colour"), "path.segments[0].colour", [1.0]),
    ("program", ("path", "segments", 0), "path.segments[0]", [1.0, "line", [], True]),
    ("program", ("path", "segments"), "path.segments", [1.0, "x", [], {"kind": "line"}]),
    ("program", ("path", "segments"), "path.segments", [[_ARC | {"angle": 0.0}], [_LINE | {"by": [1e-300, 0.0, 0.0]}]]),
    ("program", ("path", "segments"), "path.segments", [[{"kind": "screw", "twist": [0.0] * 6, "duration": 0.1}]]),
    *(
        ("program", ("path", "segments", 0), f"path.segments[0].{key}", [segment | {key: v} for v in values])
        for segment, key, values in [
            (_ARC, "angle", [1e300, INF, NAN, True, "x", 2e3]),
            (_ARC, "pitch", [1e300, NAN, 2e3]),
            (_ARC, "point", [[0.0, 0.0, 1e300], [2e3, 0.0, 0.0], [1.0]]),
            (_ARC, "axis", [[0.0, 0.0, 0.0], [INF, 0.0, 0.0]]),
            (_ARC, "rate", FLOORED_BAD[-4:]),
            ({"kind": "screw", "duration": 0.1}, "twist", [[1e300, 0, 0, 0, 0, 0], [0, 0, 0, 2e3, 0, 0], [0.0] * 5]),
            (
                {"kind": "pose", "duration": 1.0},
                "goal",
                [[[2.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], 1.0],
            ),
        ]
    ),
    ("program", ("path", "max_speed"), "path.max_speed", FLOORED_BAD),
    ("program", ("path", "max_acceleration"), "path.max_acceleration", FLOORED_BAD),
    ("program", ("path", "max_angular_speed"), "path.max_angular_speed", FLOORED_BAD),
    ("program", ("path", "speed_override"), "path.speed_override", [*POSITIVE_BAD, 1e-4, 1e4]),
    ("helix", ("controller", 0, "gain"), "controller[0].gain", [*FLOORED_BAD, 2e9]),
    ("helix", ("controller", 0, "singularity"), "controller[0].singularity", [1, True, "ignore"]),
    ("helix", ("controller", 0, "law"), "controller[0].law", [1, True, "magic", []]),
    ("helix", ("controller", 0, "label"), "controller[0].label", [1, True, []]),
    ("helix", ("controller", 0), "controller[0]", [1.0, "stabilized", []]),
    ("helix", ("controller",), "controller", [1.0, "x", []]),
    ("helix", ("plant", 0, "payload_mass"), "plant[0].payload_mass", [*NONNEGATIVE_BAD, 2e3]),
    ("helix", ("plant", 0, "payload_com"), "plant[0].payload_com", [*NOT_A_3_VECTOR, [2e3, 0.0, 0.0]]),
    ("helix", ("plant", 0, "friction_scale"), "plant[0].friction_scale", [*NONNEGATIVE_BAD, 2e3]),
    ("helix", ("plant", 0, "parameters"), "plant[0].parameters", [1, True, "nope"]),
    ("helix", ("plant", 0, "engine"), "plant[0].engine", [1, "bullet"]),
    ("helix", ("plant", 0, "label"), "plant[0].label", [1, True]),
    ("helix", ("plant",), "plant", [1.0, "x", []]),
    ("helix", ("simulation", "duration"), "simulation.duration", [*POSITIVE_BAD, 2e4]),
    ("helix", ("simulation", "control_rate"), "simulation.control_rate", [*POSITIVE_BAD, 2e9, 1e8, 1.0]),
    ("helix", ("simulation", "noise"), "simulation.noise", [*NOT_A_2_VECTOR, [-1.0, 0.0], [2e3, 0.0]]),
    ("helix", ("simulation", "torque_limits"), "simulation.torque_limits", [1.0, "lots", [1.0] * 5, [0.0] * 6]),
    ("helix", ("simulation", "seed"), "simulation.seed", [-1, 1.5, True, "x", 2**63, 10**400, NAN]),
    ("helix", ("simulation", "max_steps"), "simulation.max_steps", [0, -1, 1.5, True, "x", 10**8, 10**400]),
    ("helix", ("simulation", "tolerance", "position_mm"), "simulation.tolerance.position_mm", TOLERANCE_BAD),
    ("helix", ("simulation", "tolerance", "saturation_fraction"), "tolerance.saturation_fraction", [1.5, -1.0]),
    ("helix", ("simulation", "tolerance"), "simulation.tolerance", [1.0, "x", []]),
    ("helix", ("simulation", "colour"), "unknown key simulation.colour", ["red"]),
    ("helix", ("simulation",), "simulation", [1.0, "x", []]),
    ("helix", ("robot", "start"), "robot.start", [1.0, True, "qq", [0.0] * 5, [INF] * 6, [1e300] * 6, [True] * 6]),
    ("helix", ("robot", "model"), "robot.model", [1, True, "puma9000", []]),
    ("helix", ("robot", "friction"), "robot.friction", [1, "some"]),
    ("helix", ("robot", "locked_joints"), "robot.locked_joints", [1.0, "x", {"j1": INF}, {"j1": True}]),
    ("helix", ("robot",), "robot", [1.0, "x", []]),
    ("helix", ("path",), "path", [1.0, "x", []]),
    ("helix", ("title",), "title", [1, True, [], {"a": 1}]),
]
LAW_CASES = [
    ("tracking", "kp", [*NONNEGATIVE_BAD, 2e9]),
    ("tracking", "kv", [*FLOORED_BAD, 2e9]),
    ("accelerating", "acceleration", [*FLOORED_BAD, 2e6]),
    ("adaptive", "gamma", [*FLOORED_BAD, 2e9]),
    ("adaptive", "kp", [1e3]),  # kv^2 >= 4 kp (kv = 20)
    ("adaptive", "max_payload", [*POSITIVE_BAD, 2e3]),
    ("adaptive", "adapt_friction", [1, "yes"]),
    ("integral", "ki", [*NONNEGATIVE_BAD, 1e4]),  # ki < kp kv = 2000
    ("integral", "integral_limit", FLOORED_BAD),
    ("computed_torque", "ik_tol", [*POSITIVE_BAD, 1e-2]),
    ("computed_torque", "task", [1, "most", ["v_x", "v_x"], ["w_x"]]),
]


def _cases():
    for kind, where, key, values in SCENARIO_CASES:
        for v in values:
            yield pytest.param(kind, None, where, v, key, id=f"{'.'.join(map(str, where))}={v!r:.30}")
    for law, option, values in LAW_CASES:
        for v in values:
            yield pytest.param(
                "helix", law, ("controller", 0, option), v, f"controller[0].{option}", id=f"{law}.{option}={v!r:.30}"
            )


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "law", "where", "value", "key"), list(_cases()))
def test_a_bad_scenario_value_exits_2_naming_the_key(tmp_path, capsys, kind, law, where, value, key):
    _refused(tmp_path, capsys, _set(_scenario(kind, law), where, value), key)


# ------------------------------------------------------------------ the sweep file
SWEEP_CASES = [
    (("sweep", "payload_mass"), "sweep.payload_mass", [1.0, "x", {"a": 1.0}, []]),  # table or number for a list
    (("sweep", "payload_mass"), "sweep.payload_mass[0]", [[v] for v in (*NONNEGATIVE_BAD[:-2], 2e3)]),
    (("sweep", "friction_scale"), "sweep.friction_scale[0]", [[1e300], [INF], [-1.0], ["x"], [True]]),
    (("sweep", "payload_com"), "sweep.payload_com[0]", [[v] for v in NOT_A_3_VECTOR]),
    (("sweep", "control_rate"), "sweep.control_rate[0]", [[v] for v in POSITIVE_BAD[1:]]),
    (("sweep", "noise"), "sweep.noise[0]", [[[1e300, 0.0]], [[NAN, 0.0]], [[-1.0, 0.0]], [0.1], [[True, 0.0]]]),
    (("sweep", "seed"), "sweep.seed[0]", [[-1], [1.5], [True], [2**63]]),
    (("sweep", "parameters"), "sweep.parameters[0]", [[3], [True], ["nope"]]),
    (("sweep", "engine"), "sweep.engine[0]", [[1], ["bullet"]]),
    (("sweep", "torque_limits"), "sweep.torque_limits[0]", [[1e300], ["lots"], [[1.0, 2.0]]]),
    (("sweep", "controllers"), "sweep.controllers[0]", [[1.0], ["stabilized"], [[]]]),
    (
        ("sweep", "controllers"),
        "sweep.controllers[0].gain",
        [[{"law": "stabilized", "gain": v}] for v in (1e300, NAN, -1.0, True, "x")],
    ),
    (("sweep", "batch"), "sweep.batch", [1, "yes", [True]]),
    (("sweep", "payload"), "unknown key sweep.payload", [[1.0]]),
    (("sweep",), "sweep", [1.0, "x", [1.0]]),
    (("path", "rate"), "path.rate", [1e300, INF, NAN, -0.0, True, "x"]),
    (("path", "pitch"), "path.pitch", [1e300, -1e300, INF, True]),
    (("simulation", "duration"), "simulation.duration", [1e300, -1.0, True]),
    (("title",), "title", [1, []]),
]


def _sweep_data() -> dict:
    data = _scenario("helix")
    del data["controller"]
    data["sweep"] = {"controllers": [{"law": "stabilized"}], "payload_mass": [0.0, 1.0]}
    return data


@pytest.mark.slow
@pytest.mark.parametrize(
    ("where", "value", "key"),
    [
        pytest.param(where, v, key, id=f"{'.'.join(map(str, where))}={v!r:.30}")
        for where, key, values in SWEEP_CASES
        for v in values
    ],
)
def test_a_bad_sweep_value_exits_2_naming_the_key(tmp_path, capsys, where, value, key):
    _refused(tmp_path, capsys, _set(_sweep_data(), where, value), key, command="sweep")


# ------------------------------------------------------------------ a drive scenario's [drive] table
DRIVE_CASES = [
    ("ramp", [*NONNEGATIVE_BAD, 2e4]),
    ("tool_speed", [*POSITIVE_BAD, 2e3]),
    ("deadline", [*POSITIVE_BAD, 2e4]),
    ("velocity_fraction", [1.5, 0.0, True, "x"]),
    ("workspace", [1.0, [[0.0] * 3], [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0]], [[0.0, 0.0, -1e300], [1.0, 1.0, 1.0]]]),
    ("max_consecutive_misses", [0, 1.5, True, 10**400 * -1]),
    ("friction", [1, "yes"]),
    ("colour", ["red"]),
]


@pytest.mark.slow
@pytest.mark.parametrize(
    ("key", "value"), [pytest.param(k, v, id=f"{k}={v!r:.30}") for k, values in DRIVE_CASES for v in values]
)
def test_a_bad_drive_value_exits_2_naming_the_key(tmp_path, capsys, key, value):
    path = tmp_path / "bad.toml"
    path.write_text(_toml({**_scenario(), "drive": {key: value}}))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code = main(["drive", "franka", str(path), "--dry-run", "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "internal error" not in err, err
    assert f"{path}: " in err and f"drive.{key}" in err, err
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------ at and beyond the caps
def _beyond(x: float) -> float:
    """The next float past a cap, away from zero (just beyond: refused)."""
    return math.nextafter(x, math.inf if x > 0 else -math.inf)


def _below(x: float) -> float:
    return math.nextafter(x, 0.0)


def _start_position() -> np.ndarray:
    robot = load_scenario_data(_scenario()).robot
    return build.build_robot(robot).fk(np.asarray(robot.q0))[:3, 3]


def load_scenario_data(data):
    """The scenario of ``data`` (written to a temporary file), parsed with warnings as errors."""
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "s.toml"
        path.write_text(_toml(data))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            return load_scenario(path)


def _axis_through_the_base_origin() -> dict:
    """A helix whose axis passes through the base origin: its twist's speed is rate * |pitch| exactly."""
    data = _scenario("helix")
    data["path"]["point"] = (-_start_position()).tolist()
    return data


def _bound_cases():
    """(data, where, the cap's value, the value just beyond, key), each path parameter and the plant's and laws'."""
    helix = _scenario("helix")
    slow = _set(_scenario("helix"), ("path", "rate"), 0.1)
    yield "rate max", helix, ("path", "rate"), caps.PATH_MAX_RATE, _beyond(caps.PATH_MAX_RATE), "path.rate"
    yield "rate min", helix, ("path", "rate"), caps.PATH_MIN_RATE, _below(caps.PATH_MIN_RATE), "path.rate"
    for kind, key in (("circle", "rate"), ("line", "speed")):
        cap = caps.PATH_MAX_RATE if key == "rate" else caps.PATH_MAX_SPEED
        yield f"{kind} {key}", _scenario(kind), ("path", key), cap, _beyond(cap), f"path.{key}"
    yield (
        "line speed min",
        _scenario("line"),
        ("path", "speed"),
        caps.PATH_MIN_SPEED,
        _below(caps.PATH_MIN_SPEED),
        "path.speed",
    )
    # The helix's speed: rate * |pitch| at most PATH_MAX_SPEED (1 rad/s: |pitch| <= 1000 m/rad).
    through = _axis_through_the_base_origin()
    yield "pitch", through, ("path", "pitch"), caps.PATH_MAX_SPEED, _beyond(caps.PATH_MAX_SPEED), "path.pitch"
    yield "-pitch", through, ("path", "pitch"), -caps.PATH_MAX_SPEED, _beyond(-caps.PATH_MAX_SPEED), "path.pitch"
    yield "pitch, a far axis", helix, ("path", "pitch"), 0.5 * caps.PATH_MAX_SPEED, caps.PATH_MAX_SPEED, "path.point"
    d = caps.SCENARIO_MAX_DISTANCE
    yield "point", slow, ("path", "point"), [0.0, 0.0, -d], [0.0, 0.0, -_beyond(d)], "path.point"
    yield (
        "centre",
        _set(_scenario("circle"), ("path", "rate"), 0.1),
        ("path", "centre"),
        [d, 0.0, 0.0],
        [_beyond(d), 0.0, 0.0],
        "path.centre",
    )
    p2p = _scenario("pose_to_pose")
    yield (
        "translation",
        _set(_scenario("pose_to_pose"), ("path", "duration"), 10.0),
        ("path", "translation"),
        [0.0, d, 0.0],
        [0.0, _beyond(d), 0.0],
        "path.translation",
    )
    T = caps.SCENARIO_MAX_DURATION
    yield "p2p duration max", p2p, ("path", "duration"), T, _beyond(T), "path.duration"
    # 0.1 rad in the duration: at least 0.1 / PATH_MAX_RATE s (1e-4 s), on average.
    yield "p2p duration min", p2p, ("path", "duration"), 1.001e-4, 0.999e-4, "path.duration"
    segment = ("path", "segments", 0, "speed")
    yield (
        "segment speed",
        _scenario("program"),
        segment,
        caps.PATH_MAX_SPEED,
        _beyond(caps.PATH_MAX_SPEED),
        "path.segments[0].speed",
    )
    yield (
        "override",
        _scenario("program"),
        ("path", "speed_override"),
        caps.PATH_MAX_SPEED_OVERRIDE,
        _beyond(caps.PATH_MAX_SPEED_OVERRIDE),
        "path.speed_override",
    )
    accelerating = _scenario("helix", "accelerating")
    A = caps.PATH_MAX_ACCELERATION
    yield "acceleration", accelerating, ("controller", 0, "acceleration"), A, _beyond(A), "controller[0].acceleration"
    G = caps.CONTROL_MAX_GAIN
    yield "gain", helix, ("controller", 0, "gain"), G, _beyond(G), "controller[0].gain"
    yield (
        "gain min",
        helix,
        ("controller", 0, "gain"),
        caps.CONTROL_MIN_GAIN,
        _below(caps.CONTROL_MIN_GAIN),
        "controller[0].gain",
    )
    M = caps.SCENARIO_MAX_PAYLOAD
    yield "payload", helix, ("plant", 0, "payload_mass"), M, _beyond(M), "plant[0].payload_mass"
    F = caps.SCENARIO_MAX_FRICTION_SCALE
    yield "friction", helix, ("plant", 0, "friction_scale"), F, _beyond(F), "plant[0].friction_scale"
    yield (
        "payload_com",
        helix,
        ("plant", 0, "payload_com"),
        [0.0, d, 0.0],
        [0.0, _beyond(d), 0.0],
        "plant[0].payload_com",
    )
    N = caps.SCENARIO_MAX_NOISE
    yield "noise", helix, ("simulation", "noise"), [N, 0.0], [_beyond(N), 0.0], "simulation.noise"
    long = _set(_scenario("helix"), ("simulation", "control_rate"), 10.0)
    yield "duration", long, ("simulation", "duration"), T, _beyond(T), "simulation.duration"
    fast = _set(_scenario("helix"), ("simulation", "duration"), 1e-3)
    R = caps.SCENARIO_MAX_CONTROL_RATE
    yield "control rate", fast, ("simulation", "control_rate"), R, _beyond(R), "simulation.control_rate"
    S = caps.SIMULATION_MAX_STEPS
    yield "max_steps", helix, ("simulation", "max_steps"), S, S + 1, "simulation.max_steps"
    yield "seed", helix, ("simulation", "seed"), 2**63 - 1, 2**63, "simulation.seed"


BOUNDS = [pytest.param(*case[1:], id=case[0]) for case in _bound_cases()]


@pytest.mark.slow
@pytest.mark.parametrize(("data", "where", "at", "beyond", "key"), BOUNDS)
def test_a_value_at_its_cap_is_accepted_and_just_beyond_is_refused(tmp_path, capsys, data, where, at, beyond, key):
    data = json.loads(json.dumps(data))
    scenario = load_scenario_data(_set(data, where, at))  # the parser accepts the cap ...
    (spec, *_) = scenario.runs()
    model = build.build_robot(spec.robot)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build.law_path(
            spec.controller, build.build_path(spec.path, model, spec.robot.q0)
        )  # ... and so does the builder
    err = _refused(tmp_path, capsys, _set(data, where, beyond), key)
    assert f"{key} = " in err or key.startswith("unknown"), err


def test_the_messages_name_the_value_and_the_bound(tmp_path, capsys):
    err = _refused(tmp_path, capsys, _set(_scenario(), ("path", "rate"), 1e300), "path.rate")
    assert "path.rate = 1e+300: expected a positive number between 1e-09 and 1000" in err
    err = _refused(tmp_path, capsys, _set(_scenario(), ("path", "pitch"), 1e300), "path.pitch")
    assert "path.pitch = 1e+300: expected |pitch| <= 1000 m/rad at rate = 1 rad/s" in err
    err = _refused(tmp_path, capsys, _set(_scenario("line"), ("path", "speed"), True), "path.speed")
    assert "path.speed = True: expected a positive number" in err  # a bool is not a number
    err = _refused(tmp_path, capsys, _set(_scenario(), ("plant", 0, "payload_mass"), 10**400), "payload_mass")
    assert "plant[0].payload_mass = 1000000" in err and "..." in err  # the huge integer, cut to one line


@pytest.mark.parametrize(
    "program",
    [
        "G21 G90\nG1 X1e300 F600\n",
        "G21 G90\nG1 X3 F1e300\n",
        "G21 G90\nG1 X3 Q\n",
        "G21 G90\nG1 X3 F-600\n",
    ],
)
def test_a_bad_gcode_program_is_refused_at_parse_time_naming_path_file(tmp_path, capsys, program):
    (tmp_path / "part.nc").write_text(program)
    data = _set(_scenario("program"), ("path",), {"kind": "program", "file": "part.nc"})
    err = _refused(tmp_path, capsys, data, "path.file = 'part.nc': expected a G-code program")
    assert "part.nc:2" in err, err


def test_a_value_that_slipped_past_the_parser_still_exits_2(tmp_path, capsys, monkeypatch):
    """An ArgumentError from a lower layer (a value no parse check caught) is bad input, exit 2, not a bug."""
    from chasles.errors import ArgumentError, ArgumentTypeError

    for error in (ArgumentError, ArgumentTypeError):

        def refuse(spec, g0, error=error):
            raise error("rate = 1e+300 rad/s is beyond the bound 1000 rad/s")

        monkeypatch.setattr(build, "build_path", lambda *a, error=error: refuse(*a[:2], error=error))
        path = tmp_path / "s.toml"
        path.write_text(_toml(_scenario()))
        assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "chasles: error: rate = 1e+300" in err and "internal error" not in err


# ------------------------------------------------------------------ through the real command
def _chasles(*args):
    exe = Path(sys.executable).with_name("chasles")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "chasles"]
    return subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=600)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("command", "data", "message"),
    [
        ("run", _set(_scenario(), ("path", "rate"), 1e300), "path.rate = 1e+300: expected"),
        ("run", _set(_scenario(), ("path", "pitch"), 1e300), "path.pitch = 1e+300: expected |pitch| <= 1000"),
        ("run", _set(_scenario(), ("path", "point"), [0.0, 0.0, 1e300]), "path.point = [0.0, 0.0, 1e+300]"),
        ("run", _set(_scenario("pose_to_pose"), ("path", "translation"), [1e300, 0.0, 0.0]), "path.translation"),
        ("run", _set(_scenario("pose_to_pose"), ("path", "duration"), 1e-320), "path.duration = 1e-320"),
        ("run", _set(_scenario("program"), ("path", "segments", 0, "speed"), 1e-320), "path.segments[0].speed"),
        ("run", _set(_scenario(), ("plant", 0, "friction_scale"), 1e300), "plant[0].friction_scale = 1e+300"),
        ("sweep", _set(_sweep_data(), ("sweep", "payload_mass"), [0.0, 1e300]), "sweep.payload_mass[1] = 1e+300"),
    ],
    ids=["rate", "pitch", "point", "translation", "duration", "segment", "friction", "sweep"],
)
def test_the_command_prints_one_line_and_no_warning(tmp_path, command, data, message):
    path = tmp_path / "bad.toml"
    path.write_text(_toml(data))
    proc = _chasles(command, str(path), "--out", str(tmp_path / "out"), "--quiet")
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith(f"chasles: error: {path}: "), proc.stderr
    assert message in proc.stderr, proc.stderr
    assert "Warning" not in proc.stderr and "internal error" not in proc.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_every_example_still_parses():
    examples = Path(__file__).resolve().parents[1] / "examples"
    for path in sorted(examples.glob("*.toml")):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            (load_sweep if "[sweep]" in path.read_text() else load_scenario)(path)
    with pytest.raises(ScenarioError):
        load_scenario_data(_set(_scenario(), ("path", "rate"), 1e300))
