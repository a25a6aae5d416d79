"""A run's verdict: did it do what was asked, within the scenario's tolerances?

"Finished" is not "ok". :func:`judge` takes the engine's
:class:`~chasles.simulate.SimulationResult` (which says whether the run
reached its duration), the run's :func:`~chasles.metrics.summary` and the
plant robot, and returns a :class:`Verdict`: one status and a message that
names every violated tolerance with its value.

Statuses, in the order they take precedence (the first that applies is the
status; the message lists all that apply):

===================== ========================================================
status                meaning
===================== ========================================================
``ok``                reached the duration; every check below passed
``singular``          the engine stopped at a singular Jacobian (the law
                      raised), or the smallest singular value of ``J`` along
                      the run fell below ``tolerance.sigma_min``
``ik_failed``         the engine stopped: a baseline's inverse kinematics did
                      not converge
``joint_limit``       the engine stopped: a joint left its position limits
``velocity_limit``    a joint's speed exceeded its velocity limit (URDF
                      ``velocity``, a model's ``velocity_limits``) at some
                      sample (the engine may also stop on it)
``nonfinite``         the engine stopped: a non-finite state or torque
``integrator_failed`` the engine stopped: the plant's integrator failed
``jammed``            a bolt: the contact force or torque on the tool exceeded
                      ``tolerance.contact_force_max_N`` or
                      ``tolerance.contact_torque_max_Nm`` before the nut
                      seated (the message gives the time and the values)
``overloaded``        a scene's contact force or torque exceeded those limits
                      (a plane; a bolt after it seated: over-tightened)
``saturated``         more than ``tolerance.saturation_fraction`` of the
                      samples had a joint torque clipped at its limit
``off_path``          the peak position error exceeded ``tolerance.position_mm``
                      or the peak orientation error ``tolerance.orientation_deg``
``incomplete``        a program (a G-code file, a sequence) did not run whole:
                      ``simulation.duration`` is shorter than the program; the
                      message says how much ran (fraction, time, last line)
===================== ========================================================

A status the engine gives that is not listed here is passed through as it
is. The errors of a run that stopped early are those of the samples up to
the stop (``nan`` when there are none), never 0.

Tolerances (``[simulation] tolerance = {...}`` in a scenario) and their
defaults: :class:`Tolerance`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..algorithms.geometry import SINGULAR_THRESHOLD
from ..errors import ArgumentError
from ..se3 import as_real

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.sim.closed_loop import SimulationResult

__all__ = ["STATUSES", "Tolerance", "Verdict", "judge"]

#: Every status a verdict can have, in order of precedence.
STATUSES = (
    "ok",
    "singular",
    "ik_failed",
    "joint_limit",
    "velocity_limit",
    "nonfinite",
    "integrator_failed",
    "jammed",
    "overloaded",
    "saturated",
    "off_path",
    "incomplete",
)
_ENGINE_ORDER = ("singular", "ik_failed", "joint_limit", "velocity_limit", "nonfinite", "integrator_failed")


@dataclass(frozen=True)
class Tolerance:
    """What a run must achieve to be ``ok`` (the defaults are those of ``[simulation] tolerance``).

    Attributes
    ----------
    position_mm : float
        Largest peak position error, mm.
    orientation_deg : float
        Largest peak orientation error, deg.
    saturation_fraction : float
        Largest fraction of samples with a torque clipped at its limit.
    sigma_min : float
        Smallest allowed singular value of the plant's Jacobian along the run.
    contact_force_max_N : float
        Largest contact force on the tool in a scene, N (default no limit).
    contact_torque_max_Nm : float
        Largest contact torque about the tool point in a scene, N m (default no limit).
    """

    position_mm: float = 10.0
    orientation_deg: float = 5.0
    saturation_fraction: float = 0.01
    sigma_min: float = SINGULAR_THRESHOLD
    contact_force_max_N: float = math.inf
    contact_torque_max_Nm: float = math.inf

    def __post_init__(self):
        # Each a number >= 0: a NaN bound would judge every run ok (every comparison with it is False).
        # The wrench limits may be infinite (no limit), the others are finite.
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            x = as_real(value, name)
            unbounded = name.startswith("contact_")
            if not (0.0 <= x < math.inf or (unbounded and x == math.inf)):
                raise ArgumentError(f"{name} must be a finite number >= 0, got {value!r}")
            object.__setattr__(self, name, x)


@dataclass(frozen=True)
class Verdict:
    """The judgement of one run.

    Attributes
    ----------
    status : str
        One of :data:`STATUSES` (or an engine status not listed there).
    message : str
        Why, with the values: the engine's message first, then each violated
        tolerance; empty when ``ok``.
    velocity_ratio : float
        Largest ``|qd_i| / velocity_limit_i`` over the samples (0 without
        finite limits, ``nan`` without samples).
    """

    status: str
    message: str
    velocity_ratio: float

    @property
    def ok(self) -> bool:
        """Whether the status is ``"ok"``."""
        return self.status == "ok"


def _velocity(result, robot) -> tuple[float, str]:
    limits = np.asarray(robot.velocity_limits, dtype=float)
    qd = np.asarray(result.qd, dtype=float)
    if qd.size == 0:
        return math.nan, ""
    finite = np.isfinite(limits) & (limits > 0)
    if not np.any(finite):
        return 0.0, ""
    ratio = np.abs(qd[:, finite]) / limits[finite]
    k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    worst = float(ratio[k, j])
    if worst <= 1.0:
        return worst, ""
    joint = int(np.flatnonzero(finite)[j])
    name = robot.joint_names[joint]
    return worst, (
        f"t = {result.t[k]:.4f} s: joint {joint} ({name!r}) at {qd[k, joint]:.4g} rad/s exceeds its velocity "
        f"limit {limits[joint]:.4g} rad/s"
    )


def _overload(result, summary: dict, tol: Tolerance) -> tuple[str, str] | None:
    """``("jammed" | "overloaded", message)`` when the contact wrench passed a limit; None otherwise."""
    wrench = getattr(result, "wrench", None)
    if wrench is None or not (math.isfinite(tol.contact_force_max_N) or math.isfinite(tol.contact_torque_max_Nm)):
        return None
    from .contact_metrics import contact_torques, first_over

    w = np.asarray(wrench, dtype=float)
    force = np.linalg.norm(w[:, 3:], axis=1)
    torque = np.linalg.norm(contact_torques(w, np.asarray(result.poses, dtype=float)), axis=1)
    hits = [
        (k, f"contact force {force[k]:.4g} N > {tol.contact_force_max_N:g} N")
        for k in [first_over(force, tol.contact_force_max_N)]
        if k is not None
    ]
    hits += [
        (k, f"contact torque {torque[k]:.4g} N m > {tol.contact_torque_max_Nm:g} N m")
        for k in [first_over(torque, tol.contact_torque_max_Nm)]
        if k is not None
    ]
    if not hits:
        return None
    k, what = min(hits)
    t = float(result.t[k])
    seated = summary.get("seated_time_s", math.nan)
    if "seated" in summary and not (math.isfinite(seated) and seated <= t):
        return "jammed", f"the part jammed at t = {t:.4f} s: {what}, before the nut seated"
    return "overloaded", f"t = {t:.4f} s: {what}"


def judge(result: SimulationResult, summary: dict, robot: SerialRobot, tolerance: Tolerance | None = None) -> Verdict:
    """The verdict of a run.

    Parameters
    ----------
    result : SimulationResult
        The run (its ``status`` and ``message`` are the engine's).
    summary : dict
        :func:`chasles.metrics.summary` of the run.
    robot : SerialRobot
        The plant's robot (its ``velocity_limits``).
    tolerance : Tolerance, optional
        Default :class:`Tolerance()`.

    Returns
    -------
    Verdict
        The status by the precedence of :data:`STATUSES`; the message names
        every check that failed.
    """
    tol = Tolerance() if tolerance is None else tolerance
    found = {}
    if result.status != "ok":
        found[result.status] = result.message
    ratio, vmsg = _velocity(result, robot)
    if vmsg and "velocity_limit" not in found:
        found["velocity_limit"] = vmsg
    sigma = summary.get("sigma_min", math.nan)
    if math.isfinite(sigma) and sigma < tol.sigma_min and "singular" not in found:
        found["singular"] = f"smallest singular value of J along the run {sigma:.3g} < {tol.sigma_min:g}"
    sat = summary.get("saturated_fraction", 0.0)
    if sat > tol.saturation_fraction:
        found["saturated"] = f"{100 * sat:.3g} % of samples saturated > {100 * tol.saturation_fraction:g} %"
    off = []
    # A reduced task (an arm of fewer joints) is judged on the directions it controls; the free ones are reported.
    pos = summary.get("controlled_position_peak_mm", summary.get("position_peak_mm", math.nan))
    ori = summary.get("controlled_orientation_peak_deg", summary.get("orientation_peak_deg", math.nan))
    if math.isfinite(pos) and pos > tol.position_mm:
        off.append(f"peak position error {pos:.4g} mm > {tol.position_mm:g} mm")
    if math.isfinite(ori) and ori > tol.orientation_deg:
        off.append(f"peak orientation error {ori:.4g} deg > {tol.orientation_deg:g} deg")
    if off:
        found["off_path"] = "; ".join(off)
    overload = _overload(result, summary, tol)
    if overload:
        found[overload[0]] = overload[1]
    fraction = summary.get("program_fraction", 1.0)
    if math.isfinite(fraction) and fraction < 1.0:
        found["incomplete"] = (
            f"the program ran {100 * fraction:.3g} % ({summary.get('program_time_s', math.nan):.4g} s of "
            f"{summary.get('program_duration_s', math.nan):.4g} s), to {summary.get('program_last_line', '')!r}; "
            "leave out simulation.duration to run it whole"
        )
    if not found:
        return Verdict("ok", "", ratio)
    order = [s for s in _ENGINE_ORDER if s in found] + [s for s in found if s not in STATUSES]
    order += [s for s in ("jammed", "overloaded", "saturated", "off_path", "incomplete") if s in found]
    status = order[0]
    message = "; ".join(found[s] if s == status else f"{s}: {found[s]}" for s in order)
    return Verdict(status, message, ratio)
