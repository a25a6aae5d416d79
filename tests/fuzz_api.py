"""Fuzzing chasles' whole public API at extreme numbers (issue 29; run by tests/test_fuzz_api.py).

Usage: ``python tests/fuzz_api.py [GROUP ...]`` with GROUP a key of
:func:`public_callables`' groups (default all). Exit status 0 when every call
passed, 1 with the failing call printed.

The functions are not listed here: they are read from ``chasles.__all__``
and the ``__all__`` of every module of :data:`chasles.PUBLIC_MODULES` (plus
``se3`` and ``control``), so that a new public function is fuzzed without
editing this file. Only the names in :data:`SKIP` (each with its reason:
they take no number) are left out. A function's arguments are built by
their *names* from :data:`VALID` (``q``, ``qd``, ``t``, ``robot``,
``path``...), or a ``"function.argument"`` entry where one name means
another thing; an optional argument not in the table keeps its default. A
required argument with no entry fails the run, naming it: add a valid value
for it to :data:`VALID`.

Each example then replaces one or two numeric arguments (a float, an int or
an array of floats among the valid ones) by extremes of the same shape:
one entry or all of them among +-1e308, +-1e200, NaN, +-inf, 0, 5e-324,
and times among the extremes of ``t``. The property: the call raises a
:class:`~chasles.errors.ChaslesError` whose message names a replaced
argument, or returns a finite result (every float in the arrays, tuples,
dicts and dataclasses it returns). A returned control law's ``torque``, a
path's ``pose``/``twist``/``twist_rate`` and a plant's ``reset``/``advance``
are fuzzed likewise at extreme times and states.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import os
import re
import sys
import warnings

import numpy as np
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

import chasles
from chasles.errors import ChaslesError, SingularConfigurationError
from chasles.ik import InverseKinematicsError

EXAMPLES = int(os.environ.get("CHASLES_FUZZ_API_EXAMPLES", "8"))

#: Public names not fuzzed, each because it takes no number to bound.
SKIP = {
    # Exceptions: a message and the numbers describing what went wrong, built by chasles itself.
    "ChaslesError", "SingularConfigurationError", "URDFError", "InverseKinematicsError", "GCodeError",
    # Records of results: what chasles computed, built by chasles (their fields are outputs, not inputs).
    "SimulationResult", "BatchResult", "PayloadEstimate", "Excitation", "SegmentSpan", "TaskError",
    "DeviationSpectrum", "Verdict", "VisualElement", "MeshPart", "RobotMeshes", "Diagnostics",
    "ScrewPath", "TimeOptimalPath", "SequencePath", "RetimedProgram",  # built by the path functions (fuzzed)
    # Protocols (no body to call).
    "Controller", "Plant",
    # Files and names only: a path on disk, a text name, a string method.
    "load_urdf", "visual_elements", "load_urdf_meshes", "resolve_mesh_path", "load", "save", "available",
    "by_name", "check_method", "Payload", "task_rows",
    # The built-in robots take no argument but fr3's armature (fuzzed through SerialRobot's).
    "panda", "puma560", "puma560_akb", "stanford_arm", "ur5", "fr3",
    # A converter to a file's text.
    "to_urdf",
}  # fmt: skip

#: Work bounded per example: the slow calls get fewer examples (the total stays within ~60 s).
SLOW = {"simulate": 4, "simulate_batch": 3, "time_optimal": 3, "time_optimal_closed_loop": 1, "excitation": 2, "run_excitation": 2, "payload": 2,
        "torque_fit": 1, "parse": 4, "PlantStack": 4, "sequence": 4, "judge": 3, "summary": 3}  # fmt: skip

_EXTREMES = [1e308, -1e308, 1e200, -1e200, np.nan, np.inf, -np.inf, 0.0, 5e-324]
_TIMES = [1e308, -1e308, 1e300, 1e13, np.inf, -np.inf, np.nan, -1e-300, 5e-324, 0.0]
_INTS = [0, -1, 2**62, 10**18]


# ------------------------------------------------------------- valid values
def _valid_table():
    """Valid arguments by name (``"function.argument"`` first), each a zero-argument factory."""
    from chasles import control, dynamics, identify, models, paths, plants
    from chasles.sim.batch import PlantStack

    robot = models.puma560()
    q0 = np.array([0.2, 0.7, -2.5, 0.3, 0.9, 0.2])
    ur5, uq = models.ur5(), np.array([0.2, -1.0, 1.4, -1.9, -1.6, 0.3])  # limits of its own (time_optimal_closed_loop)
    pose = robot.fk(q0)
    helix = paths.helix(pose, point=pose[:3, 3] + [-0.1, 0.05, 0.0], axis=[0, 0, 1], pitch=0.02, rate=0.5)
    line = paths.line(pose, direction=[0, 1.0, 0], speed=0.05)
    law = control.StabilizedGeodesicController(robot, helix.screw, gain=10.0)
    result = chasles.simulate(robot, law, q0, duration=0.02)
    limits = {"velocity": 2.0, "acceleration": 5.0, "torque": 100.0}
    ref = identify.excitation(robot, q0, duration=2.0, harmonics=2, iterations=2, limits=limits)
    seq = paths.sequence([paths.Line(by=[0.0, 0.02, 0.0], speed=0.05)], start_pose=pose)
    n = robot.n
    z = np.zeros(n)
    J = robot.jacobian(q0)
    theta = np.array([0.5, 0.0, 0.0, 0.025, 0.01, 0.01, 0.01, 0.0, 0.0, 0.0])
    table = {
        "robot": lambda: robot, "model": lambda: robot, "plant": lambda: plants.RigidBodyPlant(robot),
        "plants": lambda: robot, "controller": lambda: law,
        "q": lambda: q0.copy(), "q0": lambda: q0.copy(), "q_guess": lambda: q0.copy(), "qr": lambda: q0.copy(),
        "qd": lambda: np.full(n, 0.1), "qdr": lambda: np.full(n, 0.1), "qdd": lambda: np.full(n, 0.2),
        "tau": lambda: np.full(n, 1.0), "qd0": lambda: z.copy(),
        "t": lambda: 0.5, "duration": lambda: 0.01, "period": lambda: 1e-3,
        "g": lambda: pose.copy(), "g0": lambda: pose.copy(), "g1": lambda: pose @ paths.line(
            np.eye(4), direction=[1.0, 0, 0], speed=0.1).pose(1.0),
        "start_pose": lambda: pose.copy(), "target": lambda: pose.copy(), "tool_pose": lambda: pose.copy(),
        "home_pose": lambda: robot.home_pose.copy(),
        "s": lambda: np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6]), "a": lambda: np.array([0.1, 0.2, 0.3, 1, 2, 3.0]),
        "b": lambda: np.array([0.3, 0.1, 0.2, 3, 1, 2.0]), "twist": lambda: helix.screw.copy(),
        "screw1": lambda: np.array([0, 0, 1.0, 0, 0, 0]), "screw2": lambda: np.array([1.0, 0, 0, 0, 0, 0]),
        "V": lambda: np.array([0, 0, 0.1, 0.01, 0, 0]), "S": lambda: np.array(
            [[0, -3, 2, 4], [3, 0, -1, 5], [-2, 1, 0, 6], [0, 0, 0, 0.0]]),
        "w": lambda: np.array([0.1, -0.2, 0.3]), "W": lambda: np.array([[0, -3, 2], [3, 0, -1], [-2, 1, 0.0]]),
        "axis": lambda: np.array([0, 0, 1.0]), "point": lambda: np.array([0.1, 0.2, 0.3]),
        "direction": lambda: np.array([1.0, 0, 0]), "centre": lambda: pose[:3, 3] + [0.1, 0, 0],
        "pitch": lambda: 0.02, "rate": lambda: 0.5, "speed": lambda: 0.05, "acceleration": lambda: 0.5,
        "gain": lambda: 10.0, "kp": lambda: 100.0, "kv": lambda: 20.0, "p": lambda: 0.3, "threshold": lambda: 1e-3,
        "mass": lambda: 0.5, "com": lambda: np.array([0, 0, 0.05]), "inertia": lambda: np.eye(3) * 1e-3,
        "matrix": lambda: np.diag([0.1, 0.1, 0.1, 1.0, 1.0, 1.0]), "theta": lambda: theta.copy(),
        "J": lambda: J.copy(), "R": lambda: pose[:3, :3].copy(), "rpy": lambda: np.array([0.1, -0.2, 0.3]),
        "x": lambda: 1.5, "name": lambda: "x", "rows": lambda: (0, 1, 2, 3, 4, 5), "n": lambda: n,
        "result": lambda: result, "path": lambda: helix, "reference": lambda: ref, "task": lambda: "full",
        "screws": lambda: robot.screws.copy(), "joint_types": lambda: robot.joint_types,
        "segments": lambda: [paths.Line(by=[0.0, 0.02, 0.0], speed=0.05)], "spec": lambda: {
            "kind": "line", "by": [0.0, 0.02, 0.0], "speed": 0.05},
        "text": lambda: "G21 G90\nG1 X1 Y2 F600\nG2 X3 Y2 I1 J0\n",
        "summary": lambda: chasles.metrics.summary(result, helix), "estimate": None,  # set below
        "x_ls": lambda: theta.copy(), "radius": lambda: 0.05, "window": lambda: 1.0, "settle": lambda: 0.0,
        # One name, another meaning in these functions:
        "consistent_least_squares.R": lambda: np.eye(10), "pullback_metric.p": lambda: 0.3,
        "parameters_from_pseudo_inertia.J": lambda: identify.pseudo_inertia(theta),
        "check_invertible.J": lambda: J.copy(), "joint_state.path": lambda: line,
        "time_optimal.path": lambda: line, "time_optimal_closed_loop.path": lambda: paths.pose_to_pose(
            ur5.fk(uq), ur5.fk(uq) @ paths.line(np.eye(4), direction=[1.0, 0, 0], speed=0.05).pose(1.0), 0.5),
        "time_optimal_closed_loop.law": lambda: lambda p: control.ScrewTrackingController(ur5, p, kp=100.0, kv=20.0),
        "time_optimal_closed_loop.rounds": lambda: 1, "time_optimal_closed_loop.robot": lambda: ur5,
        "time_optimal_closed_loop.q0": lambda: uq.copy(), "time_optimal.velocity": lambda: np.full(n, 2.0), "simulate_batch.path": lambda: helix,
        "SequenceController.path": lambda: seq, "to_urdf.path": lambda: None,
        "PlantStack.robot": lambda: robot, "RockingPath.amplitude": lambda: np.array([0.5, 0.5]),
        "RockingPath.frequency": lambda: np.array([0.3, 0.47]), "with_payload.inertia": lambda: np.eye(3) * 1e-3,
        "SpatialInertia.matrix": lambda: np.diag([0.1, 0.1, 0.1, 1.0, 1.0, 1.0]),
        "Posture.q_rest": lambda: q0.copy(), "Line.by": lambda: np.array([0.0, 0.02, 0.0]),
        "Line.speed": lambda: 0.05, "Arc.axis": lambda: np.array([0, 0, 1.0]), "Arc.point": lambda: np.zeros(3),
        "Arc.angle": lambda: 1.0, "Arc.rate": lambda: 0.5, "ArcTranslation.axis": lambda: np.array([0, 0, 1.0]),
        "ArcTranslation.point": lambda: np.zeros(3), "ArcTranslation.angle": lambda: 1.0,
        "ArcTranslation.rate": lambda: 0.5, "Screw.twist": lambda: np.array([0, 0, 0.5, 0, 0, 0.01]),
        "Screw.duration": lambda: 1.0, "Dwell.duration": lambda: 0.5, "Pose.goal": lambda: np.eye(4),
        "Pose.duration": lambda: 1.0, "excitation.duration": lambda: 0.5, "excitation.limits": lambda: limits, "excitation.harmonics": lambda: 2,
        "excitation.iterations": lambda: 2, "helix_distance.window": lambda: 1.0,
        "held_friction_torque.period": lambda: 1e-3, "SerialRobot.inertias": lambda: robot.inertias.copy(),
        "mass_matrix_derivatives.q": lambda: q0.copy(), "segment_errors.path": lambda: seq,
        "normal": lambda: np.array([0, 0, 1.0]), "center": lambda: pose[:3, 3] + [0.0, 0.0, 0.3],
        "links": lambda: ("tool",), "ScrewImpedanceController.inertia": lambda: np.full(6, 2.0),
        "HybridScrewController.inertia": lambda: np.full(6, 2.0),
    }  # fmt: skip
    estimate = identify.payload(
        robot, identify.run_excitation(chasles.with_payload(robot, 0.5, [0, 0, 0.05]), robot, ref)
    )
    table["estimate"] = lambda: estimate
    _ = (dynamics, PlantStack)
    return table


# --------------------------------------------------------- the API itself
def public_callables():
    """``{group: [(qualified name, callable)]}`` of every public callable not in :data:`SKIP`, each once."""
    groups = {"chasles": chasles}
    for short in ("se3", "control", *chasles.PUBLIC_MODULES):
        groups[short] = importlib.import_module(f"chasles.{short}")
    seen, out = set(), {}
    for group, module in groups.items():
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name, None)
            if not callable(obj) or inspect.ismodule(obj) or name in SKIP or id(obj) in seen:
                continue
            if isinstance(obj, type) and issubclass(obj, BaseException):
                continue
            seen.add(id(obj))
            out.setdefault(group, []).append((f"{group}.{name}", obj))
    return out


def _arguments(call, table):
    """Valid keyword arguments of ``call``; raises naming a required argument with no valid value."""
    short = call.__name__
    kwargs = {}
    for p in inspect.signature(call).parameters.values():
        if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) or p.name.startswith("_"):
            continue
        factory = table.get(f"{short}.{p.name}") or table.get(p.name)
        if factory is None or (p.default is not p.empty and p.name not in _NUMERIC_OPTIONS
                               and f"{short}.{p.name}" not in table):  # fmt: skip
            if p.default is p.empty:
                raise LookupError(f"{short}: no valid value for its required argument {p.name!r}; add it to VALID")
            if isinstance(p.default, float | int | np.ndarray) and not isinstance(p.default, bool):
                kwargs[p.name] = p.default  # an optional number keeps its default, to be fuzzed
            continue
        kwargs[p.name] = factory()
    return kwargs


#: Optional arguments given a valid value from the table (not their default).
_NUMERIC_OPTIONS = {"qd0", "duration", "com", "inertia", "q_rest", "period", "settle", "amplitude", "frequency"}


def _numeric(value) -> bool:
    if isinstance(value, bool | np.bool_):
        return False
    if isinstance(value, float | int | np.floating | np.integer):
        return True
    return isinstance(value, np.ndarray) and value.dtype.kind == "f" and value.size > 0


def _extreme(d, name, value):
    """``value`` with one or all entries replaced by extremes (same type and shape)."""
    if isinstance(value, int | np.integer) and not isinstance(value, bool):
        return d(st.sampled_from(_INTS + [1e308, np.nan]))
    pool = _TIMES if name == "t" else _EXTREMES
    if not isinstance(value, np.ndarray):
        return d(st.sampled_from(pool))
    a = np.array(value, dtype=float)
    if d(st.booleans()):
        a[...] = d(st.sampled_from(pool))
    else:
        a.flat[d(st.integers(0, a.size - 1))] = d(st.sampled_from(pool))
    return a


# ------------------------------------------------------------ the property
def _floats(x, depth=0):
    """Every float array or number inside ``x`` (arrays, tuples, lists, dicts, dataclasses)."""
    if depth > 4:
        return
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "fc":
            yield x
    elif isinstance(x, float | np.floating):
        yield np.asarray(x)
    elif isinstance(x, tuple | list):
        for item in x:
            yield from _floats(item, depth + 1)
    elif isinstance(x, dict):
        for item in x.values():
            yield from _floats(item, depth + 1)
    elif dataclasses.is_dataclass(x) and not isinstance(x, type):
        for f in dataclasses.fields(x):
            if f.name in _MAY_BE_INFINITE_FIELDS:
                continue
            yield from _floats(getattr(x, f.name, None), depth + 1)


#: Results that may hold a non-finite float by their definition (a documented infinity).
_MAY_BE_INFINITE = {
    "se3.pitch",  # a pure rotation's pitch is 0, a pure translation's inf
    "se3.as_real", "se3.as_real_array", "se3.as_float",  # type converters, documented as not checking finiteness
    "identify.payload_from_parameters",  # a mass <= 0 gives a non-finite centre of mass, documented
}  # fmt: skip

#: The moves of a program (:func:`chasles.paths.sequence` checks them, naming the segment and its key).
_SEGMENTS = {"Line", "Arc", "ArcTranslation", "Screw", "Pose", "Dwell"}

#: Other words an error may use for an argument (the quantity it stands for).
ALIASES = {
    "matrix": ("spatial inertia", "mass"),
    "mass": ("payload mass",),
    # A path's geometry is bounded through the motion it makes: the error names that speed and its cap.
    "centre": ("moves at",),
    "point": ("moves at",),
    "pitch": ("moves at",),
    "g0": ("moves at",),
    "g1": ("moves at",),
    "start_pose": ("moves at",),
    "screws": ("joint",),  # SerialRobot names the joint whose screw is wrong
    "max_acceleration": ("acceleration",),  # gcode.parse passes them on to paths.sequence under these names
    "max_angular_acceleration": ("angular_acceleration",),
    "max_speed": ("speed",),
    "max_angular_speed": ("angular_speed",),
}
#: A tolerance is valid at any positive size; at a tiny one the error names the value it held to it.
_TOLERANCE_OF = {"atol": ("g",)}

#: Fields of a returned record that are inf by definition: a path that runs for ever, a joint with no limit.
_MAY_BE_INFINITE_FIELDS = {
    "duration", "velocity_limits", "effort_limits", "lower", "upper",
    "contact_force_max_N", "contact_torque_max_Nm",  # a tolerance with no limit on the contact wrench
}  # fmt: skip

#: Errors that name the configuration rather than an argument (they carry it): a singular Jacobian, and an
#: inverse kinematics that does not converge (an unreachable target: it says so, with the residual).
_STATE_ERRORS = (SingularConfigurationError, InverseKinematicsError)


def _names_argument(message: str, names) -> bool:
    names = [*names, *(a for n in names for a in ALIASES.get(n, ()) + _TOLERANCE_OF.get(n, ()))]
    return any(re.search(rf"(?<![A-Za-z0-9_]){re.escape(n)}(?![A-Za-z0-9_(])", message) for n in names)


def check(what: str, call, kwargs: dict, changed: tuple, finite: bool = True, returns: bool = False):
    """``call(**kwargs)``: a finite result, or a ChaslesError naming one of ``changed``; returns the result.

    With ``returns``, True when the call returned (its result may be None), False when it raised.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = call(**kwargs)
    except _STATE_ERRORS:
        return None
    except ChaslesError as exc:
        message = str(exc)
        assert not changed or _names_argument(message, changed), (
            f"{what}({_short(kwargs)}) raised {type(exc).__name__} naming none of {changed}: {message}"
        )
        return None
    except ValueError as exc:
        # A law with memory (the integral law) called at a t before its last refuses on purpose with a plain
        # ValueError naming t, so that simulate does not take a misuse for bad input (control/adaptive.py).
        if not (what.endswith(".torque") and "non-decreasing t" in str(exc)):
            raise AssertionError(f"{what}({_short(kwargs)}) raised {type(exc).__name__}: {exc}") from exc
        return None
    except RuntimeError as exc:
        # A plant whose integration diverges raises RuntimeError, as the Plant protocol documents
        # (simulate ends the run with status integrator_failed); nothing else may.
        if not (what.endswith(".advance") and "diverged" in str(exc)):
            raise AssertionError(f"{what}({_short(kwargs)}) raised RuntimeError (not a ChaslesError): {exc}") from exc
        return None
    except Exception as exc:
        raise AssertionError(
            f"{what}({_short(kwargs)}) raised {type(exc).__name__} (not a ChaslesError): {exc}"
        ) from exc
    if finite and what not in _MAY_BE_INFINITE and type(out).__name__ not in _SEGMENTS:
        for a in _floats(out):
            assert np.all(np.isfinite(a)), f"{what}({_short(kwargs)}) returned a non-finite value {a!r:.300}"
    return True if returns else out


def _short(kwargs):
    return ", ".join(f"{k}={_repr(v)}" for k, v in kwargs.items())


def _repr(v):
    if isinstance(v, np.ndarray):
        return f"array({v.tolist()!r:.120})"
    if isinstance(v, float | int | str | tuple | list | type(None)):
        return f"{v!r:.120}"
    return type(v).__name__


# ------------------------------------------------- what a result offers
def _follow(d, what, out, table):
    """Fuzz what a returned object offers: a law's torque, a path's pose, a plant's reset/advance."""
    if callable(getattr(out, "torque", None)) and hasattr(out, "model"):
        for _ in range(2):
            args = _mutate(d, {"t": 0.5, "q": table["q"](), "qd": table["qd"]()}, n_max=2)
            check(f"{what}.torque", out.torque, args[0], args[1])
    elif all(callable(getattr(out, m, None)) for m in ("pose", "twist", "twist_rate")):
        t = d(st.sampled_from(_TIMES))
        for m in ("pose", "twist", "twist_rate"):
            check(f"{what}.{m}", getattr(out, m), {"t": t}, ("t",))
    elif type(out).__name__ in _SEGMENTS:  # a program's move is a spec: checked where a program is built
        check(f"paths.sequence([{what}])", chasles.paths.sequence, {"segments": [out], "start_pose": table["g"]()}, ())
    elif callable(getattr(out, "advance", None)) and callable(getattr(out, "reset", None)):
        args, changed = _mutate(d, {"q": table["q"](), "qd": table["qd"]()}, n_max=1)
        if check(f"{what}.reset", out.reset, args, changed) is None and not changed:
            tau, changed = _mutate(d, {"tau": table["tau"](), "duration": 1e-3}, n_max=1)
            advanced = check(f"{what}.advance", out.advance, tau, changed, finite=False, returns=True)
            if advanced:  # the state after an advance that did not fail
                check(f"{what}.state", out.state, {}, ())


def _mutate(d, kwargs, n_max=2):
    numeric = [k for k, v in kwargs.items() if _numeric(v)]
    if not numeric or not d(st.integers(0, 4)):
        return kwargs, ()
    chosen = d(st.lists(st.sampled_from(numeric), min_size=1, max_size=min(n_max, len(numeric)), unique=True))
    out = dict(kwargs)
    for k in chosen:
        out[k] = _extreme(d, k, kwargs[k])
    return out, tuple(chosen)


def fuzz(what, call, table):
    """One hypothesis test of ``call``; raises on the first failing example."""
    _arguments(call, table)  # a missing valid value fails up front

    @settings(
        max_examples=SLOW.get(call.__name__, EXAMPLES),
        deadline=None,
        database=None,
        derandomize=True,
        suppress_health_check=list(HealthCheck),
        phases=(Phase.explicit, Phase.generate),
        report_multiple_bugs=False,
    )
    @given(st.data())
    def test(data):
        d = data.draw
        kwargs, changed = _mutate(d, _arguments(call, table))
        out = check(what, call, kwargs, changed)
        if out is not None:
            _follow(d, what, out, table)

    test()


def main(groups) -> int:
    table = _valid_table()
    callables = public_callables()
    failures = 0
    for group in groups or callables:
        before = failures
        for what, call in callables[group]:
            try:
                fuzz(what, call, table)
            except Exception as exc:  # report every function's first failure, then fail
                failures += 1
                print(f"FAIL {what}: {type(exc).__name__}: {str(exc)[:1500]}", flush=True)
        print(f"{group}: {'ok' if failures == before else 'failed'}", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
