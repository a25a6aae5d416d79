"""Fault injection on files and outputs (issue 29, items 3, 7, 8 and 9).

What a user or a file can do to the command's files: a binary or non-UTF-8
``sweep.csv``, a full disk (real ``ENOSPC`` from ``/dev/full``: the files the
writers open are redirected there), an unreachable Dask scheduler, a
``kill -9`` while a run's outputs are written, a second run into the folder
of an earlier one, scenario and URDF names that point at files of another
kind (``/etc/passwd``-like files, ``/proc``, symbolic links, ``package://``
escapes, absolute mesh paths). Each case checks what the user sees: the exit
code (2 for bad input), a message naming the file and never its content, and
the files left behind (whole, or the earlier ones unchanged).
"""

from __future__ import annotations

import builtins
import io
import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from chasles.cli import main
from chasles.errors import URDFError
from chasles.model import meshes
from chasles.output import writer
from chasles.output.writer import RUN_FILES
from chasles.scenario.sweep import parse_sweep, run_sweep

SECRET = "TOP-SECRET-token-4711"

SCENARIO = """
title = "faults"
[robot]
model = "puma560"
[path]
kind = "helix"
point = [0.3, 0.0, 0.3]
axis = [0.0, 0.0, 1.0]
pitch = 0.01
rate = 1.0
[[controller]]
law = "tracking"
[simulation]
duration = 0.05
"""

GRID = """
[robot]
model = "puma560"
start = "qn"
[path]
kind = "helix"
point = [0.0, 0.0, -0.1]
axis = [1.0, 0.0, 0.0]
pitch = 0.02
rate = 0.5
[simulation]
duration = 0.05
[sweep]
controllers = [{law = "tracking"}]
payload_mass = [0.0, 0.5]
"""


def _scenario(tmp_path: Path, text: str = SCENARIO, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _grid(tmp_path: Path) -> Path:
    p = tmp_path / "grid.toml"
    p.write_text(GRID)
    return p


def _disk_full_under(monkeypatch, folder: Path, only: str = "") -> None:
    """Every file opened for writing under ``folder`` (its name ending ``only``) writes into /dev/full instead."""
    real = io.open
    root = str(folder)

    def open_(file, mode="r", *args, **kwargs):
        if isinstance(file, str | os.PathLike) and any(c in mode for c in "wax+"):
            name = os.fspath(file)
            if str(name).startswith(root) and str(name).endswith(only):
                return real("/dev/full", mode.replace("x", "w").replace("a", "w"), *args, **kwargs)
        return real(file, mode, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", open_)
    monkeypatch.setattr(io, "open", open_)


def _run_files(out: Path) -> set[str]:
    return {p.name for p in out.iterdir() if p.name in RUN_FILES or p.name.startswith("ros_trajectory_")}


def _assert_whole_or_unmarked(out: Path) -> str:
    """A folder holds either no metrics.json (no whole run) or a complete one listing exactly its run files."""
    marker = out / "metrics.json"
    if not marker.exists():
        return "unmarked"
    doc = json.loads(marker.read_text())
    assert doc.get("complete") is True, "a metrics.json that is not marked complete"
    assert set(doc["files"]) == _run_files(out), (doc["files"], sorted(_run_files(out)))
    return "whole"


# ------------------------------------------------------------- sweep.csv
@pytest.mark.parametrize("kind", ["random bytes", "latin-1 text"])
def test_a_table_that_is_not_text_is_refused_naming_it_without_echo(tmp_path, capsys, kind):
    out = tmp_path / "out"
    out.mkdir()
    if kind == "random bytes":
        data = np.random.default_rng(29).integers(0, 256, 4000, dtype=np.uint8).tobytes() + SECRET.encode()
    else:
        data = f"{SECRET},caf\xe9,na\xefve\n".encode("latin-1")
    (out / "sweep.csv").write_bytes(data)
    code = main(["sweep", str(_grid(tmp_path)), "--out", str(out), "--workers", "1", "--quiet", "--no-precheck"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "sweep.csv: not a sweep table" in err and "internal error" not in err
    assert SECRET not in err and "caf" not in err
    assert (out / "sweep.csv").read_bytes() == data  # left as it was


@pytest.mark.slow
@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_the_rewritten_table_has_the_mode_the_umask_gives(tmp_path, umask):
    previous = os.umask(umask)
    try:
        table = tmp_path / "sweep.csv"
        run_sweep(parse_sweep(GRID), table, workers=1)
        reference = tmp_path / "reference"
        reference.write_text("")  # what any new file of the user's gets
    finally:
        os.umask(previous)
    assert stat.S_IMODE(table.stat().st_mode) == 0o666 & ~umask == stat.S_IMODE(reference.stat().st_mode)


@pytest.mark.slow
def test_a_full_disk_during_a_sweep_is_bad_input_and_keeps_the_rows(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    grid = _grid(tmp_path)
    assert main(["sweep", str(grid), "--out", str(out), "--workers", "1", "--quiet", "--no-precheck"]) == 0
    before = (out / "sweep.csv").read_text()
    extended = GRID.replace("payload_mass = [0.0, 0.5]", "payload_mass = [0.0, 0.5, 1.0]")
    grid.write_text(extended)
    _disk_full_under(monkeypatch, out, only="sweep.csv")
    code = main(["sweep", str(grid), "--out", str(out), "--workers", "1", "--quiet", "--no-precheck"])
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert code == 2, err
    assert "sweep.csv" in err and "No space left on device" in err and "internal error" not in err
    assert (out / "sweep.csv").read_text() == before  # the two finished rows kept, nothing cut


@pytest.mark.slow
def test_a_full_disk_while_a_sweep_draws_its_plots_is_bad_input(tmp_path, capsys, monkeypatch):
    pytest.importorskip("matplotlib")
    out = tmp_path / "out"
    _disk_full_under(monkeypatch, out, only=".png")
    code = main(["sweep", str(_grid(tmp_path)), "--out", str(out), "--workers", "1", "--quiet", "--no-precheck"])
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert code == 2, err
    assert "No space left on device" in err and f"--out {out}" in err and "internal error" not in err
    assert len((out / "sweep.csv").read_text().splitlines()) == 3  # the table is whole


@pytest.mark.slow
def test_a_malformed_scheduler_address_is_bad_input(tmp_path, capsys):
    pytest.importorskip("distributed")
    out = tmp_path / "out"
    args = ["sweep", str(_grid(tmp_path)), "--out", str(out), "--scheduler", "nonsense:::", "--quiet"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler 'nonsense:::'" in err and "internal error" not in err
    assert not out.exists()


# ------------------------------------------------------------- a run's outputs
@pytest.mark.slow
@pytest.mark.parametrize("failing", ["trajectory.npz", "report.html"])
def test_a_full_disk_while_writing_a_run_leaves_the_earlier_run_whole(tmp_path, capsys, monkeypatch, failing):
    scenario, out = _scenario(tmp_path), tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    _disk_full_under(monkeypatch, out, only=failing)
    code = main(["run", str(scenario), "--out", str(out), "--quiet", "--ros"])
    monkeypatch.undo()
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"cannot write {failing}" in err and "No space left on device" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing added, nothing half-written
    assert _assert_whole_or_unmarked(out) == "whole"


@pytest.mark.slow
def test_a_new_run_removes_the_files_of_an_earlier_one_and_keeps_the_users(tmp_path, capsys):
    scenario, out = _scenario(tmp_path), tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--ros"]) == 0
    assert (out / "ros_trajectory_0.json").exists()
    (out / "segments.csv").write_text("run,index\nold,0\n")  # left by an earlier program run
    (out / "notes.txt").write_text("mine")
    (out / "sweep.csv").write_text("a sweep's table\n")
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    names = {p.name for p in out.iterdir()}
    assert "ros_trajectory_0.json" not in names and "segments.csv" not in names
    assert {"notes.txt", "sweep.csv"} <= names and (out / "notes.txt").read_text() == "mine"
    assert not [n for n in names if n.startswith(".chasles-partial")]
    assert _assert_whole_or_unmarked(out) == "whole"


@pytest.mark.slow
def test_at_every_step_of_moving_the_outputs_the_folder_is_whole_or_unmarked(tmp_path, capsys, monkeypatch):
    scenario, out = _scenario(tmp_path), tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--ros"]) == 0
    states = []
    real_replace, real_unlink = os.replace, Path.unlink

    def replace(src, dst):
        real_replace(src, dst)
        states.append(_assert_whole_or_unmarked(out))

    def unlink(self, missing_ok=False):
        real_unlink(self, missing_ok=missing_ok)
        if self.parent == out:
            states.append(_assert_whole_or_unmarked(out))

    monkeypatch.setattr(writer.os, "replace", replace)
    monkeypatch.setattr(Path, "unlink", unlink)
    assert main(["run", str(scenario), "--out", str(out), "--quiet"]) == 0
    monkeypatch.undo()
    capsys.readouterr()
    assert states[-1] == "whole" and states.count("whole") == 1 and len(states) >= 8


#: Run in a child process: ``chasles run`` that kills itself (SIGKILL, as ``kill -9``) at a chosen point of writing.
_KILLED_RUN = """
import os, signal, sys
from chasles.cli import main
from chasles.output import writer
where, k = sys.argv[1], int(sys.argv[2])
count = [0]
def killer(real):
    def step(*args, **kwargs):
        out = real(*args, **kwargs)
        count[0] += 1
        if count[0] == k:
            os.kill(os.getpid(), signal.SIGKILL)
        return out
    return step
if where == "staging":
    writer.RunOutputs.write = killer(writer.RunOutputs.write)
else:
    writer.os.replace = killer(writer.os.replace)
sys.exit(main(sys.argv[3:]))
"""


@pytest.mark.slow
@pytest.mark.parametrize(("where", "k"), [("staging", 3), ("moving", 2)])
def test_kill_9_while_a_run_writes_leaves_a_whole_or_unmarked_folder(tmp_path, capsys, where, k):
    scenario, out = _scenario(tmp_path), tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--ros"]) == 0
    capsys.readouterr()
    earlier = {p.name: p.read_bytes() for p in out.iterdir()}
    args = ["run", str(scenario), "--out", str(out), "--quiet"]
    killed = subprocess.run([sys.executable, "-c", _KILLED_RUN, where, str(k), *args], capture_output=True)
    assert killed.returncode == -9, killed.stderr[-500:]
    state = _assert_whole_or_unmarked(out)
    if where == "staging":  # killed before the move: the earlier run is there, whole and unchanged
        assert state == "whole"
        assert {p.name: p.read_bytes() for p in out.iterdir() if not p.name.startswith(".")} == earlier
    else:  # killed in the move: no complete marker, the earlier run's marker gone first
        assert state == "unmarked"
    assert main(args) == 0  # the next run: whole again, and the killed run's hidden folder removed
    capsys.readouterr()
    assert _assert_whole_or_unmarked(out) == "whole"
    assert not [p for p in out.iterdir() if p.name.startswith(".chasles-partial")]


# ------------------------------------------------------------- library loggers
#: A Dask scheduler and one worker in a child process (its own logs go to /dev/null): prints the address.
#: The worker runs two runs of a sweep, then holds each further run until this process is gone (its parent:
#: the kill -9), so that the sweep cannot finish before the kill, however the machine's load paces the test.
_CLUSTER = """
import os, time, distributed


class TwoRunsThenHold(distributed.WorkerPlugin):
    def setup(self, worker):
        from chasles.scenario import sweep

        real, runs, parent = sweep.run_row, [], os.getppid()

        def run_row(job):  # the sweep's runner, looked up by name when the worker unpickles a task
            runs.append(job[0])
            while len(runs) > 2:
                if os.getppid() != parent:  # the cluster is gone: so is its worker, with no row
                    os._exit(0)
                time.sleep(0.05)
            return real(job)

        sweep.run_row = run_row


if __name__ == "__main__":
    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None,
                                       host="127.0.0.1")
    distributed.Client(cluster).register_plugin(TwoRunsThenHold())
    print(cluster.scheduler_address, flush=True)
    time.sleep(600)
"""


def _chasles() -> list[str]:
    exe = Path(sys.executable).with_name("chasles")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "chasles"]


@pytest.mark.slow
def test_a_lost_scheduler_prints_no_library_traceback(tmp_path):
    """``chasles sweep --scheduler`` as a real process (Dask's log handlers hold the process's stderr)."""
    pytest.importorskip("distributed")
    grid = tmp_path / "grid.toml"
    more = "payload_mass = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5]"
    grid.write_text(GRID.replace("payload_mass = [0.0, 0.5]", more).replace("duration = 0.05", "duration = 0.3"))
    out, script = tmp_path / "out", tmp_path / "cluster.py"
    script.write_text(_CLUSTER)
    cluster = subprocess.Popen(
        [sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True
    )
    try:
        address = cluster.stdout.readline().strip()
        assert address.startswith("tcp://127.0.0.1:"), address
        args = ["sweep", str(grid), "--out", str(out), "--no-precheck", "--no-batch", "--quiet", "--scheduler"]
        sweep = subprocess.Popen([*_chasles(), *args, address], stderr=subprocess.PIPE, text=True)
        table, end = out / "sweep.csv", time.monotonic() + 300
        while time.monotonic() < end and not (table.exists() and len(table.read_text().splitlines()) >= 3):
            time.sleep(0.02)
        cluster.kill()  # kill -9 of the scheduler mid-sweep
        err = sweep.communicate(timeout=120)[1]
    finally:
        cluster.kill()
        cluster.wait()
    assert sweep.returncode == 1, err
    assert "sweep interrupted" in err and "lost the Dask scheduler" in err
    assert "Traceback" not in err and "distributed." not in err, err


# ------------------------------------------------------------- files a scenario names
def _robot_program(tmp_path: Path, file: str) -> Path:
    text = SCENARIO.replace(
        '[path]\nkind = "helix"\npoint = [0.3, 0.0, 0.3]\naxis = [0.0, 0.0, 1.0]\npitch = 0.01\nrate = 1.0',
        f'[path]\nkind = "program"\nfile = "{file}"',
    )
    assert "program" in text
    return _scenario(tmp_path, text, "p.toml")


def _urdf_scenario(tmp_path: Path, urdf: str) -> Path:
    return _scenario(tmp_path, SCENARIO.replace('model = "puma560"', f'urdf = "{urdf}"'), "u.toml")


@pytest.mark.parametrize(
    ("name", "content", "why"),
    [
        ("secrets/passwd", f"root:x:0:0:{SECRET}:/root:/bin/bash\n", "does not end with"),
        ("../elsewhere/env", f"HOME=/root\0{SECRET}=1\0", "does not end with"),
        ("bin.ngc", f"G1 X1\0{SECRET}\0", "binary file"),
    ],
)
def test_a_program_that_is_another_kind_of_file_is_refused_without_echo(tmp_path, capsys, name, content, why):
    work = tmp_path / "work"
    target = work / name
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(content)
    code = main(["run", str(_robot_program(work, name)), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "path.file" in err and "expected a G-code program" in err and why in err
    assert SECRET not in err and "root:x" not in err
    assert not (tmp_path / "out").exists()


def test_a_link_to_another_kind_of_file_and_proc_files_are_refused(tmp_path, capsys):
    (tmp_path / "hidden").write_text(f"{SECRET}\n")
    (tmp_path / "part.ngc").symlink_to(tmp_path / "hidden")
    for name in ("part.ngc", "/proc/self/environ"):
        assert main(["run", str(_robot_program(tmp_path, name)), "--out", str(tmp_path / "o"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "expected a G-code program" in err and SECRET not in err
        assert "PATH=" not in err and "HOME=" not in err
    for name in ("/proc/self/environ", "hidden"):
        assert main(["run", str(_urdf_scenario(tmp_path, name)), "--out", str(tmp_path / "o"), "--quiet"]) == 2
        err = capsys.readouterr().err
        assert "robot.urdf" in err and "expected a URDF file" in err and SECRET not in err and "PATH=" not in err


def test_a_urdf_named_file_that_is_not_xml_is_refused(tmp_path, capsys):
    (tmp_path / "arm.urdf").write_text(f"{SECRET} is not a robot\n")
    assert main(["run", str(_urdf_scenario(tmp_path, "arm.urdf")), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "robot.urdf" in err and "not XML" in err and SECRET not in err


# ------------------------------------------------------------- mesh names in a URDF
def test_package_names_stay_inside_their_package(tmp_path):
    pkg = tmp_path / "share/my_arm"
    (pkg / "meshes").mkdir(parents=True)
    (pkg / "meshes/a.stl").write_text("solid a\nendsolid a\n")
    (tmp_path / "outside.stl").write_text("solid o\nendsolid o\n")
    (pkg / "meshes/link.stl").symlink_to(tmp_path / "outside.stl")
    urdf = pkg / "arm.urdf"
    urdf.write_text("<robot name='x'/>")
    packages = {"my_arm": pkg}
    assert meshes.resolve_mesh_path("package://my_arm/meshes/a.stl", urdf, packages) == pkg / "meshes/a.stl"
    for name in ("package://my_arm/../../outside.stl", "package://my_arm//etc/x.stl", "package://../x/y.stl"):
        with pytest.raises(URDFError, match=r"out of the package|leaves its package"):
            meshes.resolve_mesh_path(name, urdf, packages)
    with pytest.raises(URDFError, match="leaves its package folder"):
        meshes.resolve_mesh_path("package://my_arm/meshes/link.stl", urdf, packages)
    with pytest.raises(URDFError, match="not a mesh file name"):
        meshes.resolve_mesh_path("package://my_arm/../../../etc/passwd", urdf, packages)


def test_absolute_mesh_paths_only_when_asked(tmp_path, monkeypatch):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text("<robot name='x'/>")
    monkeypatch.delenv("CHASLES_ALLOW_ABSOLUTE_MESHES", raising=False)
    for name in ("/opt/meshes/a.stl", "file:///opt/meshes/a.stl"):
        with pytest.raises(URDFError, match=r"absolute mesh path.*CHASLES_ALLOW_ABSOLUTE_MESHES=1"):
            meshes.resolve_mesh_path(name, urdf)
        assert meshes.resolve_mesh_path(name, urdf, allow_absolute=True) == Path("/opt/meshes/a.stl")
    monkeypatch.setenv("CHASLES_ALLOW_ABSOLUTE_MESHES", "1")
    assert meshes.resolve_mesh_path("/opt/meshes/a.stl", urdf) == Path("/opt/meshes/a.stl")
    with pytest.raises(URDFError, match="absolute"):
        meshes.resolve_mesh_path("/opt/meshes/a.stl", urdf, allow_absolute=False)


def test_refused_meshes_are_never_opened_and_their_links_become_solids(tmp_path, monkeypatch):
    pytest.importorskip("trimesh")
    secret = tmp_path / "secret.stl"
    secret.write_text(f"solid {SECRET}\nendsolid\n")
    pkg = tmp_path / "pkg/arm"
    pkg.mkdir(parents=True)
    urdf = pkg / "arm.urdf"
    urdf.write_text(
        f"""<robot name="two">
  <link name="base"><visual><geometry><mesh filename="package://arm/../../secret.stl"/></geometry></visual></link>
  <link name="l1"><visual><geometry><mesh filename="{secret}"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>"""
    )
    opened = []
    real = meshes._read_mesh
    monkeypatch.setattr(meshes, "_read_mesh", lambda f: opened.append(f) or real(f))
    monkeypatch.delenv("CHASLES_ALLOW_ABSOLUTE_MESHES", raising=False)
    with pytest.warns(UserWarning, match="2 mesh") as record:
        parts = meshes.load_urdf_meshes(urdf, package_map={"arm": pkg})
    assert opened == [] and parts.kind == "solids"
    assert SECRET not in str(record[0].message)
