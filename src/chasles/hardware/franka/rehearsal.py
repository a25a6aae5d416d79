"""A rehearsal arm: chasles' RigidBodyPlant behind the interface of a pylibfranka connection (:mod:`.arm`).

``drive(..., dry_run=True)`` runs the same loop against it, at real-time pace
or unpaced (for tests), with the compensation a Franka arm does: the torque
a Franka arm is sent is "without gravity and friction" (libfranka's
``Torques``), the arm adds both, so the rehearsal plant has neither. A law
that cancels the model's friction itself (``friction=True``) adds it on top,
on the arm as here.
"""

from __future__ import annotations

import time

import numpy as np

from ..._compiled import api as fast
from ...model.robot import SerialRobot
from .limits import CYCLE
from .wrench import franka_wrench

__all__ = ["ArmFault"]


class ArmFault(RuntimeError):
    """A fault of the rehearsal arm (what a test injects for the arm's own error, a reflex)."""


class _PlantState:
    """The fields of a pylibfranka RobotState that :func:`drive` reads."""

    __slots__ = ("EE_T_K", "F_T_EE", "O_F_ext_hat_K", "O_T_EE", "O_ddP_O", "dq", "q", "tau_J", "tau_J_d", "time")

    def __init__(self, robot, q, dq, t, tau_J_d, wrench=None):
        self.q, self.dq, self.time, self.tau_J_d = list(q), list(dq), t, list(tau_J_d)
        # The joint torque sensors of a real arm: the torque sent plus the weight the arm compensates.
        z = np.zeros(robot.n)
        weight = fast.inverse_dynamics(
            robot, np.array(q, dtype=float), z, z, gravity=np.array([0.0, 0.0, -9.81]), friction=False
        )
        self.tau_J = list(np.asarray(tau_J_d, dtype=float) + weight)
        self.O_T_EE = list(fast.fk(robot, np.array(q, dtype=float)).T.ravel())
        self.F_T_EE = list(np.eye(4).ravel())
        self.O_ddP_O = [0.0, 0.0, -9.81]
        # The arm's estimate of the external wrench (K = EE): zero, the rehearsal arm touches nothing, unless a
        # test injects one (chasles' convention, reported in libfranka's).
        self.EE_T_K = list(np.eye(4).ravel())
        if wrench is None:
            self.O_F_ext_hat_K = [0.0] * 6
        else:
            self.O_F_ext_hat_K = list(franka_wrench(wrench, fast.fk(robot, np.array(q, dtype=float))))


class _PlantModel:
    """pylibfranka's Model interface on a chasles robot (column-major mass matrix)."""

    def __init__(self, robot):
        self.robot = robot

    def mass(self, state):
        # Link side, as the arm's Model: without the motor armature.
        mass = fast.mass_matrix(self.robot, np.array(state.q)) - np.diag(self.robot.armature)
        return list(mass.T.ravel())

    def coriolis(self, state):
        z = np.zeros(self.robot.n)
        return list(
            fast.inverse_dynamics(
                self.robot, np.array(state.q), np.array(state.dq), z, gravity=np.zeros(3), friction=False
            )
        )

    def gravity(self, state):
        z = np.zeros(self.robot.n)
        return list(
            fast.inverse_dynamics(self.robot, np.array(state.q), z, z, gravity=np.array(state.O_ddP_O), friction=False)
        )


class _PlantArm:
    """A rehearsal arm: chasles' RigidBodyPlant stepped 1 ms per command, paced to real time.

    The plant has no gravity and no friction: a Franka arm compensates both,
    and the torque it is sent excludes them. (With the FR3's 0.2 N m ideal
    Coulomb friction in the plant and a law that does not cancel it, the
    light wrist chattered and the helix of ``examples/drive/fr3_helix.toml``
    ended 28.5 deg off the path.) Its inertia is ``robot``'s, armature
    included.

    ``external_wrench`` (a test's hook) is the external wrench estimate the
    arm reports: ``None`` (zero), a constant shape (6,) or ``callable(t) ->
    (6,)`` of the arm's time, s, in chasles' convention ``(moment about the
    base origin, force)``, base frame, N m and N. It is reported only (as
    ``O_F_ext_hat_K``); the plant does not feel it.
    """

    def __init__(self, robot: SerialRobot, q0, pace: bool = True, external_wrench=None):
        from ...sim.plants import RigidBodyPlant

        self.robot = robot
        frictionless = robot.replace(coulomb=np.zeros(robot.n), viscous=np.zeros(robot.n))
        self.plant = RigidBodyPlant(frictionless, gravity=np.zeros(3))
        self.plant.reset(np.array(q0, dtype=float), np.zeros(robot.n))
        self.model = _PlantModel(robot)
        self.pace = pace
        self.external_wrench = external_wrench
        self.host = "dry-run"
        self._t = 0.0
        self._next: float | None = None
        self._last = np.zeros(robot.n)
        #: The ``(mass, F_x_Cload, load_inertia)`` of the last ``set_load``, as sent (the plant is the model's,
        #: which carries the payload already).
        self.load: tuple[float, list[float], list[float]] | None = None

    def set_load(self, mass, F_x_Cload, load_inertia):
        self.load = (float(mass), list(F_x_Cload), list(load_inertia))

    def read_state(self):
        q, dq = self.plant.state()
        w = self.external_wrench
        if callable(w):
            w = w(self._t)
        return _PlantState(self.robot, q, dq, self._t, self._last, w)

    def start(self):
        self._next = time.perf_counter()
        self._first = True

    def read_once(self):
        if self.pace:
            self._next += CYCLE  # type: ignore[operator]  # set by start()
            while time.perf_counter() < self._next:
                pass
        period = 0.0 if self._first else CYCLE
        self._first = False
        return self.read_state(), period

    def command(self, tau):
        return np.array(tau, dtype=float)

    def write(self, command, finished: bool = False):
        self.plant.advance(command, CYCLE)
        self._last = np.array(command, dtype=float)
        self._t += CYCLE

    def errors(self):
        # an ArmFault is the arm's error; a ConnectionError the arm lost (tests inject them)
        return (ArmFault, ConnectionError)

    def lost(self):
        return (ConnectionError,)

    def not_ready(self, state):
        return None

    def close(self):
        pass
