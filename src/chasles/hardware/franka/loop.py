"""The 1 kHz control cycle of a run on a Franka arm: :class:`ControlLoop`.

One cycle, every millisecond::

    state, period = arm.read_once()           # blocks until the arm's next state
    tau_law = controller.torque(t, q, dq)     # any chasles controller (the start-up move first)
    arm.write(rate_limited(clipped(tau_law - G(q))))   # the arm adds its own gravity compensation

with the monitors (:mod:`.monitors`) asked as the figures become known, and
the row recorded (:mod:`.recording`). A cycle returns ``None`` to go on, or
the :class:`~.monitors.Stop` that ends the run (:data:`FINISHED` when the
law's duration is over).

The law's ``t`` advances by the cycles the arm's physics advanced
(:mod:`.elapsed`: the arm's period on a real arm; franka-sim's state stream
is not in step with its physics when the host is loaded); a state that
repeats the previous one gets the previous command again, and is not recorded.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..._compiled import api as fast
from ...errors import ChaslesError, SingularConfigurationError
from ...model.robot import SerialRobot
from .elapsed import ElapsedCycles
from .limits import CYCLE, SafetyLimits
from .model_check import ModelCheck
from .monitors import Cycle, Monitors, Stop, first_stop
from .rate import RateLimiter
from .recording import Recording
from .startup import JointMove
from .wrench import state_wrench

if TYPE_CHECKING:
    from ...control.base import Controller

__all__ = ["FINISHED", "Clock", "ControlLoop", "Plan", "law_failure"]

#: What a cycle returns when the law's duration is over.
FINISHED = Stop("ok", "")
#: Calls of the law before the session (its kernels load and compile on the first).
_WARM_UP_CALLS = 20


@dataclass(frozen=True)
class Plan:
    """Everything decided before the arm moves.

    Attributes
    ----------
    controller : Controller
        The law: ``torque(t, q, qd)``.
    model : SerialRobot
        Its model.
    path : object or None
        Its path.
    duration : float
        s, of the law.
    gravity : numpy.ndarray, shape (3,)
        The law's gravity, m/s^2 (``G(q)`` taken off the command).
    limits : SafetyLimits
        The run's limits.
    torque_limits : numpy.ndarray, shape (n,)
        N m, on the law's torque (a law asking for more is stopped).
    sent_limits : numpy.ndarray, shape (n,)
        N m, the clip of the torque sent (gravity excluded).
    box : numpy.ndarray, shape (2, 3)
        The workspace box, m.
    q_now : numpy.ndarray, shape (n,)
        The arm's configuration before the run, rad.
    q_start : numpy.ndarray, shape (n,)
        Where the law starts, rad.
    move : JointMove or None
        The start-up move.
    check : ModelCheck
        The model check.
    offset : numpy.ndarray, shape (4, 4)
        Reported ``O_T_EE`` @ offset = the model's tool frame.
    """

    controller: Controller
    model: SerialRobot
    path: Any
    duration: float
    gravity: np.ndarray
    limits: SafetyLimits
    torque_limits: np.ndarray
    sent_limits: np.ndarray
    box: np.ndarray
    q_now: np.ndarray
    q_start: np.ndarray
    move: JointMove | None
    check: ModelCheck
    offset: np.ndarray


class Clock:
    """The arm's time, and the phase: the start-up move (if any), then the law.

    Parameters
    ----------
    plan : Plan
        Its ``move``, ``q_start`` and ``duration``.

    Attributes
    ----------
    arm : float
        Time the arm's physics has advanced since the session started, s
        (from its motion, :class:`~.elapsed.ElapsedCycles`).
    law : bool
        Whether the law runs.
    law_start, law_start_wall : float
        Arm time and wall time (``perf_counter``) at which the law started
        (``law_start_wall`` is ``None`` before).
    lost : int
        Cycles the arm reported as skipped.
    startup : dict
        ``duration`` and ``final_error`` of the start-up move.
    """

    def __init__(self, plan: Plan) -> None:
        self.move_time = plan.move.duration + 0.3 if plan.move is not None else 0.0
        self.q_start, self.duration = plan.q_start, plan.duration
        self.arm, self.law, self.lost = 0.0, plan.move is None, 0
        self.law_start = 0.0
        self.law_start_wall: float | None = None
        self.startup = {"duration": 0.0}

    @property
    def t(self) -> float:
        """Time since the law started, s (the arm's time during the start-up move)."""
        return self.arm - self.law_start

    def advance(self, elapsed: float, period: float, wall: float, q: np.ndarray) -> bool:
        """Advance by the time the arm's physics advanced; whether the run goes on.

        Parameters
        ----------
        elapsed : float
            s the arm's physics advanced since its previous state
            (:class:`~.elapsed.ElapsedCycles`).
        period : float
            s since the arm's previous state, as the arm reports it (the lost cycles).
        wall : float
            ``perf_counter`` at the state.
        q : numpy.ndarray, shape (n,)
            The reported configuration (the start-up move's final error).

        Returns
        -------
        bool
            ``False`` once the law has run its duration.
        """
        self.arm += elapsed
        if period > 1.5 * CYCLE:
            self.lost += round(period / CYCLE) - 1
        if not self.law and self.arm >= self.move_time:
            self.law, self.law_start = True, self.arm
            self.startup = {"duration": self.arm, "final_error": float(np.max(np.abs(q - self.q_start)))}
        if self.law and self.law_start_wall is None:
            self.law_start_wall, self.law_start = wall, self.arm
        return not (self.law and self.t > self.duration + 0.5 * CYCLE)

    def stamp(self, text: str) -> str:
        """``text`` with the time and the phase, for a result's message.

        Parameters
        ----------
        text : str
            What happened.

        Returns
        -------
        str
        """
        return f"t = {self.t if self.law else self.arm:.4f} s ({'law' if self.law else 'start-up move'}): {text}"


def law_failure(exc: ChaslesError) -> Stop:
    """The stop for an error the law raised: ``"singular"`` or ``"controller_error"``.

    Parameters
    ----------
    exc : ChaslesError
        The law's error.

    Returns
    -------
    Stop
    """
    kind = "singular" if isinstance(exc, SingularConfigurationError) else "controller_error"
    return Stop(kind, str(exc))


class ControlLoop:
    """The control cycle of one run.

    Parameters
    ----------
    arm : object
        The connection (:mod:`.arm`).
    plan : Plan
        The run.

    Attributes
    ----------
    clock : Clock
    monitors : Monitors
    rate : RateLimiter
    recording : Recording
    elapsed : ElapsedCycles
        The cycles of the arm's physics between its states (the law's time).
    """

    def __init__(self, arm: Any, plan: Plan) -> None:
        self.arm, self.plan = arm, plan
        self.clock = Clock(plan)
        rows = getattr(plan.controller, "task_rows", (0, 1, 2, 3, 4, 5))
        self.monitors = Monitors.of(plan.model, plan.limits, plan.torque_limits, plan.box, plan.path, rows)
        self.rate = RateLimiter(plan.limits.torque_rate, plan.model.n)
        self.recording = Recording(plan.model, plan.duration, plan.offset)
        self.cycle = Cycle()
        self.elapsed = ElapsedCycles()
        self.zeros = np.zeros(plan.model.n)
        observe = getattr(plan.controller, "observe_wrench", None)
        #: The law's ``observe_wrench``, fed the arm's ``O_F_ext_hat_K`` in chasles' convention each cycle.
        self.observe = observe if callable(observe) else None

    def warm_up(self) -> None:
        """Call the law, the move and the loop's kernels before the session, then reset the law.

        The first calls of a law load and compile its kernels, milliseconds
        that must not land in a 1 ms cycle. An error of the law is left for
        the loop to report, with the arm stopped cleanly.
        """
        p, zeros = self.plan, self.zeros
        for i in range(_WARM_UP_CALLS):
            try:
                p.controller.torque(i * CYCLE, p.q_start.copy(), zeros.copy())
            except ChaslesError:
                break
            if p.move is not None:
                p.move.torque(0.0, p.q_now.copy(), zeros.copy())
            fast.inverse_dynamics(p.model, p.q_start.copy(), zeros, zeros, gravity=p.gravity, friction=False)
            np.cross(fast.jacobian(p.model, p.q_start.copy())[:3, 0], zeros[:3])
        if callable(getattr(p.controller, "reset", None)):
            p.controller.reset()

    def step(self) -> Stop | None:
        """One cycle: read the state, the law's torque, minus gravity, the monitors, write.

        Returns
        -------
        Stop or None
            ``None`` to go on; :data:`FINISHED` or what stopped the run.
        """
        state, period = self.arm.read_once()
        tick = time.perf_counter()
        c, m, clock, model = self.cycle, self.monitors, self.clock, self.plan.model
        c.q, c.qd = np.array(state.q), np.array(state.dq)
        cycles = self.elapsed.between(c.q, c.qd, period)
        c.period, c.repeated = self.elapsed.gap, cycles == 0
        if c.repeated:  # the same state again: the arm's physics has not advanced; hold the command
            if (stop := first_stop(m.joint, c)) is not None:
                return stop
            self.arm.write(self.arm.command(self.rate.sent))
            return None
        if not clock.advance(cycles * CYCLE, period, tick, c.q):
            return FINISHED
        c.law_phase, c.t = clock.law, clock.t
        if (stop := first_stop(m.joint, c)) is not None:
            return stop
        c.tool = fast.fk(model, c.q)
        if (stop := first_stop(m.tool, c)) is not None:
            return stop
        c.wrench = wrench = state_wrench(state)
        if (stop := first_stop(m.contact, c)) is not None:
            return stop
        try:
            if clock.law:
                if self.observe is not None:
                    self.observe(wrench)  # the arm's own estimate, with the state the law acts on
                law = self.plan.controller.torque(clock.t, c.q, c.qd)
            else:
                law = self.plan.move.torque(clock.arm, c.q, c.qd)  # type: ignore[union-attr]  # the start-up move
        except ChaslesError as exc:
            return law_failure(exc)
        c.law = np.asarray(law, dtype=float)
        if (stop := first_stop(m.command, c)) is not None:
            return stop
        grav = fast.inverse_dynamics(model, c.q, self.zeros, self.zeros, gravity=self.plan.gravity, friction=False)
        wanted = c.law - grav
        clipped = np.clip(wanted, -self.plan.sent_limits, self.plan.sent_limits)
        sent, c.lag = self.rate.limit(clipped)
        if (stop := first_stop(m.rate, c)) is not None:
            return stop
        command = self.arm.command(sent)
        c.elapsed = time.perf_counter() - tick
        if (stop := first_stop(m.timing, c)) is not None:
            return stop
        self.arm.write(command)
        self.rate.written(sent)
        if clock.law:
            limited = c.lag > 0.0 or bool(np.any(clipped != wanted))
            self.recording.record(clock.t, state, c.q, c.qd, sent, grav, c.elapsed, limited, wrench)
        return None
