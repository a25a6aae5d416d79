"""``chasles identify``: the excitation of a scenario's ``[identify]`` table run on its first plant, and the fit."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ScenarioError
from ..sim import identify
from .build import bare_robot, build_plant
from .load import Scenario

if TYPE_CHECKING:
    from ..model.robot import SerialRobot
    from ..sim.closed_loop import SimulationResult

__all__ = ["Identification", "design_excitation", "identify_scenario"]


@dataclass(frozen=True)
class Identification:
    """What ``chasles identify`` found.

    Attributes
    ----------
    excitation : chasles.identify.Excitation
        The motion run.
    result : chasles.SimulationResult
        The run on the plant (``tau`` as applied, without the sensor noise).
    measured : chasles.SimulationResult
        The run as the fit saw it (``tau`` with the ``torque_noise``).
    estimate : chasles.identify.PayloadEstimate
        The payload the model lacks, tool frame.
    plant : str
        The plant's description.
    limits : dict
        The limits the excitation kept inside, before its margins: ``velocity`` rad/s and
        ``torque`` N m, shape (n,) (``[identify]``'s, else the robot's).
    gravity : tuple or None
        The gravity the fit took, m/s^2 (None: the default, ``(0, 0, -9.81)``).
    """

    excitation: identify.Excitation
    result: SimulationResult
    measured: SimulationResult
    estimate: identify.PayloadEstimate
    plant: str
    limits: dict = dataclasses.field(default_factory=dict)
    gravity: tuple | None = None


def identify_scenario(scenario: Scenario) -> Identification:
    """Run the ``[identify]`` excitation on the scenario's first ``[[plant]]`` and fit the payload.

    The model is the scenario's robot without any ``[robot] payload`` (the whole payload is
    identified) and without the plant's; the motion starts and ends at rest at ``robot.start``.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario (:func:`chasles.scenario.load_scenario`).

    Returns
    -------
    Identification

    Raises
    ------
    chasles.errors.ScenarioError
        If the robot has no finite velocity or torque limits and
        ``[identify]`` gives none.
    chasles.errors.ArgumentError
        If no excitation fits the limits at the start.
    """
    spec = scenario.identify
    model = bare_robot(scenario.robot)
    q0 = np.asarray(scenario.robot.q0, dtype=float)
    period = scenario.simulation.control_period
    plant, description = build_plant(
        scenario.plants[0], model, period, scenario.robot.friction, scenario.robot.locked_joints, q0
    )
    motion, shown = design_excitation(scenario, model)
    result = identify.run_excitation(plant, model, motion, control_period=period)
    measured = result
    if spec.torque_noise > 0:
        rng = np.random.default_rng(scenario.simulation.seed)
        measured = dataclasses.replace(result, tau=result.tau + rng.normal(0.0, spec.torque_noise, result.tau.shape))
    estimate = identify.payload(model, measured, friction=spec.friction, bandwidth=spec.bandwidth)
    return Identification(motion, result, measured, estimate, description, shown)


def design_excitation(scenario: Scenario, model: SerialRobot, velocity: ArrayLike | None = None) -> tuple:
    """The ``[identify]`` excitation of ``scenario`` for ``model``, at rest at ``robot.start``.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.
    model : SerialRobot
        The model without the payload (:func:`chasles.scenario.build.bare_robot`).
    velocity : array_like, shape (n,), optional
        rad/s: the velocity limits where ``[identify]`` gives none (default the robot's); on a
        Franka arm, the drive's (``velocity_fraction`` of the robot's).

    Returns
    -------
    excitation : chasles.identify.Excitation
        The motion.
    limits : dict
        ``velocity`` (rad/s) and ``torque`` (N m), shape (n,): the limits it was designed within,
        before the margins.

    Raises
    ------
    chasles.errors.ScenarioError
        If the robot has no finite velocity or torque limits and ``[identify]`` gives none.
    chasles.errors.ArgumentError
        If no excitation fits the limits at the start.
    """
    spec = scenario.identify
    limits = {k: np.asarray(getattr(spec, k)) for k in ("acceleration", "velocity", "torque") if getattr(spec, k)}
    if velocity is not None:
        limits.setdefault("velocity", np.broadcast_to(np.asarray(velocity, dtype=float), (model.n,)))
    for key, own in (("velocity", model.velocity_limits), ("torque", model.effort_limits)):
        if key not in limits and not np.all(np.isfinite(own)):
            raise ScenarioError(
                f"{scenario.source}: {model.name} has no finite {key} limits for the excitation: "
                f"give identify.{key} = [...] ({model.n} numbers) in the [identify] table"
            )
    motion = identify.excitation(
        model,
        np.asarray(scenario.robot.q0, dtype=float),
        duration=spec.duration,
        harmonics=spec.harmonics,
        periods=spec.periods,
        limits=limits,
        margin=spec.margin,
        position_margin=spec.position_margin,
        amplitude=spec.amplitude,
        rng=scenario.simulation.seed,
    )
    shown = {
        "velocity": np.broadcast_to(limits.get("velocity", model.velocity_limits), (model.n,)).astype(float),
        "torque": np.broadcast_to(limits.get("torque", model.effort_limits), (model.n,)).astype(float),
    }
    return motion, shown
