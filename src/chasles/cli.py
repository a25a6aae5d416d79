"""The ``chasles`` command: a thin layer over the library.

Exit codes, decided in one place (:func:`main`):

==== ==========================================================================
code meaning
==== ==========================================================================
0    every run's verdict is ``ok`` (``chasles demo``: the demo ran; its table
     marks the runs that are not ok)
1    a run's verdict is not ``ok`` (the table marks it; stderr says why);
     a sweep that lost its workers or its Dask scheduler (rows kept: rerun to
     resume); or an internal error — a bug: the message says so, and
     ``--debug`` shows the traceback
2    bad input, refused before any work and with nothing written: a bad
     scenario or sweep file, a path that fails the precheck, an ``--out``
     that cannot be written (or a full disk: the earlier outputs stay), an
     unreachable Dask ``--scheduler``, a table locked by another sweep, a
     missing extra (every :class:`~chasles.errors.ChaslesError`)
130  interrupted (Ctrl-C)
141  stdout closed early (``chasles run ... --json | head``)
==== ==========================================================================

``--json`` prints strict JSON (``null`` for a non-finite number) on stdout;
``metrics.json`` is the same. Warnings are printed as one line each,
``chasles: warning: ...``; other libraries' log messages (Dask's, asyncio's)
only with ``--debug``.
"""

from __future__ import annotations

import argparse
import dataclasses
import errno
import json
import logging
import math
import os
import sys
import time
import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ._version import __version__
from .errors import ChaslesError, InterruptedSweepError, MissingExtraError

if TYPE_CHECKING:
    from .hardware.franka.identification import StoppedExcitation
    from .scenario.spec import Run

__all__ = ["format_table", "main", "strict_json"]

EXAMPLES = {
    "demo": "chasles demo --out chasles-out",
    "run": "chasles run examples/helix.toml --out out/helix",
    "compare": "chasles compare examples/helix.toml --out out/compare",
    "animate": "chasles animate examples/helix.toml --out out/anim",
    "models": "chasles models",
    "warmup": "chasles warmup",
    "inspect": "chasles inspect puma560",
    "sweep": "chasles sweep examples/sweep_small.toml --out out/sweep",
    "identify": "chasles identify examples/identify_fr3.toml --out out/payload",
}

_TABLE = [
    ("run", "label", "{}"),
    ("status", "status", "{}"),
    ("pos rms mm", "position_rms_mm", "{:.3g}"),
    ("pos peak mm", "position_peak_mm", "{:.3g}"),
    ("ori rms deg", "orientation_rms_deg", "{:.3g}"),
    # Reduced tasks (arms of fewer joints): the peaks in the controlled and in the free directions.
    ("task pos peak mm", "controlled_position_peak_mm", "{:.3g}"),
    ("task ori peak deg", "controlled_orientation_peak_deg", "{:.3g}"),
    ("free ori peak deg", "free_orientation_peak_deg", "{:.3g}"),
    ("twist rms", "twist_rms", "{:.3g}"),
    ("tau rms N m", "torque_rms", "{:.3g}"),
    ("tau peak N m", "torque_peak", "{:.3g}"),
    # A [scene]: the contact load (lateral force, torque about the tool point) and the bolt's turns.
    ("lateral N", "lateral_force_peak_N", "{:.3g}"),
    ("contact N m", "contact_torque_peak_Nm", "{:.3g}"),
    ("axial err N", "axial_force_rms_error_N", "{:.3g}"),
    ("normal err N", "normal_force_rms_error_N", "{:.3g}"),
    ("turns", "turns", "{:.3g}"),
    ("sat", "saturated_samples", "{:d}"),
    ("damped", "damped_steps", "{:d}"),
    ("us/step", "cost_per_step_us", "{:.0f}"),
]

_TASK_KEYS = ("controlled_", "free_")
#: Columns shown only when some run has them (a reduced task, a scene).
_OPTIONAL_KEYS = (*_TASK_KEYS, "lateral_", "contact_", "axial_", "normal_", "turns")


# ------------------------------------------------------------------ output
def strict_json(obj: Any) -> Any:
    """``obj`` with numpy values as Python ones and every non-finite float as ``None`` (JSON ``null``).

    Parameters
    ----------
    obj : object
        Dicts, lists, tuples, numbers, numpy scalars and arrays, strings.

    Returns
    -------
    object
        Data ``json.dumps(..., allow_nan=False)`` accepts.
    """
    if isinstance(obj, dict):
        return {str(k): strict_json(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple | np.ndarray):
        return [strict_json(v) for v in obj]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    return obj


def _dumps(obj) -> str:
    return json.dumps(strict_json(obj), indent=2, allow_nan=False)


def _cell(fmt: str, value) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return fmt.format(value)


def format_table(runs: Sequence[Run]) -> str:
    """The metrics table of a list of runs, as aligned text; a run that is not ok has its status marked ``!``.

    Parameters
    ----------
    runs : sequence of Run
        Runs with a ``summary``.

    Returns
    -------
    str
        Header, rule and one line per run.
    """
    # The reduced-task columns only when some run has a reduced task.
    table = [c for c in _TABLE if not c[1].startswith(_OPTIONAL_KEYS) or any(c[1] in r.summary for r in runs)]
    rows = [[h for h, _, _ in table]]
    for run in runs:
        row = []
        for _, key, fmt in table:
            if key == "label":
                row.append(run.label)
            elif key == "status":
                row.append(run.status if run.ok else f"!{run.status}")
            else:
                row.append(_cell(fmt, run.summary.get(key)))
        rows.append(row)
    widths = [max(len(r[i]) for r in rows) for i in range(len(table))]
    lines = [
        "  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths, strict=True)))
        for r in rows
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _metrics_json(scenario, runs) -> dict:
    from .output.export import metrics_document

    start = {"q0": scenario.robot.q0, "note": scenario.robot.start_note}
    return metrics_document(runs, scenario.title, start=start)


def _check_out(out: Path) -> Path:
    """Refuse an ``--out`` that is not (and cannot become) a writable directory, before any work."""
    if out.exists() and not out.is_dir():
        raise ChaslesError(f"--out {out}: exists and is not a directory: give a directory")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise ChaslesError(f"--out {out}: {probe} is not a writable directory")
    return out


def _need_pictures() -> None:
    import importlib.util

    missing = [m for m in ("matplotlib", "plotly") if importlib.util.find_spec(m) is None]
    if missing:
        raise MissingExtraError(f"the pictures and report need {' and '.join(missing)}: pip install 'chasles[plot]'")


def write_outputs(out: Path, scenario, runs, pictures: bool = True, ros: bool = False) -> list[Path]:
    """Write metrics.json, trajectory.npz, trajectory.csv and (with ``pictures``) the PNGs and report.html.

    Through :func:`chasles.output.writer.write_run_outputs`: staged, then moved into ``out`` with
    ``metrics.json`` last (``"complete": true``); an earlier run's files are removed, never mixed in.

    Parameters
    ----------
    out : pathlib.Path
        Output directory (created).
    scenario : Scenario
        The scenario the runs came from.
    runs : list of Run
        The runs.
    pictures : bool
        Also draw path.png, errors.png, torques.png and report.html.
    ros : bool
        Also write each run's executed joint trajectory as ROS
        ``JointTrajectory``-shaped JSON, ``ros_trajectory_<k>.json`` (k: the
        run's position in the table).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from .output.writer import write_run_outputs

    metrics = strict_json(_metrics_json(scenario, runs))
    return write_run_outputs(out, scenario, runs, metrics, pictures=pictures, ros=ros)


def _bar(total: float, enabled: bool, initial: int = 0, **options):
    """The one progress bar (tqdm) on stderr, drawn only on a terminal and without ``--quiet``."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        disable=not (enabled and sys.stderr.isatty()),
        file=sys.stderr,
        dynamic_ncols=True,
        leave=False,
        **options,
    )


#: The bar of a scenario's runs: simulated seconds, so that it moves within a long run too.
_SECONDS_BAR = "{l_bar}{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}{postfix}]"


def _run_and_report(args, scenario, pictures: bool = True, demo: bool = False) -> int:
    from .scenario.run import compile_ahead, run_scenario, scenario_seconds

    out = _check_out(Path(args.out))
    if pictures:
        _need_pictures()
    compile_ahead(scenario)
    if scenario.robot.start_note and not args.quiet:
        print(f"chasles: {scenario.robot.start_note}", file=sys.stderr)
    with _bar(scenario_seconds(scenario), not args.quiet, bar_format=_SECONDS_BAR) as bar:

        def progress(run):
            bar.set_postfix_str(run.label[:40])

        def time_progress(seconds):
            bar.update(seconds - bar.n)

        runs = run_scenario(
            scenario,
            progress=progress,
            precheck=not args.no_precheck,
            time_progress=time_progress,
            notes=None if args.quiet else _print_note,
        )
    written = write_outputs(out, scenario, runs, pictures=pictures, ros=args.ros)
    if args.json:
        print(_dumps(_metrics_json(scenario, runs)))
    else:
        print(scenario.title)
        print(format_table(runs))
        for r in runs:
            if r.summary.get("segments"):
                print(
                    f"{r.label}: {r.summary['segments']} segments; worst {r.summary['worst_segment']!r} "
                    f"{r.summary['worst_segment_peak_mm']:.3g} mm; joins {r.summary['join_peak_mm']:.3g} mm "
                    f"(blends deviate {r.summary['blend_deviation_peak_mm']:.3g} mm from the corners); "
                    "per segment: segments.csv"
                )
            if hasattr(r.path, "binding"):  # a time-optimal path: its duration and the limit that binds
                print(f"{r.label}: timing {_timing_line(_timing_figures(r.path))}")
        if not args.quiet:
            print(f"\nwrote {', '.join(p.name for p in written)} to {out}/")
    failed = [r for r in runs if not r.ok]
    for r in failed:
        print(f"chasles: run '{r.label}' is not ok ({r.status}): {r.message}", file=sys.stderr)
    return 0 if demo or not failed else 1


# ---------------------------------------------------------------- commands
def cmd_demo(args) -> int:
    from .scenario.load import parse_scenario

    text = resources.files("chasles").joinpath("scenario/data/demo.toml").read_text()
    return _run_and_report(args, parse_scenario(text, source="<built-in demo>"), demo=True)


def cmd_run(args) -> int:
    from .scenario.load import load_scenario

    return _run_and_report(args, load_scenario(args.scenario))


def cmd_identify(args) -> int:
    from .scenario.build import bare_robot
    from .scenario.identification import identify_scenario
    from .scenario.load import load_scenario

    if args.robot == "franka":
        if not args.dry_run and not args.host:
            raise ChaslesError("give the arm's address with --host HOST (or rehearse with --dry-run)")
        scenario, options = _drive_scenario(Path(args.scenario))
        model = _franka_model(bare_robot(scenario.robot), options, Path(args.scenario), args.dry_run)
    elif args.host or args.dry_run:
        raise ChaslesError("--host and --dry-run are for --robot franka (the default identifies on the first plant)")
    else:
        scenario, model = load_scenario(args.scenario), None
    out = _check_out(Path(args.out))
    if not args.no_pictures:
        _need_pictures()
    if model is not None:
        found = _identify_on_franka(args, scenario, model, options, out)
        if found is None:
            return 1
    else:
        found = identify_scenario(scenario)
        model = bare_robot(scenario.robot)
    return _identify_report(args, out, scenario, found, model)


def _identify_report(args, out: Path, scenario, found, model) -> int:
    """Write an identification's files (through the writer), print its estimate; the exit code (0 ok, 1 not)."""
    from .output.writer import write_identification_outputs

    written = write_identification_outputs(out, scenario, found, model, found.limits, pictures=not args.no_pictures)
    e, run = found.estimate, found.result
    if args.json:
        record = json.loads((out / "payload.json").read_text())
        print(_dumps({"payload": record, "run": {"status": run.status, "message": run.message}}))
    elif not args.quiet:
        print(f"{scenario.title}: payload on {found.plant}")
        print(f"mass  {e.mass:.4f} +- {e.mass_std:.4f} kg")
        print(f"com   {np.round(e.com, 5).tolist()} +- {np.round(e.com_std, 5).tolist()} m (tool frame)")
        inertia = np.round(e.inertia, 6).tolist() if e.inertia_identified else "not identified (point mass)"
        print(f"inertia about the com  {inertia}")
        print(f"condition number {e.condition_number:.3g}, residual RMS {e.residual_rms.max():.3g} N m (largest joint)")
        print(f"wrote {', '.join(p.name for p in written)} to {out}/")
    if not run.ok:
        print(f"chasles: the excitation run is not ok ({run.status}): {run.message}", file=sys.stderr)
    return 0 if run.ok else 1


def _identify_on_franka(args, scenario, model, options, out: Path):
    """The ``[identify]`` excitation on the arm through the driver, and the fit of its ``tau_J``; None if stopped.

    Interrupted (Ctrl-C, SIGTERM) or stopped by an error in the loop, the arm stopped, the samples recorded so
    far are fitted and written (status ``"interrupted"`` or ``"loop_error"``), then the exception goes on.
    """
    from .hardware.franka import driver as franka
    from .hardware.franka.identification import excite, measured_run
    from .scenario.identification import Identification, design_excitation
    from .sim import identify

    spec = scenario.identify
    limits = franka.SafetyLimits(**_drive_limits(options, scenario.simulation))
    # Designed inside the drive's velocity limits (less [identify] margin): the watchdog stops at them.
    motion, shown = design_excitation(scenario, model, velocity=limits.velocity_fraction * model.velocity_limits)

    def fitted(result, tau_j, weighed):
        run = measured_run(result, tau_j)
        included = weighed if spec.gravity_in_torque == "auto" else spec.gravity_in_torque == "included"
        gravity = (0.0, 0.0, -9.81) if included else (0.0, 0.0, 0.0)
        estimate = identify.payload(model, run, friction=spec.friction, bandwidth=spec.bandwidth, gravity=gravity)
        return Identification(motion, run, run, estimate, result.plant, shown, gravity)

    try:
        with _sigterm_interrupts():
            result, tau_j, weighed = excite(
                model,
                motion,
                args.host,
                friction=bool(options["friction"]),
                limits=limits,
                dry_run=args.dry_run,
                **{k: options[k] for k in ("startup_speed", "model_rtol", "realtime") if options[k] is not None},
            )
    except BaseException as exc:
        if getattr(exc, "measured", None) is not None:
            stopped = cast("StoppedExcitation", exc)  # what excite() attached
            try:
                found = fitted(stopped.drive_result, stopped.measured, stopped.weighed)
            except ChaslesError as why:  # too few samples to fit: nothing to write
                print(
                    f"chasles: the {len(stopped.drive_result.t)} samples recorded cannot be fitted: {why}",
                    file=sys.stderr,
                )
            else:
                _identify_report(args, out, scenario, found, model)
        raise
    if not result.ok:
        print(f"chasles: the excitation on the arm stopped ({result.status}): {result.message}", file=sys.stderr)
        return None
    return fitted(result, tau_j, weighed)


def cmd_compare(args) -> int:
    from .scenario import laws
    from .scenario.load import load_scenario
    from .scenario.path_kinds import is_timed

    scenario = load_scenario(args.scenario)
    chosen = laws.compare_laws(scenario.path.kind, is_timed(scenario.path))
    return _run_and_report(args, scenario.with_controllers([{"law": x.name, "label": x.title} for x in chosen]))


def cmd_animate(args) -> int:
    from .output import plot
    from .scenario.load import load_scenario
    from .scenario.run import run_scenario

    scenario = load_scenario(args.scenario)
    if not args.run:  # the first controller on the first plant, unless runs are named
        scenario = dataclasses.replace(scenario, controllers=scenario.controllers[:1], plants=scenario.plants[:1])
    size = _size(args.size)
    if args.fps <= 0 or not math.isfinite(args.speed) or args.speed <= 0:
        raise ChaslesError(f"--fps {args.fps} and --speed {args.speed}: expected positive numbers")
    out = _check_out(Path(args.out))
    _need_pictures()
    runs = run_scenario(scenario, precheck=not args.no_precheck)
    labels = [r.label for r in runs]
    select = None if not args.run or args.run == ["all"] else args.run
    unknown = [x for x in select or [] if x not in labels]
    if unknown:
        raise ChaslesError(f"--run {unknown[0]!r}: no such run; the scenario's runs are {labels}")
    out.mkdir(parents=True, exist_ok=True)
    target = out / ("animation.mp4" if args.mp4 else "animation.gif")
    plot.animate(runs, target, fps=args.fps, speed=args.speed, select=select, layout=args.layout, size=size)
    chosen = [r for r in runs if select is None or r.label in select]
    if args.json:
        print(_dumps({"animation": str(target), "runs": [{"label": r.label, "status": r.status} for r in chosen]}))
    else:
        bad = [f"{r.label}: {r.status}" for r in chosen if not r.ok]
        print(f"wrote {target}" + (f" (not ok: {'; '.join(bad)})" if bad else ""))
    return 0 if all(r.ok for r in chosen) else 1


def _size(text):
    if text is None:
        return None
    try:
        w, h = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise ChaslesError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 1280x720") from None
    if w <= 0 or h <= 0:
        raise ChaslesError(f"--size {text!r}: expected positive pixel counts")
    return (w, h)


def cmd_warmup(args) -> int:
    from ._compiled import warmup

    def report(unit, seconds):
        if not args.quiet:
            print(f"chasles: {unit}: {seconds:.1f} s", file=sys.stderr)

    start = time.perf_counter()
    warmup.warm_all(args.unit or None, jobs=args.jobs, report=report)
    if not args.quiet:
        print(f"chasles: numba's cache is warm ({time.perf_counter() - start:.1f} s)", file=sys.stderr)
    return 0


def cmd_models(args) -> int:
    from .model import library as models

    rows = models.available()
    if args.json:
        print(_dumps([{"name": n, "source": s} for n, s in rows]))
        return 0
    width = max(len(n) for n, _ in rows)
    for name, source in rows:
        print(f"{name.ljust(width)}  {source}")
    return 0


def _inspect_scenario(args):
    """``chasles inspect SCENARIO [--find-start]``: its robot, the start and the path's smallest singular value."""
    from .scenario.build import build_robot
    from .scenario.load import load_scenario
    from .scenario.precheck import path_conditioning

    scenario = load_scenario(args.robot)
    robot = build_robot(scenario.robot)
    note = scenario.robot.start_note
    if args.find_start and not note:
        from .scenario.precheck import find_start, run_torque_limits, scenario_motions

        sim = scenario.simulation
        choice = find_start(
            robot,
            scenario_motions(scenario.robot, scenario.path, scenario.controllers),
            sim.duration,
            sim.control_period,
            given=scenario.robot.q0,
            sigma_threshold=sim.tolerance.sigma_min,
            torque_limits=run_torque_limits(sim, robot),
        )
        if not choice.found:
            raise ChaslesError(f"{args.robot}: --find-start: {choice.message}")
        scenario = dataclasses.replace(
            scenario,
            robot=dataclasses.replace(scenario.robot, q0=tuple(choice.q0.tolist())),  # type: ignore[union-attr]  # found
        )
        note = choice.message
    sigma, t = path_conditioning(scenario)
    extra = {"start": list(scenario.robot.q0), "start_note": note, "sigma_min_path": sigma, "sigma_min_path_t": t}
    return robot, {**extra, **_timing_info(scenario, robot), **_obstacle_info(scenario, robot)}


def _obstacle_info(scenario, robot) -> dict:
    """``{"obstacles": [...]}``: each ``[[obstacle]]`` table as checked, with its clearance at the start, m."""
    from .algorithms.obstacles import smallest_clearances

    if not scenario.obstacles:
        return {}
    at_start = smallest_clearances(robot, np.asarray(scenario.robot.q0, dtype=float), scenario.obstacles)
    out = []
    for ob, d in zip(scenario.obstacles, at_start, strict=True):
        if ob.kind == "plane":
            entry = {"kind": "plane", "point": ob.point.tolist(), "normal": ob.normal.tolist(), "radius": ob.radius}
        else:
            entry = {"kind": "sphere", "center": ob.center.tolist(), "radius": ob.radius, "link_radius": ob.link_radius}
        links = [[x[0], list(x[1])] if isinstance(x, tuple) else x for x in ob.links]
        out.append({**entry, "links": links, "clearance_at_start_m": float(d)})
    return {"obstacles": out}


def _print_obstacles(info) -> None:
    for k, ob in enumerate(info.get("obstacles", ())):
        where = (
            f"plane through {ob['point']} normal {np.round(ob['normal'], 4).tolist()}, link radius {ob['radius']:g} m"
            if ob["kind"] == "plane"
            else f"sphere at {ob['center']} radius {ob['radius']:g} m, link radius {ob['link_radius']:g} m"
        )
        print(f"obstacle[{k}]: {where}; links {ob['links']}; clearance at the start {ob['clearance_at_start_m']:.4g} m")


def _timing_info(scenario, robot) -> dict:
    """``{"timing": ...}`` of a time-optimal path: its duration, peaks and the share of the path each limit binds.

    A controller whose law takes its own joint path (not six joints, or a reduced task) has its own timing,
    under ``"timing_by_controller"`` (label -> the same figures, and the re-timing ``rounds``).
    """
    from .scenario.build import build_path
    from .scenario.law_timing import law_timed, law_timing
    from .scenario.path_kinds import TIME_OPTIMAL

    if dict(scenario.path.values).get("timing") != TIME_OPTIMAL:
        return {}
    own = [c for c in scenario.controllers if law_timed(c, scenario.path, robot.n)]
    out: dict = {}
    if len(own) < len(scenario.controllers) or not scenario.controllers:
        out["timing"] = _timing_figures(build_path(scenario.path, robot, scenario.robot.q0))
    if own:
        out["timing_by_controller"] = {}
        for c in own:
            path, rounds = law_timing(c, scenario.path, robot, scenario.robot.q0)
            out["timing_by_controller"][c.label] = {**_timing_figures(path), "rounds": len(rounds)}
    return out


def _timing_figures(path) -> dict:
    """A time-optimal path's kind, duration, peaks and the share of its intervals each limit binds."""
    from collections import Counter

    from .scenario.path_kinds import TIME_OPTIMAL

    share: Counter = Counter(path.binding)
    return {
        "kind": TIME_OPTIMAL,
        "duration": path.duration,
        "peaks": path.peaks,
        "binding": {k: v / len(path.binding) for k, v in share.most_common()},
    }


def _timing_line(tm: dict) -> str:
    binds = ", ".join(f"{k} {100 * v:.0f} %" for k, v in tm["binding"].items())
    return f"time-optimal, {tm['duration']:.4g} s; the limit that binds, share of the intervals: {binds}"


def _print_timing(info) -> None:
    if "timing" in info:
        print(f"timing: {_timing_line(info['timing'])}")
    for label, tm in info.get("timing_by_controller", {}).items():
        print(f"timing of {label!r} (along its law's joint path, {tm['rounds']} rounds): {_timing_line(tm)}")


def _joint_rows(robot) -> list[dict]:
    """One dict per joint for ``chasles inspect``: name, type, home screw, limits, effort, link mass."""
    masses = [] if robot.inertias is None else [float(N[3, 3]) for N in robot.inertias]
    columns = zip(
        robot.joint_names,
        robot.joint_types,
        robot.screws,
        robot.lower.tolist(),
        robot.upper.tolist(),
        robot.velocity_limits.tolist(),
        robot.effort_limits.tolist(),
        strict=True,
    )
    return [
        {
            "name": nm,
            "type": k,
            "screw": s.round(6).tolist(),
            "lower": lo,
            "upper": up,
            "velocity": ve,
            "effort": ef,
            "mass": masses[i] if masses else None,
        }
        for i, (nm, k, s, lo, up, ve, ef) in enumerate(columns)
    ]


def cmd_inspect(args) -> int:
    from .model import library as models

    extra = {}
    if args.robot.endswith(".toml"):
        robot, extra = _inspect_scenario(args)
    elif args.find_start:
        raise ChaslesError(f"--find-start: expected a scenario file (.toml), got {args.robot!r}")
    elif args.robot.endswith(".urdf"):
        from .errors import URDFError
        from .model.urdf import load_urdf

        try:
            robot = load_urdf(args.robot, tip_link=args.tip_link)
        except URDFError as exc:  # the loader's keyword is the command line's flag here
            raise URDFError(str(exc).replace("tip_link=", "--tip-link LINK")) from None
    else:
        try:
            robot = models.by_name(args.robot)
        except ValueError as exc:
            raise ChaslesError(str(exc)) from None
    sigma = float(robot.smallest_singular_value(np.zeros(robot.n)))
    info = {
        "name": robot.name,
        "source": robot.source,
        "joints": _joint_rows(robot),
        "home_pose": robot.home_pose.round(6).tolist(),
        "sigma_min_home": sigma,
        "configurations": {k: v.tolist() for k, v in robot.configurations.items()},
        **extra,
    }
    if args.json:
        print(_dumps(info))
        return 0
    print(f"{robot.name}: {robot.n} joints  ({robot.source})")
    w = max(5, *(len(n) for n in robot.joint_names))
    print(
        f"{'joint':<{w}} {'type':<9} {'screw (omega, v) at home':<52} {'limits rad|m':<20} {'effort':>8} {'mass kg':>8}"
    )
    for j in info["joints"]:
        screw = " ".join(f"{x:7.3f}" for x in j["screw"])
        lim = f"[{j['lower']:.3g}, {j['upper']:.3g}]"
        mass = f"{j['mass']:.3g}" if j["mass"] is not None else "-"
        print(f"{j['name']:<{w}} {j['type']:<9} {screw:<52} {lim:<20} {j['effort']:>8.3g} {mass:>8}")
    print("home pose M:")
    for row in robot.home_pose:
        print("  " + " ".join(f"{x:9.4f}" for x in row))
    print(f"smallest singular value of J at q = 0: {sigma:.4g}" + ("  (singular)" if sigma < 1e-3 else ""))
    if robot.configurations:
        print("named configurations: " + ", ".join(robot.configurations))
    if extra:
        print(extra["start_note"] or f"start: {np.round(extra['start'], 4).tolist()}")
        print(
            f"smallest singular value of the controlled rows of J along the path from the start: "
            f"{extra['sigma_min_path']:.4g} at t = {extra['sigma_min_path_t']:.4g} s"
        )
        _print_timing(extra)
        _print_obstacles(extra)
    return 0


def cmd_sweep(args) -> int:
    from .output import plot
    from .scenario.precheck import precheck_runs
    from .scenario.sweep import load_sweep, run_sweep

    sweep = load_sweep(args.sweep)
    out = _check_out(Path(args.out))
    if args.workers is not None and args.workers < 1:
        raise ChaslesError(f"--workers {args.workers}: expected a positive number of processes")
    if not args.no_precheck:
        precheck_runs([spec for _, spec in sweep.plan()], sweep.scenario.source)
    with _bar(len(sweep), not args.quiet) as bar:

        def progress(done, total, row):
            bar.n = done
            bar.set_postfix_str(f"{row['controller']} {row['payload_mass']:g} kg {row['control_rate']:g} Hz"[:44])
            bar.refresh()

        rows = run_sweep(
            sweep,
            out / "sweep.csv",
            workers=args.workers,
            scheduler=args.scheduler,
            progress=progress,
            batch=False if args.no_batch else None,
        )
    try:
        pictures = plot.plot_sweep(rows, out)
    except ImportError:
        pictures = []
        warnings.warn("matplotlib is not installed: no plots (pip install 'chasles[plot]')", stacklevel=1)
    failed = [r for r in rows if r["status"] != "ok"]
    if args.json:
        print(
            _dumps(
                {
                    "title": sweep.title,
                    "table": str(out / "sweep.csv"),
                    "runs": len(rows),
                    "not_ok": len(failed),
                    "statuses": {
                        s: sum(r["status"] == s for r in rows) for s in dict.fromkeys(r["status"] for r in rows)
                    },
                    "plots": [str(p) for p in pictures],
                    "failed": [
                        {k: r[k] for k in ("run_id", "controller", "payload_mass", "status", "message")} for r in failed
                    ],
                }
            )
        )
    elif not args.quiet:
        print(f"{sweep.title}: {len(rows)} runs, {len(failed)} not ok; table {out / 'sweep.csv'}")
        for p in pictures:
            print(f"  {p}")
        for r in failed[:10]:
            print(f"  !{r['status']} {r['run_id']} {r['controller']} {r['payload_mass']:g} kg: {r['message']}")
    return 1 if failed else 0


# ------------------------------------------------------- drive (real robots)
#: [drive] keys of a scenario that go to chasles.robots.franka.SafetyLimits.
def _workspace(v):
    """``[drive] workspace``: the box ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``, m, base frame."""
    from .caps import SCENARIO_MAX_DISTANCE
    from .scenario.fields import Invalid, vector

    if not isinstance(v, list) or len(v) != 2:
        raise Invalid(_workspace.expected)  # type: ignore[attr-defined]  # a function attribute
    corner = vector(3, maximum=SCENARIO_MAX_DISTANCE)
    lo, hi = corner(v[0]), corner(v[1])
    if not all(a < b for a, b in zip(lo, hi, strict=True)):
        raise Invalid(_workspace.expected)  # type: ignore[attr-defined]  # a function attribute
    return (lo, hi)


_workspace.expected = "[[xmin, ymin, zmin], [xmax, ymax, zmax]] with each min below its max, m"  # type: ignore[attr-defined]  # a function attribute


def _drive_fields() -> dict:
    """The keys of a drive scenario's ``[drive]`` table: start-up, model and the safety limits."""
    from .caps import PATH_MAX_SPEED, SCENARIO_MAX_DURATION
    from .scenario.fields import Field, boolean, choice, integer, number

    positive = Field(number(positive=True), default=None)
    seconds = Field(number(positive=True, maximum=SCENARIO_MAX_DURATION), default=None)
    return {
        "ramp": Field(
            number(nonnegative=True, maximum=SCENARIO_MAX_DURATION),
            default=0.3,
            doc="s: a constant-twist path starts from rest",
        ),
        "friction": Field(boolean(), default=None, doc="the law cancels the model's friction"),
        "armature": Field(number(nonnegative=True), default=0.0, doc="kg m^2 on every joint of the model"),
        "startup": Field(choice(("move", "refuse")), default=None, doc="move to the start, or refuse"),
        "start_tolerance": positive,
        "startup_speed": positive,
        "model_rtol": positive,
        "realtime": Field(boolean(), default=None),
        # franka.SafetyLimits
        "torque_rate": positive,
        "rate_lag": positive,
        "velocity_fraction": Field(number(positive=True, maximum=1.0), default=None),
        "position_margin": Field(number(nonnegative=True), default=None),
        "workspace": Field(_workspace, default=None),
        "workspace_margin": Field(number(nonnegative=True), default=None),
        "tool_speed": Field(number(positive=True, maximum=PATH_MAX_SPEED), default=None),
        "deadline": seconds,
        "max_consecutive_misses": Field(integer(minimum=1), default=None),
        "tracking_mm": Field(number(positive=True), default=None, doc="mm; default: tolerance.position_mm"),
        "tracking_deg": Field(number(positive=True, maximum=180.0), default=None, doc="deg; tolerance.orientation_deg"),
        "max_missing_states": Field(integer(minimum=1), default=None, doc="cycles without a state: arm lost"),
        "contact_force_max_N": Field(number(positive=True), default=None, doc="N; the arm's force estimate: stop"),
        "contact_torque_max_Nm": Field(number(positive=True), default=None, doc="N m about the tool point: stop"),
        "set_load": Field(boolean(), default=True, doc="set [robot] payload on the arm (setLoad) before moving"),
    }


_DRIVE_LIMITS = (
    "tracking_mm",
    "tracking_deg",
    "max_missing_states",
    "contact_force_max_N",
    "contact_torque_max_Nm",
    "torque_rate",
    "rate_lag",
    "velocity_fraction",
    "position_margin",
    "workspace",
    "workspace_margin",
    "tool_speed",
    "deadline",
    "max_consecutive_misses",
)
_DRIVE_OPTIONS = ("startup", "start_tolerance", "startup_speed", "model_rtol", "realtime")


def cmd_drive(args) -> int:
    """``chasles drive franka --host HOST SCENARIO.toml``: the scenario's first controller on the arm."""
    from .hardware.franka import driver as franka

    if not args.dry_run and not args.host:
        raise ChaslesError("give the arm's address with --host HOST (or rehearse with --dry-run)")
    scenario, spec, model, path, controller, limits, options = _drive_setup(Path(args.scenario), args.dry_run)
    out = _check_out(Path(args.out))
    if not args.no_pictures:
        _need_pictures()
    load = _drive_load(spec, options)
    try:
        with _sigterm_interrupts():
            result = franka.drive(
                controller,
                args.host,
                duration=spec.simulation.duration,
                q_start=np.asarray(spec.robot.q0, dtype=float),
                limits=franka.SafetyLimits(**limits),
                dry_run=args.dry_run,
                load=load,
                **{k: options[k] for k in _DRIVE_OPTIONS if options[k] is not None},
            )
    except (franka.ModelMismatchError, franka.StartupError) as exc:
        print(f"chasles: drive refused: {exc}", file=sys.stderr)
        return 2
    except BaseException as exc:
        # Ctrl-C, SIGTERM or an error in the loop, the arm stopped: keep the data, then exit as main decides
        result = getattr(exc, "drive_result", None)  # type: ignore[assignment]  # or None: checked below
        if result is not None:
            _drive_report(args, out, scenario, spec, model, path, result, load)
        raise
    return _drive_report(args, out, scenario, spec, model, path, result, load)


def _drive_load(spec, options) -> dict | None:
    """``[robot] payload`` as the arguments of the arm's ``setLoad`` (None without one or with ``set_load = false``)."""
    from .hardware.franka.load import arm_load

    if spec.robot.payload is None or not options["set_load"]:
        return None
    p = np.asarray(spec.robot.payload, dtype=float)
    return arm_load({"mass": p[0], "F_x_Cload": p[1:4], "load_inertia": p[4:].reshape(3, 3).flatten(order="F")})


def _drive_setup(source: Path, dry_run: bool):
    """The drive scenario's parts: scenario, first run, model, path, controller, SafetyLimits keywords, options."""
    from .hardware.franka import driver as franka
    from .scenario import build
    from .scenario.build import controller_path

    scenario, options = _drive_scenario(source)
    spec = scenario.runs()[0]
    model = _franka_model(build.build_robot(spec.robot), options, source, dry_run)
    q0 = np.asarray(spec.robot.q0, dtype=float)
    path = controller_path(spec.controller, spec.path, model, q0)  # a time-optimal one along the law's joint path
    if options["ramp"] > 0 and path.is_constant_twist:
        path = franka.ramp_in(path, options["ramp"])
    controller = build.build_controller(spec.controller, model, path)
    if options["friction"] is not None:
        controller.friction = options["friction"]  # type: ignore[attr-defined]  # every law of drive has it
    return scenario, spec, model, path, controller, _drive_limits(options, spec.simulation), options


def _drive_scenario(source: Path):
    """A drive scenario: a scenario (checked as one) plus a ``[drive]`` table; ``(scenario, options)``."""
    from .scenario.fields import check_table
    from .scenario.load import _load_toml, scenario_from_dict

    data, text = _load_toml(source)
    options = check_table(data.pop("drive", {}), _drive_fields(), "drive", str(source))
    return scenario_from_dict(data, str(source), source.parent, text), options


def _franka_model(model, options, source: Path, dry_run: bool):
    """``model`` with the ``[drive] armature``; refused unless a Franka's (or a dry run)."""
    if not model.name.lower().startswith(("fr3", "panda")) and not dry_run:
        raise ChaslesError(f"{source}: a Franka arm needs a Franka model (robot.model = 'fr3'), got {model.name!r}")
    return model.replace(armature=np.full(model.n, options["armature"]))


def _drive_limits(options, simulation) -> dict:
    """The SafetyLimits keywords of a ``[drive]`` table and the scenario's ``[simulation]``."""
    limits = {k: options[k] for k in _DRIVE_LIMITS if options[k] is not None}
    if "workspace" in limits:
        limits["workspace"] = np.array(limits["workspace"])
    # The tracking watchdog and the precheck default to the scenario's tolerances; its torque limits clip the
    # torque sent (with "robot" or "none" the arm's own limits do).
    tol, torque_limits = simulation.tolerance, simulation.torque_limits
    limits.setdefault("tracking_mm", tol.position_mm)
    limits.setdefault("tracking_deg", tol.orientation_deg)
    limits.setdefault("sigma_min", tol.sigma_min)
    for key in ("contact_force_max_N", "contact_torque_max_Nm"):  # the contact watchdog: a finite tolerance
        if np.isfinite(getattr(tol, key)):
            limits.setdefault(key, getattr(tol, key))
    if not isinstance(torque_limits, str):
        limits["saturation"] = np.asarray(torque_limits, dtype=float)
    return limits


@contextmanager
def _sigterm_interrupts():
    """SIGTERM raises :class:`chasles.hardware.franka.session.Terminated` (a KeyboardInterrupt) in the block."""
    import signal

    from .hardware.franka.session import Terminated

    def handler(signum, frame):
        raise Terminated("SIGTERM")

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave SIGTERM alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _drive_report(args, out: Path, scenario, spec, model, path, result, load=None) -> int:
    """Judge a drive run, write its files (through the one run writer), print its table; the exit code (0 ok, 1 not)."""
    from .scenario.spec import Run
    from .sim import metrics
    from .sim.verdict import judge

    stats = result.cycle_stats()
    summary = metrics.summary(result, path)
    verdict = judge(result, summary, model, spec.simulation.tolerance)
    summary.update(status=verdict.status, **{f"cycle_{k}": v for k, v in stats.items()})
    summary["tau_recorded"] = _DRIVE_TAU
    if load is not None:
        summary["arm_load"] = load  # what setLoad was sent before the move
    label = spec.controller.label
    run = Run(label, result, model, path, summary, label, result.plant, verdict.message, result.plant)
    written = write_outputs(out, scenario, [run], pictures=not args.no_pictures)
    line = (
        f"real time: {stats['cycles']} cycles, compute p50 {stats['p50_us']:.0f} us, p99 {stats['p99_us']:.0f} us, "
        f"worst {stats['worst_us']:.0f} us; {stats['deadline_misses']} over the {stats['deadline_us']:.0f} us "
        f"deadline; {stats['lost_cycles']} lost cycles; real-time factor {stats['realtime_factor']:.2f}"
    )
    if args.json:
        print(_dumps(_metrics_json(scenario, [run])))
    else:
        print(f"{scenario.title} ({result.plant})")
        print(format_table([run]))
        print(line)
        print(f"model check: {result.model_check.summary()}")
        if load is not None:
            print(
                f"load set on the arm (setLoad): {load['mass']:.4g} kg at {np.round(load['F_x_Cload'], 4).tolist()} m"
            )
        if not args.quiet:
            print(f"\nwrote {', '.join(p.name for p in written)} to {out}/")
    if not run.ok:
        print(f"chasles: drive run is not ok ({run.status}): {run.message}", file=sys.stderr)
    return 0 if run.ok else 1


#: What a drive run's ``tau`` is (metrics.json's ``tau_recorded``, trajectory.npz's ``tau_recorded``).
_DRIVE_TAU = "the torque sent to the arm, N m: gravity excluded (the arm adds its own), rate-limited and clipped"


def _add_drive_parser(sub, common) -> None:
    p = sub.add_parser(
        "drive",
        help="run a scenario's controller on a real arm (Franka, through pylibfranka)",
        parents=[common],
        description="Run the first controller of a scenario on a Franka arm at 1 kHz, with the safety limits of its "
        "[drive] table; --dry-run rehearses the same loop against chasles' own plant at real-time pace.",
        epilog="example:\n  chasles drive franka --host 172.16.0.2 examples/drive/fr3_helix.toml --out out/arm",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("robot", choices=["franka"], help="the kind of arm")
    p.add_argument("scenario", help="scenario TOML file (robot.model = 'fr3')")
    p.add_argument("--host", default=None, help="the arm's (or franka-sim's) address")
    p.add_argument("--out", default="chasles-out", help="output directory (default: ./chasles-out)")
    p.add_argument("--dry-run", action="store_true", help="rehearse against chasles' RigidBodyPlant, no arm")
    p.add_argument("--no-pictures", action="store_true", help="write metrics.json and trajectory.npz only")
    p.set_defaults(func=cmd_drive)


# ------------------------------------------------------------------- parser
def _parents() -> tuple[argparse.ArgumentParser, argparse.ArgumentParser]:
    """The options every command takes (``--quiet``, ``--json``, ``--debug``), and ``--no-precheck``."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--quiet", action="store_true", help="no progress bar or chatter")
    common.add_argument("--json", action="store_true", help="machine-readable output on stdout (strict JSON)")
    common.add_argument("--debug", action="store_true", help="show tracebacks")
    prechecked = argparse.ArgumentParser(add_help=False)
    prechecked.add_argument(
        "--no-precheck", action="store_true", help="run even if the path fails the inverse-kinematics precheck"
    )
    return common, prechecked


def _adder(sub, common):
    """``add(name, help, func, *parents)``: one subcommand with the common options and its example."""

    def add(name, help_, func, *parents):
        p = sub.add_parser(
            name,
            help=help_,
            parents=[common, *parents],
            description=help_,
            epilog=f"example:\n  {EXAMPLES[name]}",
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        p.set_defaults(func=func)
        return p

    return add


def _add_output(p, ros: bool = True) -> None:
    p.add_argument("--out", default="chasles-out", help="output directory (default: ./chasles-out)")
    if ros:
        p.add_argument("--ros", action="store_true", help="also write ROS JointTrajectory-shaped JSON per run")


def _add_animate_options(p) -> None:
    p.add_argument("--run", action="append", help="a run's label to draw (repeat; 'all': every run)")
    p.add_argument("--speed", type=float, default=1.0, help="run seconds per second of animation (1: real time)")
    p.add_argument("--fps", type=int, default=25, help="frames per second (default 25)")
    p.add_argument("--size", default=None, help="frame size WIDTHxHEIGHT in pixels")
    p.add_argument("--layout", choices=("side", "overlay"), default="side", help="runs side by side or overlaid")
    p.add_argument("--mp4", action="store_true", help="write animation.mp4 (needs ffmpeg) instead of a GIF")


def _add_scenario_commands(add, prechecked) -> None:
    """``demo``, and ``run``, ``compare`` and ``animate`` of a scenario file."""
    p = add(
        "demo",
        "PUMA 560 on a helix: geodesic laws vs computed torque, with and without an unknown payload",
        cmd_demo,
        prechecked,
    )
    _add_output(p)
    for name, help_, func in [
        ("run", "run the controllers of a scenario file", cmd_run),
        ("compare", "run every controller on a scenario and compare", cmd_compare),
        ("animate", "write an animation (GIF) of the arm following the path", cmd_animate),
    ]:
        p = add(name, help_, func, prechecked)
        p.add_argument("scenario", help="scenario TOML file")
        _add_output(p, ros=name != "animate")
        if name == "animate":
            _add_animate_options(p)


def _add_sweep_parser(add, prechecked) -> None:
    p = add(
        "sweep",
        "run every combination of a sweep file: controllers, payloads, model errors, rates",
        cmd_sweep,
        prechecked,
    )
    p.add_argument("sweep", help="sweep TOML file (a scenario plus a [sweep] table of lists)")
    p.add_argument("--out", default="chasles-out", help="output directory: sweep.csv (resumed, locked) and plots")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help="a Dask scheduler address, e.g. tcp://host:8786")
    p.add_argument(
        "--no-batch",
        action="store_true",
        help="run every run alone (as [sweep] batch = false): no compiled batches of chasles-plant runs",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``chasles``.

    Returns
    -------
    argparse.ArgumentParser
        With one subcommand per command.
    """
    parser = argparse.ArgumentParser(
        prog="chasles",
        description="Drive a robot's gripper along lines, circles and helices by geodesic feedback on SE(3).",
        epilog="examples:\n" + "\n".join(f"  {v}" for v in EXAMPLES.values()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"chasles {__version__}")
    common, prechecked = _parents()
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    add = _adder(sub, common)
    _add_scenario_commands(add, prechecked)
    add("models", "list the built-in robots and their sources", cmd_models)
    p = add("warmup", "compile the numerical kernels into numba's cache now (for an image or a CI cache)", cmd_warmup)
    p.add_argument(
        "unit",
        nargs="*",
        help="kernels, law, adaptive, adaptive_square, multicore, observer, contact, simulation (default: all; simulation is a part of kernels)",
    )
    p.add_argument("--jobs", type=int, default=None, help="processes at once (default: all cores)")
    p = add("inspect", "print a robot's joint screws, home pose, masses and limits", cmd_inspect)
    p.add_argument("robot", help="a built-in model name, a .urdf file or a scenario (.toml)")
    p.add_argument("--tip-link", default=None, help="tip link of a URDF robot")
    p.add_argument(
        "--find-start", action="store_true", help="scenario: search for a start from which the whole path passes"
    )
    _add_sweep_parser(add, prechecked)
    p = add("identify", "identify the payload: an optimised excitation on the first plant, payload.json", cmd_identify)
    p.add_argument("scenario", help="scenario TOML file; its [identify] table sets the excitation and the fit")
    p.add_argument(
        "--robot",
        choices=["plant", "franka"],
        default="plant",
        help="plant: the scenario's first [[plant]] (default); franka: a Franka arm through the driver "
        "(its [drive] table's limits and watchdogs, as chasles drive franka)",
    )
    p.add_argument("--host", default=None, help="--robot franka: the arm's (or franka-sim's) address")
    p.add_argument("--dry-run", action="store_true", help="--robot franka: rehearse against chasles' own plant")
    p.add_argument("--out", default="chasles-out", help="output directory for payload.json (default: ./chasles-out)")
    p.add_argument(
        "--no-pictures",
        action="store_true",
        help="write payload.json and metrics.json only (no identify.png, report.html)",
    )
    _add_drive_parser(sub, common)
    return parser


#: errno values of a write that failed because of the disk or the folder (full, read-only, not allowed).
_CANNOT_WRITE = frozenset(
    getattr(errno, n) for n in ("ENOSPC", "EDQUOT", "EROFS", "EACCES", "EPERM") if hasattr(errno, n)
)


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"chasles: warning: {category.__name__}: {' '.join(str(message).split())}\n"


def _print_note(note: str) -> None:
    """A note of the precheck, on stderr (``chasles run``)."""
    print(f"chasles: {note}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``chasles`` command; returns the exit code (see the module docstring).

    Parameters
    ----------
    argv : sequence of str, optional
        The command-line arguments after the program name; default
        ``sys.argv[1:]``.

    Returns
    -------
    int
        0, 1, 2, 130 or 141, as the module docstring's table says.
    """
    args = build_parser().parse_args(argv)
    if getattr(args, "quiet", False):
        os.environ["CHASLES_QUIET"] = "1"  # no "compiling the kernels" line either (chasles._jit_cache)
    previous = warnings.formatwarning
    warnings.formatwarning = _one_line_warning
    # Libraries' loggers (Dask's tracebacks when a scheduler is lost, asyncio, numba) only with --debug: chasles
    # itself reports through its messages and warnings, never through logging.
    logs = logging.root.manager.disable
    if not getattr(args, "debug", False):
        logging.disable(logging.CRITICAL)
    try:
        return args.func(args)
    except ChaslesError as exc:
        if args.debug:
            raise
        print(f"chasles: error: {' '.join(str(exc).splitlines())}", file=sys.stderr)
        return 2
    except InterruptedSweepError as exc:
        if args.debug:
            raise
        print(f"chasles: sweep interrupted: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        # The reader went away (`| head`): point stdout at /dev/null so the exit flush does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 141
    except KeyboardInterrupt:
        return 130
    except Exception as exc:
        if args.debug:
            raise
        if isinstance(exc, OSError) and exc.errno in _CANNOT_WRITE:  # the disk, not a bug: bad input, exit 2
            where = exc.filename or (f"--out {args.out}" if getattr(args, "out", None) else "a file")
            print(f"chasles: error: {where}: {exc.strerror} (refused by the disk or the folder)", file=sys.stderr)
            return 2
        print(
            f"chasles: internal error (a bug in chasles; please report it): {type(exc).__name__}: {exc}; "
            f"run again with --debug to see the traceback",
            file=sys.stderr,
        )
        return 1
    finally:
        warnings.formatwarning = previous
        logging.disable(logs)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
