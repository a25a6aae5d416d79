"""Motions of the tool: screw paths, programs of them, G-code.

This package is also ``chasles.paths``: every path and program name is here.

- :mod:`.paths`: lines, circles, helices, pose to pose (:class:`ScrewPath`);
- :mod:`.programs`: sequences of screw motions, stop-and-go or blended
  (:func:`sequence`, :class:`SequencePath`);
- :mod:`.gcode`: RS274NGC programs turned into sequences (``chasles.gcode``);
- :mod:`.excitation`: exciting references for identification (:class:`RockingPath`);
- :mod:`.optimal_timing`: the fastest timing of a screw path under joint limits (:func:`time_optimal`);
- :mod:`.program_timing`: the same for a program (:class:`RetimedProgram`).
"""

from __future__ import annotations

from . import excitation, optimal_timing, paths, program_timing, programs
from .excitation import *  # noqa: F403
from .optimal_timing import *  # noqa: F403
from .paths import *  # noqa: F403
from .program_timing import *  # noqa: F403
from .programs import *  # noqa: F403

# The names of the modules, once: each module's own __all__ is the list.
__all__ = [*excitation.__all__, *paths.__all__, *programs.__all__, *optimal_timing.__all__, *program_timing.__all__]
