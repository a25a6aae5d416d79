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
``close()``
    Release the arm (it serves one client).
``host``
    Its address, or ``"dry-run"``.
"""

from __future__ import annotations

from ...errors import MissingExtraError

__all__: list[str] = []


class _PylibfrankaArm:
    """The arm through pylibfranka."""

    def __init__(self, host: str, realtime: bool):
        try:
            import pylibfranka
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise MissingExtraError('chasles.hardware.franka needs pylibfranka: pip install "chasles[franka]"') from exc
        self._pf = pylibfranka
        config = pylibfranka.RealtimeConfig.kEnforce if realtime else pylibfranka.RealtimeConfig.kIgnore
        self.robot = pylibfranka.Robot(host, config)
        self.model = self.robot.load_model()
        self.control = None
        self.host = host

    def read_state(self):
        return self.robot.read_once()

    def start(self):
        self.control = self.robot.start_torque_control()

    def read_once(self):
        state, period = self.control.readOnce()
        return state, period.to_sec()

    def command(self, tau):
        return self._pf.Torques([float(x) for x in tau])

    def write(self, command, finished: bool = False):
        command.motion_finished = finished
        self.control.writeOnce(command)

    def errors(self):
        # libfranka's own exceptions that end a session: the arm's reflexes, the link, a refused command
        return (self._pf.ControlException, self._pf.NetworkException, self._pf.CommandException)

    def close(self):
        # Dropping the last reference to the Robot disconnects it.
        self.control = self.model = self.robot = None
