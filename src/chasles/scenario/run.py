"""Run a parsed scenario: precheck its paths, then build and judge every run."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .load import Scenario
from .spec import Run

__all__ = [
    "run_scenario",
    "scenario_seconds",
]


# ------------------------------------------------------------------ running
def run_scenario(
    scenario: Scenario,
    progress: Callable[..., Any] | None = None,
    precheck: bool = False,
    time_progress: Callable[..., Any] | None = None,
    notes: Callable[[str], Any] | None = None,
) -> list[Run]:
    """Run every controller of a scenario on every plant.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario (:func:`load_scenario`).
    progress : callable, optional
        Called as ``progress(run)`` after each run.
    precheck : bool
        First check the path through inverse kinematics
        (:func:`chasles.precheck.precheck`; raises
        :class:`~chasles.errors.PrecheckError` before any simulation).
    time_progress : callable, optional
        Called as ``time_progress(seconds)`` during the runs with the
        simulated time done so far, s, summed over the runs (their total is
        :func:`scenario_seconds`): a progress bar within long runs.
    notes : callable, optional
        Called as ``notes(text)`` with each note of the precheck (a law whose task needs its limits:
        :func:`chasles.scenario.precheck.precheck_runs`), before the runs.

    Returns
    -------
    list of Run
        In the order controllers x plants.
    """
    from .build import execute

    specs = scenario.runs()
    if precheck:
        from .precheck import precheck_runs

        for note in precheck_runs(specs, scenario.source):
            if notes is not None:
                notes(note)
    runs, done = [], 0.0
    for spec in specs:
        within = None if time_progress is None else (lambda t, done=done: time_progress(done + t))
        runs.append(execute(spec, progress=within))
        done += spec.simulation.duration
        if time_progress is not None:
            time_progress(done)
        if progress is not None:
            progress(runs[-1])
    return runs


def scenario_seconds(scenario: Scenario) -> float:
    """The simulated time of all the runs of ``scenario``, s (the total that ``time_progress`` reaches).

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.

    Returns
    -------
    float
        The sum of the runs' durations, s.
    """
    return float(sum(spec.simulation.duration for spec in scenario.runs()))
