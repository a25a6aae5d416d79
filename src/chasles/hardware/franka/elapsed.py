"""How far the arm's physics advanced between two of its states: :class:`ElapsedCycles`.

A real arm samples its state and publishes it in lockstep, one state per 1 ms
cycle: the period it reports (``RobotState.time``) is the time its physics
advanced. franka-sim does not: its physics thread and its state stream run on
separate wall-clock schedules, so when the host is loaded a state can repeat
the previous one (no physics step in between) or come several physics steps
after it, each stamped one cycle later. A law whose path is read at the
stamped time then compares the arm with the path at the wrong time: at 0.5 x
real time the helix of the simulator example ended 0.3-0.6 mm off, against
0.06 mm with one step per state (replayed offline in MuJoCo: the steps per
state are the cause, not the torque arriving a cycle late).

The joints tell how much time passed: over ``m`` cycles they move by
``m * CYCLE`` times their mean velocity. :meth:`ElapsedCycles.between` reads
``m`` from the motion when the motion resolves it (a clear whole number of
cycles), and otherwise takes the arm's period; on an arm in lockstep both say
the same. A state identical to the previous one while the arm moves is the
same measurement again: zero cycles (the loop repeats its command).
"""

from __future__ import annotations

import numpy as np

from .limits import CYCLE

__all__ = ["RESOLVABLE", "WHOLE", "ElapsedCycles"]

#: rad: the joints' mean motion over one cycle must be at least this for it to tell the time: eighty
#: times what the arm's float32 angles resolve at 2 rad (2.4e-7 rad), so that a real arm's sensor noise
#: (its state in step, one cycle per state) cannot make a cycle of it.
RESOLVABLE = 2e-5
#: How near a whole number of cycles the motion must say, to be taken over the arm's period.
WHOLE = 0.25


class ElapsedCycles:
    """Cycles of the arm's physics between consecutive states, from their motion or the arm's period.

    Attributes
    ----------
    repeated : int
        States that repeated the previous one while the arm moved (zero cycles).
    unreported : int
        Cycles of motion with no state of their own (more cycles than the period said).
    gap : float
        s since the previous new state, by the arm's periods (the repeats in
        between included): what the communication watchdog judges.
    """

    def __init__(self) -> None:
        self.q: np.ndarray | None = None  # the previous new state's (n,) rad, None before the first
        self.qd: np.ndarray | None = None  # rad/s
        self.repeated = self.unreported = 0
        self.gap = self._repeats = 0.0

    def between(self, q: np.ndarray, qd: np.ndarray, period: float) -> int:
        """Cycles the arm's physics advanced since the previous state; 0 for a repeat of it.

        Parameters
        ----------
        q, qd : numpy.ndarray, shape (n,)
            The state, rad and rad/s.
        period : float
            s since the previous state, as the arm reports it.

        Returns
        -------
        int
            Whole cycles: from the joints' motion when it resolves them,
            otherwise ``round(period / CYCLE)``.
        """
        reported = max(round(period / CYCLE), 1)
        cycles = reported if self.q is None else self._from_motion(q, qd, reported)
        if cycles == 0:
            self.repeated += 1
            self._repeats += period
            self.gap = self._repeats
            return 0
        self.unreported += max(cycles - reported, 0)
        self.gap, self._repeats = self._repeats + period, 0.0
        self.q, self.qd = q, qd
        return cycles

    def _from_motion(self, q: np.ndarray, qd: np.ndarray, reported: int) -> int:
        """``m`` with ``q - q_prev = m CYCLE (qd + qd_prev) / 2``, if the motion tells it; else ``reported``."""
        mean = 0.5 * (qd + self.qd)
        speed2 = float(np.dot(mean, mean))
        if speed2 * CYCLE**2 < RESOLVABLE**2:
            return reported
        if np.array_equal(q, self.q) and np.array_equal(qd, self.qd):  # type: ignore[arg-type]  # set: after the first state
            return 0
        cycles = float(np.dot(q - self.q, mean)) / (CYCLE * speed2)
        whole = round(cycles)
        return whole if whole >= 1 and abs(cycles - whole) < WHOLE else reported
