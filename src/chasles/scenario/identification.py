"""``chasles identify``: the excitation of a scenario's ``[identify]`` table run on its first plant, and the fit."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ScenarioError
from ..sim import identify
from .build import bare_robot, build_plant
from .load import Scenario

if TYPE_CHECKING:
    from ..sim.closed_loop import SimulationResult

__all__ = ["Identification", "identify_scenario"]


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
    """

    excitation: identify.Excitation
    result: SimulationResult
    measured: SimulationResult
    estimate: identify.PayloadEstimate
    plant: str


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
    limits = {k: np.asarray(getattr(spec, k)) for k in ("acceleration", "velocity", "torque") if getattr(spec, k)}
    for key, own in (("velocity", model.velocity_limits), ("torque", model.effort_limits)):
        if key not in limits and not np.all(np.isfinite(own)):
            raise ScenarioError(
                f"{scenario.source}: {model.name} has no finite {key} limits for the excitation: "
                f"give identify.{key} = [...] ({model.n} numbers) in the [identify] table"
            )
    motion = identify.excitation(
        model,
        q0,
        duration=spec.duration,
        harmonics=spec.harmonics,
        periods=spec.periods,
        limits=limits,
        margin=spec.margin,
        position_margin=spec.position_margin,
        amplitude=spec.amplitude,
        rng=scenario.simulation.seed,
    )
    result = identify.run_excitation(plant, model, motion, control_period=period)
    measured = result
    if spec.torque_noise > 0:
        rng = np.random.default_rng(scenario.simulation.seed)
        measured = dataclasses.replace(result, tau=result.tau + rng.normal(0.0, spec.torque_noise, result.tau.shape))
    estimate = identify.payload(model, measured, friction=spec.friction, bandwidth=spec.bandwidth)
    return Identification(motion, result, measured, estimate, description)
