"""Numba-compiled clearance rows of links against obstacles (private).

The same rows as :func:`chasles.algorithms.obstacles.clearance_rows` (whose notes give the geometry and the
formulas), from plain arrays: ``links`` the packed robot of :mod:`chasles._compiled.kernels`, ``table`` the
packed obstacle table of :mod:`chasles._compiled.obstacle_layout` (written by
:func:`chasles.algorithms.obstacles.pack_obstacles`). :func:`clearance_rows_into` is the core a compiled
control step calls with its own scratch; :func:`clearance_rows_one` allocates the scratch and calls it.

For a point ``x`` carried by link ``i`` (twist ``V_i = (w, v)``, bias rate ``A_i``)::

    x' = v + w x x,     x'' = (J_i qdd terms) + A_v + A_w x x + w x x'

a plane row is ``n . (x - p) - r``; a sphere row ``|x - c| - R - r`` with ``x`` the point, or the closest
point of the segment (``t*`` clamped to ``[0, 1]``; its rate ``t*'`` enters ``x'`` where ``t*`` is inside).
One signature is compiled (float64 C arrays), on first use.
"""

from __future__ import annotations

import math
from typing import Any

from numba import njit

from . import jit_cache as _jit_cache
from . import kernels as _kernels
from . import obstacle_layout as _ol
from .kernels import _cross, _screw_exp


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._compiled.jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(_anchor, (_kernels, _ol))

_OPTS: dict[str, Any] = {"cache": True, "error_model": "numpy"}

_KIND, _BODY, _A, _B, _SITE, _NORMAL, _OFFSET = _ol.KIND, _ol.BODY, _ol.A, _ol.B, _ol.SITE, _ol.NORMAL, _ol.OFFSET
_POSE, _SCREW, _TWIST, _BIAS = _ol.S_POSE, _ol.S_SCREW, _ol.S_TWIST, _ol.S_BIAS
_PLANE_POINT, _SPHERE_SEGMENT = _ol.PLANE_POINT, _ol.SPHERE_SEGMENT
_POINT_LENGTH = 1e-9


@njit(**_OPTS)
def _previous(scratch, i, r, c):  # pragma: no cover - compiled
    """Entry ``(r, c)`` of ``P_{i-1}`` (the identity before the first link)."""
    if i == 0:
        return 1.0 if r == c else 0.0
    return scratch[i - 1, _POSE + 4 * r + c]


@njit(**_OPTS)
def _rotate_row(scratch, i, r, x0, x1, x2):  # pragma: no cover - compiled
    """Row ``r`` of ``P_{i-1}``'s rotation times ``x``."""
    return _previous(scratch, i, r, 0) * x0 + _previous(scratch, i, r, 1) * x1 + _previous(scratch, i, r, 2) * x2


@njit(**_OPTS)
def link_motion_into(links, q, qd, scratch):  # pragma: no cover - compiled
    """Each link's pose ``P_i``, joint screw ``s_i(q)``, twist ``V_i`` and bias rate ``A_i`` into ``scratch``."""
    n = links.shape[0]
    for i in range(n):
        row = scratch[i]
        # s_i(q) = Ad(P_{i-1}) s_i(0): (R w, R v + p x R w)
        for r in range(3):
            row[_SCREW + r] = _rotate_row(scratch, i, r, links[i, 0], links[i, 1], links[i, 2])
            row[_SCREW + 3 + r] = _rotate_row(scratch, i, r, links[i, 3], links[i, 4], links[i, 5])
        c0, c1, c2 = _cross(
            _previous(scratch, i, 0, 3),
            _previous(scratch, i, 1, 3),
            _previous(scratch, i, 2, 3),
            row[_SCREW],
            row[_SCREW + 1],
            row[_SCREW + 2],
        )
        row[_SCREW + 3] += c0
        row[_SCREW + 4] += c1
        row[_SCREW + 5] += c2
        # V_i = V_{i-1} + qd_i s_i; A_i = A_{i-1} + qd_i [V_{i-1}, s_i]
        d = qd[i]
        for m in range(6):
            row[_TWIST + m] = 0.0 if i == 0 else scratch[i - 1, _TWIST + m]
            row[_BIAS + m] = 0.0 if i == 0 else scratch[i - 1, _BIAS + m]
        w0, w1, w2 = row[_TWIST], row[_TWIST + 1], row[_TWIST + 2]
        u0, u1, u2 = row[_TWIST + 3], row[_TWIST + 4], row[_TWIST + 5]
        sw0, sw1, sw2 = row[_SCREW], row[_SCREW + 1], row[_SCREW + 2]
        b0, b1, b2 = _cross(w0, w1, w2, sw0, sw1, sw2)
        e0, e1, e2 = _cross(w0, w1, w2, row[_SCREW + 3], row[_SCREW + 4], row[_SCREW + 5])
        f0, f1, f2 = _cross(u0, u1, u2, sw0, sw1, sw2)
        bracket = (b0, b1, b2, e0 + f0, e1 + f1, e2 + f2)
        for m in range(6):
            row[_BIAS + m] += d * bracket[m]
            row[_TWIST + m] += d * row[_SCREW + m]
        # P_i = P_{i-1} exp(q_i s_i(0)); the exponential's rotation rows (9 values) then its translation (3)
        e = _screw_exp(q[i], links[i, 0], links[i, 1], links[i, 2], links[i, 3], links[i, 4], links[i, 5])
        for r in range(3):
            for c in range(3):
                row[_POSE + 4 * r + c] = _rotate_row(scratch, i, r, e[c], e[3 + c], e[6 + c])
            row[_POSE + 4 * r + 3] = _previous(scratch, i, r, 3) + _rotate_row(scratch, i, r, e[9], e[10], e[11])


@njit(**_OPTS)
def _carried(row, off, x0, x1, x2):  # pragma: no cover - compiled
    """The home point ``x`` moved by the pose stored at ``row[off:off + 12]``."""
    return (
        row[off] * x0 + row[off + 1] * x1 + row[off + 2] * x2 + row[off + 3],
        row[off + 4] * x0 + row[off + 5] * x1 + row[off + 6] * x2 + row[off + 7],
        row[off + 8] * x0 + row[off + 9] * x1 + row[off + 10] * x2 + row[off + 11],
    )


@njit(**_OPTS)
def _velocity(row, x0, x1, x2):  # pragma: no cover - compiled
    """``v + w x x`` of the point ``x`` carried by the link whose twist is ``row[_TWIST:]``."""
    c0, c1, c2 = _cross(row[_TWIST], row[_TWIST + 1], row[_TWIST + 2], x0, x1, x2)
    return row[_TWIST + 3] + c0, row[_TWIST + 4] + c1, row[_TWIST + 5] + c2


@njit(**_OPTS)
def _jacobian_row(scratch, body, u0, u1, u2, x0, x1, x2, J, k):  # pragma: no cover - compiled
    """``J[k, j] = u . (s_j,v + s_j,w x x)`` for the joints ``j <= body``, 0 after."""
    n = scratch.shape[0]
    for j in range(n):
        if j > body:
            J[k, j] = 0.0
            continue
        s = scratch[j]
        c0, c1, c2 = _cross(s[_SCREW], s[_SCREW + 1], s[_SCREW + 2], x0, x1, x2)
        J[k, j] = u0 * (s[_SCREW + 3] + c0) + u1 * (s[_SCREW + 4] + c1) + u2 * (s[_SCREW + 5] + c2)


@njit(**_OPTS)
def clearance_rows_into(table, scratch, d, J, bias):  # pragma: no cover - compiled
    """The rows of ``table`` into ``d`` (k,), ``J`` (k, n), ``bias`` (k,), from ``scratch`` (link_motion_into)."""
    for k in range(table.shape[0]):
        t = table[k]
        body = int(t[_BODY])
        row = scratch[body]
        x0, x1, x2 = _carried(row, _POSE, t[_A], t[_A + 1], t[_A + 2])
        w0, w1, w2 = row[_TWIST], row[_TWIST + 1], row[_TWIST + 2]
        kind = int(t[_KIND])
        rate = 0.0  # t*' of a segment's closest point
        s0 = s1 = s2 = 0.0
        if kind == _SPHERE_SEGMENT:
            y0, y1, y2 = _carried(row, _POSE, t[_B], t[_B + 1], t[_B + 2])
            s0, s1, s2 = y0 - x0, y1 - x1, y2 - x2
            L2 = s0 * s0 + s1 * s1 + s2 * s2
            g0, g1, g2 = t[_SITE] - x0, t[_SITE + 1] - x1, t[_SITE + 2] - x2
            tau = (g0 * s0 + g1 * s1 + g2 * s2) / L2
            if 0.0 < tau < 1.0:
                a0, a1, a2 = _velocity(row, x0, x1, x2)
                m0, m1, m2 = _cross(w0, w1, w2, s0, s1, s2)
                rate = (-(a0 * s0 + a1 * s1 + a2 * s2) + g0 * m0 + g1 * m1 + g2 * m2) / L2
            tau = min(max(tau, 0.0), 1.0)
            x0, x1, x2 = x0 + tau * s0, x1 + tau * s1, x2 + tau * s2
        xd0, xd1, xd2 = _velocity(row, x0, x1, x2)
        f0, f1, f2 = xd0 + rate * s0, xd1 + rate * s1, xd2 + rate * s2  # the closest point's own velocity
        c0, c1, c2 = _cross(row[_BIAS], row[_BIAS + 1], row[_BIAS + 2], x0, x1, x2)
        e0, e1, e2 = _cross(w0, w1, w2, f0, f1, f2)
        b0, b1, b2 = row[_BIAS + 3] + c0 + e0, row[_BIAS + 4] + c1 + e1, row[_BIAS + 5] + c2 + e2
        if kind == _PLANE_POINT:
            u0, u1, u2 = t[_NORMAL], t[_NORMAL + 1], t[_NORMAL + 2]
            g0, g1, g2 = x0 - t[_SITE], x1 - t[_SITE + 1], x2 - t[_SITE + 2]
            d[k] = u0 * g0 + u1 * g1 + u2 * g2 - t[_OFFSET]
            bias[k] = u0 * b0 + u1 * b1 + u2 * b2
        else:
            g0, g1, g2 = x0 - t[_SITE], x1 - t[_SITE + 1], x2 - t[_SITE + 2]
            dist = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
            if dist < _POINT_LENGTH:  # the centre on the link: take the base x axis as the normal
                g0, g1, g2, dist = _POINT_LENGTH, 0.0, 0.0, _POINT_LENGTH
            u0, u1, u2 = g0 / dist, g1 / dist, g2 / dist
            uf = u0 * f0 + u1 * f1 + u2 * f2
            d[k] = dist - t[_OFFSET]
            bias[k] = (
                u0 * b0
                + u1 * b1
                + u2 * b2
                + ((f0 - u0 * uf) * xd0 + (f1 - u1 * uf) * xd1 + (f2 - u2 * uf) * xd2) / dist
            )
        _jacobian_row(scratch, body, u0, u1, u2, x0, x1, x2, J, k)


@njit(**_OPTS)
def clearance_rows_one(links, table, q, qd, scratch, d, J, bias):  # pragma: no cover - compiled
    """:func:`link_motion_into` then :func:`clearance_rows_into`; 0, or 1 if a row is not finite."""
    link_motion_into(links, q, qd, scratch)
    clearance_rows_into(table, scratch, d, J, bias)
    for k in range(d.shape[0]):
        if not (math.isfinite(d[k]) and math.isfinite(bias[k])):
            return 1
    return 0
