"""A plant simulated by MuJoCo, an engine independent of chasles' dynamics.

:class:`MujocoPlant` follows the plant protocol of :mod:`chasles.plants`
(``robot``, ``reset``, ``state``, ``advance``), so ``chasles.simulate``
drives it like :class:`~chasles.plants.RigidBodyPlant`. The MuJoCo model is
written by :func:`~chasles.plants.mjcf.mjcf_from_robot` from the same
:class:`~chasles.SerialRobot` (see there for the exact construction and the
two documented differences: dry friction and degenerate inertias).

Torques go to ``MjData.qfrc_applied``, MuJoCo's applied generalised force,
rather than through ``<motor>`` actuators: it is added to the equations of
motion unchanged, with no actuator model, gear or control clamping between
the controller's torque and the joint, and it leaves ``ctrl`` free.

Needs the ``mujoco`` extra: ``pip install chasles[mujoco]``.

Examples
--------
>>> import numpy as np
>>> from chasles import SerialRobot, SpatialInertia, se3
>>> from chasles.plants import MujocoPlant
>>> link = SpatialInertia.from_mass_com_inertia(1.0, [0.5, 0, 0], np.diag([0.01, 0.02, 0.02]))
>>> robot = SerialRobot.from_screws([se3.screw([0, 0, 1], [0, 0, 0])], np.eye(4), inertias=[link])
>>> plant = MujocoPlant(robot, timestep=1e-3, substeps=4)
>>> plant.reset([0.0], [0.0])
>>> plant.advance([0.27], 0.01)  # 0.27 N m on 0.02 + 1 * 0.5**2 kg m^2: 1 rad/s^2, 10 ms
>>> q, qd = plant.state()
>>> bool(np.isclose(qd[0], 0.01)), bool(np.isclose(q[0], 0.5 * 0.01**2))
(True, True)
"""

from __future__ import annotations

import os
import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...algorithms import dynamics
from ...caps import PLANT_MAX_SUBSTEPS, PLANT_MAX_TIMESTEP
from ...errors import ArgumentError, ArgumentTypeError, MissingExtraError
from ...model.robot import SerialRobot
from .mjcf import canonical_integrator, mjcf_from_robot
from .protocol import Plant, checked_state
from .rigid_body import RK4_STABILITY, _unstable_step_message, check_substeps
from .scene_physics import Thread, add_scene, contact_wrench
from .scenes import BoltScene, PlaneScene

__all__ = ["MujocoPlant"]

# |duration / h - round(duration / h)| above this is not a whole number of
# MuJoCo steps h.
_STEP_TOL = 1e-6


def _import_mujoco():
    try:
        import mujoco
    except ImportError as exc:
        raise MissingExtraError(
            "MujocoPlant needs the MuJoCo simulator, which is not installed: "
            "install the extra with `pip install chasles[mujoco]` (or `pip install mujoco`)"
        ) from exc
    _route_mujoco_warnings(mujoco)
    return mujoco


def _mujoco_warning(message: str) -> None:
    warnings.warn(f"MuJoCo: {message}", RuntimeWarning, stacklevel=2)


def _route_mujoco_warnings(mujoco) -> None:
    """MuJoCo's warnings as Python ``RuntimeWarning``s, not a MUJOCO_LOG.TXT in the working directory (#12).

    Only when no handler is installed already (an application's own is kept).
    """
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_mujoco_warning)


def _is_number(x) -> bool:
    return isinstance(x, int | float | np.integer | np.floating) and not isinstance(x, bool)


class MujocoPlant(Plant):
    """The robot simulated by MuJoCo, torque in, ``(q, qd)`` out.

    Parameters
    ----------
    robot : SerialRobot
        The true robot, with inertias; revolute and prismatic joints only
        (MuJoCo has no helical joint).
    timestep : float
        The step the plant is advanced by, s; usually the control period.
    integrator : str
        MuJoCo's integrator: ``"RK4"`` (default; explicit 4th order, the one
        to compare against chasles' own plant), ``"implicit"``,
        ``"implicitfast"`` or ``"Euler"`` (semi-implicit, damping implicit).
        Case-insensitive.
    substeps : int
        MuJoCo steps per ``timestep``: MuJoCo's own step
        (``model.opt.timestep``) is ``h = timestep / substeps``.
    gravity : array_like, shape (3,)
        m/s^2, base frame.
    joint_limits : bool
        Let MuJoCo enforce the robot's finite joint limits (as soft
        constraints). ``False`` leaves every joint free, as chasles' own
        plant does.
    scene : BoltScene or PlaneScene, optional
        What the tool touches (:mod:`chasles.plants.scenes`): a threaded
        bolt whose nut the tool holds, or a plane the tool's tip sphere
        presses on. Without one the robot touches nothing.

    Attributes
    ----------
    robot : SerialRobot
    model : mujoco.MjModel
    data : mujoco.MjData
    xml : str
        The MJCF document the model was compiled from.
    step : float
        MuJoCo's step ``h``, s.

    Raises
    ------
    chasles.errors.MissingExtraError
        If ``mujoco`` is not installed (the message names the extra).
    chasles.errors.ArgumentError
        On a robot MuJoCo cannot represent or an out-of-range argument
        (:class:`~chasles.errors.ArgumentTypeError` for a robot that is not a
        :class:`~chasles.SerialRobot`).

    Notes
    -----
    :meth:`reset`, :meth:`state` and :meth:`advance` are those of the
    :class:`~chasles.plants.Plant` protocol. :meth:`reset` also zeroes the
    time and forces and, under ``"RK4"``, refuses a MuJoCo step beyond RK4's
    stability limit for the robot's friction at ``q``
    (:func:`chasles.dynamics.friction_rate`; the message names the substeps
    needed). ``advance(tau, duration)`` takes ``round(duration / h)`` MuJoCo
    steps with ``tau`` held in ``qfrc_applied``; ``duration`` must be a whole
    number of steps ``h`` (to 1e-6 of a step, :meth:`steps_in`), so that the
    torque switches exactly on a step boundary, and a diverged simulation
    (non-finite state) raises a ``RuntimeError``. A regularised Coulomb friction
    (``robot.coulomb_velocity > 0``) is applied there too, re-evaluated at
    every MuJoCo step (first order in ``h``: use a few ``substeps``); an ideal
    one is MuJoCo's ``frictionloss`` constraint.

    With a ``scene``, :attr:`measures_wrench` is True and
    :meth:`external_wrench` reports the contact wrench on the tool (the
    thread's penalty wrench, applied through ``xfrc_applied`` at every MuJoCo
    step, or the sum of MuJoCo's contact forces on the tip): the wrench of a
    force-torque sensor at the flange compensated for the tool's weight and
    inertia.
    """

    def __init__(
        self,
        robot: SerialRobot,
        timestep: float = 1e-3,
        integrator: str = "RK4",
        substeps: int = 1,
        gravity: ArrayLike = dynamics.GRAVITY,
        joint_limits: bool = True,
        scene: BoltScene | PlaneScene | None = None,
    ) -> None:
        mujoco = _import_mujoco()
        if scene is not None and not isinstance(scene, BoltScene | PlaneScene):
            raise ArgumentTypeError(f"scene must be a BoltScene or a PlaneScene, got {type(scene).__name__}")
        if not isinstance(robot, SerialRobot):
            raise ArgumentTypeError(f"robot must be a SerialRobot, got {type(robot).__name__}")
        if not (_is_number(timestep) and 0 < timestep <= PLANT_MAX_TIMESTEP):
            raise ArgumentError(
                f"timestep must be a positive number of seconds, at most {PLANT_MAX_TIMESTEP:g} s, got {timestep!r}"
            )
        if isinstance(substeps, str) or check_substeps(substeps, error=False) is None:  # "auto" is RigidBodyPlant's
            raise ArgumentError(
                f"substeps must be a positive integer, got {substeps!r} "
                f"(at most chasles.caps.PLANT_MAX_SUBSTEPS = {PLANT_MAX_SUBSTEPS})"
            )
        self.robot = robot
        self.timestep = float(timestep)
        self.substeps = int(substeps)
        self.integrator = canonical_integrator(integrator)
        self.gravity = dynamics._check_gravity(gravity)
        self.joint_limits = bool(joint_limits)
        self.step = self.timestep / self.substeps
        self.xml = mjcf_from_robot(
            robot, self.step, integrator=self.integrator, gravity=self.gravity, joint_limits=self.joint_limits
        )
        self.scene = scene
        if scene is not None:
            self.xml = add_scene(self.xml, scene, robot.home_pose)
        self._thread = Thread(scene) if isinstance(scene, BoltScene) else None
        self._mujoco = mujoco
        smooth = (robot.coulomb > 0) & (robot.coulomb_velocity > 0)
        self._smooth = None
        if np.any(smooth):
            v = np.where(smooth, robot.coulomb_velocity, 1.0)
            self._smooth = (np.where(smooth, robot.coulomb, 0.0), v)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        if self.model.nv != robot.n:  # a guard on the writer, not on user input
            raise RuntimeError(f"the MuJoCo model has {self.model.nv} degrees of freedom, the robot {robot.n}")
        self._site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "tool")
        self._body = int(self.model.site_bodyid[self._site])
        self.reset(np.zeros(robot.n), np.zeros(robot.n))

    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        timestep: float = 1e-3,
        integrator: str = "RK4",
        substeps: int = 1,
        gravity: Any = dynamics.GRAVITY,
        joint_limits: bool = True,
        **load_options: Any,
    ) -> MujocoPlant:
        """The robot of a URDF file, read by :func:`chasles.load_urdf`.

        The file is read by chasles' loader and written back by
        :func:`~chasles.plants.mjcf.mjcf_from_robot`, rather than compiled by
        MuJoCo's own URDF importer, so that the plant simulates exactly
        the :class:`~chasles.SerialRobot` that a controller built from the
        same file models (same joints, same merging of fixed links, same
        inertias, ``q = 0`` at the URDF zero).

        Parameters
        ----------
        path : str or os.PathLike
            The URDF file.
        timestep, integrator, substeps, gravity, joint_limits
            As for :class:`MujocoPlant`.
        **load_options
            Passed to :func:`chasles.load_urdf` (e.g. the base and tip links).

        Returns
        -------
        MujocoPlant
            The plant of the file's robot.
        """
        from ...model.urdf import load_urdf

        robot = load_urdf(path, **load_options)
        return cls(robot, timestep, integrator, substeps, gravity, joint_limits)

    def __repr__(self) -> str:
        return (
            f"MujocoPlant({self.robot!r}, timestep={self.timestep!r}, integrator={self.integrator!r}, "
            f"substeps={self.substeps})"
        )

    # ------------------------------------------------------------ pickling
    def __getstate__(self):
        # MjModel/MjData are rebuilt from the robot: the plant can be sent to
        # another process (a sweep's worker) with its state.
        q, qd = self.state()
        # (a bolt's thread restarts disengaged: its turn since engagement is not kept)
        args = (self.robot, self.timestep, self.integrator, self.substeps, self.gravity, self.joint_limits, self.scene)
        return {"args": args, "q": q, "qd": qd, "time": float(self.data.time)}

    def __setstate__(self, state):
        self.__init__(*state["args"])  # type: ignore[misc]  # unpickling: this very class
        self.reset(state["q"], state["qd"])
        self.data.time = state["time"]

    # ------------------------------------------------------------ protocol
    def reset(self, q: ArrayLike, qd: ArrayLike) -> None:
        q, qd = checked_state(self.robot, q, qd)
        if self.integrator == "RK4":  # MuJoCo's RK4 takes the joint damping explicitly, as chasles' does
            rate = float(dynamics.friction_rate(self.robot, q))
            if self.step * rate > RK4_STABILITY:
                who = f"{self.robot.name!r} in MuJoCo (integrator='implicitfast' takes the damping implicitly)"
                raise ArgumentError(_unstable_step_message(who, rate, self.timestep, self.substeps))
        self._mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q
        self.data.qvel[:] = qd
        self._mujoco.mj_forward(self.model, self.data)
        self._mean_wrench: np.ndarray | None = None  # the scene's wrench over the last advance
        if self._thread is not None:
            self._thread.reset()
            self._thread_step()

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.qpos.copy(), self.data.qvel.copy()

    @property
    def time(self) -> float:
        """Simulated time since the last :meth:`reset`, s."""
        return float(self.data.time)

    def steps_in(self, duration: float) -> int:
        """The number of MuJoCo steps ``h`` in ``duration`` s.

        Parameters
        ----------
        duration : float
            A time span, s, positive: a whole number of steps ``h`` (to 1e-6 of
            a step).

        Returns
        -------
        int
            ``round(duration / h)``, at least 1.

        Raises
        ------
        chasles.errors.ArgumentError
            If ``duration`` is not positive, not a whole number of steps, or more than
            :data:`chasles.caps.PLANT_MAX_SUBSTEPS` of them.
        """
        if not (_is_number(duration) and np.isfinite(duration) and duration > 0):
            raise ArgumentError(f"duration must be positive, got {duration!r}")
        steps = duration / self.step
        if steps > PLANT_MAX_SUBSTEPS:  # as a float: round(inf) raises, and 1e9 MuJoCo steps are an hour
            raise ArgumentError(
                f"duration {duration!r} s is {steps:.4g} MuJoCo steps h = timestep / substeps = {self.step!r} s, "
                f"more than chasles.caps.PLANT_MAX_SUBSTEPS = {PLANT_MAX_SUBSTEPS} per advance; take a larger "
                "timestep or a shorter control period"
            )
        n = round(steps)
        if n < 1 or abs(steps - n) > _STEP_TOL:
            raise ArgumentError(
                f"duration {duration!r} s is not a whole number of MuJoCo steps h = timestep / substeps = "
                f"{self.step!r} s ({steps:.9g} steps); use a multiple of h"
            )
        return n

    def advance(self, tau: ArrayLike, duration: float) -> None:
        tau = self.robot.check_configuration(tau, "tau")
        if tau.shape != (self.robot.n,):
            raise ArgumentError(f"tau must have shape ({self.robot.n},), got shape {tau.shape}")
        n = self.steps_in(duration)
        if self._smooth is None and self.scene is None:
            self.data.qfrc_applied[:] = tau
            self._mujoco.mj_step(self.model, self.data, n)
        else:
            # Regularised Coulomb friction and the thread: force laws, updated every MuJoCo step
            # (held within the step, so first order in h: use a few substeps). The scene's wrench
            # is averaged over the steps (the impulse the tool received over the call / duration).
            self.data.qfrc_applied[:] = tau
            total = np.zeros(6)
            for _ in range(n):
                if self._smooth is not None:
                    coulomb, v = self._smooth
                    self.data.qfrc_applied[:] = tau - coulomb * np.tanh(self.data.qvel / v)
                if self._thread is not None:
                    self._mujoco.mj_forward(self.model, self.data)
                    total += self._thread_step()
                self._mujoco.mj_step(self.model, self.data)
                if self.scene is not None and self._thread is None:
                    total += contact_wrench(self._mujoco, self.model, self.data)
            self._mean_wrench = total / n if self.scene is not None else None
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            raise RuntimeError(
                f"MuJoCo's simulation diverged at t = {self.data.time:.6g} s (non-finite state); "
                f"a smaller step than h = {self.step:g} s or a smaller torque may help"
            )

    # ------------------------------------------------------------ the scene
    @property
    def measures_wrench(self) -> bool:
        """Whether the plant has a scene, whose contact wrench :meth:`external_wrench` reports."""
        return self.scene is not None

    def _tool_motion(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The tool point (m), orientation, velocity (m/s) and angular velocity (rad/s), base frame, as last computed."""
        x = self.data.site_xpos[self._site].copy()
        R = self.data.site_xmat[self._site].reshape(3, 3).copy()
        rate = np.zeros(6)
        self._mujoco.mj_objectVelocity(self.model, self.data, self._mujoco.mjtObj.mjOBJ_SITE, self._site, rate, 0)
        return x, R, rate[3:], rate[:3]

    def _thread_step(self) -> np.ndarray:
        """Follow the nut, and hold the thread's wrench in ``xfrc_applied`` for the next step; the wrench (6,)."""
        x, R, v, w = self._tool_motion()
        self._thread.update(x, R)  # type: ignore[union-attr]  # called with a thread only
        force, couple = self._thread.wrench(x, R, v, w)  # type: ignore[union-attr]
        com = self.data.xipos[self._body]
        self.data.xfrc_applied[self._body, :3] = force
        self.data.xfrc_applied[self._body, 3:] = couple + np.cross(x - com, force)
        return np.concatenate([couple + np.cross(x, force), force])

    def external_wrench(self) -> np.ndarray:
        """The contact wrench the scene applies on the tool at the current state, shape ``(6,)``.

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``(moment about the base origin, force)``, base frame, N m and N:
            the thread's wrench on the nut, or the sum of MuJoCo's contact
            forces on the tip (``mj_contactForce``); zero without a scene.
            After an :meth:`advance`, its mean over the MuJoCo steps of that
            call (the impulse the tool received, over the duration: what a
            sensor read at the control rate through an anti-alias filter
            gives; a stiff contact can touch and leave within one control
            period); after a :meth:`reset`, its value at that state.
        """
        if self.scene is None:
            return np.zeros(6)
        if self._mean_wrench is not None:
            return self._mean_wrench.copy()
        self._mujoco.mj_forward(self.model, self.data)
        if self._thread is not None:
            return self._thread_step()
        return contact_wrench(self._mujoco, self.model, self.data)

    @property
    def thread(self) -> Thread | None:
        """The bolt's thread and its state (engaged, turn), or None without a bolt."""
        return self._thread

    # ---------------------------------------------- dynamics at the state
    def mass_matrix(self) -> np.ndarray:
        """MuJoCo's mass matrix at the current state (armature included), shape ``(n, n)``."""
        self._mujoco.mj_forward(self.model, self.data)
        M = np.zeros((self.model.nv, self.model.nv))
        self._mujoco.mj_fullM(self.model, self.data, M)
        return M

    def bias_torque(self) -> np.ndarray:
        """MuJoCo's ``qfrc_bias`` at the current state: Coriolis, centrifugal and gravity torques, shape ``(n,)``.

        Equals ``chasles.dynamics.inverse_dynamics(robot, q, qd, 0, friction=False)``.
        """
        self._mujoco.mj_forward(self.model, self.data)
        return self.data.qfrc_bias.copy()

    def passive_torque(self) -> np.ndarray:
        """MuJoCo's ``qfrc_passive`` at the current state: ``-viscous * qd``, shape ``(n,)``.

        MuJoCo's dry friction (``frictionloss``) is a constraint force and
        is not part of it.
        """
        self._mujoco.mj_forward(self.model, self.data)
        return self.data.qfrc_passive.copy()
