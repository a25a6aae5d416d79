"""One torque-control session on a Franka arm: start, run the cycles, stop cleanly, release the arm.

However the session ends, the samples recorded up to the end become the
result, with the status and the reason:

- the law's duration (``"ok"``) or a monitor (its status): the extra torque
  is ramped to zero at the rate limit and the last command carries
  ``motion_finished``;
- the arm's own error (``"robot_error"``) or the arm no longer answering
  (``"arm_lost"``): libfranka has ended the session itself;
- Ctrl-C or SIGTERM (``"interrupted"``) or any other exception in the loop
  (``"loop_error"``): the arm is stopped as for a monitor, then the
  exception propagates with the result attached as its ``drive_result``
  attribute, so a caller can keep the data (``chasles drive`` writes it,
  then exits 130 for an interrupt).

The arm is released and the garbage collector, paused during the session,
resumes in every case.
"""

from __future__ import annotations

import gc
import time
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from .loop import FINISHED, ControlLoop
from .result import FrankaResult

__all__ = ["Terminated", "run_session"]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like Ctrl-C (``chasles drive`` installs the handler)."""


@dataclass
class _End:
    """How a session ended: status, message, whether the arm still needs stopping, the exception to re-raise."""

    status: str
    message: str
    stop_arm: bool = True
    exc: BaseException | None = None
    wall: float = 0.0


def run_session(arm: Any, loop: ControlLoop) -> FrankaResult:
    """Run ``loop`` on ``arm`` until it stops; the result of the run.

    Parameters
    ----------
    arm : object
        The connection (:mod:`.arm`), not started; closed on return.
    loop : ControlLoop
        The run, warmed up.

    Returns
    -------
    FrankaResult
        ``status`` one of :data:`~.result.FRANKA_STATUSES`.

    Raises
    ------
    KeyboardInterrupt, Exception
        Ctrl-C, SIGTERM (:class:`Terminated`) or an exception in the loop,
        after the arm is stopped, with ``drive_result`` (the
        :class:`FrankaResult` so far, status ``"interrupted"`` or
        ``"loop_error"``) attached.
    """
    end = _session(arm, loop)
    result = _result(arm, loop, end)
    if end.exc is not None:
        end.exc.drive_result = result  # type: ignore[attr-defined]  # attached for the caller
        raise end.exc
    return result


def _result(arm, loop: ControlLoop, end: _End) -> FrankaResult:
    """The rows recorded, as the result of the run."""
    plan, clock = loop.plan, loop.clock
    wall = end.wall - clock.law_start_wall if clock.law_start_wall is not None else 0.0
    dry = arm.host == "dry-run"
    return loop.recording.result(
        wall,
        status=end.status,
        message=end.message,
        controller=type(plan.controller).__name__,
        plant=f"dry run: RigidBodyPlant({plan.model.name})" if dry else f"Franka arm at {arm.host}",
        deadline=plan.limits.deadline,
        deadline_misses=loop.monitors.timing[0].misses,
        lost_cycles=clock.lost,
        repeated_states=loop.elapsed.repeated,
        unreported_cycles=loop.elapsed.unreported,
        model_check=plan.check,
        startup=clock.startup,
        path=plan.path,
        host=arm.host,
    )


@contextmanager
def _gc_paused():
    """The garbage collector paused (nothing it frees may land in a 1 ms cycle), resumed however it ends."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


def _session(arm, loop: ControlLoop) -> _End:
    """Start the session (a refusal to start propagates: nothing moved), run it, stop the arm, release it."""
    errors = arm.errors()
    lost = arm.lost() if callable(getattr(arm, "lost", None)) else ()
    try:
        with _gc_paused():
            arm.start()
            end = _run(loop, errors, lost)
            end.wall = time.perf_counter()
            if end.stop_arm:
                _stop(arm, loop, errors, end)
    finally:
        arm.close()
    return end


def _run(loop: ControlLoop, errors: tuple, lost: tuple) -> _End:
    """The cycles until one stops the run, and how it ended."""
    stamp = loop.clock.stamp
    try:
        stop = None
        while stop is None:
            stop = loop.step()
    except lost as exc:
        text = f"the arm stopped answering: {type(exc).__name__}: {exc}"
        return _End("arm_lost", stamp(text), stop_arm=False)
    except errors as exc:
        return _End("robot_error", stamp(f"{type(exc).__name__}: {exc}"), stop_arm=False)
    except KeyboardInterrupt as exc:
        why = "SIGTERM" if isinstance(exc, Terminated) else "SIGINT (Ctrl-C)"
        return _End("interrupted", stamp(f"interrupted by {why}; the arm was stopped"), exc=exc)
    except Exception as exc:
        return _End("loop_error", stamp(f"{type(exc).__name__} in the control loop: {exc}"), exc=exc)
    if stop is FINISHED:
        return _End("ok", "")
    return _End(stop.status, stamp(stop.text))


def _stop(arm, loop: ControlLoop, errors: tuple, end: _End) -> None:
    """Ramp the extra torque to zero and finish the motion; an error on the way is the arm's, if all was well."""
    try:
        loop.rate.ramp_to_zero(arm)
    except errors as exc:
        if end.status == "ok":
            end.status = "robot_error"
            end.message = loop.clock.stamp(f"while stopping: {type(exc).__name__}: {exc}")
    except KeyboardInterrupt as exc:  # a second Ctrl-C while stopping: the data is still kept
        if end.exc is None:
            end.status, end.exc = "interrupted", exc
            end.message = loop.clock.stamp("interrupted while stopping the arm")
