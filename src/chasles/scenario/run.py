"""Run a parsed scenario: precheck its paths, then build and judge every run."""

from __future__ import annotations

from .load import Scenario
from .spec import Run

__all__ = [
    "run_scenario",
]


# ------------------------------------------------------------------ running
def run_scenario(scenario: Scenario, progress=None, precheck: bool = False) -> list[Run]:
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

    Returns
    -------
    list of Run
        In the order controllers x plants.
    """
    from .build import execute

    specs = scenario.runs()
    if precheck:
        from .precheck import precheck_runs

        precheck_runs(specs, scenario.source)
    runs = []
    for spec in specs:
        runs.append(execute(spec))
        if progress is not None:
            progress(runs[-1])
    return runs
