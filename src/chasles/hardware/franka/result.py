"""A run on a Franka arm: :class:`FrankaResult`, and every status it can end with.

The result is a :class:`~chasles.SimulationResult` built from the states the
arm reported, so :mod:`chasles.metrics`, :mod:`chasles.plot` and
:mod:`chasles.report` work on it unchanged; it adds the real-time statistics
(:meth:`FrankaResult.cycle_stats`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...sim.closed_loop import SimulationResult
from .model_check import ModelCheck

__all__ = ["FRANKA_STATUSES", "FrankaResult"]

#: Every ``FrankaResult.status``.
FRANKA_STATUSES = (
    "ok",
    "torque_limit",
    "torque_rate",
    "joint_position",
    "joint_velocity",
    "workspace",
    "tool_speed",
    "deadline",
    "tracking",
    "contact_force",
    "contact_torque",
    "arm_lost",
    "nonfinite",
    "singular",
    "controller_error",
    "robot_error",
    "interrupted",
    "loop_error",
)


@dataclass
class FrankaResult(SimulationResult):
    """A run on an arm: a :class:`~chasles.SimulationResult` from the reported states, plus real-time figures.

    ``t``, ``q``, ``qd`` are what the arm reported; ``poses`` and ``twists``
    the controller model's tool at them; ``tau`` the torque *sent to the arm*
    (gravity excluded: the arm adds its own compensation; rate-limited and
    clipped to the run's limits), which is what a drive run's trajectory files
    record; ``step_times`` the compute time of each cycle (read to write); ``wrench`` the arm's own
    external-wrench estimate ``O_F_ext_hat_K`` at each state, converted to the wrench the environment applies
    to the arm, ``(moment about the base origin, force)``, base frame (:mod:`.wrench`; zero in a dry run).

    Other Parameters
    ----------------
    t, q, qd, tau, poses, twists, sigma_min, status, message, control_period, saturated : see SimulationResult
        The fields of :class:`~chasles.SimulationResult`; ``status`` is one of
        :data:`FRANKA_STATUSES`.
    control_time, control_steps, step_times, wall_time, controller, plant, wrench : see SimulationResult
        The fields of :class:`~chasles.SimulationResult`.

    Attributes
    ----------
    tau_sent : numpy.ndarray, shape (m, n)
        The torque written to the arm (gravity excluded, rate-limited), N m: ``tau``.
    tau_gravity : numpy.ndarray, shape (m, n)
        The model's gravity torque at the reported states, N m (``tau_sent +
        tau_gravity`` is the joint torque the law asked for, within the limits).
    tau_reported : numpy.ndarray, shape (m, n)
        The commanded torque the arm reports in its state (``tau_J_d``), N m:
        the previous cycle's command as the arm received it (``nan`` if the
        state has none).
    reported_poses : numpy.ndarray, shape (m, 4, 4)
        The arm's own ``O_T_EE`` moved to the model's tool frame.
    deadline : float
        The compute deadline per cycle, s.
    deadline_misses : int
        Cycles whose compute time exceeded it.
    lost_cycles : int
        Cycles the arm reported as skipped (a period longer than 1 ms).
    repeated_states : int
        States that repeated the previous one while the arm moved: its physics
        had not advanced (franka-sim when loaded; never a real arm). The
        previous command was sent again; not recorded.
    unreported_cycles : int
        Cycles of the arm's physics that had no state of their own (its
        joints moved by more cycles than its period said; franka-sim when loaded).
    arm_time : float
        Time the arm's physics advanced during the law (the law's last ``t``), s.
    realtime_factor : float
        ``arm_time`` over the wall time of the law, 1 on a real arm.
    model_check : ModelCheck or None
    startup : dict
        ``duration`` (s) and ``final_error`` (rad) of the start-up move, or
        ``{"duration": 0.0}``.
    path : object or None
        The path the law followed (for :mod:`chasles.metrics`).
    host : str
        The arm's address, or ``"dry-run"``.
    """

    tau_sent: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    tau_gravity: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    tau_reported: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    reported_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))
    deadline: float = 0.8e-3
    deadline_misses: int = 0
    lost_cycles: int = 0
    repeated_states: int = 0
    unreported_cycles: int = 0
    arm_time: float = 0.0
    realtime_factor: float = float("nan")
    model_check: ModelCheck | None = None
    startup: dict = field(default_factory=dict)
    path: object = None
    host: str = ""

    def cycle_stats(self) -> dict:
        """Compute time per cycle: p50, p99 and worst (us), deadline misses, lost cycles, real-time factor.

        Returns
        -------
        dict
            ``p50_us``, ``p99_us``, ``worst_us``, ``cycles``,
            ``deadline_us``, ``deadline_misses``, ``lost_cycles``,
            ``repeated_states``, ``unreported_cycles``, ``realtime_factor``.
        """
        times = self.step_times * 1e6
        has = len(times) > 0
        return {
            "p50_us": float(np.percentile(times, 50)) if has else float("nan"),
            "p99_us": float(np.percentile(times, 99)) if has else float("nan"),
            "worst_us": float(np.max(times)) if has else float("nan"),
            "cycles": len(times),
            "deadline_us": self.deadline * 1e6,
            "deadline_misses": int(self.deadline_misses),
            "lost_cycles": int(self.lost_cycles),
            "repeated_states": int(self.repeated_states),
            "unreported_cycles": int(self.unreported_cycles),
            "realtime_factor": float(self.realtime_factor),
        }
