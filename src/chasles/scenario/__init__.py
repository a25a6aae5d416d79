"""Scenarios: a TOML file to frozen specs, the one builder, the precheck, runs and sweeps.

- :mod:`.fields`: one check per file key; :mod:`.laws`: the registry of control laws;
- :mod:`.spec`: the frozen specs and the judged :class:`Run`;
- :mod:`.path_kinds`: the kinds of ``[path]``; :mod:`.load`: parse a file;
- :mod:`.build`: a :class:`RunSpec` to plant, controller, path and a judged run;
- :mod:`.precheck`: the path through inverse kinematics before anything runs;
- :mod:`.run`: :func:`run_scenario`; :mod:`.sweep`: grids of runs;
- :mod:`.law_timing`: a time-optimal path timed along each law's own joint path (not six joints, reduced tasks).
"""

from __future__ import annotations

from ..errors import ScenarioError
from . import spec as _spec
from .load import Scenario, load_scenario, parse_scenario, scenario_from_dict
from .path_kinds import PATH_KINDS, PathKind
from .run import run_scenario, scenario_seconds
from .spec import *  # noqa: F403  (the frozen specs and the judged Run: spec.__all__)

__all__ = [
    "PATH_KINDS",
    "PathKind",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "run_scenario",
    "scenario_seconds",
    "scenario_from_dict",
    *_spec.__all__,
]
