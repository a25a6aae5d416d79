"""The layout of a packed obstacle table (private; pure Python, so that it packs without numba).

:func:`chasles.algorithms.obstacles.pack_obstacles` writes it, :func:`chasles._compiled.obstacle_kernels.
clearance_rows_into` reads it. The table has shape ``(k, ROW_WIDTH)``: **one row per clearance row**, in the
order of :func:`chasles.algorithms.obstacles.clearance_rows` (a capsule against a plane is two rows, one per
end, of kind :data:`PLANE_POINT`). Every point is given at home (``q = 0``), base frame, m, and is carried
by the link ``BODY`` (0-based; the tool is carried by the last link).

- ``KIND``: :data:`PLANE_POINT` (a point against a plane), :data:`SPHERE_POINT` (a point against a
  sphere) or :data:`SPHERE_SEGMENT` (the segment ``A -> B`` against a sphere, its closest point);
- ``BODY``: the link that carries the geometry;
- ``A``, ``B``: the point, or the segment's ends (``B`` unused for a point);
- ``SITE``: the plane's point or the sphere's centre;
- ``NORMAL``: the plane's unit normal (unused for a sphere);
- ``OFFSET``: what is subtracted from the distance: the link radius (plane), the sphere's radius plus the
  link radius (sphere).

The kernel's scratch, shape ``(n, SCRATCH_WIDTH)``, one row a link: its pose ``P_i`` (rows 0..2 of the
4x4, row-major), its current joint screw ``s_i(q)``, its spatial twist ``V_i`` and the bias rate of that
twist ``A_i = sum_{j <= i} qd_j [V_{j-1}, s_j]`` (``dV_i/dt = J_i qdd + A_i``).
"""

from __future__ import annotations

from .layout import Layout

ROW = Layout("obstacle row")
KIND = ROW.field("KIND")  # PLANE_POINT, SPHERE_POINT or SPHERE_SEGMENT
BODY = ROW.field("BODY")  # 0-based link carrying the geometry
A = ROW.field("A", 3)  # point or first end at home, base frame, m
B = ROW.field("B", 3)  # second end (SPHERE_SEGMENT)
SITE = ROW.field("SITE", 3)  # plane point or sphere centre, m
NORMAL = ROW.field("NORMAL", 3)  # plane's unit normal
OFFSET = ROW.field("OFFSET")  # radii subtracted from the distance, m
ROW_WIDTH = ROW.close()
ROW.check(globals())

SCRATCH = Layout("obstacle scratch row")
S_POSE = SCRATCH.field("S_POSE", 12)  # P_i, rows 0..2 row-major
S_SCREW = SCRATCH.field("S_SCREW", 6)  # s_i(q)
S_TWIST = SCRATCH.field("S_TWIST", 6)  # V_i
S_BIAS = SCRATCH.field("S_BIAS", 6)  # A_i
SCRATCH_WIDTH = SCRATCH.close()
SCRATCH.check(globals())

PLANE_POINT, SPHERE_POINT, SPHERE_SEGMENT = 0, 1, 2
