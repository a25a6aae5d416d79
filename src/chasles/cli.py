"""The ``chasles`` command: a thin layer over the library.

Exit codes: 0 success, 2 bad input (one line, no traceback), 1 a run that
failed (a singular configuration, a joint limit, ...: the message says where
and when). ``--debug`` shows tracebacks.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np

from . import __version__

__all__ = ["main"]

EXAMPLES = {
    "demo": "chasles demo --out chasles-out",
    "run": "chasles run examples/helix.toml --out out/helix",
    "compare": "chasles compare examples/helix.toml --out out/compare",
    "animate": "chasles animate examples/helix.toml --out out/anim",
    "models": "chasles models",
    "inspect": "chasles inspect puma560",
    "sweep": "chasles sweep examples/sweep_small.toml --out out/sweep",
}

# Gains of every law when `compare` runs them all on a scenario.
_COMPARE_LAWS = [
    {"law": "geodesic", "label": "geodesic"},
    {"law": "stabilized", "label": "stabilized", "gain": 10.0},
    {"law": "tracking", "label": "screw tracking", "kp": 100.0, "kv": 20.0},
    {"law": "computed_torque", "label": "computed torque"},
    {"law": "inverse_dynamics", "label": "joint-space ID+PD", "kp": 100.0, "kv": 20.0},
    {"law": "task_space", "label": "task-space ID", "kp": 100.0, "kv": 20.0},
]

_TABLE = [
    ("run", "label", "{}"),
    ("status", "status", "{}"),
    ("pos rms mm", "position_rms_mm", "{:.3g}"),
    ("pos peak mm", "position_peak_mm", "{:.3g}"),
    ("ori rms deg", "orientation_rms_deg", "{:.3g}"),
    ("twist rms", "twist_rms", "{:.3g}"),
    ("tau rms N m", "torque_rms", "{:.3g}"),
    ("tau peak N m", "torque_peak", "{:.3g}"),
    ("us/step", "cost_per_step_us", "{:.0f}"),
]


class BadInput(Exception):
    """Bad command-line input: exit 2 with this message."""


class _Progress:
    """A one-line progress bar on stderr, only on a terminal."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.start = time.perf_counter()

    def __call__(self, done: int, total: int, label: str):
        if not self.enabled:
            return
        width = 30
        filled = int(width * done / max(total, 1))
        elapsed = time.perf_counter() - self.start
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} {elapsed:5.1f}s {label[:40]:<40}")
        if done == total:
            sys.stderr.write("\n")
        sys.stderr.flush()


# ------------------------------------------------------------------ output
def format_table(runs) -> str:
    """The metrics table of a list of runs, as aligned text."""
    rows = [[h for h, _, _ in _TABLE]]
    for run in runs:
        row = []
        for _, key, fmt in _TABLE:
            value = run.label if key == "label" else run.summary[key]
            row.append(fmt.format(value))
        rows.append(row)
    widths = [max(len(r[i]) for r in rows) for i in range(len(_TABLE))]
    lines = [
        "  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths, strict=True)))
        for r in rows
    ]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def _metrics_json(scenario, runs) -> dict:
    return {
        "title": scenario.title,
        "chasles_version": __version__,
        "runs": [
            {"label": r.label, "controller": r.controller, "plant": r.plant, "message": r.result.message, **r.summary}
            for r in runs
        ],
    }


def write_outputs(out: Path, scenario, runs, pictures: bool = True) -> list[Path]:
    """Write metrics.json, trajectory.npz and (with ``pictures``) the PNGs and report.html."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    (out / "metrics.json").write_text(json.dumps(_metrics_json(scenario, runs), indent=2))
    written.append(out / "metrics.json")
    arrays = {}
    for i, r in enumerate(runs):
        res = r.result
        for key in ("t", "q", "qd", "tau", "poses", "twists", "sigma_min"):
            arrays[f"run{i}_{key}"] = getattr(res, key)
    arrays["labels"] = np.array([r.label for r in runs])
    np.savez_compressed(out / "trajectory.npz", **arrays)
    written.append(out / "trajectory.npz")
    if pictures:
        from . import plot, report

        limits = runs[0].robot.effort_limits if runs else None
        plot.path_figure(runs, out / "path.png")
        plot.errors_figure(runs, out / "errors.png")
        plot.torques_figure(runs, out / "torques.png", limits=limits)
        report.write_html(out / "report.html", runs, scenario.text, scenario.title)
        written += [out / n for n in ("path.png", "errors.png", "torques.png", "report.html")]
    return written


def _demo_text() -> str:
    return resources.files("chasles").joinpath("scenarios/demo.toml").read_text()


def _run_and_report(args, scenario, pictures=True) -> int:
    from .scenario import run_scenario

    out = Path(args.out)
    progress = _Progress(not args.quiet)
    runs = run_scenario(scenario, progress=progress)
    written = write_outputs(out, scenario, runs, pictures=pictures)
    if args.json:
        print(json.dumps(_metrics_json(scenario, runs), indent=2))
    else:
        print(scenario.title)
        print(format_table(runs))
        if not args.quiet:
            print(f"\nwrote {', '.join(p.name for p in written)} to {out}/")
    failed = [r for r in runs if not r.result.ok]
    for r in failed:
        print(f"chasles: run '{r.label}' failed ({r.result.status}): {r.result.message}", file=sys.stderr)
    return 1 if failed else 0


# ---------------------------------------------------------------- commands
def cmd_demo(args) -> int:
    from .scenario import parse_scenario

    scenario = parse_scenario(_demo_text(), source="<built-in demo>")
    return _run_and_report(args, scenario)


def cmd_run(args) -> int:
    from .scenario import load_scenario

    return _run_and_report(args, load_scenario(args.scenario))


def cmd_compare(args) -> int:
    from .scenario import load_scenario

    scenario = load_scenario(args.scenario)
    kind = scenario.path["kind"]
    # The geodesic laws follow constant-twist screws; a timed pose-to-pose path is for the trackers.
    scenario.controllers = [
        dict(c) for c in _COMPARE_LAWS if not (kind == "pose_to_pose" and c["law"] in ("geodesic", "stabilized"))
    ]
    return _run_and_report(args, scenario)


def cmd_animate(args) -> int:
    from . import plot
    from .scenario import load_scenario, run_scenario

    scenario = load_scenario(args.scenario)
    scenario.controllers = scenario.controllers[:1]
    scenario.plants = scenario.plants[:1]
    runs = run_scenario(scenario, progress=_Progress(not args.quiet))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    target = out / "animation.gif"
    plot.animate(runs[0], target)
    print(f"wrote {target}")
    return 0 if runs[0].result.ok else 1


def cmd_models(args) -> int:
    from . import models

    rows = models.available()
    if args.json:
        print(json.dumps([{"name": n, "source": s} for n, s in rows], indent=2))
        return 0
    width = max(len(n) for n, _ in rows)
    for name, source in rows:
        print(f"{name.ljust(width)}  {source}")
    return 0


def cmd_inspect(args) -> int:
    from . import models

    if args.robot.endswith(".urdf"):
        from .urdf import load_urdf

        robot = load_urdf(args.robot, tip_link=args.tip_link)
    else:
        try:
            robot = models.by_name(args.robot)
        except ValueError as exc:
            raise BadInput(str(exc)) from None
    sigma = float(robot.smallest_singular_value(np.zeros(robot.n)))
    masses = [] if robot.inertias is None else [float(N[3, 3]) for N in robot.inertias]
    info = {
        "name": robot.name,
        "source": robot.source,
        "joints": [
            {
                "name": nm,
                "type": k,
                "screw": s.round(6).tolist(),
                "lower": lo,
                "upper": up,
                "effort": ef,
                "mass": masses[i] if masses else None,
            }
            for i, (nm, k, s, lo, up, ef) in enumerate(
                zip(
                    robot.joint_names,
                    robot.joint_types,
                    robot.screws,
                    robot.lower.tolist(),
                    robot.upper.tolist(),
                    robot.effort_limits.tolist(),
                    strict=True,
                )
            )
        ],
        "home_pose": robot.home_pose.round(6).tolist(),
        "sigma_min_home": sigma,
        "configurations": {k: v.tolist() for k, v in robot.configurations.items()},
    }
    if args.json:
        print(json.dumps(info, indent=2))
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
    return 0


def cmd_sweep(args) -> int:
    from .sweep import main_sweep

    return main_sweep(args.sweep, args.out, workers=args.workers, scheduler=args.scheduler, quiet=args.quiet)


# ------------------------------------------------------- drive (real robots)
#: [drive] keys of a scenario that go to chasles.robots.franka.SafetyLimits.
_DRIVE_LIMITS = (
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
#: Other [drive] keys: options of chasles.robots.franka.drive, and of the model and path.
_DRIVE_OPTIONS = ("startup", "start_tolerance", "startup_speed", "model_rtol", "realtime")


def cmd_drive(args) -> int:
    """``chasles drive franka --host HOST SCENARIO.toml``: the scenario's first controller on the arm."""
    import tomllib
    from types import SimpleNamespace

    from . import metrics
    from .robots import franka
    from .scenario import Run, build_controller, build_path, build_robot

    if not args.dry_run and not args.host:
        raise BadInput("give the arm's address with --host HOST (or rehearse with --dry-run)")
    source = Path(args.scenario)
    text = source.read_text()
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise BadInput(f"{source}: {exc}") from None
    try:
        robot_spec, path_spec = dict(data["robot"]), dict(data["path"])
        cspec = dict(data["controller"][0])
    except (KeyError, IndexError, TypeError):
        raise BadInput(f"{source}: a drive scenario needs [robot], [path] and one [[controller]]") from None
    options = dict(data.get("drive", {}))
    unknown = sorted(set(options) - {*_DRIVE_LIMITS, *_DRIVE_OPTIONS, "armature", "ramp", "friction"})
    if unknown:
        raise BadInput(f"{source}: unknown [drive] keys {unknown}")
    model = build_robot(robot_spec)
    if not model.name.lower().startswith(("fr3", "panda")) and not args.dry_run:
        raise BadInput(f"{source}: chasles drive franka needs a Franka model (robot.model = 'fr3'), got {model.name!r}")
    model = model.replace(armature=np.broadcast_to(np.asarray(options.get("armature", 0.0), float), (model.n,)).copy())
    if "q0" in robot_spec:
        q0 = np.asarray(robot_spec["q0"], dtype=float)
    else:
        start = robot_spec.get("start", "qr")
        if start not in model.configurations:
            raise BadInput(f"{source}: robot.start {start!r} is not one of {sorted(model.configurations)}")
        q0 = np.asarray(model.configurations[start], dtype=float)
    try:
        path = build_path(path_spec, model, q0)
        ramp = float(options.get("ramp", 0.3))
        if ramp > 0 and path.is_constant_twist:
            path = franka.ramp_in(path, ramp)
        controller = build_controller(cspec, model, path)
    except KeyError as exc:
        raise BadInput(f"{source}: missing key {exc}") from None
    if "friction" in options:
        controller.friction = bool(options["friction"])
    duration = float(data.get("simulation", {}).get("duration", getattr(path, "duration", np.inf)))
    limits = franka.SafetyLimits(**{k: options[k] for k in _DRIVE_LIMITS if k in options})
    try:
        result = franka.drive(
            controller,
            args.host,
            duration=duration,
            q_start=q0,
            limits=limits,
            dry_run=args.dry_run,
            **{k: options[k] for k in _DRIVE_OPTIONS if k in options},
        )
    except (franka.ModelMismatchError, franka.StartupError) as exc:
        print(f"chasles: drive refused: {exc}", file=sys.stderr)
        return 1
    stats = result.cycle_stats()
    label = cspec.get("label", cspec.get("law", "controller"))
    summary = {**metrics.summary(result, path), **{f"cycle_{k}": v for k, v in stats.items()}}
    run = Run(label, label, result.plant, result, model, path, summary)
    scenario = SimpleNamespace(title=data.get("title", source.stem), text=text)
    out = Path(args.out)
    written = write_outputs(out, scenario, [run], pictures=not args.no_pictures)
    line = (
        f"real time: {stats['cycles']} cycles, compute p50 {stats['p50_us']:.0f} us, p99 {stats['p99_us']:.0f} us, "
        f"worst {stats['worst_us']:.0f} us; {stats['deadline_misses']} over the {stats['deadline_us']:.0f} us "
        f"deadline; {stats['lost_cycles']} lost cycles; real-time factor {stats['realtime_factor']:.2f}"
    )
    if args.json:
        print(json.dumps(_metrics_json(scenario, [run]), indent=2))
    else:
        print(f"{scenario.title} ({result.plant})")
        print(format_table([run]))
        print(line)
        print(f"model check: {result.model_check.summary()}")
        if not args.quiet:
            print(f"\nwrote {', '.join(p.name for p in written)} to {out}/")
    if not result.ok:
        print(f"chasles: drive stopped ({result.status}): {result.message}", file=sys.stderr)
    return 0 if result.ok else 1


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
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="chasles",
        description="Drive a robot's gripper along lines, circles and helices by geodesic feedback on SE(3).",
        epilog="examples:\n" + "\n".join(f"  {v}" for v in EXAMPLES.values()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"chasles {__version__}")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--quiet", action="store_true", help="no progress bar or chatter")
    common.add_argument("--json", action="store_true", help="machine-readable output on stdout")
    common.add_argument("--debug", action="store_true", help="show tracebacks")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def add(name, help_, func):
        p = sub.add_parser(
            name,
            help=help_,
            parents=[common],
            description=help_,
            epilog=f"example:\n  {EXAMPLES[name]}",
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        p.set_defaults(func=func)
        return p

    p = add(
        "demo", "PUMA 560 on a helix: geodesic laws vs computed torque, with and without an unknown payload", cmd_demo
    )
    p.add_argument("--out", default="chasles-out", help="output directory (default: ./chasles-out)")
    for name, help_, func in [
        ("run", "run the controllers of a scenario file", cmd_run),
        ("compare", "run every controller on a scenario and compare", cmd_compare),
        ("animate", "write an animation (GIF) of the arm following the path", cmd_animate),
    ]:
        p = add(name, help_, func)
        p.add_argument("scenario", help="scenario TOML file")
        p.add_argument("--out", default="chasles-out", help="output directory (default: ./chasles-out)")
    add("models", "list the built-in robots and their sources", cmd_models)
    p = add("inspect", "print a robot's joint screws, home pose, masses and limits", cmd_inspect)
    p.add_argument("robot", help="a built-in model name or a .urdf file")
    p.add_argument("--tip-link", default=None, help="tip link of a URDF robot")
    p = add("sweep", "run every combination of a sweep file: controllers, payloads, model errors, rates", cmd_sweep)
    p.add_argument("sweep", help="sweep TOML file (a scenario plus a [sweep] table of lists)")
    p.add_argument("--out", default="chasles-out", help="output directory: sweep.csv (resumed) and plots")
    p.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    p.add_argument("--scheduler", default=None, help="a Dask scheduler address, e.g. tcp://host:8786")
    _add_drive_parser(sub, common)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``chasles`` command; returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        The command-line arguments after the program name; default
        ``sys.argv[1:]``.

    Returns
    -------
    int
        0 on success, 1 when a run did not finish ``ok``, 2 on bad input or a
        missing extra, 130 on interrupt.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (BadInput, ValueError, FileNotFoundError) as exc:
        if args.debug:
            raise
        print(f"chasles: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        if args.debug:
            raise
        print(f"chasles: error: {exc} (install the extras: pip install 'chasles[all]')", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
