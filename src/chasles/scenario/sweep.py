"""Sweeps: a scenario plus axes; plan the runs, run them, write one table row per run.

A sweep file is a scenario (:mod:`chasles.scenario`: ``[robot]``, ``[path]``,
``[simulation]``, optionally ``[[controller]]``) plus a ``[sweep]`` table whose
keys are lists; the sweep runs every combination of their values::

    [sweep]
    controllers = [{law = "stabilized", gain = 10.0}, {law = "tracking", kp = 100.0, kv = 20.0}]
    payload_mass = [0.0, 1.0, 2.0]                 # kg, unknown to the controllers
    payload_com = [[0.0, 0.0, 0.05]]               # m, tool frame
    parameters = ["model", "puma560_akb"]          # the plant's parameter set; "model": the model's own
    friction_scale = [1.0]                         # plant friction = model friction * scale
    control_rate = [250.0, 500.0, 1000.0]          # Hz (overrides simulation.control_rate)
    noise = [[0.0, 0.0], [1e-4, 1e-3]]             # sensor noise std: rad, rad/s
    torque_limits = ["robot"]                      # "robot", "none" or a list of n values (N m)
    seed = [0, 1]
    engine = ["chasles", "mujoco"]                 # the plant: chasles' own dynamics or MuJoCo

Every key is optional (an absent key keeps the scenario's value, or its
default); besides the lists, ``batch = false`` (a boolean, not an axis) turns
off the batched runs described below; ``controllers`` replaces the ``[[controller]]`` tables (give one or
the other); ``[[plant]]`` tables are not used (sweep the plant keys instead).
Each value is checked by the same field as the scenario key it stands for
(:mod:`chasles.scenario`), and named as ``sweep.<key>[<i>]``.

:meth:`Sweep.plan` lists the runs as :class:`~chasles.scenario.RunSpec`
with a stable ``run_id`` (a hash of the run's parameters and of a URDF's
content); :func:`run_sweep` runs them through :func:`chasles.build.execute`
— the builder of ``chasles run`` — on local processes
(:class:`concurrent.futures.ProcessPoolExecutor`), in this process, or on a
Dask cluster (``Client.get_executor()``), and appends each finished run to a
CSV table. A run that raises is a row with status ``"error"``; re-running a
sweep on the same table runs only the missing rows.

Batched runs: the runs on chasles' own plant (``engine = "chasles"``) without
sensor noise whose law compiles whole (:func:`chasles.batch.batchable`: the
geodesic, stabilised, accelerating and full-task screw-tracking laws) are run
many at a time by :func:`chasles.simulate_batch` (``keep="trajectories"``):
grouped by robot, duration and control period, in chunks (one chunk a job of
the executor, on one thread; in this process with ``workers=1``), each row
then measured and judged from :meth:`~chasles.batch.BatchResult.result` by
:func:`chasles.build.finish`, as :func:`~chasles.build.execute` does. A
batched row equals the row of the run alone to round-off (the batch's runs
are ``simulate``'s); only its timing columns differ in meaning:
``cost_per_step_us`` is empty (the compiled loop does not time single
controller calls) and ``wall_time_s`` is the run's own building and judging
plus its share (by samples) of its chunk's compiled loop. A chunk keeps
every sample of its runs (``(3 n + 1) * 8`` bytes a sample and run) until
they are judged: it holds at most :data:`BATCH_MEMORY` bytes divided by the
number of workers (and :data:`chasles.simulate.MAX_SAMPLES` samples), so the
chunks in flight hold at most that together. Anything else (MuJoCo, noise,
adaptive, baseline or reduced-task laws, a custom ``runner``), and any run of
a chunk that raises, runs alone through :func:`~chasles.build.execute`.
``batch = false`` in ``[sweep]``, or ``run_sweep(..., batch=False)``, runs
every run alone.

Safety of the table:

- a lock (``flock`` on ``<table>.lock``, released when the process ends,
  however it ends) keeps a second sweep off the same table: it refuses with
  :class:`~chasles.errors.SweepLockedError` (exit 2);
- each row is appended in one write; a last row cut short (a killed sweep) is
  dropped on reading; the table is rewritten in grid order through a unique
  temporary file and an atomic rename, with the mode the umask gives
  (``0666 & ~umask``, as any new file);
- a table that is not one (binary, not UTF-8, other columns) is refused with
  :class:`~chasles.errors.ScenarioError`, its content never echoed; a table
  that cannot be written (a full disk) is an
  :class:`~chasles.errors.OutputError` naming it (both exit 2; the finished
  rows stay);
- an unreachable Dask scheduler is refused before anything is written
  (:class:`~chasles.errors.ArgumentError`, exit 2);
- worker processes end when the sweep's process dies (``PR_SET_PDEATHSIG`` on
  Linux, and a watchdog on the parent's pid everywhere);
- a worker or Dask scheduler lost during the sweep stops it with
  :class:`~chasles.errors.InterruptedSweepError`; the finished rows stay and a
  rerun resumes.

Examples
--------
>>> sweep = parse_sweep('''
... [robot]
... model = "puma560"
... [path]
... kind = "helix"
... point = [0.0, 0.0, -0.1]
... axis = [1.0, 0.0, 0.0]
... pitch = 0.02
... rate = 0.5
... [simulation]
... duration = 0.01
... [sweep]
... controllers = [{law = "stabilized"}, {law = "computed_torque"}]
... payload_mass = [0.0, 2.0]
... ''')
>>> len(sweep), [(r.controller.law, r.plant.payload_mass) for _, r in sweep.plan()][:2]
(4, [('stabilized', 0.0), ('stabilized', 2.0)])
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import itertools
import json
import math
import os
import secrets
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._docstrings import fill
from ..errors import (
    ArgumentError,
    InterruptedSweepError,
    MissingExtraError,
    OutputError,
    ScenarioError,
    SweepLockedError,
)
from .fields import check_table, fail
from .load import (
    Scenario,
    _check_simulation,
    _parse_controllers,
    _parse_robot_and_path,
    _parse_simulation,
    _parse_title,
    _parse_toml,
    _plant_fields,
    _program_of,
    _read_file,
    _simulation_fields,
)
from .spec import PlantSpec, RunSpec

__all__ = [
    "BATCH_MEMORY",
    "COLUMNS",
    "METRICS",
    "SWEEP_KEYS",
    "Sweep",
    "batch_rows",
    "load_sweep",
    "parse_sweep",
    "read_table",
    "run_row",
    "run_sweep",
    "sweep_from_dict",
]

#: Bytes of kept trajectories that the batched chunks in flight hold together, at most (about; see above).
BATCH_MEMORY = 400_000_000

_PLANT_AXES = ("payload_mass", "payload_com", "parameters", "friction_scale", "engine")
_SIM_AXES = ("control_rate", "noise", "torque_limits", "seed")
#: The keys of a ``[sweep]`` table, each a list of values, in grid order (the first outermost).
SWEEP_KEYS = ("controllers", *_PLANT_AXES, *_SIM_AXES)

#: The metrics of a row: :func:`chasles.metrics.summary`'s keys but ``status``, and the run's counts.
METRICS = (
    "position_rms_mm",
    "position_peak_mm",
    "orientation_rms_deg",
    "orientation_peak_deg",
    "twist_rms",
    "twist_peak",
    "axis_distance_rms_mm",
    "torque_rms",
    "torque_peak",
    "sigma_min",
    "saturated_fraction",
    "saturated_samples",
    "damped_steps",
    "velocity_ratio",
    "cost_per_step_us",
    "final_position_mm",
    "final_orientation_deg",
    "duration",
)
_PARAMETER_COLUMNS = (
    "robot",
    "controller",
    "law",
    "payload_mass",
    "payload_com",
    "parameters",
    "friction_scale",
    "engine",
    "control_rate",
    "noise_q",
    "noise_qd",
    "torque_limits",
    "seed",
)
#: The columns of a sweep table, in order. ``payload_com`` and ``torque_limits`` are JSON text (a list,
#: or ``"robot"``/``"none"``); ``status`` is the verdict (:mod:`chasles.verdict`, or ``"error"`` for a run
#: that raised); ``duration`` the simulated time reached, s; ``plant`` the plant as built, with its step;
#: ``wall_time_s`` the wall time of the whole run (a batched run: its building and judging plus its share of
#: its chunk's compiled loop, whose ``cost_per_step_us`` is empty). An empty cell is a value that does not exist
#: (NaN).
COLUMNS = ("run_id", *_PARAMETER_COLUMNS, "status", "message", *METRICS, "plant", "wall_time_s")
_FLOAT_COLUMNS = {"payload_mass", "friction_scale", "control_rate", "noise_q", "noise_qd", *METRICS, "wall_time_s"}
_INT_COLUMNS = {"seed", "saturated_samples", "damped_steps"}


# ------------------------------------------------------------------ the plan
@dataclass(frozen=True)
class Sweep:
    """A validated sweep: a base scenario and the values of each axis.

    Attributes
    ----------
    scenario : Scenario
        The base: robot, path, controllers (the ``controllers`` axis) and
        simulation; its one plant is the default :class:`PlantSpec`.
    axes : tuple of (str, tuple)
        Every key of :data:`SWEEP_KEYS` -> its checked values (a key the file
        does not sweep holds the one base value).
    batch : bool
        Run the runs that can run compiled many at a time
        (:func:`chasles.simulate_batch`; ``[sweep] batch``, default true).
    """

    scenario: Scenario
    axes: tuple
    batch: bool = True

    @property
    def title(self) -> str:
        """The sweep's title."""
        return self.scenario.title

    def __len__(self) -> int:
        return math.prod(len(v) for _, v in self.axes)

    def plan(self) -> list[tuple[str, RunSpec]]:
        """Every run of the grid, in grid order (controllers outermost), with its run id.

        Returns
        -------
        list of (str, RunSpec)
            ``(run_id, spec)``: the id is 16 hex digits of a SHA-1 of the
            run's parameters (a URDF robot by its file's content, not its
            location).
        """
        base = self.scenario
        out = []
        keys = [k for k, _ in self.axes]
        for combo in itertools.product(*(v for _, v in self.axes)):
            values = dict(zip(keys, combo, strict=True))
            controller = values["controllers"]
            plant = PlantSpec("sweep", **{k: values[k] for k in _PLANT_AXES})
            sim = dataclasses.replace(base.simulation, **{k: values[k] for k in _SIM_AXES})
            spec = RunSpec(controller.label, base.robot, base.path, controller, plant, sim, obstacles=base.obstacles)
            out.append((_run_id(spec), spec))
        return out


def _run_id(spec: RunSpec) -> str:
    identity = dataclasses.asdict(spec)
    identity.pop("label")
    if not spec.obstacles:  # the ids of the runs without obstacles stay those they had before obstacles existed
        identity.pop("obstacles")
    identity["plant"].pop("label")
    # Runs without a scene or wrench limits keep the ids of earlier versions (a sweep's table resumes).
    if identity["plant"].get("scene") is None:
        identity["plant"].pop("scene", None)
    options = identity["controller"]["options"]  # a law without limits: the options it had before limits existed
    identity["controller"]["options"] = type(options)(kv for kv in options if tuple(kv) != ("limits", None))
    tolerance = identity["simulation"]["tolerance"]
    for key in ("contact_force_max_N", "contact_torque_max_Nm"):
        if tolerance.get(key) == math.inf:
            tolerance.pop(key)
    if spec.robot.urdf is not None:  # the file's content, not where it lies
        identity["robot"]["urdf"] = "sha1:" + spec.robot.urdf_sha1  # type: ignore[operator]  # set with urdf
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def load_sweep(path: str | os.PathLike[str]) -> Sweep:
    """Read and validate a sweep file (as :func:`chasles.scenario.load_scenario` reads a scenario).

    Parameters
    ----------
    path : str or pathlib.Path
        The sweep's TOML file; relative names in it are resolved against its directory.

    Returns
    -------
    Sweep
        The validated sweep; a bad file raises :class:`~chasles.errors.ScenarioError` naming the key.
    """
    return _read_file(path, "sweep", sweep_from_dict)


@fill
def parse_sweep(text: str, source: str = "<sweep>", base_dir: str | os.PathLike[str] | None = None) -> Sweep:
    """Validate a sweep given as TOML text (as :func:`chasles.scenario.parse_scenario` does a scenario).

    %(params_toml_text)s

    Returns
    -------
    Sweep
        The validated sweep.
    """
    return sweep_from_dict(_parse_toml(text, source), source=source, base_dir=base_dir, text=text)


@fill
def sweep_from_dict(
    data: dict, source: str = "<sweep>", base_dir: str | os.PathLike[str] | None = None, text: str = ""
) -> Sweep:
    """Validate a sweep given as plain data (the tables of a sweep file as dicts).

    Parameters
    ----------
    data : dict
        The tables: ``robot``, ``path``, ``simulation``, ``sweep`` and
        optionally ``controller`` (a list of dicts) and ``title``.
    %(source_base_dir_text)s

    Returns
    -------
    Sweep
        The validated sweep.

    Raises
    ------
    ScenarioError
        If any key or value is invalid; the message names the key.
    """
    base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    _check_top_keys(data, source)
    data = dict(data)
    sw, batch = _sweep_table(data.pop("sweep", None), source)
    robot, model, path = _parse_robot_and_path(data, source, base_dir)
    controllers = _sweep_controllers(sw, data, source, path)
    sim = _parse_simulation(data.get("simulation", {}), source, model.n, _program_of(path, model, robot))
    axes = _sweep_axes(sw, controllers, sim, model.n, source)
    title = _parse_title(data, source, f"sweep: {model.name}: {path.kind}")
    scenario = Scenario(title, robot, path, controllers, (PlantSpec(),), sim, source, base_dir, text)
    return Sweep(scenario, tuple(axes), batch)


def _check_top_keys(data, source: str) -> None:
    """A sweep file's tables: a scenario's but ``[[plant]]`` (the plant is swept), and ``[sweep]``."""
    if isinstance(data, dict) and "plant" in data:
        raise ScenarioError(
            f"{source}: [[plant]] is not used in a sweep: sweep the plant with "
            + ", ".join(f"sweep.{k}" for k in _PLANT_AXES)
        )
    check_table(data, {}, "", source, extra=("controller", "limits", "path", "robot", "simulation", "sweep", "title"))


def _sweep_table(sw, source: str) -> tuple[dict, bool]:
    """The ``[sweep]`` table: its lists (every key known, every value a non-empty list) and ``batch``."""
    if sw is None:
        raise ScenarioError(
            f"{source}: the [sweep] table is missing: expected lists under keys {', '.join(SWEEP_KEYS)}"
        )
    if not isinstance(sw, dict):
        fail(source, "sweep", sw, "a table")
    sw = dict(sw)
    batch = sw.pop("batch", True)
    if not isinstance(batch, bool):
        fail(source, "sweep.batch", batch, "true or false")
    for key, values in sw.items():
        if key not in SWEEP_KEYS:
            raise ScenarioError(f"{source}: unknown key sweep.{key}; allowed: {', '.join(SWEEP_KEYS)}, batch")
        if not isinstance(values, list) or not values:
            fail(source, f"sweep.{key}", values, "a non-empty list of values")
    return sw, batch


def _sweep_controllers(sw: dict, data: dict, source: str, path) -> tuple:
    """The controllers: ``sweep.controllers`` or the ``[[controller]]`` tables (one or the other)."""
    if "controllers" in sw and "controller" in data:
        raise ScenarioError(f"{source}: give the controllers as [[controller]] or as sweep.controllers, not both")
    if "controllers" in sw:
        return _parse_controllers(sw["controllers"], "sweep.controllers", source, path)
    if "controller" in data:
        return _parse_controllers(data["controller"], "controller", source, path)
    raise ScenarioError(f"{source}: no [[controller]] given (or sweep.controllers)")


def _sweep_axes(sw: dict, controllers: tuple, sim, n: int, source: str) -> list:
    """Every axis of :data:`SWEEP_KEYS` -> its values, each checked by its scenario key's field (one base value
    for a key the file does not sweep)."""
    fields = {**_plant_fields(n), **_simulation_fields(n)}
    defaults = PlantSpec()
    axes = [("controllers", controllers)]
    for key in SWEEP_KEYS[1:]:
        if key not in sw:
            axes.append((key, (getattr(defaults if key in _PLANT_AXES else sim, key),)))
            continue
        values = tuple(fields[key].check(v, f"sweep.{key}[{i}]", source) for i, v in enumerate(sw[key]))
        if key == "control_rate":
            for i, v in enumerate(values):
                _check_simulation(dataclasses.replace(sim, control_rate=v), source, f"sweep.control_rate[{i}]")
        if len(set(values)) != len(values):
            dup = next(v for v in values if values.count(v) > 1)
            raise ScenarioError(f"{source}: sweep.{key} lists {dup!r} more than once: expected distinct values")
        axes.append((key, values))
    return axes


# ------------------------------------------------------------------ one run
def _parameter_row(run_id: str, spec: RunSpec) -> dict:
    p, s, c = spec.plant, spec.simulation, spec.controller
    lim = s.torque_limits
    return {
        "run_id": run_id,
        "robot": spec.robot.label,
        "controller": c.label,
        "law": c.law,
        "payload_mass": p.payload_mass,
        "payload_com": json.dumps(list(p.payload_com)),
        "parameters": p.parameters,
        "friction_scale": p.friction_scale,
        "engine": p.engine,
        "control_rate": s.control_rate,
        "noise_q": s.noise[0],
        "noise_qd": s.noise[1],
        "torque_limits": lim if isinstance(lim, str) else json.dumps(list(lim)),  # type: ignore[arg-type]  # a tuple
        "seed": s.seed,
    }


def run_row(job: tuple[str, RunSpec]) -> dict:
    """Run one planned run through :func:`chasles.build.execute` and make its table row.

    Parameters
    ----------
    job : (str, RunSpec)
        An entry of :meth:`Sweep.plan`.

    Returns
    -------
    dict
        The row: every key of :data:`COLUMNS`.
    """
    from .build import execute

    return _row(job, execute(job[1]))


def _row(job, run) -> dict:
    row = _parameter_row(*job)
    row.update(status=run.status, message=run.message, plant=run.plant_description)
    row.update({k: run.summary[k] for k in METRICS})
    row["wall_time_s"] = run.summary["wall_time_s"]
    return row


# ------------------------------------------------------------------ batched runs
def _batch_ready(prepared) -> bool:
    """Whether a prepared run can run in :func:`chasles.simulate_batch`: chasles' RK4 plant, no noise, a compiled law."""
    from ..sim.batch import batchable
    from ..sim.plants import RigidBodyPlant

    o = prepared.options
    return (
        isinstance(prepared.plant, RigidBodyPlant)
        and prepared.plant.integrator == "rk4"
        and o["noise"] is None
        and o["control_period"] is not None
        and batchable(prepared.controller) is None
    )


def _limits(prepared):
    """The run's torque limits as :func:`chasles.simulate` applies them, shape (n,) (inf: none)."""
    import numpy as np

    value = prepared.options["torque_limits"]
    n = prepared.plant.robot.n
    if value is None:
        return np.full(n, np.inf)
    if isinstance(value, str):  # "robot"
        return np.asarray(prepared.plant.robot.effort_limits, dtype=float)
    return np.broadcast_to(np.asarray(value, dtype=float), (n,))


class _SharedPath:
    """A path whose ``pose(t)`` and ``twist(t)`` are remembered: a chunk's runs on one motion judge from one copy.

    The same values as the path's own (each is its call, made once); anything else is the path's.
    """

    def __init__(self, path):
        self._path, self._poses, self._twists = path, {}, {}

    def pose(self, t):
        value = self._poses.get(t)
        if value is None:
            value = self._poses[t] = self._path.pose(t)
        return value.copy()

    def twist(self, t):
        value = self._twists.get(t)
        if value is None:
            value = self._twists[t] = self._path.twist(t)
        return value.copy()

    def __getattr__(self, name):
        return getattr(self._path, name)


def batch_rows(jobs: Any, threads: int = 1) -> list[dict]:
    """The rows of several planned runs, those that can run compiled in one :func:`chasles.simulate_batch`.

    Parameters
    ----------
    jobs : list of (str, RunSpec)
        Entries of :meth:`Sweep.plan` of one robot, duration and control period.
    threads : int
        Threads of the compiled loop.

    Returns
    -------
    list of dict
        One row per job, in order, each as :func:`run_row` makes it (to
        round-off; see the module docstring for the timing columns). A job
        that cannot run in the batch, and every job of a batch that raises,
        runs alone through :func:`run_row` (a run that raises there: an
        ``"error"`` row).
    """
    import numpy as np

    from ..sim.batch import simulate_batch
    from .build import finish, prepare

    rows: list[dict | None] = [None] * len(jobs)
    own = [0.0] * len(jobs)  # each run's own building (and then judging) time, s
    groups: dict[bool, list] = {}  # stop_at_velocity_limits -> [(index, prepared)]
    for i, job in enumerate(jobs):
        started = time.perf_counter()
        try:
            p = prepare(job[1])
            ready = _batch_ready(p)
        except Exception:
            ready = False
        if not ready:
            rows[i] = _safe_run(run_row, job)
            continue
        own[i] = time.perf_counter() - started
        groups.setdefault(p.options["stop_at_velocity_limits"], []).append((i, p))
    for stop_at_speed, group in groups.items():
        first = group[0][1].options
        try:
            out = simulate_batch(
                [p.plant for _, p in group],
                [p.controller for _, p in group],
                np.array([p.q0 for _, p in group]),
                np.array([p.qd0 for _, p in group]),
                first["duration"],
                control_period=first["control_period"],
                torque_limits=np.array([_limits(p) for _, p in group]),
                keep="trajectories",
                stop_at_velocity_limits=stop_at_speed,
                threads=threads,
            )
        except Exception:  # refused or failed as a batch: each run alone
            for i, _ in group:
                rows[i] = _safe_run(run_row, jobs[i])
            continue
        share = out.wall_time / max(1, int(np.sum(out.samples)))
        shared: dict[
            tuple, _SharedPath
        ] = {}  # the runs of one law on one path and robot (payloads, plants) share its values
        for k, (i, p) in enumerate(group):
            started = time.perf_counter()
            try:
                spec = p.spec
                path = shared.setdefault((spec.robot, spec.path, spec.controller), _SharedPath(p.path))
                run = finish(dataclasses.replace(p, path=path), out.result(k), wall_time=0.0)
                run.summary["wall_time_s"] = own[i] + share * int(out.samples[k]) + time.perf_counter() - started
                rows[i] = _row(jobs[i], run)
            except Exception:
                rows[i] = _safe_run(run_row, jobs[i])
    return rows  # type: ignore[return-value]  # every row filled above


def _safe_batch(jobs, threads) -> list[dict]:
    """:func:`batch_rows`, or each job alone if it raises (it should not)."""
    try:
        return batch_rows(jobs, threads)
    except Exception:
        return [_safe_run(run_row, job) for job in jobs]


def _plan_units(todo, batch: bool, concurrency: int) -> list:
    """The executor's units of work, in grid order: ``("one", job)`` or ``("batch", [jobs])``."""
    from ..sim.closed_loop import MAX_SAMPLES, _whole_periods

    if not batch:
        return [("one", job) for job in todo]
    probed = {}  # (robot, path, controller, torque limits) -> n if the law compiles, else None

    def joints(spec):
        key = (spec.robot, spec.path, spec.controller, spec.simulation.torque_limits)
        if key not in probed:
            from .build import prepare

            try:  # the law and its path decide; the plant (chasles', by the caller) does not
                p = prepare(spec)
                probed[key] = p.model.n if _batch_ready(p) else None
            except Exception:
                probed[key] = None
        return probed[key]

    groups: dict = {}
    units: list = []
    for index, job in enumerate(todo):
        spec = job[1]
        sim = spec.simulation
        n = joints(spec) if spec.plant.engine == "chasles" and not any(sim.noise) else None
        if n is None:
            units.append((index, ("one", job)))
            continue
        groups.setdefault((spec.robot, sim.duration, sim.control_period, n), []).append((index, job))
    for (_, duration, period, n), members in groups.items():
        samples = _whole_periods(duration, period) + 1
        per_run = samples * ((3 * n + 1) * 8 + 1)  # q, qd, tau, the saturation flag
        size = max(1, min(BATCH_MEMORY // (concurrency * per_run), MAX_SAMPLES // samples))
        if concurrency > 1:  # enough chunks to keep every worker busy, of up to 8 runs at least
            m = len(members)
            size = min(size, max(math.ceil(m / (2 * concurrency)), min(8, math.ceil(m / concurrency))))
        for k in range(0, len(members), size):
            chunk = [job for _, job in members[k : k + size]]
            units.append((members[k][0], ("batch", chunk) if len(chunk) > 1 else ("one", chunk[0])))
    units.sort(key=lambda u: u[0])
    return [u for _, u in units]


def _safe_run(runner, job) -> dict:
    """``runner(job)``, or the row of a run that raised (status ``"error"``)."""
    started = time.perf_counter()
    try:
        return runner(job)
    except Exception as exc:  # a failed run is a row, never a lost sweep
        row = _parameter_row(*job)
        row.update(dict.fromkeys(METRICS, math.nan), status="error", message=f"{type(exc).__name__}: {exc}")
        row.update(plant="", wall_time_s=time.perf_counter() - started)
        return row


# ------------------------------------------------------------------ the table
def _cell(value) -> str:
    if isinstance(value, float):
        return "" if not math.isfinite(value) else repr(value)
    return str(value)


def _line(row: dict) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerow([_cell(row[k]) for k in COLUMNS])
    return buf.getvalue()


def _typed(raw: dict) -> dict:
    row: dict[str, Any] = {}
    for key in COLUMNS:
        v = raw.get(key) or ""
        if key in _INT_COLUMNS and v != "" and float(v).is_integer():
            row[key] = int(float(v))
        elif key in _FLOAT_COLUMNS:
            row[key] = float(v) if v != "" else math.nan
        else:
            row[key] = v
    return row


def _not_a_table(path: Path, why: str) -> ScenarioError:
    return ScenarioError(
        f"{path}: not a sweep table of this version ({why}); expected a CSV whose header is the "
        f"{len(COLUMNS)} columns {COLUMNS[0]},{COLUMNS[1]},...,{COLUMNS[-1]}: give another output folder or "
        "remove the file"
    )


def _read_raw(path: Path) -> list[dict]:
    """The complete rows of a table, as strings; a file that is not a table refused without echoing it."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise OutputError(f"{path}: cannot read the sweep table: {exc.strerror or type(exc).__name__}") from None
    nul = data.find(b"\0")
    if nul >= 0:
        raise _not_a_table(path, f"a binary file: a NUL byte at byte {nul}")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _not_a_table(path, f"not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    if not text:
        return []
    complete = text if text.endswith("\n") else text[: text.rfind("\n") + 1]  # a row cut short: not done
    try:
        reader = csv.DictReader(io.StringIO(complete))
        if reader.fieldnames is None:
            return []
        if tuple(reader.fieldnames) != COLUMNS:
            raise _not_a_table(path, f"its header has {len(reader.fieldnames)} other columns")
        return [r for r in reader if None not in r and None not in r.values() and r.get("wall_time_s")]
    except csv.Error as exc:
        raise _not_a_table(path, f"not CSV: {exc}") from None


def read_table(path: str | os.PathLike[str]) -> list[dict]:
    """The rows of a sweep table: floats as floats (an empty cell is NaN), counts and ``seed`` as ints.

    Parameters
    ----------
    path : str or pathlib.Path
        A CSV written by :func:`run_sweep`.

    Returns
    -------
    list of dict
        One dict per row, keys :data:`COLUMNS`, in file order.
    """
    return [_typed(r) for r in _read_raw(Path(path))]


def _write_atomic(path: Path, rows) -> None:
    """Write the whole table (rows as read by :func:`_read_raw`) through a unique temporary file and a rename.

    The temporary file is created with mode ``0666`` less the umask (as ``open`` would), not ``mkstemp``'s
    ``0600``: the table keeps the mode any file of the user's gets. A full disk is an :class:`OutputError`.
    """
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "w", newline="") as f:
            f.write(",".join(COLUMNS) + "\n")
            f.writelines(_raw_line(r) for r in rows)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise OutputError(
                f"{path}: cannot write the sweep table: {exc.strerror or type(exc).__name__}; the table is as "
                "it was (its finished rows kept)"
            ) from None
        raise


def _raw_line(raw: dict) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerow([raw[k] for k in COLUMNS])
    return buf.getvalue()


class _Lock:
    """``flock`` on ``<table>.lock``: one sweep per table; released by the kernel when the process ends."""

    def __init__(self, table: Path):
        self.path = table.with_name(table.name + ".lock")
        self.fd: int | None = None

    def __enter__(self):
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return self
        self.fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = os.read(self.fd, 64).decode(errors="replace").strip() or "another process"
            os.close(self.fd)
            self.fd = None
            raise SweepLockedError(
                f"{self.path.with_suffix('')}: another sweep ({holder}) is writing this table; "
                "wait for it to finish or give another --out"
            ) from None
        os.ftruncate(self.fd, 0)
        os.write(self.fd, f"pid {os.getpid()}\n".encode())
        return self

    def __exit__(self, *exc):
        if self.fd is not None:
            os.close(self.fd)


# ------------------------------------------------------------------ executors
def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(1)


def _worker_init(parent: int) -> None:
    """In each worker process: die with the sweep's process (no orphans after a ``kill -9``)."""
    import threading

    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


class _InProcess(Executor):
    """Runs each job when it is submitted, in this process."""

    def submit(self, fn, /, *args, **kwargs):
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            future.set_exception(exc)
            if not isinstance(exc, Exception):
                raise
        return future


def _dask_executor(scheduler):
    try:
        import distributed
    except ImportError:
        raise MissingExtraError(
            "a sweep on a Dask cluster needs dask.distributed, which is not installed: install the extra with "
            "`pip install chasles[sweep]` (or `pip install 'dask[distributed]'`)"
        ) from None
    if isinstance(scheduler, distributed.Client):
        client, own = scheduler, False
    elif isinstance(scheduler, str) or hasattr(scheduler, "scheduler_address"):
        try:
            client, own = distributed.Client(scheduler, timeout="10s"), True
        except (OSError, TimeoutError, ValueError, TypeError) as exc:  # ValueError: a malformed address
            raise ArgumentError(
                f"scheduler: cannot reach the Dask scheduler {scheduler!r} ({type(exc).__name__}: "
                f"{' '.join(str(exc).split())[:200]}); expected the address of a running scheduler, "
                "e.g. 'tcp://127.0.0.1:8786'"
            ) from None
    else:
        raise ScenarioError(
            f"scheduler must be a Dask scheduler address (e.g. 'tcp://host:8786'), a cluster or a "
            f"distributed.Client, got {scheduler!r}"
        )
    workers = max(1, sum(client.nthreads().values()))
    return client, own, workers


def _default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_sweep(
    sweep: Sweep | str | os.PathLike[str],
    out_path: str | os.PathLike[str],
    workers: int | None = None,
    scheduler: Any = None,
    progress: Callable[..., Any] | None = None,
    resume: bool = True,
    runner: Callable[..., Any] | None = None,
    batch: bool | None = None,
) -> list[dict]:
    """Run every run of a sweep and write one row per run to a CSV table.

    Parameters
    ----------
    sweep : Sweep or str or pathlib.Path
        A sweep, or a sweep file (read by :func:`load_sweep`).
    out_path : str or pathlib.Path
        The CSV table (columns :data:`COLUMNS`), locked while the sweep runs.
        Each row is appended as its run finishes; once every run is done the
        file is rewritten in grid order.
    workers : int, optional
        Local worker processes; default all the cores this process may use.
        ``1`` runs in this process.
    scheduler : str, distributed.Client or cluster, optional
        Run on a Dask cluster instead (``Client.get_executor()``): a scheduler
        address, a ``Client`` or a cluster. Needs the ``sweep`` extra.
    progress : callable, optional
        ``progress(done, total, row)`` after each row is written (``done``
        counts the rows already in the table).
    resume : bool
        Keep the rows already in ``out_path`` and run only the missing ones
        (default). ``False`` starts the table afresh.
    runner : callable, optional
        ``runner((run_id, spec)) -> row``, run for each job instead of
        :func:`run_row` (custom metrics; the tests' failing runs); picklable
        for worker processes or a cluster. Every job then runs alone.
    batch : bool, optional
        Run the runs that can run compiled many at a time through
        :func:`chasles.simulate_batch` (same rows to round-off; see the module
        docstring); default the sweep's ``[sweep] batch`` (true). ``False``
        runs every run alone through :func:`chasles.build.execute`.

    Returns
    -------
    list of dict
        The rows of the grid (typed as by :func:`read_table`), in grid order.

    Raises
    ------
    MissingExtraError
        If ``scheduler`` is given and dask.distributed is not installed.
    SweepLockedError
        If another sweep holds the table's lock.
    ScenarioError
        On a bad ``workers`` or an ``out_path`` that is not a sweep table
        (binary, not UTF-8, other columns; its content is not echoed).
    ArgumentError
        If the Dask ``scheduler`` cannot be reached (before anything is
        written).
    OutputError
        If the table cannot be written (a full disk); the finished rows stay.
    InterruptedSweepError
        If a worker process or the Dask scheduler was lost (the finished rows
        are kept; run the sweep again to resume).

    Notes
    -----
    A row is "done" when its run id is in the table; the id hashes the run's
    parameters (and a URDF's content), not the library's code or a built-in
    model's numbers: after changing either, run with ``resume=False``.
    A ``KeyboardInterrupt`` (or an exception from ``progress``) stops the
    sweep; the rows written so far stay, and the next call resumes from them.
    """
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ScenarioError(f"workers must be a positive integer (number of processes), got {workers!r}")
    if batch is not None and not isinstance(batch, bool):
        raise ScenarioError(f"batch must be True, False or None (the sweep's [sweep] batch), got {batch!r}")
    batch = (sweep.batch if batch is None else batch) and runner is None
    runner = run_row if runner is None else runner
    out_path = Path(out_path)
    dask = _dask_executor(scheduler) if scheduler is not None else None  # reach the cluster before writing
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        with _Lock(out_path):
            return _run_locked(sweep, out_path, workers, dask, progress, resume, runner, batch)
    finally:
        if dask is not None and dask[1]:
            dask[0].close()


def _run_locked(sweep, out_path, workers, dask, progress, resume, runner, batch):
    """The body of :func:`run_sweep`, with the table's lock held."""
    jobs = sweep.plan()
    todo = _resume(jobs, out_path, resume)
    done = len(jobs) - len(todo)
    if dask is not None:
        concurrency = dask[2]
    elif (workers or _default_workers()) == 1 or len(todo) <= 1:
        concurrency = 1
    else:
        concurrency = min(workers or _default_workers(), len(todo))
    units = _plan_units(todo, batch, concurrency)
    client = dask[0] if dask is not None else None
    executor, window = _executor(dask, concurrency, len(units))
    pending: dict = {}
    lost: list = []
    write = _row_writer(None, done, len(jobs), progress)
    try:
        with open(out_path, "a", newline="") as write.table:
            _drain(executor, window, iter(units), pending, runner, client, lost, write)
            done = write.done
    except InterruptedSweepError as exc:
        raise InterruptedSweepError(
            f"{exc}; the {write.done} finished rows are in {out_path}: run the sweep again to resume"
        ) from None
    except OSError as exc:  # a full disk (on a write, or again when the table is closed): the rows before stay
        raise OutputError(
            f"{out_path}: cannot write the sweep table: {exc.strerror or type(exc).__name__}; the {write.done} "
            "finished rows are kept (a row cut short is dropped): free space and run the sweep again to resume"
        ) from None
    finally:
        if client is None:
            executor.shutdown(wait=True, cancel_futures=True)
        else:
            for fut in pending:
                fut.cancel()
    if lost:
        raise InterruptedSweepError(
            f"{len(lost)} run(s) lost with their worker process (first: {lost[0]}); "
            f"the {done} finished rows are in {out_path}: run the sweep again to resume"
        )
    return _rewrite_in_grid_order(out_path, jobs)


def _resume(jobs, out_path: Path, resume: bool) -> list:
    """The jobs not yet in the table (all of them without ``resume``); the table rewritten without a cut row."""
    done_raw = {}
    if resume and out_path.is_file():
        done_raw = {r["run_id"]: r for r in _read_raw(out_path)}
    _write_atomic(out_path, list(done_raw.values()))  # drops a row cut short, if any
    return [j for j in jobs if j[0] not in done_raw]


def _executor(dask, concurrency: int, units: int):
    """The executor of a sweep's units and how many units it holds at once: Dask, worker processes or this one."""
    if dask is not None:
        client, _, n = dask
        return client.get_executor(pure=False), 8 * n
    if concurrency == 1 or units <= 1:
        return _InProcess(), 1
    import multiprocessing

    n = min(concurrency, units)
    executor = ProcessPoolExecutor(
        n, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init, initargs=(os.getpid(),)
    )
    return executor, 4 * n


def _row_writer(table, done: int, total: int, progress):
    """``write(row)``: append one row to the open table (``write.table``), flush it, count it (``write.done``)."""

    def write(row):
        write.table.write(_line(row))  # type: ignore[attr-defined]  # a function attribute
        write.table.flush()  # type: ignore[attr-defined]  # a function attribute
        write.done += 1  # type: ignore[attr-defined]  # a function attribute
        if progress:
            progress(write.done, total, row)  # type: ignore[attr-defined]  # a function attribute

    write.done = done  # type: ignore[attr-defined]  # a function attribute
    write.table = table  # type: ignore[attr-defined]  # a function attribute
    return write


def _drain(executor, window: int, queue, pending: dict, runner, client, lost: list, write) -> None:
    """Submit the units (at most ``window`` at once) and write each finished row; a lost worker's jobs go to ``lost``."""
    while True:
        for kind, work in itertools.islice(queue, max(0, window - len(pending))):
            if kind == "batch":  # one thread a chunk: the workers are the parallelism
                pending[executor.submit(_safe_batch, work, 1)] = work
            else:
                pending[executor.submit(_safe_run, runner, work)] = [work]
        if not pending:
            return
        finished, _ = wait(pending, timeout=5.0, return_when=FIRST_COMPLETED)
        if not finished and client is not None and client.status not in ("running", "connecting"):
            raise InterruptedSweepError(f"lost the Dask scheduler (client {client.status})")
        for fut in finished:
            lost_with = pending.pop(fut)
            try:
                rows = fut.result()
            except Exception as exc:  # the worker itself died: no row, so a rerun retries it
                if client is not None and _scheduler_lost(exc, client):
                    raise InterruptedSweepError(f"lost the Dask scheduler: {type(exc).__name__}: {exc}") from None
                lost.extend(f"{job[0]}: {type(exc).__name__}: {exc}" for job in lost_with)
                continue
            for row in [rows] if isinstance(rows, dict) else rows:
                write(row)


def _rewrite_in_grid_order(out_path: Path, jobs) -> list[dict]:
    """Every run is done: the table rewritten in grid order (rows of other grids kept after); the grid's rows."""
    raw = {r["run_id"]: r for r in _read_raw(out_path)}
    order = [j[0] for j in jobs]
    in_grid = set(order)  # once: a study of 10^5 runs must not be quadratic here
    _write_atomic(out_path, [raw[i] for i in order] + [r for i, r in raw.items() if i not in in_grid])
    return [_typed(raw[i]) for i in order]


def _scheduler_lost(exc: BaseException, client) -> bool:
    """Whether a unit's exception means the Dask scheduler is gone (not that one worker died).

    The units catch every error of a run themselves, so what reaches here is
    the cluster's own: a cancelled or unreachable future, a closed comm, or
    whatever dask.distributed raises while its client reconnects (a client not
    ``"running"`` has lost its scheduler, whatever the exception says).
    """
    from concurrent.futures import CancelledError

    if isinstance(exc, CancelledError | OSError | TimeoutError) or "CommClosed" in type(exc).__name__:
        return True
    return client.status != "running"
