"""The layout of a program's segment table (private; pure Python, so that it packs without numba).

A :class:`chasles.paths.SequencePath` keeps its segments as one float64 table of shape
``(segments, ROW_WIDTH)`` (structure of arrays: one row a segment, one column a quantity), declared
here so that the compiled law step (:mod:`chasles._compiled.program_kernels`) reads the same table
that the Python evaluation reads. A row holds the segment's time span and ramps, its motion (a screw
``exp(sigma s)`` or a circular translation) and its start pose; the program's end pose and its
options are in the law's ``PROGRAM`` header (:mod:`chasles._compiled.law_layout`).
"""

from __future__ import annotations

from .layout import Layout

ROW = Layout("program row")
T0 = ROW.field("T0")  # start of the segment's span, s
RATE = ROW.field("RATE")  # cruise dsigma/dt, 1/s
RAMP_UP = ROW.field("RAMP_UP")  # duration of the ramp up from rest, s (0: none)
RAMP_DOWN = ROW.field("RAMP_DOWN")  # duration of the ramp down to rest, s (0: none)
MOTION = ROW.field("MOTION")  # SCREW_MOTION or CIRCULAR_TRANSLATION
THETA = ROW.field("THETA")  # circular translation: signed angle of the tool point about the axis, rad
ADVANCE = ROW.field("ADVANCE")  # circular translation: advance along the axis, m
BLEND = ROW.field("BLEND")  # half-width of the blend of the join into this segment, s (0: no blend)
SCREW = ROW.field("SCREW", 6)  # s_k (per unit sigma); a circular translation: the screw its point follows
START = ROW.field("START", 12)  # start pose, rows 0..2 of the 4x4, row-major
AXIS = ROW.field("AXIS", 3)  # circular translation: unit axis
RADIAL = ROW.field("RADIAL", 3)  # circular translation: from the axis to the start point, perpendicular, m
BINORMAL = ROW.field("BINORMAL", 3)  # circular translation: axis x radial, m
LENGTH = ROW.field("LENGTH")  # path length of the tool point, m
ANGLE = ROW.field("ANGLE")  # rotation of the tool, rad
ROW_WIDTH = ROW.close()
ROW.check(globals())

#: Values of the ``MOTION`` column.
SCREW_MOTION, CIRCULAR_TRANSLATION = 0.0, 1.0
#: Codes of the ramp shapes (:data:`chasles.paths.RAMPS`).
RAMP_CODES = {"smooth": 0, "constant": 1}
#: Bytes a segment costs in the table.
ROW_BYTES = 8 * ROW_WIDTH

# The header of a program packed after a law's own slots (``law[law_width(n):]``); after it the segments'
# start times (COUNT of them, contiguous: the lookup's), then the rows.
HEAD = Layout("program header")
COUNT = HEAD.field("COUNT")  # number of segments (rows)
RAMP = HEAD.field("RAMP")  # a value of RAMP_CODES
DURATION = HEAD.field("DURATION")  # end of the last segment, s
END = HEAD.field("END", 12)  # end pose, rows 0..2 of the 4x4, row-major
HINT = HEAD.field("HINT")  # the segment of the previous evaluation (where the lookup starts)
HEAD_WIDTH = HEAD.close()
HEAD.check(globals())
