"""The connection to a Franka arm through ``pylibfranka``, and the interface every connection has.

A connection (this one, or the rehearsal arm of :mod:`.rehearsal`) has:

``read_state()``
    One state before the session (a ``pylibfranka.RobotState``).
``model``
    The arm's own ``Model`` (``mass``, ``coriolis``, ``gravity`` of a state).
``start()``
    Start the torque-control session.
``read_once()``
    ``(state, period)``: the arm's next state, blocking, and the time since the
    previous one, s.
``command(tau)``, ``write(command, finished=False)``
    A torque command (gravity excluded), and sending it (``finished``: the last).
``errors()``
    The exception classes that mean the arm ended the session.
``lost()``
    The exception classes among them that mean the arm stopped answering.
``not_ready(state)``
    ``None``, or why the arm cannot start in ``state`` (its mode) and the remedy.
``close()``
    Release the arm (it serves one client).
``set_load(mass, F_x_Cload, load_inertia)``
    libfranka's ``setLoad``, before the session (:mod:`.load`).
``host``
    Its address, or ``"dry-run"``.
"""

from __future__ import annotations

from ...errors import ArmConditionError, MissingExtraError

__all__: list[str] = []

#: What to do about the arm's mode (``RobotState.robot_mode``) when it is not ``Idle``.
_MODE_REMEDY = {
    "Other": "its brakes are closed or FCI is not active: open the brakes and activate FCI in Desk",
    "Reflex": "a reflex stopped it: clear the error (Desk, or Robot.automatic_error_recovery()) and run again",
    "UserStopped": "the user stop is pressed: release it (the arm then goes to Idle) and run again",
    "Guiding": "it is in guiding mode: release the guiding button",
    "Move": "another motion is running: stop it (one FCI client at a time)",
    "AutomaticErrorRecovery": "it is recovering from an error: wait until it is Idle",
}

_REALTIME_REMEDY = (
    "this machine's kernel has no real-time capabilities, which a real arm needs (pylibfranka's kEnforce): "
    "run on a PREEMPT_RT kernel with real-time permissions for the user (see Franka's FCI documentation, "
    "'Setting up the real-time kernel'); only for franka-sim set [drive] realtime = false"
)


class _PylibfrankaArm:
    """The arm through pylibfranka."""

    def __init__(self, host: str, realtime: bool):
        try:
            import pylibfranka
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise MissingExtraError('chasles.hardware.franka needs pylibfranka: pip install "chasles[franka]"') from exc
        self._pf = pylibfranka
        config = pylibfranka.RealtimeConfig.kEnforce if realtime else pylibfranka.RealtimeConfig.kIgnore
        try:
            self.robot: pylibfranka.Robot | None = pylibfranka.Robot(host, config)
            self.model: pylibfranka.Model | None = self.robot.load_model()
        except pylibfranka.RealtimeException as exc:
            raise ArmConditionError(f"{_REALTIME_REMEDY} ({_text(exc)})") from None
        except pylibfranka.NetworkException as exc:
            raise ArmConditionError(
                f"no connection to the arm at {host!r} ({_text(exc)}): check that it is on, that FCI is active "
                "in Desk, the address and the cable, and that no other client holds it"
            ) from None
        self.control: pylibfranka.ActiveControlBase | None = None
        self.host = host

    def not_ready(self, state):
        mode = getattr(getattr(state, "robot_mode", None), "name", "Idle")
        if mode == "Idle":
            return None
        return f"the arm at {self.host!r} is in mode {mode}, not Idle: {_MODE_REMEDY.get(mode, 'bring it to Idle')}"

    def read_state(self):
        return self.robot.read_once()  # type: ignore[union-attr]  # open until close()

    def set_load(self, mass, F_x_Cload, load_inertia):
        try:
            self.robot.set_load(mass, F_x_Cload, load_inertia)  # type: ignore[union-attr]  # open until close()
        except self.errors() as exc:
            raise ArmConditionError(f"the arm at {self.host!r} refused its load (setLoad): {_text(exc)}") from None

    def start(self):
        try:
            self.control = self.robot.start_torque_control()  # type: ignore[union-attr]  # open until close()
        except self.errors() as exc:
            raise ArmConditionError(
                f"the arm at {self.host!r} refused to start torque control ({_text(exc)}): bring it to Idle with "
                "its brakes open and FCI active in Desk (clear a reflex first), then run again"
            ) from None

    def read_once(self):
        state, period = self.control.readOnce()  # type: ignore[union-attr]  # started
        return state, period.to_sec()

    def command(self, tau):
        return self._pf.Torques([float(x) for x in tau])

    def write(self, command, finished: bool = False):
        command.motion_finished = finished
        self.control.writeOnce(command)  # type: ignore[union-attr]  # started

    def errors(self):
        # libfranka's own exceptions that end a session: the arm's reflexes, the link, a refused command
        return (self._pf.ControlException, self._pf.NetworkException, self._pf.CommandException)

    def lost(self):
        return (self._pf.NetworkException,)

    def close(self):
        # Dropping the last reference to the Robot disconnects it.
        self.control = self.model = self.robot = None


def _text(exc: BaseException) -> str:
    """libfranka's message of ``exc`` on one line."""
    text = " ".join(str(exc).split()).removeprefix("libfranka: ")
    return f"libfranka: {text}" if text else type(exc).__name__
