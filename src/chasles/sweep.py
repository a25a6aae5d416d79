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
default); ``controllers`` replaces the ``[[controller]]`` tables (give one or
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

Safety of the table:

- a lock (``flock`` on ``<table>.lock``, released when the process ends,
  however it ends) keeps a second sweep off the same table: it refuses with
  :class:`~chasles.errors.SweepLockedError` (exit 2);
- each row is appended in one write; a last row cut short (a killed sweep) is
  dropped on reading; the table is rewritten in grid order through a unique
  temporary file and an atomic rename;
- worker processes end when the sweep's process dies (``PR_SET_PDEATHSIG`` on
  Linux, and a watchdog on the parent's pid everywhere);
- a lost worker or Dask scheduler stops the sweep with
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
import sys
import tempfile
import time
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path

from .errors import InterruptedSweepError, MissingExtraError, ScenarioError, SweepLockedError
from .fields import fail
from .scenario import (
    PlantSpec,
    RunSpec,
    Scenario,
    _check_free_roll,
    _check_simulation,
    _load_toml,
    _parse_controllers,
    _parse_path,
    _parse_robot,
    _parse_simulation,
    _parse_toml,
    _plant_fields,
    _simulation_fields,
)

__all__ = [
    "COLUMNS",
    "METRICS",
    "SWEEP_KEYS",
    "Sweep",
    "load_sweep",
    "parse_sweep",
    "read_table",
    "run_row",
    "run_sweep",
    "sweep_from_dict",
]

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
#: ``wall_time_s`` the wall time of the whole run. An empty cell is a value that does not exist (NaN).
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
    """

    scenario: Scenario
    axes: tuple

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
            spec = RunSpec(controller.label, base.robot, base.path, controller, plant, sim)
            out.append((_run_id(spec), spec))
        return out


def _run_id(spec: RunSpec) -> str:
    identity = dataclasses.asdict(spec)
    identity.pop("label")
    identity["plant"].pop("label")
    if spec.robot.urdf is not None:  # the file's content, not where it lies
        identity["robot"]["urdf"] = "sha1:" + spec.robot.urdf_sha1
    text = json.dumps(identity, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def load_sweep(path) -> Sweep:
    """Read and validate a sweep file.

    Parameters
    ----------
    path : str or pathlib.Path
        The sweep's TOML file; relative file names in it are resolved against
        its directory.

    Returns
    -------
    Sweep
        The validated sweep.

    Raises
    ------
    ScenarioError
        If the file is missing, not TOML, or any key or value is invalid;
        the message names the key.
    """
    data, text = _load_toml(path, "sweep")
    return sweep_from_dict(data, source=str(path), base_dir=Path(path).parent, text=text)


def parse_sweep(text: str, source: str = "<sweep>", base_dir=None) -> Sweep:
    """Validate a sweep given as TOML text; see :func:`load_sweep`.

    Parameters
    ----------
    text : str
        The sweep, in TOML.
    source : str
        Where the text came from (a file name), used in error messages.
    base_dir : str or pathlib.Path, optional
        Directory that relative file names (``robot.urdf``) are resolved
        against; default the current directory.

    Returns
    -------
    Sweep
        The validated sweep.

    Raises
    ------
    ScenarioError
        If the text is not TOML, or any key or value is invalid.
    """
    return sweep_from_dict(_parse_toml(text, source), source=source, base_dir=base_dir, text=text)


def sweep_from_dict(data: dict, source: str = "<sweep>", base_dir=None, text: str = "") -> Sweep:
    """Validate a sweep given as plain data (the tables of a sweep file as dicts).

    Parameters
    ----------
    data : dict
        The tables: ``robot``, ``path``, ``simulation``, ``sweep`` and
        optionally ``controller`` (a list of dicts) and ``title``.
    source : str
        Where it came from, used in error messages.
    base_dir : str or pathlib.Path, optional
        Directory relative file names are resolved against; default the
        current directory.
    text : str
        The file's text, kept for reports.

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
    data = dict(data)
    sw = data.pop("sweep", None)
    if sw is None:
        raise ScenarioError(
            f"{source}: the [sweep] table is missing: expected lists under keys {', '.join(SWEEP_KEYS)}"
        )
    if not isinstance(sw, dict):
        fail(source, "sweep", sw, "a table")
    for key, values in sw.items():
        if key not in SWEEP_KEYS:
            raise ScenarioError(f"{source}: unknown key sweep.{key}; allowed: {', '.join(SWEEP_KEYS)}")
        if not isinstance(values, list) or not values:
            fail(source, f"sweep.{key}", values, "a non-empty list of values")
    if "plant" in data:
        raise ScenarioError(
            f"{source}: [[plant]] is not used in a sweep: sweep the plant with "
            + ", ".join(f"sweep.{k}" for k in _PLANT_AXES)
        )
    for key in data:
        if key not in ("title", "robot", "path", "controller", "simulation"):
            raise ScenarioError(
                f"{source}: unknown key {key}; allowed: controller, path, robot, simulation, sweep, title"
            )
    robot, model = _parse_robot(data.get("robot"), source, base_dir)
    path = _parse_path(data.get("path"), source, base_dir)
    if "controllers" in sw and "controller" in data:
        raise ScenarioError(f"{source}: give the controllers as [[controller]] or as sweep.controllers, not both")
    if "controllers" in sw:
        controllers = _parse_controllers(sw["controllers"], "sweep.controllers", source, path.kind)
        _check_free_roll(path, controllers, source, "sweep.controllers")
    elif "controller" in data:
        controllers = _parse_controllers(data["controller"], "controller", source, path.kind)
        _check_free_roll(path, controllers, source)
    else:
        raise ScenarioError(f"{source}: no [[controller]] given (or sweep.controllers)")
    sim = _parse_simulation(data.get("simulation", {}), source, model.n)
    fields = {**_plant_fields(model.n), **_simulation_fields(model.n)}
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
    title = data.get("title", f"sweep: {model.name}: {path.kind}")
    if not isinstance(title, str):
        fail(source, "title", title, "a string")
    scenario = Scenario(title, robot, path, controllers, (defaults,), sim, source, base_dir, text)
    return Sweep(scenario, tuple(axes))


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
        "torque_limits": lim if isinstance(lim, str) else json.dumps(list(lim)),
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

    run_id, spec = job
    run = execute(spec)
    row = _parameter_row(run_id, spec)
    row.update(status=run.status, message=run.message, plant=run.plant_description)
    row.update({k: run.summary[k] for k in METRICS})
    row["wall_time_s"] = run.summary["wall_time_s"]
    return row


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
    row = {}
    for key in COLUMNS:
        v = raw.get(key) or ""
        if key in _INT_COLUMNS and v != "" and float(v).is_integer():
            row[key] = int(float(v))
        elif key in _FLOAT_COLUMNS:
            row[key] = float(v) if v != "" else math.nan
        else:
            row[key] = v
    return row


def _read_raw(path: Path) -> list[dict]:
    text = path.read_text()
    if not text:
        return []
    complete = text if text.endswith("\n") else text[: text.rfind("\n") + 1]  # a row cut short: not done
    reader = csv.DictReader(io.StringIO(complete))
    if reader.fieldnames is None:
        return []
    if tuple(reader.fieldnames) != COLUMNS:
        raise ScenarioError(
            f"{path}: not a sweep table of this version (columns {reader.fieldnames}); "
            f"expected the columns {list(COLUMNS)}: give another output file"
        )
    return [r for r in reader if None not in r and None not in r.values() and r.get("wall_time_s")]


def read_table(path) -> list[dict]:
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
    """Write the whole table (rows as read by :func:`_read_raw`) through a unique temporary file and a rename."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(",".join(COLUMNS) + "\n")
            f.writelines(_raw_line(r) for r in rows)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _raw_line(raw: dict) -> str:
    buf = io.StringIO()
    csv.writer(buf).writerow([raw[k] for k in COLUMNS])
    return buf.getvalue()


class _Lock:
    """``flock`` on ``<table>.lock``: one sweep per table; released by the kernel when the process ends."""

    def __init__(self, table: Path):
        self.path = table.with_name(table.name + ".lock")
        self.fd = None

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
        future = Future()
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
        except (OSError, TimeoutError) as exc:
            raise InterruptedSweepError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from None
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


def run_sweep(sweep, out_path, workers=None, scheduler=None, progress=None, resume=True, runner=None) -> list[dict]:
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
        for worker processes or a cluster.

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
        On a bad ``workers`` or an ``out_path`` that is not a sweep table.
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
    runner = run_row if runner is None else runner
    out_path = Path(out_path)
    dask = _dask_executor(scheduler) if scheduler is not None else None  # reach the cluster before writing
    try:
        out_path.parent.mkdir(parents=True, exist_ok=True)
        with _Lock(out_path):
            return _run_locked(sweep, out_path, workers, dask, progress, resume, runner)
    finally:
        if dask is not None and dask[1]:
            dask[0].close()


def _run_locked(sweep, out_path, workers, dask, progress, resume, runner):
    jobs = sweep.plan()
    done_raw = {}
    if resume and out_path.is_file():
        done_raw = {r["run_id"]: r for r in _read_raw(out_path)}
    _write_atomic(out_path, list(done_raw.values()))  # drops a row cut short, if any
    todo = [j for j in jobs if j[0] not in done_raw]
    total, done = len(jobs), len(jobs) - len(todo)

    client = None
    if dask is not None:
        client, _, n = dask
        executor, window = client.get_executor(pure=False), 8 * n
    elif (workers or _default_workers()) == 1 or len(todo) <= 1:
        executor, window = _InProcess(), 1
    else:
        import multiprocessing

        n = min(workers or _default_workers(), len(todo))
        executor = ProcessPoolExecutor(
            n, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init, initargs=(os.getpid(),)
        )
        window = 4 * n
    lost = []
    try:
        queue = iter(todo)
        pending = {}
        with open(out_path, "a", newline="") as table:
            while True:
                for job in itertools.islice(queue, max(0, window - len(pending))):
                    pending[executor.submit(_safe_run, runner, job)] = job
                if not pending:
                    break
                finished, _ = wait(pending, timeout=5.0, return_when=FIRST_COMPLETED)
                if not finished and client is not None and client.status not in ("running", "connecting"):
                    raise InterruptedSweepError(f"lost the Dask scheduler (client {client.status})")
                for fut in finished:
                    job = pending.pop(fut)
                    try:
                        row = fut.result()
                    except Exception as exc:  # the worker itself died: no row, so a rerun retries it
                        if client is not None and _scheduler_lost(exc):
                            raise InterruptedSweepError(
                                f"lost the Dask scheduler: {type(exc).__name__}: {exc}"
                            ) from None
                        lost.append(f"{job[0]}: {type(exc).__name__}: {exc}")
                        continue
                    table.write(_line(row))
                    table.flush()
                    done += 1
                    if progress:
                        progress(done, total, row)
    except InterruptedSweepError as exc:
        raise InterruptedSweepError(
            f"{exc}; the {done} finished rows are in {out_path}: run the sweep again to resume"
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
    # Every run is done: rewrite the table in grid order (rows of other grids kept after).
    raw = {r["run_id"]: r for r in _read_raw(out_path)}
    order = [j[0] for j in jobs]
    in_grid = set(order)  # once: a study of 10^5 runs must not be quadratic here
    _write_atomic(out_path, [raw[i] for i in order] + [r for i, r in raw.items() if i not in in_grid])
    return [_typed(raw[i]) for i in order]


def _scheduler_lost(exc: BaseException) -> bool:
    from concurrent.futures import CancelledError

    return isinstance(exc, CancelledError | OSError | TimeoutError) or "CommClosed" in type(exc).__name__
