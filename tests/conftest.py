"""Shared fixtures: a PUMA-like 6R arm built from screws, a random-robot factory, a running franka-sim.

The PUMA-like arm (home configuration, base frame, metres)::

    joint 1  revolute about z through the origin                      (waist)
    joint 2  revolute about y through (0, 0, H)                        (shoulder)
    joint 3  revolute about y through (A2, 0, H)                       (elbow, parallel to 2)
    joint 4  revolute about x through the wrist centre W               (forearm roll)
    joint 5  revolute about y through W                                (wrist pitch)
    joint 6  revolute about x through W                                (tool roll)
    W = (A2 + D4, D2, H + A3): D2 is the shoulder offset, A3 the forearm offset.

Joints 4, 5, 6 meet at W (a spherical wrist). At ``q5 = 0`` the axes of
joints 4 and 6 coincide, a wrist singularity.
"""

from __future__ import annotations

import importlib.metadata
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from chasles import SerialRobot, SpatialInertia, se3

# PUMA-like dimensions, m (close to the PUMA 560's: a2 = a3-ish 0.43, d2 ~ 0.15).
H = 0.66
A2 = 0.43
D2 = 0.15
A3 = 0.02
D4 = 0.43
D6 = 0.10
WRIST = np.array([A2 + D4, D2, H + A3])

#: A configuration of the PUMA-like arm well away from its singularities.
PUMA_Q0 = np.array([0.3, -0.4, 1.1, 0.5, 1.0, -0.3])


def robots_dir() -> Path:
    """The robots directory of the installed example-robot-data package; skips the test without it."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed")
    path = Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    if not path.is_dir():
        pytest.skip(f"example-robot-data robots not found at {path}")
    return path


def puma_like_robot(with_inertias: bool = False) -> SerialRobot:
    """The PUMA-like 6R arm described in the module docstring."""
    ex, ey, ez = np.eye(3)
    screws = [
        se3.screw(ez, [0.0, 0.0, 0.0]),
        se3.screw(ey, [0.0, 0.0, H]),
        se3.screw(ey, [A2, 0.0, H]),
        se3.screw(ex, WRIST),
        se3.screw(ey, WRIST),
        se3.screw(ex, WRIST),
    ]
    # Tool frame D6 beyond the wrist centre, its z axis along the base x axis.
    M = np.eye(4)
    M[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    M[:3, 3] = WRIST + [D6, 0.0, 0.0]
    inertias = None
    if with_inertias:
        rng = np.random.default_rng(560)
        coms = [[0, 0, H / 2], [A2 / 2, 0, H], [A2 + D4 / 2, D2, H + A3], WRIST, WRIST, WRIST + [D6 / 2, 0, 0]]
        inertias = [random_inertia(rng, com=c, name=f"link {i + 1}") for i, c in enumerate(coms)]
    return SerialRobot.from_screws(screws, M, inertias=inertias, name="puma_like")


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix (QR of a Gaussian matrix, sign-fixed)."""
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.diag(R))
    if np.linalg.det(Q) < 0:
        Q[:, 0] = -Q[:, 0]
    return Q


def random_pose(rng: np.random.Generator, reach: float = 1.0) -> np.ndarray:
    """A random pose: uniform rotation, translation in a cube of half-side ``reach``."""
    g = np.eye(4)
    g[:3, :3] = random_rotation(rng)
    g[:3, 3] = rng.uniform(-reach, reach, 3)
    return g


def random_inertia(rng: np.random.Generator, com=None, name=None) -> SpatialInertia:
    """A physically consistent random link inertia: a solid box, randomly oriented.

    The principal moments of a box ``m (b^2 + c^2) / 12`` etc. always satisfy the
    triangle inequality, so the inertia is consistent by construction.
    """
    m = rng.uniform(0.5, 5.0)
    a, b, c = rng.uniform(0.05, 0.4, 3)
    moments = m / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = random_rotation(rng)
    Ic = R @ np.diag(moments) @ R.T
    com = rng.uniform(-0.5, 0.5, 3) if com is None else np.asarray(com, dtype=float)
    return SpatialInertia.from_mass_com_inertia(m, com, Ic, name=name)


def random_joint_screw(rng: np.random.Generator, kind: str) -> np.ndarray:
    """A random home screw of a joint of type ``"revolute"``, ``"prismatic"`` or ``"helical"``."""
    axis = rng.normal(size=3)
    point = rng.uniform(-0.5, 0.5, 3)
    if kind == "revolute":
        return se3.screw(axis, point, 0.0)
    if kind == "prismatic":
        return se3.translation(axis)
    if kind == "helical":
        pitch = rng.choice([-1.0, 1.0]) * rng.uniform(0.02, 0.3)
        return se3.screw(axis, point, pitch)
    raise ValueError(f"unknown joint kind {kind!r}")


_KIND_LETTERS = {"R": "revolute", "P": "prismatic", "H": "helical"}


def make_random_robot(rng: np.random.Generator, kinds="RPHRHR", inertias: bool = True) -> SerialRobot:
    """A random serial robot.

    Parameters
    ----------
    rng : numpy.random.Generator
    kinds : str or sequence of str
        Joint types, either letters (``"RPH..."``) or full names.
    inertias : bool
        Attach a random consistent inertia to every link.
    """
    types = [_KIND_LETTERS.get(k, k) for k in kinds]
    screws = np.array([random_joint_screw(rng, k) for k in types])
    links = [random_inertia(rng, name=f"link {i}") for i in range(len(types))] if inertias else None
    return SerialRobot.from_screws(screws, random_pose(rng), joint_types=types, inertias=links, name="random")


@pytest.fixture
def puma_like() -> SerialRobot:
    """The PUMA-like 6R arm (kinematics only)."""
    return puma_like_robot()


@pytest.fixture
def puma_like_with_inertias() -> SerialRobot:
    """The PUMA-like 6R arm with random but physically consistent link inertias (seeded)."""
    return puma_like_robot(with_inertias=True)


@pytest.fixture
def puma_q0() -> np.ndarray:
    """A well-conditioned configuration of the PUMA-like arm."""
    return PUMA_Q0.copy()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


@pytest.fixture
def random_robot():
    """Factory ``random_robot(rng, kinds="RPHRHR", inertias=True)`` -> SerialRobot."""
    return make_random_robot


# Property tests explore at random on a developer's machine (new examples each run) and replay a fixed,
# derandomised sequence in CI, so that a green CI is reproducible.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


# ------------------------------------------------------------------ franka-sim
FRANKA_SIM_SCRIPT = Path(__file__).resolve().parents[1] / "tools" / "franka_sim.sh"


def franka_sim_command(command: str) -> subprocess.CompletedProcess:
    """``tools/franka_sim.sh COMMAND`` (install, start, status, stop), its output captured."""
    return subprocess.run(["bash", str(FRANKA_SIM_SCRIPT), command], capture_output=True, text=True, timeout=600)


def pytest_collection_modifyitems(config, items):
    """Every test on franka-sim runs on one pytest-xdist worker (``--dist loadgroup``): there is one server."""
    for item in items:
        if "franka_sim" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("franka-sim"))


@pytest.fixture(scope="module")
def franka_sim():
    """A running franka-sim on 127.0.0.1 (its server log's path); stopped afterwards if this fixture started it."""
    pytest.importorskip("pylibfranka", reason='pylibfranka is missing: pip install "chasles[franka]"')
    home = Path(os.environ.get("FRANKA_SIM_HOME", FRANKA_SIM_SCRIPT.parents[1] / ".franka-sim"))
    if not (home / "venv" / "bin" / "python").exists() or not (home / "fr3.xml").exists():
        out = franka_sim_command("install")
        if out.returncode != 0:
            pytest.skip(
                f"franka-sim could not be installed ({out.stderr.strip()[-300:]}): run tools/franka_sim.sh install"
            )
    already = franka_sim_command("status").returncode == 0
    if not already:
        out = franka_sim_command("start")
        if out.returncode != 0:
            pytest.fail(f"franka-sim did not start: {out.stdout}{out.stderr}")
    yield home / "server.log"
    if not already:
        franka_sim_command("stop")


# ------------------------------------------------------------------ a drive under way
#: ``python -c`` this with ``MARKER AFTER ARGS...``: ``chasles ARGS`` (as ``python -m chasles`` runs it), its
#: controller writing the law's time to the file MARKER at the first call at or past AFTER s of the law (the
#: loop's law phase: the start-up move and the warm-up calls, t < 0.02 s, come before it).
_LAW_UNDER_WAY = """
import sys
from pathlib import Path

from chasles.cli import main
from chasles.scenario import build

marker, after, args = Path(sys.argv[1]), float(sys.argv[2]), sys.argv[3:]
built = build.build_controller


def build_controller(*a, **k):
    law = built(*a, **k)
    torque, told = law.torque, []

    def marked(t, q, qd):
        if t >= after and not told:
            told.append(t)
            marker.write_text(repr(t))
        return torque(t, q, qd)

    law.torque = marked
    return law


build.build_controller = build_controller
sys.exit(main(args))
"""


def _cpu_seconds(pid: int) -> float:
    """CPU time process ``pid`` has used, s (user + system, from /proc; 0 where there is none)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


#: A drive child that used this much CPU time, s, without its law reaching the wanted time hangs (a cold start:
#: tens of seconds of the kernels' compilation); the wall-clock bound is for a child that hangs without spinning.
DRIVE_CPU_GUARD_S, DRIVE_WALL_GUARD_S = 600.0, 1800.0


@pytest.fixture
def drive_under_way(tmp_path):
    """Factory ``start(args, after=5.0, **popen) -> Popen``: ``chasles ARGS`` in a child, returned once its law
    has run ``after`` s (its time; not a wall-clock wait, which a loaded machine's start-up outlasts: the
    precheck, the kernels' compilation and the start-up move took over 40 s there, and over 900 s with a cold
    cache at load average 18). Fails, with the child's stderr, if it exits before that or hangs (more than
    :data:`DRIVE_CPU_GUARD_S` of CPU or :data:`DRIVE_WALL_GUARD_S` of wall time); kills a child still running at
    teardown."""
    started = []

    def start(args, after=5.0, **popen):
        marker = tmp_path / f"law-under-way-{len(started)}.txt"
        proc = subprocess.Popen([sys.executable, "-c", _LAW_UNDER_WAY, str(marker), str(after), *args], **popen)
        started.append(proc)
        end = time.monotonic() + DRIVE_WALL_GUARD_S
        while not marker.exists():
            hung = _cpu_seconds(proc.pid) > DRIVE_CPU_GUARD_S or time.monotonic() > end
            if proc.poll() is not None or hung:
                proc.kill()
                err = proc.communicate()[1]
                why = "hung" if hung else f"exit {proc.returncode}"
                pytest.fail(f"chasles {' '.join(args)}: {why} before its law reached {after} s: {err}")
            time.sleep(0.1)
        return proc

    yield start
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


# ------------------------------------------------------------------ a law fed the wrench
class HoldRecordingWrench:
    """Holds the arm still (a JointMove from q to q) and records the wrenches it is fed."""

    def __init__(self, model, q, duration):
        from chasles.hardware.franka.driver import JointMove

        self.model, self.base, self.seen = model, JointMove(model, q, q, duration), []

    @property
    def path(self):
        return self.base.path

    def reset(self):
        self.seen = []
        self.base.reset()

    def observe_wrench(self, w):
        self.seen.append(np.array(w))

    def torque(self, t, q, qd):
        return self.base.torque(t, q, qd)


# ------------------------------------------------------------------ scenario texts shared by tests
#: A Panda helix from ``{start}`` with one ``[[controller]]`` table ``{controller}`` (the limits tests).
PANDA_HELIX_SCENARIO = """
[robot]
model = "panda"
start = {start}
[path]
kind = "helix"
point = [0.05, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
pitch = 0.02
rate = 0.3
[[controller]]
{controller}
[simulation]
duration = 2.0
"""

#: A Puma 560 circle of 0.05 s at 1 kHz, its controller tables to be appended (the contact laws' tests).
PUMA_CIRCLE_SCENARIO = """
[robot]
model = "puma560"
start = "qn"

[path]
kind = "circle"
centre = [0.0, 0.03, 0.0]
axis = [0.0, 0.0, 1.0]
rate = 1.0

[simulation]
duration = 0.05
control_rate = 1000.0
"""


# ------------------------------------------------------------------ Pinocchio as the contact laws' oracle
def swap_rows(a):
    """Pinocchio's (linear, angular) rows <-> chasles' (angular, linear)."""
    return np.concatenate([a[3:], a[:3]])


def pinocchio_contact_samples(robot, tmp_path, law, q_start, samples, rng):
    """Yield ``(t, w, law.last, terms)`` at ``samples`` random states near ``q_start``: the law (reset, fed a random
    external wrench ``w``) gives ``tau``, and ``terms`` holds Pinocchio's ``J`` (spatial, chasles' row order),
    ``V = J qd``, ``dV = J qdd + dJ qd`` with ``qdd`` the ABA of ``tau + J' w``, the mass matrix ``A`` and the tool
    pose ``g``."""
    pin = pytest.importorskip("pinocchio")
    import chasles

    urdf = tmp_path / "arm.urdf"
    chasles.urdf.to_urdf(robot, urdf)
    model = pin.buildModelFromUrdf(str(urdf))
    model.armature[:] = robot.armature
    data, fid = model.createData(), model.getFrameId("tool")
    for _ in range(samples):
        t = rng.uniform(0.2, 1.8)
        q, qd, w = q_start + rng.uniform(-0.05, 0.05, robot.n), rng.uniform(-0.5, 0.5, robot.n), rng.uniform(-5, 5, 6)
        law.reset()
        law.observe_wrench(w)
        tau = law.torque(t, q, qd)
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        J = swap_rows(pin.getFrameJacobian(model, data, fid, pin.WORLD))
        qdd = pin.aba(model, data, q, qd, tau + J.T @ w)
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        dJ = swap_rows(pin.getFrameJacobianTimeVariation(model, data, fid, pin.WORLD))
        A = pin.crba(model, data, q)
        A = np.triu(A) + np.triu(A, 1).T
        g = data.oMf[fid].homogeneous
        yield t, w, law.last, {"J": J, "dV": J @ qdd + dJ @ qd, "V": J @ qd, "A": A, "g": g}
