"""One writer for a run's outputs: whole or marked, never a mix of two runs.

``chasles run`` (``demo``, ``compare``, ``drive``) writes its files through
:class:`RunOutputs`:

1. every file is written into a hidden folder inside ``--out``
   (``.chasles-partial-<pid>-<token>``; the same file system, so the moves
   below are renames); nothing in ``--out`` changes meanwhile, so a failure
   or a ``kill -9`` while the files are written leaves the earlier run's
   files whole (and, at worst, the hidden folder, removed by the next run);
2. then the earlier run's ``metrics.json`` is removed first, the earlier
   run's other files that the new run does not write are removed (the files
   its ``metrics.json`` lists, and the names a run writes:
   :data:`RUN_FILES`, ``ros_trajectory_<k>.json``); no other file in
   ``--out`` is touched (a sweep's table, an animation, the user's own);
3. the new files are renamed into place, and ``metrics.json`` last, with
   ``"complete": true`` and the list of the run's ``"files"``.

So a folder whose ``metrics.json`` is missing or lacks ``"complete": true``
holds no whole run; one whose ``metrics.json`` has it holds exactly the
files it lists, all of that run. Files are created with the modes the
umask gives (``0666 & ~umask``). A file that cannot be written (a full disk,
a read-only folder) is an :class:`~chasles.errors.OutputError` naming it, and
the earlier outputs are left as they were.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import secrets
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import OutputError

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.scenario.identification import Identification
    from chasles.scenario.load import Scenario
    from chasles.scenario.spec import Run

__all__ = [
    "IDENTIFY_FILES",
    "RUN_FILES",
    "RunOutputs",
    "write_identification_outputs",
    "write_run_outputs",
]

#: The files a run may write into ``--out`` (besides ``ros_trajectory_<k>.json``): removed when stale.
RUN_FILES = (
    "metrics.json",
    "trajectory.npz",
    "trajectory.csv",
    "segments.csv",
    "path.png",
    "errors.png",
    "torques.png",
    "wrench.png",
    "report.html",
)
#: The files ``chasles identify`` may write into ``--out`` (with ``metrics.json``, ``report.html``).
IDENTIFY_FILES = ("payload.json", "identify.png")
_RUN_PATTERN = re.compile(r"ros_trajectory_\d+\.json")
_PARTIAL = ".chasles-partial-"
_MARKER = "metrics.json"


def _reason(exc: OSError) -> str:
    return exc.strerror or errno.errorcode.get(exc.errno or 0, "") or type(exc).__name__


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class RunOutputs:
    """Stage a run's files in a hidden folder inside ``out`` and move them into place at the end.

    Use as a context manager: :meth:`write` each file, then :meth:`commit`
    the metrics document; leaving the block without a commit (an error, an
    interrupt) removes the staged files and leaves ``out`` as it was.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder (created when missing, with the umask's mode).
    known : tuple of str
        The names removed when stale besides those the earlier manifest
        lists: :data:`RUN_FILES`, and :data:`IDENTIFY_FILES` for ``chasles identify``.

    Raises
    ------
    chasles.errors.OutputError
        If the folder cannot be created or written.
    """

    def __init__(self, out: str | os.PathLike[str], known: tuple[str, ...] = RUN_FILES) -> None:
        self.out = Path(os.fspath(out))
        self.known = tuple(known)
        self.stage: Path | None = None
        self.names: list[str] = []
        self.committed = False

    def __enter__(self) -> RunOutputs:
        try:
            self.out.mkdir(parents=True, exist_ok=True)
            self._remove_abandoned()
            self.stage = self.out / f"{_PARTIAL}{os.getpid()}-{secrets.token_hex(4)}"
            self.stage.mkdir(mode=0o777)
        except OSError as exc:
            raise OutputError(f"--out {self.out}: cannot write there: {_reason(exc)}") from None
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if self.stage is not None and not self.committed:
            shutil.rmtree(self.stage, ignore_errors=True)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(f"--out {self.out}: cannot write the outputs: {_reason(exc)}") from None

    def _remove_abandoned(self) -> None:
        """Staging folders of runs that died (their process is gone): removed."""
        for d in self.out.glob(f"{_PARTIAL}*"):
            pid = d.name[len(_PARTIAL) :].split("-", 1)[0]
            if d.is_dir() and pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
                shutil.rmtree(d, ignore_errors=True)

    def write(self, name: str, writer: Callable[..., Any]) -> Path:
        """Write one file into the staging folder.

        Parameters
        ----------
        name : str
            The file's name in ``out`` (no folder).
        writer : callable
            ``writer(path)`` writes the file at ``path``.

        Returns
        -------
        pathlib.Path
            Where the file will be once committed: ``out / name``.

        Raises
        ------
        chasles.errors.OutputError
            If the file cannot be written (full disk, permissions), naming it.
        """
        if self.stage is None or "/" in name or name in ("", ".", ".."):
            raise OutputError(f"cannot stage {name!r}: give a plain file name inside an open RunOutputs")
        try:
            writer(self.stage / name)
        except OSError as exc:
            raise OutputError(
                f"--out {self.out}: cannot write {name}: {_reason(exc)}; nothing of this run was put in "
                "place (the earlier outputs are unchanged)"
            ) from None
        if name not in self.names:
            self.names.append(name)
        return self.out / name

    def _stale(self) -> list[Path]:
        """The earlier run's files the new run does not write (its manifest's, and the names a run writes)."""
        listed: list[str] = []
        with contextlib.suppress(OSError, ValueError, UnicodeDecodeError):
            old = json.loads((self.out / _MARKER).read_text(encoding="utf-8"))
            listed = [f for f in old.get("files", []) if isinstance(f, str)]
        keep = set(self.names) | {_MARKER}
        stale = []
        for name in dict.fromkeys([*listed, *self.known]):
            if name not in keep and "/" not in name and name not in ("", ".", ".."):
                stale.append(self.out / name)
        stale += [p for p in self.out.glob("ros_trajectory_*.json") if _RUN_PATTERN.fullmatch(p.name)]
        return [p for p in stale if p.name not in keep and (p.is_file() or p.is_symlink())]

    def commit(self, metrics: dict) -> list[Path]:
        """Write ``metrics.json`` (with ``"files"`` and ``"complete": true``) and move every file into ``out``.

        Parameters
        ----------
        metrics : dict
            The metrics document, JSON-ready (no NaN, no numpy values).

        Returns
        -------
        list of pathlib.Path
            The files now in ``out``, ``metrics.json`` first.

        Raises
        ------
        chasles.errors.OutputError
            If a file cannot be written or moved.
        """
        names = [_MARKER, *(n for n in self.names if n != _MARKER)]
        document = {**metrics, "files": names, "complete": True}
        text = json.dumps(document, indent=2, allow_nan=False)
        self.write(_MARKER, lambda p: p.write_text(text, encoding="utf-8"))
        try:
            (self.out / _MARKER).unlink(missing_ok=True)  # from here on the folder is marked incomplete
            for p in self._stale():
                p.unlink(missing_ok=True)
            for name in names[1:]:
                os.replace(self.stage / name, self.out / name)  # type: ignore[operator]  # staged: set on entry
            os.replace(self.stage / _MARKER, self.out / _MARKER)  # type: ignore[operator]  # the marker: last
            self.committed = True
            shutil.rmtree(self.stage, ignore_errors=True)  # type: ignore[arg-type]  # as above
        except OSError as exc:
            raise OutputError(
                f"--out {self.out}: cannot move the outputs into place: {_reason(exc)}; the folder holds no "
                f"whole run (no complete {_MARKER})"
            ) from None
        return [self.out / n for n in names]


def write_run_outputs(
    out: str | os.PathLike[str],
    scenario: Scenario,
    runs: list[Run],
    metrics: dict,
    pictures: bool = True,
    ros: bool = False,
) -> list[Path]:
    """Write a scenario's outputs into ``out`` through :class:`RunOutputs`: whole, or the earlier ones unchanged.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder.
    scenario : Scenario
        The scenario the runs came from (its text and title, for the report).
    runs : list of Run
        The runs.
    metrics : dict
        The metrics document (JSON-ready), written as ``metrics.json``.
    pictures : bool
        Also draw path.png, errors.png, torques.png and report.html.
    ros : bool
        Also write ``ros_trajectory_<k>.json`` for each run.

    Returns
    -------
    list of pathlib.Path
        The files written, ``metrics.json`` first.

    Raises
    ------
    chasles.errors.OutputError
        If a file cannot be written (naming it); ``out`` is then as before.
    """
    import numpy as np

    from .export import write_joint_trajectory_json, write_runs_csv

    with RunOutputs(out) as staged:
        arrays = {}
        for i, r in enumerate(runs):
            for key in ("t", "q", "qd", "tau", "poses", "twists", "sigma_min"):
                arrays[f"run{i}_{key}"] = getattr(r.result, key)
            if getattr(r.result, "wrench", None) is not None:  # (moment about the base origin, force), N m and N
                arrays[f"run{i}_wrench"] = r.result.wrench
        recorded = [r.summary.get("tau_recorded") for r in runs if r.summary and r.summary.get("tau_recorded")]
        if recorded:  # a drive run says what its tau is (the torque sent to the arm)
            arrays["tau_recorded"] = np.array(recorded[0])
        arrays["labels"] = np.array([r.label for r in runs])
        arrays["statuses"] = np.array([r.status for r in runs])
        staged.write("trajectory.npz", lambda p: np.savez_compressed(p, **arrays))
        staged.write("trajectory.csv", lambda p: write_runs_csv(p, runs))
        if any(hasattr(r.path, "segments") for r in runs):
            staged.write("segments.csv", lambda p: _write_segments_csv(p, runs))
        if ros:
            for k, r in enumerate(runs):
                staged.write(
                    f"ros_trajectory_{k}.json", lambda p, r=r: write_joint_trajectory_json(p, r.result, r.robot)
                )
        if pictures:
            from . import plot, report

            limits = runs[0].robot.effort_limits if runs else None
            staged.write("path.png", lambda p: plot.path_figure(runs, p))
            staged.write("errors.png", lambda p: plot.errors_figure(runs, p))
            staged.write("torques.png", lambda p: plot.torques_figure(runs, p, limits=limits))
            if any(getattr(r.result, "wrench", None) is not None for r in runs):  # a contact scene
                from .contact_plot import wrench_figure

                staged.write("wrench.png", lambda p: wrench_figure(runs, p))
            # The page embeds the path and error figures just drawn (not drawn twice); its torque figure is its own.
            drawn = {"path": staged.stage / "path.png", "errors": staged.stage / "errors.png"}  # type: ignore[operator]  # entered
            staged.write("report.html", lambda p: report.write_html(p, runs, scenario.text, scenario.title, drawn))
        return staged.commit(metrics)


def write_identification_outputs(
    out: str | os.PathLike[str],
    scenario: Scenario,
    found: Identification,
    model: SerialRobot,
    limits: dict,
    pictures: bool = True,
) -> list[Path]:
    """Write ``chasles identify``'s outputs into ``out`` through :class:`RunOutputs`: whole, or the earlier ones unchanged.

    ``payload.json`` and (with ``pictures``) ``identify.png`` and ``report.html`` are staged, then
    moved into place with ``metrics.json`` last: ``"command": "identify"``, the run's status, the
    ``payload`` record, ``"files"`` and ``"complete": true``.

    Parameters
    ----------
    out : str or os.PathLike
        The output folder.
    scenario : Scenario
        The scenario (its text and title, for the report).
    found : chasles.scenario.identification.Identification
        The identification: ``excitation``, ``result``, ``measured``, ``estimate``, ``plant``.
    model : SerialRobot
        The model the estimate was fitted with (without the payload).
    limits : dict
        ``velocity`` and ``torque`` (shape (n,)) the excitation was designed within, for the report.
    pictures : bool
        Also draw identify.png and report.html.

    Returns
    -------
    list of pathlib.Path
        ``out``'s files of this identification, its marker (``metrics.json``) first.

    Raises
    ------
    chasles.errors.OutputError
        Naming the file that could not be written; the earlier files in ``out`` are left whole.
    """
    from ..sim import identify

    record = identify.to_record(found.estimate)
    text = json.dumps(record, indent=2, allow_nan=False) + "\n"
    run = found.result
    with RunOutputs(out, known=RUN_FILES + IDENTIFY_FILES) as staged:
        staged.write("payload.json", lambda p: p.write_text(text, encoding="utf-8"))
        if pictures:
            from .identify_plot import identification_figure
            from .identify_report import write_identification_html

            gravity = getattr(found, "gravity", None)
            options = {} if gravity is None else {"gravity": gravity}
            fit = identify.torque_fit(model, found.measured, found.estimate, **options)
            staged.write("identify.png", lambda p: identification_figure(found.excitation, run, fit, p))
            staged.write(
                "report.html",
                lambda p: write_identification_html(
                    p, record, found.excitation, run, fit, model, limits, scenario.text, scenario.title
                ),
            )
        metrics = {
            "command": "identify",
            "title": scenario.title,
            "plant": found.plant,
            "status": run.status,
            "message": run.message,
            "payload": record,
        }
        return staged.commit(metrics)


def _write_segments_csv(path: Path, runs) -> Path:
    """Each program run's error on each segment (:func:`chasles.metrics.segment_errors`), one row a segment."""
    import csv

    from ..sim import metrics

    keys = ("index", "label", "kind", "t0", "t1", "samples", "position_rms_mm", "position_peak_mm")
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["run", *keys, "orientation_peak_deg"])
        for r in runs:
            if not hasattr(r.path, "segments") or len(r.result.t) == 0:
                continue
            for seg in metrics.segment_errors(r.result, r.path)["segments"]:
                w.writerow([r.label, *(seg[k] for k in keys), seg["orientation_peak_deg"]])
    return path
