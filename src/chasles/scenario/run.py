"""Run a parsed scenario: precheck its paths, then build and judge every run."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..errors import ChaslesError
from .laws import LAWS
from .load import Scenario
from .spec import Run

__all__ = [
    "compile_ahead",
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
    runs: list[Run | None] = [None] * len(specs)
    done = 0.0
    # Runs whose law's step a background process is compiling go last: the others run meanwhile.
    for i in sorted(range(len(specs)), key=lambda i: _compiling_in_background(specs[i].controller)):
        spec = specs[i]
        within = None if time_progress is None else (lambda t, done=done: time_progress(done + t))
        runs[i] = run = execute(spec, progress=within)
        done += spec.simulation.duration
        if time_progress is not None:
            time_progress(done)
        if progress is not None:
            progress(run)
    return runs  # type: ignore[return-value]  # every slot filled


# ------------------------------------------------------- background compile
# With a cold cache a command compiles, in this order, the kinematics its validation calls, its laws' step, then
# the plant's integrator and the metrics' kernels. One background process (chasles._compiled.warmup) compiles
# into numba's cache, on a second core, what this process needs last. With an adaptive law, its step: the
# longest compile, which no other kernel module calls into, while this process compiles and runs the other laws
# (the adaptive law's runs go last). Without one, the simulation's kernels (the plant's integrator, the inverse
# dynamics, the batch kinematics of the metrics), which this process then loads after the laws' step. Not both:
# on the two cores of a small machine this process has about as much left to compile as the adaptive step alone
# (with the simulation's kernels too, the background process of a cold demo ended 8 s after this one had
# compiled its own, benchmarks/RESULTS.md).
_ADAPTIVE = "adaptive:AdaptiveScrewTrackingController"


def compile_ahead(scenario: Scenario) -> None:
    """Start compiling, in a background process, kernels the runs need later, if the cache is cold.

    The adaptive law's step if a run has that law (:func:`run_scenario` then runs those runs after the others),
    else the simulation's kernels (the integrator of the plant, the inverse dynamics, the batch kinematics of the
    metrics) if a run is simulated by chasles.

    Parameters
    ----------
    scenario : Scenario
        A validated scenario.
    """
    from .._compiled import warmup

    tasks = [c.kwargs.get("task") for c in scenario.controllers if _is_adaptive(c)]
    if tasks:
        # six joints and the full task: the shorter square step; anything else, the general one
        n = len(scenario.robot.q0)
        warmup.start_background("adaptive_square" if all(_is_square(n, task) for task in tasks) else "adaptive")
    elif any(p.engine == "chasles" for p in scenario.plants):
        warmup.start_background("simulation")


def _is_square(n: int, task) -> bool:
    """Does an adaptive law of ``task`` on ``n`` joints have six joints and the full task (its square step)?"""
    from ..algorithms.task import task_rows

    try:
        return n == 6 and len(task_rows(task, n)) == 6
    except (ChaslesError, ValueError, TypeError):
        return False


def _compiling_in_background(controller) -> bool:
    """Is a background process compiling the step of ``controller``'s law now?"""
    from .._compiled import warmup

    return _is_adaptive(controller) and warmup.compiling(warmup.UNITS["adaptive"][0])


def _is_adaptive(controller) -> bool:
    """Does ``controller`` run the adaptive law (whose step the background process compiles)?"""
    return LAWS[controller.law].controller == _ADAPTIVE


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
