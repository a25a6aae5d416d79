"""A rehearsal arm: chasles' RigidBodyPlant behind the interface of a pylibfranka connection (:mod:`.arm`).

``drive(..., dry_run=True)`` runs the same loop against it, at real-time pace
or unpaced (for tests), with the gravity compensation a Franka arm does.
"""

from __future__ import annotations

import time

import numpy as np

from ..._compiled import api as fast
from ...model.robot import SerialRobot
from .limits import CYCLE

__all__ = ["PLANT_COULOMB_VELOCITY"]


class _PlantState:
    """The fields of a pylibfranka RobotState that :func:`drive` reads."""

    __slots__ = ("F_T_EE", "O_T_EE", "O_ddP_O", "dq", "q", "time")

    def __init__(self, robot, q, dq, t):
        self.q, self.dq, self.time = list(q), list(dq), t
        self.O_T_EE = list(fast.fk(robot, np.array(q, dtype=float)).T.ravel())
        self.F_T_EE = list(np.eye(4).ravel())
        self.O_ddP_O = [0.0, 0.0, -9.81]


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


#: Regularisation of ideal Coulomb friction in the rehearsal arm, rad/s.
PLANT_COULOMB_VELOCITY = 1e-3


class _PlantArm:
    """A rehearsal arm: chasles' RigidBodyPlant stepped 1 ms per command, paced to real time.

    The plant has no gravity: a Franka arm compensates its own, and the torque
    it is sent excludes it. Ideal Coulomb friction (``coulomb_velocity`` 0)
    is regularised in the plant as ``coulomb tanh(qd / 1e-3 rad/s)``: the
    ideal ``sign(qd)`` at rest makes a fixed-step integrator's result depend
    on the sign of round-off in the torque.
    """

    def __init__(self, robot: SerialRobot, q0, pace: bool = True):
        from ...sim.plants import RigidBodyPlant

        self.robot = robot
        cv = np.where(robot.coulomb_velocity > 0, robot.coulomb_velocity, PLANT_COULOMB_VELOCITY)
        self.plant = RigidBodyPlant(robot.replace(coulomb_velocity=cv), gravity=np.zeros(3))
        self.plant.reset(np.array(q0, dtype=float), np.zeros(robot.n))
        self.model = _PlantModel(robot)
        self.pace = pace
        self.host = "dry-run"
        self._t = 0.0
        self._next = None

    def read_state(self):
        q, dq = self.plant.state()
        return _PlantState(self.robot, q, dq, self._t)

    def start(self):
        self._next = time.perf_counter()
        self._first = True

    def read_once(self):
        if self.pace:
            self._next += CYCLE
            while time.perf_counter() < self._next:
                pass
        period = 0.0 if self._first else CYCLE
        self._first = False
        return self.read_state(), period

    def command(self, tau):
        return np.array(tau, dtype=float)

    def write(self, command, finished: bool = False):
        self.plant.advance(command, CYCLE)
        self._t += CYCLE

    def errors(self):
        return (RuntimeError,)

    def close(self):
        pass
