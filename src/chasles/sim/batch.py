"""Many closed loops at once: :func:`simulate_batch`.

``simulate_batch(plants, controller, q0, ...)`` runs ``N`` closed loops of a
twist law on chasles' own rigid-body plant (:class:`~chasles.plants.RigidBodyPlant`
with its ``"rk4"`` integrator) in one compiled loop, spread over the cores
(``numba.prange``, one workspace per run). Each run is the zero-order-hold
loop of :func:`chasles.simulate.simulate` written with the same compiled
cores, so its states, torques, status and stop time are those of
``simulate(plant_i, controller_i, q0_i, qd0_i, duration, ...)`` to round-off.

What varies per run: the plant (its robot, e.g. a payload or parameter
errors, of the same number of joints; its gravity and RK4 substeps), the
initial state, the torque limits, and optionally the controller (``N``
controllers of any twist law, e.g. different gains or models). One
controller is shared: each run gets its own copy of its packed law.

Which laws: those whose whole step compiles, i.e. ``controller._law_update``
is ``None`` after packing: the geodesic, stabilised and accelerating laws,
and :class:`~chasles.control.ScrewTrackingController` with the full task
(any number of joints, with the posture null space) on a
:class:`~chasles.paths.ScrewPath`, or on any other path (a time-optimal one,
a program): its ``g_d``, ``V_d``, ``dV_d`` are then evaluated in Python once
per control step before the loop (all such controllers of a batch share one
path) and written into the law at each step. Any other law (a reduced task, a null-space
callable, adaptive or baseline controllers) needs Python on every step; :func:`simulate_batch` refuses it with a
:class:`~chasles.errors.ArgumentError` naming the law (run :func:`chasles.simulate` in a loop
instead; :func:`batchable` says which case applies).

What is kept: by default only the summary of each run (computed on the fly:
peak and RMS position and orientation errors against the path's ``g_d(t)``
after ``settle``, final errors, torque RMS and peak, the plant Jacobian's
lowest singular value, saturated samples, status, stop time), about 250
bytes a run; with ``keep="trajectories"`` also ``q``, ``qd``, ``tau`` and the
saturation flag of every sample (``(3 n + 1) * 8`` bytes a sample and run),
refused before any work beyond ``max_samples`` samples in all.

Sensor noise and continuous control (``control_period=None``) are
:func:`chasles.simulate`'s only.

Statuses are those of :data:`chasles.simulate.STATUSES` (``ok``,
``singular``, ``joint_limit``, ``velocity_limit``, ``nonfinite``), with the
same messages; :meth:`BatchResult.verdicts` judges every run as
:func:`chasles.verdict.judge` does.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import caps, se3
from .._docstrings import fill
from ..caps import BATCH_MAX_BYTES, SIMULATION_MAX_SAMPLES, SIMULATION_MAX_STEPS
from ..errors import ArgumentError, ArgumentTypeError
from ..model.robot import SerialRobot
from .closed_loop import SimulationResult, _cap, _check_start, _Limits, _period, _whole_periods
from .plants import RigidBodyPlant
from .plants.rigid_body import check_substeps

if TYPE_CHECKING:
    from chasles.control.base import Controller, TwistLaw
    from chasles.sim.verdict import Tolerance

__all__ = ["KEEP", "BatchResult", "PlantStack", "batchable", "simulate_batch"]

#: What :func:`simulate_batch` keeps of each run.
KEEP = ("summary", "trajectories")

_STATUS_NAMES = ("ok", "singular", "joint_limit", "velocity_limit", "nonfinite", "nonfinite", "nonfinite")


def batchable(controller: Controller) -> str | None:
    """Why ``controller`` cannot run in :func:`simulate_batch`, or ``None`` if it can.

    Parameters
    ----------
    controller : Controller
        Any controller.

    Returns
    -------
    str or None
        ``None`` when the law's whole step compiles; else a sentence naming
        the law and what needs Python on every step.

    Notes
    -----
    Packing the law resets the controller (as :func:`chasles.simulate` does
    before a run).
    """
    from ..control.base import TwistLaw

    name = type(controller).__name__
    if not isinstance(controller, TwistLaw):
        return f"{name} is not a twist law (chasles.control.base.TwistLaw); only twist laws run in a compiled batch"
    controller.reset()
    controller._compile()
    if controller._law_update is not None and not _tabulated(controller):
        what = []
        if not controller._full:
            what.append(f"its reduced task {controller.controlled_directions}")
        path = getattr(controller, "path", None)
        if path is not None:
            from ..motion.paths import ScrewPath

            if type(path) is not ScrewPath:
                what.append(f"its path ({type(path).__name__}, no compiled form)")
        if controller.redundancy and controller.null_space is not None:
            from ..control.posture import Posture

            ns = controller.null_space
            if not (isinstance(ns, Posture) and ns.limit_gain == 0.0):
                what.append("its null-space task (evaluated in Python)")
        reason = ", ".join(what) if what else "its twist rate (evaluated in Python)"
        controller.reset()
        return (
            f"{name} ({controller.law_name}) needs Python on every step: {reason}; "
            "run chasles.simulate in a loop for it"
        )
    controller.reset()
    return None


def _tabulated(controller) -> bool:
    """Whether the packed law's only Python step is writing its path's reference (tabulated before the loop)."""
    return controller._law_update == getattr(controller, "_update_reference", None)


def _reference(ctrl_list, t) -> np.ndarray:
    """``(len(t), 24)``: ``g_d`` rows, ``V_d``, ``dV_d`` of the one path of the tabulated laws (one dummy row if none)."""
    laws = [c for c in ctrl_list if c._law_update is not None and _tabulated(c)]
    if not laws:
        return np.zeros((1, 24))
    shared = {id(c.path) for c in laws}
    if len(shared) > 1:
        raise ArgumentError(
            f"the controllers whose path is evaluated in Python ({type(laws[0].path).__name__}, ...) must share "
            f"one path object; got {len(shared)} different paths"
        )
    path = laws[0].path
    ref = np.empty((len(t), 24))
    for k, tk in enumerate(t):
        ref[k, :12] = path.pose(tk)[:3].ravel()
        ref[k, 12:18] = path.twist(tk)
        ref[k, 18:] = path.twist_rate(tk)
    if not np.all(np.isfinite(ref)):
        raise ArgumentError(f"the path {type(path).__name__} is not finite at some control step")
    return ref


# ------------------------------------------------------------------ plants
class PlantStack:
    """``N`` variants of one robot's rigid-body plant, packed for :func:`simulate_batch` without ``N`` robots.

    Run ``i``'s true robot is ``with_payload(robot.replace(inertias=robot.inertias * mass_scale[i][:, None,
    None]), payload_mass[i], payload_com[i])`` (:func:`chasles.models.with_payload`, a point mass), integrated
    as ``RigidBodyPlant(that robot, gravity=gravity, substeps=substeps)``; the stack computes its packed
    links directly (10^4 variants in milliseconds, where building 10^4 validated robots takes seconds).
    Kinematics, friction and limits are the robot's.

    Parameters
    ----------
    robot : SerialRobot
        The nominal robot, with inertias.
    payload_mass : array_like, shape (N,), optional
        Payload masses, kg, finite and >= 0 (default none).
    payload_com : array_like, shape (N, 3) or (3,), optional
        Payload centres of mass in the tool frame, m (default the tool origin).
    mass_scale : array_like, shape (N, n) or (N,), optional
        Factor on each link's spatial inertia (mass and rotational inertia
        together, centre of mass kept), positive (default 1).
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    substeps : int or "auto"
        RK4 steps per control period; ``"auto"`` (default) chooses them per run
        as :class:`~chasles.plants.RigidBodyPlant` does, from that run's true
        robot at its start.

    Raises
    ------
    chasles.errors.ArgumentError
        On a bad variant, no variant (``N = 0``), or, before any allocation, arrays estimated beyond
        :data:`chasles.caps.BATCH_MAX_BYTES`.

    Attributes
    ----------
    robot : SerialRobot
        The nominal robot.
    links : numpy.ndarray, shape (N, n, LINK_WIDTH)
        The packed true robots (layout of :mod:`chasles._kernels`).
    """

    def __init__(
        self,
        robot: SerialRobot,
        *,
        payload_mass: ArrayLike | None = None,
        payload_com: ArrayLike | None = None,
        mass_scale: ArrayLike | None = None,
        gravity: ArrayLike | None = None,
        substeps: int | str = "auto",
    ) -> None:
        from .._compiled import api as fast
        from ..algorithms import dynamics

        if not isinstance(robot, SerialRobot):
            raise ArgumentTypeError(f"robot must be a SerialRobot with inertias, got {robot!r}")
        if not robot.has_dynamics:
            raise ArgumentError(f"robot must be a SerialRobot with inertias, got {robot!r}")
        n = robot.n
        mass, com, scale, N = _variants(payload_mass, payload_com, mass_scale, n)
        base = fast._packed(robot)
        width = base.links.shape[1]
        # the packed links (N, n, W), the last links' copies of _add_payload (3 x (N, W)), scale, mass and com
        _check_memory(N * 8 * (n * width + 3 * width + 2 * n + 4), f"a PlantStack of {N} variants of {n} joints")
        k = fast._k()
        links = np.repeat(base.links[None], N, axis=0)
        factor = np.broadcast_to(scale, (N, n))
        links[:, :, k.L_MASS] *= factor
        links[:, :, k.L_IC : k.L_IC + 6] *= factor[:, :, None]
        if mass is not None:
            _add_payload(links[:, -1], k, robot.home_pose, np.broadcast_to(mass, (N,)), np.broadcast_to(com, (N, 3)))
        substeps = check_substeps(substeps)  # type: ignore[assignment]  # error=True: never None
        self.robot = robot
        self.links = np.ascontiguousarray(links)
        self.gravity = dynamics._check_gravity(dynamics.GRAVITY if gravity is None else gravity)
        self.substeps = substeps
        self._mass = None if mass is None else np.broadcast_to(mass, (N,)).copy()
        self._com = np.broadcast_to(com, (N, 3)).copy()
        self._scale = np.broadcast_to(scale, (N, n)).copy()

    def __len__(self) -> int:
        return len(self.links)

    @fill
    def true_robot(self, i: int) -> SerialRobot:
        """Run ``i``'s true robot as a :class:`~chasles.SerialRobot` (built on demand).

        %(params_run_index)s

        Returns
        -------
        SerialRobot
            ``with_payload(robot.replace(inertias=...), mass, com)``.
        """
        from ..model.library import with_payload

        r = self.robot
        scaled = r.replace(inertias=r.inertias * self._scale[i][:, None, None])
        return scaled if self._mass is None else with_payload(scaled, self._mass[i], self._com[i])


def _check_memory(estimate: int, what: str) -> None:
    """Refuse, before any allocation, arrays estimated at more than :data:`chasles.caps.BATCH_MAX_BYTES`."""
    if estimate > BATCH_MAX_BYTES:
        raise ArgumentError(
            f"{what} needs about {estimate / 2**30:.3g} GiB of arrays, more than chasles.caps.BATCH_MAX_BYTES = "
            f"{BATCH_MAX_BYTES / 2**30:.3g} GiB; split it into smaller batches"
        )


def _batch_bytes(N: int, n: int, S: int, keep_all: bool, width: int, law: int) -> int:
    """Bytes of the arrays of a :func:`simulate_batch` of ``N`` runs of ``n`` joints and ``S`` samples.

    Per run: the plant's packed links and home, its law, states, limits, stop bounds, outputs and summary
    (float64 or int64), the kept trajectories' ``(3 n + 1)`` values a sample, and about 200 bytes of
    Python per run (the per-run lists).
    """
    per_run = 8 * (2 * n * width + 16 + law + 40 + 11 * n) + 200
    if keep_all:
        per_run += S * (3 * n * 8 + 1)
    return N * per_run


def _variants(payload_mass, payload_com, mass_scale, n: int):
    """``(mass (N,) or None, com (3,) or (N, 3), scale (n,) or (N, n), N)`` of a :class:`PlantStack`, checked."""
    sizes = {}
    mass = None if payload_mass is None else se3.as_real_array(payload_mass, "payload_mass")
    if mass is not None:
        if mass.ndim != 1 or not np.all((mass >= 0) & (mass <= caps.ARRAY_MAX_MAGNITUDE)):
            raise ArgumentError(
                f"payload_mass must be N finite masses >= 0 (kg), at most {caps.ARRAY_MAX_MAGNITUDE:g}, "
                f"got {mass.tolist()[:8] if mass.ndim == 1 else mass.shape}"
            )
        sizes["payload_mass"] = len(mass)
    com = np.zeros(3) if payload_com is None else se3.as_real_array(payload_com, "payload_com")
    # |com| within caps.SCENARIO_MAX_DISTANCE: with a mass, m |c|^2 stays finite (1e200 m overflowed the inertia).
    if com.shape[-1:] != (3,) or com.ndim > 2 or not np.all(np.abs(com) <= caps.SCENARIO_MAX_DISTANCE):
        raise ArgumentError(
            f"payload_com must be (3,) or (N, 3) finite positions (m, tool frame) within "
            f"+-{caps.SCENARIO_MAX_DISTANCE:g} m, got {com.tolist() if com.size <= 24 else com.shape}"
        )
    if com.ndim == 2:
        sizes["payload_com"] = len(com)
    scale = np.ones(n) if mass_scale is None else se3.as_real_array(mass_scale, "mass_scale")
    if scale.ndim == 1 and mass_scale is not None:
        scale = scale[:, None] * np.ones(n)
    if scale.ndim == 2 and mass_scale is not None:
        sizes["mass_scale"] = len(scale)
    if scale.shape[-1] != n or not np.all((scale > 0) & (scale <= caps.ARRAY_MAX_MAGNITUDE)):
        raise ArgumentError(
            f"mass_scale must be (N,) or (N, {n}) positive factors, at most {caps.ARRAY_MAX_MAGNITUDE:g}, "
            f"got {scale.tolist() if scale.size <= 24 else scale.shape}"
        )
    N = _broadcast(sizes) if sizes else 1
    if N < 1:
        raise ArgumentError(
            "a PlantStack needs at least one variant; got none ("
            + ", ".join(f"{k} of length {v}" for k, v in sizes.items())
            + ")"
        )
    return mass, com, scale, N


def _add_payload(last, k, home_pose, mp, com_t) -> None:
    """Add point masses ``mp`` (N,) at ``com_t`` (N, 3, tool frame) to the packed last links ``last`` (N, W), in place."""
    H = np.asarray(home_pose, dtype=float)
    p = com_t @ H[:3, :3].T + H[:3, 3]  # base frame at q = 0
    m = last[:, k.L_MASS].copy()
    c = last[:, k.L_COM : k.L_COM + 3].copy()
    total = m + mp
    new_c = (m[:, None] * c + mp[:, None] * p) / total[:, None]
    Ic = last[:, k.L_IC : k.L_IC + 6].copy()
    for w, d in ((m, c - new_c), (mp, p - new_c)):  # parallel axes: w (|d|^2 I - d d')
        d2 = np.einsum("ni,ni->n", d, d)
        Ic[:, 0] += w * (d2 - d[:, 0] ** 2)
        Ic[:, 1] += w * (d2 - d[:, 1] ** 2)
        Ic[:, 2] += w * (d2 - d[:, 2] ** 2)
        Ic[:, 3] -= w * d[:, 0] * d[:, 1]
        Ic[:, 4] -= w * d[:, 0] * d[:, 2]
        Ic[:, 5] -= w * d[:, 1] * d[:, 2]
    last[:, k.L_MASS] = total
    last[:, k.L_COM : k.L_COM + 3] = new_c
    last[:, k.L_IC : k.L_IC + 6] = Ic


# ------------------------------------------------------------------ result
@dataclass
class BatchResult:
    """The runs of :func:`simulate_batch`: arrays with one entry per run (leading axis ``N``).

    Attributes
    ----------
    status : numpy.ndarray, shape (N,) of str
        Each run's :data:`chasles.simulate.STATUSES` entry.
    messages : list of str
        What ended each run early, with the time (as ``simulate``'s
        ``message``); empty for ``ok``.
    samples : numpy.ndarray, shape (N,) of int
        Samples of each run (``steps + 1`` for a run that reached the
        duration; a failed run ends on the state at the failure).
    t_stop : numpy.ndarray, shape (N,)
        Time of each run's last sample, s.
    position_rms_mm, position_peak_mm : numpy.ndarray, shape (N,)
        Tool position error against ``g_d(t)`` from ``t >= settle`` on, mm
        (NaN without a path or without samples after ``settle``).
    orientation_rms_deg, orientation_peak_deg : numpy.ndarray, shape (N,)
        Tool orientation error, deg, likewise.
    final_position_mm, final_orientation_deg : numpy.ndarray, shape (N,)
        The errors at the last sample.
    torque_rms, torque_peak : numpy.ndarray, shape (N,)
        Over joints and the commanded samples from ``settle`` on, N m.
    sigma_min : numpy.ndarray, shape (N,)
        Lowest smallest singular value of the plant's Jacobian over the samples.
    saturated_fraction : numpy.ndarray, shape (N,)
        Fraction of samples with some torque clipped.
    speed_ratio : numpy.ndarray, shape (N,)
        Largest ``|qd_i| / velocity_limit_i`` over the samples (0 without finite limits).
    controller_sigma_min, damped_steps : numpy.ndarray, shape (N,)
        The law's diagnostics: lowest ``sigma_min`` of its controlled rows
        and the damped-least-squares steps.
    q_last, qd_last : numpy.ndarray, shape (N, n)
        The state at each run's last sample, rad and rad/s.
    t : numpy.ndarray, shape (steps + 1,)
        The sample times, s.
    q, qd, tau : numpy.ndarray, shape (N, steps + 1, n), or None
        With ``keep="trajectories"``: the samples (rad, rad/s, N m); past
        ``samples[i]`` unused (NaN); ``tau`` NaN at a failed run's last sample.
    saturated : numpy.ndarray, shape (N, steps + 1) of bool, or None
        Whether some torque was clipped at each sample.
    settle : float
        s.
    control_period : float
        s.
    wall_time : float
        Wall time of the compiled loop, s.
    threads : int
        Threads the loop ran on.
    """

    status: np.ndarray
    messages: list
    samples: np.ndarray
    t_stop: np.ndarray
    position_rms_mm: np.ndarray
    position_peak_mm: np.ndarray
    orientation_rms_deg: np.ndarray
    orientation_peak_deg: np.ndarray
    final_position_mm: np.ndarray
    final_orientation_deg: np.ndarray
    torque_rms: np.ndarray
    torque_peak: np.ndarray
    sigma_min: np.ndarray
    saturated_fraction: np.ndarray
    speed_ratio: np.ndarray
    controller_sigma_min: np.ndarray
    damped_steps: np.ndarray
    q_last: np.ndarray
    qd_last: np.ndarray
    t: np.ndarray
    q: np.ndarray | None = None
    qd: np.ndarray | None = None
    tau: np.ndarray | None = None
    saturated: np.ndarray | None = None
    settle: float = 0.0
    control_period: float = 1e-3
    wall_time: float = 0.0
    threads: int = 1
    _robots: list = field(default_factory=list, repr=False)
    _controller_names: list = field(default_factory=list, repr=False)

    def __len__(self) -> int:
        return len(self.status)

    def __repr__(self) -> str:
        names, counts = np.unique(self.status, return_counts=True)
        statuses = ", ".join(f"{s}: {c}" for s, c in zip(names, counts, strict=True))
        kept = "trajectories" if self.q is not None else "summaries"
        return (
            f"BatchResult({len(self)} runs of {len(self.t)} samples, {statuses}; {kept} kept; "
            f"{self.wall_time:.3g} s on {self.threads} threads)"
        )

    @property
    def ok(self) -> np.ndarray:
        """Whether each run reached its duration, shape (N,) of bool."""
        return self.status == "ok"

    @fill
    def summary(self, i: int) -> dict:
        """Run ``i``'s figures with the keys of :func:`chasles.metrics.summary` that a batch computes.

        %(params_run_index)s

        Returns
        -------
        dict
            ``position_rms_mm``, ``position_peak_mm``, ``orientation_rms_deg``,
            ``orientation_peak_deg``, ``torque_rms``, ``torque_peak``,
            ``sigma_min``, ``saturated_fraction``, ``final_position_mm``,
            ``final_orientation_deg``, ``duration`` (s reached), ``status``.
        """
        i = self._index(i)
        keys = (
            "position_rms_mm",
            "position_peak_mm",
            "orientation_rms_deg",
            "orientation_peak_deg",
            "torque_rms",
            "torque_peak",
            "sigma_min",
            "saturated_fraction",
            "final_position_mm",
            "final_orientation_deg",
        )
        out: dict[str, float | str] = {k: float(getattr(self, k)[i]) for k in keys}
        out["duration"] = float(self.t_stop[i])
        out["status"] = str(self.status[i])
        return out

    @fill
    def result(self, i: int) -> SimulationResult:
        """Run ``i`` as the :class:`~chasles.simulate.SimulationResult` ``simulate`` returns.

        %(params_run_index)s

        Returns
        -------
        SimulationResult
            Its samples, with the plant's tool poses, twists and singular
            values computed here; ``control_steps`` the commanded samples;
            ``step_times`` empty (the batch does not time single steps).

        Raises
        ------
        chasles.errors.ArgumentError
            If the batch kept no trajectories (``keep="summary"``).
        """
        if self.q is None:
            raise ArgumentError('this batch kept only summaries; run simulate_batch(..., keep="trajectories")')
        from .closed_loop import _recorded_result

        i = self._index(i)
        m = int(self.samples[i])
        robot = self._robots[i]
        return _recorded_result(
            SimulationResult,
            robot,
            self.t[:m].copy(),
            self.q[i, :m].copy(),
            self.qd[i, :m].copy(),  # type: ignore[index]  # kept with q (checked above)
            self.tau[i, :m].copy(),  # type: ignore[index]  # as qd
            status=str(self.status[i]),
            message=self.messages[i],
            control_period=self.control_period,
            saturated=self.saturated[i, :m].copy(),  # type: ignore[index]  # as qd
            control_steps=int(np.all(np.isfinite(self.tau[i, :m]), axis=1).sum()),  # type: ignore[index]  # as qd
            controller=self._controller_names[i],
            plant=f"RigidBodyPlant({robot!r}, integrator='rk4')",
        )

    def verdicts(self, tolerance: Tolerance | None = None) -> np.ndarray:
        """Each run's :func:`chasles.verdict.judge` status, shape (N,) of str.

        Parameters
        ----------
        tolerance : chasles.verdict.Tolerance, optional
            Default ``Tolerance()``.

        Returns
        -------
        numpy.ndarray, shape (N,) of str
            By the precedence of :data:`chasles.verdict.STATUSES`: the
            engine's status, then ``velocity_limit`` (``speed_ratio > 1``),
            ``singular`` (``sigma_min`` below ``tolerance.sigma_min``),
            ``saturated`` and ``off_path`` (peak errors beyond the tolerances).
        """
        from .verdict import Tolerance

        tol = Tolerance() if tolerance is None else tolerance
        out = np.array(self.status, dtype=object)
        with np.errstate(invalid="ignore"):
            singular = np.isfinite(self.sigma_min) & (self.sigma_min < tol.sigma_min)
            speed = self.speed_ratio > 1.0
            saturated = self.saturated_fraction > tol.saturation_fraction
            off = (np.isfinite(self.position_peak_mm) & (self.position_peak_mm > tol.position_mm)) | (
                np.isfinite(self.orientation_peak_deg) & (self.orientation_peak_deg > tol.orientation_deg)
            )
        ok = out == "ok"
        # engine statuses first (singular before velocity_limit), then saturated, off_path
        engine_rank = {s: r for r, s in enumerate(("singular", "joint_limit", "velocity_limit", "nonfinite"))}
        for i in range(len(out)):
            found = [] if ok[i] else [out[i]]
            if speed[i]:
                found.append("velocity_limit")
            if singular[i]:
                found.append("singular")
            engine = sorted({s for s in found}, key=lambda s: engine_rank.get(s, 99))
            if engine:
                out[i] = engine[0]
            elif saturated[i]:
                out[i] = "saturated"
            elif off[i]:
                out[i] = "off_path"
            else:
                out[i] = "ok"
        return out.astype(str)

    def _index(self, i) -> int:
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or not -len(self) <= i < len(self):
            raise ArgumentError(f"run index must be an integer in [0, {len(self)}), got {i!r}")
        return int(i) % len(self)


# ------------------------------------------------------------------ inputs
def _plants(plants):
    """``(robots, links (P, n, W), home (P, 4, 4), gravity (P, 3), substeps (P,))`` of the plants given."""
    from .._compiled import api as fast

    if isinstance(plants, PlantStack):
        P = len(plants)
        home = np.repeat(np.asarray(fast._packed(plants.robot).home)[None], P, axis=0)
        return (
            [plants.robot],
            plants.links,
            home,
            np.tile(plants.gravity, (P, 1)),
            np.full(P, _AUTO if plants.substeps == "auto" else plants.substeps, np.int64),
        )
    items = list(plants) if isinstance(plants, Sequence) and not isinstance(plants, str) else [plants]
    if not items:
        raise ArgumentError("plants must be a plant, a robot, or a non-empty sequence of them, got an empty sequence")
    out = []
    for k, p in enumerate(items):
        if isinstance(p, SerialRobot):
            p = RigidBodyPlant(p)
        if not isinstance(p, RigidBodyPlant):
            raise ArgumentTypeError(
                f"plants[{k}] must be a chasles.plants.RigidBodyPlant, a SerialRobot or a PlantStack, got "
                f"{type(p).__name__} (other plants, e.g. MuJoCo, run through chasles.simulate)"
            )
        if p.integrator != "rk4":
            raise ArgumentError(
                f"plants[{k}] uses the integrator {p.integrator!r}; the compiled batch integrates by 'rk4' only"
            )
        out.append(p)
    packs = [fast._packed(p.robot) for p in out]
    return (
        [p.robot for p in out],
        np.stack([pk.links for pk in packs]),
        np.stack([pk.home for pk in packs]),
        np.stack([np.asarray(p.gravity, dtype=float) for p in out]),
        np.array([_AUTO if p.substeps == "auto" else p.substeps for p in out], dtype=np.int64),
    )


#: ``substeps="auto"`` in the per-run array of RK4 steps (resolved by :func:`_resolve_substeps`).
_AUTO = 0


def _resolve_substeps(substeps, links, q0, dt, robots):
    """Each run's RK4 steps per period, as ``RigidBodyPlant.steps_for`` gives them after ``reset(q0)``.

    ``substeps`` (N,) holds a count or :data:`_AUTO`; ``links`` (N, n, W) the true robots, packed; ``q0`` (N, n);
    ``robots`` (N,) their descriptions, for the message.
    A given count whose step is unstable for the friction at the run's start is refused, naming the run.
    """
    from .._compiled import api as fast
    from .._compiled import kernels as _kernels
    from ..algorithms import dynamics
    from .plants.rigid_body import RK4_STABILITY, _unstable_step_message, rk4_substeps

    k = fast._k()
    slope = dynamics._friction_slope(links[..., k.L_VISC], links[..., k.L_COUL], links[..., k.L_CVEL])
    rates = np.zeros(len(links))
    rows = np.flatnonzero(np.any(slope > 0, axis=1))
    if len(rows):
        n = links.shape[1]
        A = np.empty((len(rows), n, n))
        for j, r in enumerate(rows):  # copies: the runs' arrays may be read-only broadcasts
            _kernels.mass_matrix_one(np.array(links[r]), np.array(q0[r]), A[j])
        rates[rows] = dynamics._largest_rate(slope[rows], A)
    out = np.empty(len(links), np.int64)
    for i, (given, rate) in enumerate(zip(substeps, rates, strict=True)):
        if given == _AUTO:
            out[i] = rk4_substeps(rate, dt)
        elif dt / given * rate > RK4_STABILITY:
            raise ArgumentError(_unstable_step_message(f"run {i} ({robots[i].name!r})", rate, dt, int(given)))
        else:
            out[i] = given
    return out


def _controllers(controller) -> list:
    items = list(controller) if isinstance(controller, Sequence) else [controller]
    if not items:
        raise ArgumentError("controller must be a twist law or a non-empty sequence of them, got an empty sequence")
    for k, c in enumerate(items):
        why = batchable(c)
        if why is not None:
            raise ArgumentError(f"controller[{k}]: {why}")
    for c in items:  # packed afresh (a shared controller once), as simulate's reset and first call do
        c.reset()
        c._compile()
    return items


def _states(value, name: str, n: int, default_zero: bool) -> np.ndarray:
    if value is None and default_zero:
        return np.zeros((1, n))
    a = se3.as_real_array(value, name)
    if a.ndim == 1:
        a = a[None]
    if a.ndim != 2 or a.shape[1] != n or a.shape[0] < 1:
        raise ArgumentError(f"{name} must have shape ({n},) or (N, {n}) (rad, rad/s), got {np.shape(value)}")
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.all(np.isfinite(a), axis=1))[0])
        raise ArgumentError(f"{name}[{bad}] must be finite, got {a[bad].tolist()}")
    # The compiled law's own bounds (caps; law_kernels._check_call), checked here where the states enter.
    bound, unit = (caps.JOINT_MAX_RATE, "rad/s or m/s") if name == "qd0" else (caps.JOINT_MAX_COORDINATE, "rad or m")
    if not np.all(np.abs(a) <= bound):
        bad = int(np.flatnonzero(~np.all(np.abs(a) <= bound, axis=1))[0])
        raise ArgumentError(f"{name}[{bad}] must be within +-{bound:g} ({unit}), got {a[bad].tolist()}")
    return np.ascontiguousarray(a, dtype=float)


def _broadcast(counts: dict) -> int:
    sizes = {k: v for k, v in counts.items() if v != 1}
    if len(set(sizes.values())) > 1:
        raise ArgumentError(
            "the number of runs must agree (or be 1, shared): " + ", ".join(f"{k} gives {v}" for k, v in counts.items())
        )
    return next(iter(sizes.values()), 1)


def _torque_max(value, robots, N: int, n: int) -> np.ndarray:
    if value is None:
        return np.full((N, n), np.inf)
    if isinstance(value, str):
        if value != "robot":
            raise ArgumentError(
                f"torque_limits must be None, 'robot', a number or (n,) or (N, n) limits, got {value!r}"
            )
        return np.array([r.effort_limits for r in robots], dtype=float)
    lim = se3.as_real_array(value, "torque_limits")
    try:
        lim = np.broadcast_to(lim, (N, n)).astype(float)
    except ValueError:
        raise ArgumentError(
            f"torque_limits must be a number, {n} limits or ({N}, {n}) limits (N m), got shape {np.shape(value)}"
        ) from None
    if np.any(np.isnan(lim)) or np.any(lim <= 0):
        raise ArgumentError(f"torque_limits must be positive (N m), got {np.unique(lim).tolist()[:8]}")
    return np.ascontiguousarray(lim)


def _pick(items: Sequence | np.ndarray, i: int):
    return items[0] if len(items) == 1 else items[i]


def _same_kinematics(links, home, model) -> bool:
    return np.array_equal(links[:, :6], model.links[:, :6]) and np.array_equal(home, model.home)


# --------------------------------------------------------------- simulate
def simulate_batch(
    plants: RigidBodyPlant | SerialRobot | Sequence[Any] | PlantStack,
    controller: TwistLaw | Sequence[TwistLaw],
    q0: ArrayLike,
    qd0: ArrayLike | None = None,
    duration: float = 1.0,
    *,
    control_period: float = 1e-3,
    torque_limits: str | float | ArrayLike | None = None,
    path: Any = None,
    settle: float = 0.0,
    keep: str = "summary",
    stop_at_joint_limits: bool = True,
    stop_at_velocity_limits: bool = True,
    threads: int | None = None,
    max_samples: int = SIMULATION_MAX_SAMPLES,
    max_steps: int = SIMULATION_MAX_STEPS,
) -> BatchResult:
    """Run ``N`` closed loops of a twist law on chasles' rigid-body plant in one compiled, parallel loop.

    Run ``i`` is ``simulate(plants[i], controller[i], q0[i], qd0[i], duration,
    control_period=..., torque_limits=...)`` (a single plant, controller or
    state is shared by every run).

    Parameters
    ----------
    plants : RigidBodyPlant, SerialRobot, sequence of them (length N), or PlantStack
        The true robots (a robot means ``RigidBodyPlant(robot)``), all with
        the controller's number of joints ``n``, integrated by ``"rk4"``; a
        :class:`PlantStack` gives ``N`` variants of one robot already packed.
    controller : TwistLaw or sequence of TwistLaw (length N)
        A law whose whole step compiles (see :func:`batchable`); reset and
        packed here (each run gets its own copy of the packed law). With one
        controller a run, each controller's ``diagnostics`` end as after
        ``simulate``; a shared controller's are left as packed (the per-run
        counts are in the result).
    q0 : array_like, shape (n,) or (N, n)
        Initial joint positions, rad (m).
    qd0 : array_like, shape (n,) or (N, n), optional
        Initial joint velocities, rad/s; default zero.
    duration : float
        s, positive.
    control_period : float
        Keyword only (as every option below). Zero-order-hold period, s
        (default 1 kHz), at most ``duration``.
    torque_limits : None, "robot", float or array_like, shape (n,) or (N, n)
        Symmetric saturation ``|tau_i| <= limit_i``, N m; ``"robot"``: each
        plant robot's ``effort_limits``.
    path : optional
        The desired motion (``pose(t)``) the errors are measured against;
        default the controllers' ``path`` (one object shared by all), else
        no pose errors (NaN).
    settle : float
        Ignore samples before this time in the RMS and peak figures, s (as
        :func:`chasles.metrics.summary`).
    keep : {"summary", "trajectories"}
        Keep the summary of each run only (default), or also every sample.
    stop_at_joint_limits, stop_at_velocity_limits : bool
        End a run as ``simulate`` does (statuses ``"joint_limit"``,
        ``"velocity_limit"``).
    threads : int, optional
        Threads of the compiled loop (default numba's, the number of cores).
    max_samples : int
        With ``keep="trajectories"``, refuse before any work a batch of more
        samples in all (runs times samples a run; default
        :data:`chasles.caps.SIMULATION_MAX_SAMPLES`, about 0.2 GB for 6 joints).
    max_steps : int
        Refuse runs of more control steps each (default
        :data:`chasles.caps.SIMULATION_MAX_STEPS`).

    Returns
    -------
    BatchResult
        Per-run arrays; :meth:`BatchResult.result` gives run ``i`` as a
        :class:`~chasles.simulate.SimulationResult` when trajectories are kept.

    Raises
    ------
    chasles.errors.ArgumentError
        Before any work: a law that cannot run compiled (naming it), plants
        or states of the wrong number of joints, counts of runs that
        disagree, no run at all, a bad option, a start outside the limits, too many
        samples to keep, or arrays estimated beyond :data:`chasles.caps.BATCH_MAX_BYTES` (a ``ValueError``;
        :class:`~chasles.errors.ArgumentTypeError`, also a ``TypeError``,
        for an argument of the wrong type).
    """
    robots, p_links, p_home, p_gravity, p_substeps = _plants(plants)
    ctrl_list = _controllers(controller)
    n = _joint_count(ctrl_list, robots)
    Q0, QD0 = _states(q0, "q0", n, False), _states(qd0, "qd0", n, True)
    counts = {"plants": len(p_links), "controller": len(ctrl_list), "q0": len(Q0), "qd0": len(QD0)}
    N = _broadcast(counts)
    if N < 1:  # numpy's "need at least one array to stack" otherwise
        raise ArgumentError(
            "simulate_batch needs at least one run; got " + ", ".join(f"{k}: {v}" for k, v in counts.items())
        )
    dt, steps = _timing(duration, control_period, _cap(max_steps, "max_steps"))
    settle = _settle(settle)
    stops = (stop_at_joint_limits, stop_at_velocity_limits)
    _check_options(keep, *stops, threads)
    keep_all = keep == "trajectories"
    _check_kept(keep_all, N, steps + 1, n, _cap(max_samples, "max_samples"))
    law_width = max(len(c._law) for c in ctrl_list)
    _check_memory(_batch_bytes(N, n, steps + 1, keep_all, p_links.shape[2], law_width), f"a batch of {N} runs")
    per_run = [_pick(robots, i) for i in range(N)]
    torque_max = _torque_max(torque_limits, per_run, N, n)
    for i in range(N):
        _check_start(per_run[i], _pick(Q0, i), _pick(QD0, i), *stops, f"[{i}]")
    t = np.arange(steps + 1) * dt
    path, gd = _desired(path, ctrl_list, t)
    runs = _pack(ctrl_list, per_run, (p_links, p_home, p_gravity, p_substeps), Q0, QD0, dt, torque_max, stops)
    out = _Outputs(N, steps + 1, n, keep_all)
    ref = _reference(ctrl_list, t)
    timing = _run_compiled(runs, out, dt, steps, settle, (gd, path is not None, ref), keep_all, threads)
    if len(ctrl_list) == N and len({id(c) for c in ctrl_list}) == N:  # one controller a run: its diagnostics
        for c, d in zip(ctrl_list, runs.diags, strict=True):
            c.diagnostics.counts[:] = d
    return _batch_result(out, runs.diags, t, dt, n, path is None, keep_all, per_run, ctrl_list, stops, settle, timing)


# ------------------------------------------------- the steps of simulate_batch


def _joint_count(ctrl_list, robots) -> int:
    """The controllers' number of joints ``n``, which every controller and plant must share."""
    n = ctrl_list[0].model.n
    for k, c in enumerate(ctrl_list):
        if c.model.n != n:
            raise ArgumentError(f"controller[{k}] has {c.model.n} joints; controller[0] has {n}")
    for k, r in enumerate(robots):
        if r.n != n:
            raise ArgumentError(f"plants[{k}] ({r.name!r}) has {r.n} joints; the controller's model has {n}")
    return n


def _timing(duration, control_period, max_steps: int) -> tuple[float, int]:
    """``(dt, steps)`` of every run: the control period, s, and the whole periods in ``duration``."""
    T = se3.as_real(duration, "duration")
    if not (math.isfinite(T) and T > 0):
        raise ArgumentError(f"duration must be positive and finite (s), got {duration!r}")
    if control_period is None:
        raise ArgumentError("control_period must be a period in s; continuous control runs through chasles.simulate")
    dt = _period(control_period, "control_period", T)
    steps = _whole_periods(T, dt)
    if steps > max_steps:
        raise ArgumentError(
            f"each run needs {steps} control steps ({T!r} s at {dt!r} s), more than max_steps={max_steps}"
        )
    return dt, steps


def _settle(settle) -> float:
    settle = se3.as_real(settle, "settle")
    if not (math.isfinite(settle) and settle >= 0):
        raise ArgumentError(f"settle must be a finite time >= 0 (s), got {settle!r}")
    return settle


def _check_options(keep, stop_at_joint_limits, stop_at_velocity_limits, threads) -> None:
    if keep not in KEEP:
        raise ArgumentError(f"keep must be one of {KEEP}, got {keep!r}")
    for name, flag in (
        ("stop_at_joint_limits", stop_at_joint_limits),
        ("stop_at_velocity_limits", stop_at_velocity_limits),
    ):
        if not isinstance(flag, bool | np.bool_):
            raise ArgumentTypeError(f"{name} must be True or False, got {flag!r}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int | np.integer) or threads < 1):
        raise ArgumentError(f"threads must be a positive integer or None, got {threads!r}")


def _check_kept(keep_all: bool, N: int, S: int, n: int, max_samples: int) -> None:
    """Refuse trajectories of more than ``max_samples`` samples in all (``N`` runs of ``S`` samples)."""
    if keep_all and N * S > max_samples:
        raise ArgumentError(
            f"keeping trajectories needs {N} runs x {S} samples = {N * S} samples "
            f"(about {N * S * (3 * n + 1) * 8 / 1e9:.2g} GB), more than max_samples={max_samples}; "
            'keep="summary", fewer or shorter runs, or pass a larger max_samples'
        )


def _desired(path, ctrl_list, t) -> tuple:
    """The path the errors are measured against (default the controllers' one shared path) and its ``g_d(t)[:3]``."""
    if path is None:
        paths = {id(getattr(c, "path", None)): getattr(c, "path", None) for c in ctrl_list}
        path = next(iter(paths.values())) if len(paths) == 1 else None
    if path is None:
        return None, np.zeros((1, 3, 4))
    if not callable(getattr(path, "pose", None)):
        raise ArgumentTypeError(f"path must have pose(t), got {type(path).__name__}")
    return path, np.ascontiguousarray(np.array([path.pose(tk)[:3] for tk in t], dtype=float))


@dataclass
class _Packed:
    """The per-run inputs of the compiled loop (``batch_kernels.run_batch``), each with a leading axis ``N``."""

    plant_links: np.ndarray
    plant_home: np.ndarray
    links: np.ndarray
    home: np.ndarray
    model_index: np.ndarray
    laws: np.ndarray
    diags: np.ndarray
    gravity: np.ndarray
    substeps: np.ndarray
    Q0: np.ndarray
    QD0: np.ndarray
    torque_max: np.ndarray
    reuse: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    speed_stop: np.ndarray
    speed_limit: np.ndarray


def _stop_bounds(per_run, n: int, stop_at_joint_limits: bool, stop_at_velocity_limits: bool) -> dict:
    """The position and speed bounds each run stops at (infinite where it does not stop), and its speed limits."""
    inf = np.full(n, np.inf)
    lower = np.stack([r.lower if stop_at_joint_limits else -inf for r in per_run]).astype(float)
    upper = np.stack([r.upper if stop_at_joint_limits else inf for r in per_run]).astype(float)
    speed_limit = np.stack([r.velocity_limits for r in per_run]).astype(float)
    speed_stop = speed_limit.copy() if stop_at_velocity_limits else np.full((len(per_run), n), np.inf)
    return {
        "lower": np.ascontiguousarray(lower),
        "upper": np.ascontiguousarray(upper),
        "speed_stop": speed_stop,
        "speed_limit": speed_limit,
    }


def _stack_laws(laws) -> np.ndarray:
    """The laws' arrays as rows of one (N, longest) array, zero-padded (a program's law is longer: its table)."""
    out = np.zeros((len(laws), max(len(x) for x in laws)))
    for i, x in enumerate(laws):
        out[i, : len(x)] = x
    return out


def _pack(ctrl_list, per_run, plant_arrays, Q0, QD0, dt, torque_max, stops) -> _Packed:
    """The plants, laws and states of the ``N`` runs as the compiled loop takes them; RK4 substeps resolved."""
    from .._compiled import api as fast

    N, n = len(per_run), Q0.shape[1]
    p_links, p_home, p_gravity, p_substeps = plant_arrays
    model_packs = [fast._packed(c.model) for c in ctrl_list]

    def per_run_array(a, dtype=float):
        return np.ascontiguousarray(np.broadcast_to(a, (N, *a.shape[1:])), dtype=dtype)

    plant_links, plant_home = per_run_array(p_links), per_run_array(p_home)
    reuse = np.array(
        [
            _same_kinematics(plant_links[i], plant_home[i], _pick(model_packs, i)) and _pick(ctrl_list, i)._full
            for i in range(N)
        ],
        dtype=np.bool_,
    )
    Q0 = np.ascontiguousarray(np.broadcast_to(Q0, (N, n)))
    QD0 = np.ascontiguousarray(np.broadcast_to(QD0, (N, n)))
    return _Packed(
        plant_links=plant_links,
        plant_home=plant_home,
        links=np.ascontiguousarray(np.stack([m.links for m in model_packs])),
        home=np.ascontiguousarray(np.stack([m.home for m in model_packs])),
        model_index=np.zeros(N, np.int64) if len(ctrl_list) == 1 else np.arange(N, dtype=np.int64),
        laws=_stack_laws([_pick(ctrl_list, i)._law for i in range(N)]),
        diags=np.tile(np.array([0.0, np.nan, np.inf, 0.0, np.nan]), (N, 1)),
        gravity=per_run_array(p_gravity),
        substeps=_resolve_substeps(per_run_array(p_substeps, np.int64), plant_links, Q0, dt, per_run),
        Q0=Q0,
        QD0=QD0,
        torque_max=torque_max,
        reuse=reuse,
        **_stop_bounds(per_run, n, *stops),
    )


class _Outputs:
    """What the compiled loop writes: samples (with ``keep="trajectories"``), statuses, summaries, last states."""

    def __init__(self, N: int, S: int, n: int, keep_all: bool):
        from .._compiled import batch_kernels as bk

        if keep_all:
            self.q = np.full((N, S, n), np.nan)
            self.qd = np.full((N, S, n), np.nan)
            self.tau = np.full((N, S, n), np.nan)
            self.saturated = np.zeros((N, S), np.bool_)
        else:
            self.q = self.qd = self.tau = np.zeros((1, 1, n))
            self.saturated = np.zeros((1, 1), np.bool_)
        self.status = np.zeros(N, np.int64)
        self.samples = np.zeros(N, np.int64)
        self.summary = np.zeros((N, bk.SUMMARY_WIDTH))
        self.last = np.zeros((N, 2 * n))


def _run_compiled(runs: _Packed, out: _Outputs, dt, steps, settle, desired, keep_all, threads):
    """Run the compiled loop on ``threads`` threads (numba's setting restored after); ``(wall time s, threads)``.

    ``desired`` is ``(gd, has_path, ref)``: the poses the errors are measured against, whether there are
    any, and the reference rows of the tabulated laws (:func:`_reference`).
    """
    gd, has_path, ref = desired
    import numba

    from .._compiled import batch_kernels as bk
    from .._compiled import jit_cache as _jit_cache

    N = len(runs.Q0)
    previous = numba.get_num_threads()
    used = previous if threads is None else min(int(threads), numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]  # set at import
    numba.set_num_threads(used)
    # Runs are handed out in small chunks, not in one block per thread: a thread slowed by
    # another process's work then takes fewer runs instead of keeping the others waiting.
    chunk = numba.set_parallel_chunksize(max(1, min(16, N // (16 * used))))
    # compiled on its first call in a new environment (about 20 s on 2 cores), then loaded from the cache
    _jit_cache.announce_if_cold(bk.run_batch.py_func, "the batched closed loop of simulate_batch", 20)
    started = time.perf_counter()
    try:
        bk.run_batch(
            runs.plant_links, runs.plant_home, runs.links, runs.home, runs.model_index, runs.laws, runs.diags,
            runs.gravity, runs.substeps, runs.Q0, runs.QD0, runs.lower, runs.upper, runs.speed_stop,
            runs.speed_limit, runs.torque_max, dt, steps, settle, gd, has_path, ref, runs.reuse, keep_all,
            out.q, out.qd, out.tau, out.saturated, out.status, out.samples, out.summary, out.last,
        )  # fmt: skip
    finally:
        wall = time.perf_counter() - started
        numba.set_num_threads(previous)
        numba.set_parallel_chunksize(chunk)
    return wall, used


def _messages(out: _Outputs, dt, n, per_run, ctrl_list, diags, limits) -> list[str]:
    """What ended each run early, with the time, as ``simulate``'s ``message`` (empty for ``ok``)."""
    from .._compiled import batch_kernels as bk
    from .._compiled import law_kernels as lk

    names = np.array(_STATUS_NAMES, dtype=object)[out.status].astype(str)
    t_stop = (out.samples - 1) * dt
    messages = []
    for i in range(len(out.status)):
        code = int(out.status[i])
        tk = float(t_stop[i])
        q_i, qd_i = out.last[i, :n], out.last[i, n:]
        if code == bk.OK:
            messages.append("")
        elif code in (bk.JOINT_LIMIT, bk.VELOCITY_LIMIT):
            hit = _Limits(per_run[i], *limits).violation(q_i, qd_i, tk)
            messages.append(hit[1] if hit else f"t = {tk:.4f} s: {names[i]}")
        elif code == bk.SINGULAR:
            ctrl = _pick(ctrl_list, i)
            try:
                ctrl._check_singular(q_i.copy(), float(diags[i, lk.D_LAST]))
                messages.append(f"t = {tk:.4f} s: singular")
            except Exception as exc:  # the law's own SingularConfigurationError, for its message
                messages.append(f"t = {tk:.4f} s: {exc}")
        elif code == bk.NONFINITE_TORQUE:
            messages.append(f"t = {tk:.4f} s: the controller returned a non-finite torque")
        elif code == bk.STATE_BOUND:
            messages.append(
                f"t = {tk:.4f} s: the state left the control law's bounds (|q| <= {caps.JOINT_MAX_COORDINATE:g}, "
                f"|qd| <= {caps.JOINT_MAX_RATE:g}; chasles.caps): q = {q_i.tolist()}, qd = {qd_i.tolist()}"
            )
        else:
            messages.append(f"t = {tk:.4f} s: the plant state is not finite")
    return messages


def _batch_result(out: _Outputs, diags, t, dt, n, no_path, keep_all, per_run, ctrl_list, stops, settle, timing):
    """The :class:`BatchResult` of the compiled loop's outputs (RMS figures from the running sums).

    ``timing`` is ``(wall time s, threads)`` of the loop; ``stops`` the two ``stop_at_...`` flags.
    """
    from .._compiled import batch_kernels as bk
    from .._compiled import law_kernels as lk

    summ, samples, N = out.summary, out.samples, len(out.status)
    kept = summ[:, bk.S_KEPT]
    commanded = summ[:, bk.S_TAU_COUNT]
    with np.errstate(invalid="ignore", divide="ignore"):
        pos_rms = np.where(kept > 0, np.sqrt(summ[:, bk.S_POS_SQ] / kept), np.nan)
        ori_rms = np.where(kept > 0, np.sqrt(summ[:, bk.S_ORI_SQ] / kept), np.nan)
        tau_rms = np.where(commanded > 0, np.sqrt(summ[:, bk.S_TAU_SQ] / (commanded * n)), np.nan)
    return BatchResult(
        status=np.array(_STATUS_NAMES, dtype=object)[out.status].astype(str),
        messages=_messages(out, dt, n, per_run, ctrl_list, diags, stops),
        samples=samples,
        t_stop=(samples - 1) * dt,
        position_rms_mm=np.full(N, np.nan) if no_path else pos_rms,
        position_peak_mm=np.where((kept > 0) & (not no_path), summ[:, bk.S_POS_PEAK], np.nan),
        orientation_rms_deg=np.full(N, np.nan) if no_path else ori_rms,
        orientation_peak_deg=np.where((kept > 0) & (not no_path), summ[:, bk.S_ORI_PEAK], np.nan),
        final_position_mm=summ[:, bk.S_POS_FINAL].copy(),
        final_orientation_deg=summ[:, bk.S_ORI_FINAL].copy(),
        torque_rms=tau_rms,
        torque_peak=np.where(commanded > 0, summ[:, bk.S_TAU_PEAK], np.nan),
        sigma_min=summ[:, bk.S_SIGMA].copy(),
        saturated_fraction=summ[:, bk.S_SATURATED] / samples,
        speed_ratio=summ[:, bk.S_SPEED_RATIO].copy(),
        controller_sigma_min=diags[:, lk.D_LOWEST].copy(),
        damped_steps=diags[:, lk.D_DAMPED].astype(int),
        q_last=out.last[:, :n].copy(),
        qd_last=out.last[:, n:].copy(),
        t=t,
        q=out.q if keep_all else None,
        qd=out.qd if keep_all else None,
        tau=out.tau if keep_all else None,
        saturated=out.saturated if keep_all else None,
        settle=settle,
        control_period=dt,
        wall_time=timing[0],
        threads=timing[1],
        _robots=per_run,
        _controller_names=[type(_pick(ctrl_list, i)).__name__ for i in range(N)],
    )
