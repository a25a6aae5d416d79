"""What a run on a Franka arm records each cycle of the law, and the result it makes of it.

The arrays are allocated before the session for the whole duration (nothing
grows inside the 1 kHz loop); a cycle writes one row. However the run ends
(its duration, a monitor, the arm's error), :meth:`Recording.result` trims
them to the cycles recorded and adds the model's tool at the reported states.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ...model.robot import SerialRobot
from ...sim.closed_loop import _recorded_result
from .limits import CYCLE
from .model_check import pose_from_column_major
from .result import FrankaResult

__all__ = ["Recording"]


class Recording:
    """The rows of a run: time, reported state, torques, reported tool pose, compute time.

    Parameters
    ----------
    model : SerialRobot
        The controller's model.
    duration : float
        s, of the law: the rows allocated.
    offset : numpy.ndarray, shape (4, 4)
        Reported ``O_T_EE`` @ offset = the model's tool frame.

    Attributes
    ----------
    k : int
        Rows recorded.
    """

    def __init__(self, model: SerialRobot, duration: float, offset: np.ndarray) -> None:
        n = model.n
        self.model, self.offset = model, offset
        self.rows = int(np.ceil(duration / CYCLE)) + 2
        self.t = np.zeros(self.rows)
        self.q, self.qd, self.tau, self.sent, self.grav = (np.zeros((self.rows, n)) for _ in range(5))
        self.reported = np.zeros((self.rows, 4, 4))
        self.commanded = np.zeros((self.rows, n))
        self.step = np.zeros(self.rows)
        self.limited = np.zeros(self.rows, dtype=bool)
        self.wrench = np.zeros((self.rows, 6))
        self.k = 0

    def record(
        self,
        t: float,
        state: Any,
        q: np.ndarray,
        qd: np.ndarray,
        sent: np.ndarray,
        grav: np.ndarray,
        elapsed: float,
        limited: bool,
        wrench: np.ndarray | None = None,
    ) -> None:
        """One cycle of the law (ignored past the rows allocated).

        Parameters
        ----------
        t : float
            s since the law started.
        state : RobotState
            The arm's state: its ``O_T_EE`` (the reported tool pose,
            column-major) and ``tau_J_d`` (the torque the arm reports it was
            commanded, N m), if it has one.
        q, qd : numpy.ndarray, shape (n,)
            The reported joint state.
        sent : numpy.ndarray, shape (n,)
            The torque written (gravity excluded), N m.
        grav : numpy.ndarray, shape (n,)
            The model's gravity torque, N m.
        elapsed : float
            Compute time of the cycle, s.
        limited : bool
            Whether the rate limit changed the command.
        wrench : numpy.ndarray, shape (6,), optional
            The arm's external wrench estimate in chasles' convention (:func:`.wrench.state_wrench`),
            N m and N; NaN if not given.
        """
        k = self.k
        if k >= self.rows:
            return
        self.t[k] = t
        self.q[k] = q
        self.qd[k] = qd
        self.tau[k] = sent
        self.sent[k] = sent
        self.grav[k] = grav
        self.reported[k] = pose_from_column_major(state.O_T_EE) @ self.offset
        commanded = getattr(state, "tau_J_d", None)
        self.commanded[k] = np.nan if commanded is None else commanded
        self.step[k] = elapsed
        self.limited[k] = limited
        self.wrench[k] = np.nan if wrench is None else wrench
        self.k = k + 1

    def result(self, wall: float, **fields: Any) -> FrankaResult:
        """The run, from the rows recorded.

        Parameters
        ----------
        wall : float
            Wall time of the law, s (0 if it never started).
        **fields
            The other fields of :class:`FrankaResult`: ``status``, ``message``,
            ``controller``, ``plant``, ``deadline``, ``deadline_misses``,
            ``lost_cycles``, ``model_check``, ``startup``, ``path``, ``host``.

        Returns
        -------
        FrankaResult
        """
        k = self.k
        arm_time = self.t[k - 1] if k else 0.0
        return _recorded_result(
            FrankaResult,
            self.model,
            self.t[:k].copy(),
            self.q[:k].copy(),
            self.qd[:k].copy(),
            self.tau[:k].copy(),
            control_period=CYCLE,
            saturated=self.limited[:k].copy(),
            control_time=float(np.sum(self.step[:k])),
            control_steps=k,
            step_times=self.step[:k].copy(),
            wall_time=wall,
            tau_sent=self.sent[:k].copy(),
            tau_gravity=self.grav[:k].copy(),
            tau_reported=self.commanded[:k].copy(),
            reported_poses=self.reported[:k].copy(),
            wrench=self.wrench[:k].copy(),
            arm_time=float(arm_time),
            realtime_factor=float(arm_time / wall) if wall > 0 else float("nan"),
            **fields,
        )
