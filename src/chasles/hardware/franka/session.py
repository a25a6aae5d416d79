"""One torque-control session on a Franka arm: start, run the cycles, stop cleanly, release the arm.

However the session ends (the law's duration, a monitor, the arm's own error,
or an exception such as Ctrl-C), the extra torque is ramped to zero at the
rate limit and the last command carries ``motion_finished`` (unless the arm
itself ended the session), the arm is released and the garbage collector,
paused during the session, resumes. An exception other than the arm's
propagates after that; otherwise the rows recorded become the result.
"""

from __future__ import annotations

import gc
import time
from contextlib import contextmanager

from .loop import FINISHED, ControlLoop
from .result import FrankaResult

__all__ = ["run_session"]


def run_session(arm, loop: ControlLoop) -> FrankaResult:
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
    """
    status, message, wall_end = _cycles(arm, loop)
    plan, clock = loop.plan, loop.clock
    wall = wall_end - clock.law_start_wall if clock.law_start_wall is not None else 0.0
    dry = arm.host == "dry-run"
    return loop.recording.result(
        wall,
        status=status,
        message=message,
        controller=type(plan.controller).__name__,
        plant=f"dry run: RigidBodyPlant({plan.model.name})" if dry else f"Franka arm at {arm.host}",
        deadline=plan.limits.deadline,
        deadline_misses=loop.monitors.timing[0].misses,
        lost_cycles=clock.lost,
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


def _cycles(arm, loop: ControlLoop):
    """``(status, message, wall time at the end)`` of the session; the arm stopped and released."""
    errors = arm.errors()
    status, message = "ok", ""
    with _gc_paused():
        try:
            arm.start()
            try:
                stop = None
                while stop is None:
                    stop = loop.step()
                if stop is not FINISHED:
                    status, message = stop.status, loop.clock.stamp(stop.text)
            except errors as exc:
                status, message = "robot_error", loop.clock.stamp(f"{type(exc).__name__}: {exc}")
            finally:
                wall_end = time.perf_counter()
                if status != "robot_error":
                    try:
                        loop.rate.ramp_to_zero(arm)
                    except errors as exc:
                        if status == "ok":
                            text = f"while stopping: {type(exc).__name__}: {exc}"
                            status, message = "robot_error", loop.clock.stamp(text)
        finally:
            arm.close()
    return status, message, wall_end
