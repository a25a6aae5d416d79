"""TOPP-RA's reachability analysis on a grid, compiled (private).

:func:`chasles.paths.time_optimal` calls :func:`controllable_sets` then :func:`greedy_rates`; the method is
documented there. Each stage ``i`` of the grid ``s_0 < ... < s_N`` holds linear constraints on the path
acceleration ``u = s''`` and the squared rate ``x = s'^2``::

    g[i, k] u + f[i, k] x <= h[i, k]        k = 0 .. m-1

and ``x_{i+1} = x_i + 2 (s_{i+1} - s_i) u_i`` links two stages. A stage's two-variable linear programs
(the least and the largest ``x`` of a polygon) are solved exactly by eliminating ``u``
(Fourier-Motzkin): the projection of ``{g u + f x <= h}`` on ``x`` is the interval cut by every
constraint free of ``u`` and by every pair of constraints that bound ``u`` from either side. No
iteration, no tolerance: ``O(m^2)`` operations a stage.

Nothing here depends on the robot: plain arrays in, plain arrays out.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

_OPTS: dict[str, Any] = {"cache": True, "error_model": "numpy"}

#: Status codes of :func:`controllable_sets` and :func:`greedy_rates`.
OK = 0
EMPTY = 1  # a stage's set is empty: no timing meets the limits from there on


@njit(**_OPTS)
def _cut(f, h, lo, hi):  # pragma: no cover - compiled
    """Intersect ``[lo, hi]`` with ``{x : f x <= h}``."""
    if f > 0.0:
        hi = min(hi, h / f)
    elif f < 0.0:
        lo = max(lo, h / f)
    elif h < 0.0:
        hi = -1.0
        lo = 1.0
    return lo, hi


@njit(**_OPTS)
def project(g, f, h, m, lo, hi):  # pragma: no cover - compiled
    """The interval of ``x`` within ``[lo, hi]`` for which some ``u`` meets ``g u + f x <= h`` (first ``m`` rows).

    Returns ``(lo, hi)``; ``lo > hi`` when the polygon is empty.
    """
    for k in range(m):
        if g[k] == 0.0:
            lo, hi = _cut(f[k], h[k], lo, hi)
    for k in range(m):
        if g[k] <= 0.0:
            continue
        for j in range(m):
            if g[j] >= 0.0:
                continue
            # u <= (h_k - f_k x) / g_k and u >= (h_j - f_j x) / g_j: a u exists iff
            # (|g_j| f_k + g_k f_j) x <= |g_j| h_k + g_k h_j.
            a = g[k]
            b = -g[j]
            lo, hi = _cut(b * f[k] + a * f[j], b * h[k] + a * h[j], lo, hi)
    return lo, hi


@njit(**_OPTS)
def _stage(G, F, H, i, delta, lo_next, hi_next, g, f, h):  # pragma: no cover - compiled
    """Rows of stage ``i`` in ``(u, x_i)``: its own, stage ``i+1``'s at ``x_i + 2 delta u`` and the reach of ``K_{i+1}``.

    Returns the number of rows written into ``g, f, h``.
    """
    m = G.shape[1]
    r = 0
    for k in range(m):
        g[r] = G[i, k]
        f[r] = F[i, k]
        h[r] = H[i, k]
        r += 1
    for k in range(m):  # stage i+1 with the same u: the interval's own acceleration at its far end
        g[r] = G[i + 1, k] + 2.0 * delta * F[i + 1, k]
        f[r] = F[i + 1, k]
        h[r] = H[i + 1, k]
        r += 1
    g[r] = 2.0 * delta  # x + 2 delta u <= hi_next
    f[r] = 1.0
    h[r] = hi_next
    r += 1
    g[r] = -2.0 * delta  # x + 2 delta u >= lo_next
    f[r] = -1.0
    h[r] = -lo_next
    return r + 1


@njit(**_OPTS)
def controllable_sets(G, F, H, s, x_end, lower, upper):  # pragma: no cover - compiled
    """Backward pass: ``K_i = [lower[i], upper[i]]``, the rates from which ``x_N = x_end`` stays reachable.

    ``G, F, H`` have shape (N+1, m); ``s`` the grid, shape (N+1,). Returns ``(status, stage)``: ``OK``
    and -1, or ``EMPTY`` and the first stage (from the end) whose set is empty.
    """
    N = s.shape[0] - 1
    m = G.shape[1]
    g = np.empty(2 * m + 2)
    f = np.empty(2 * m + 2)
    h = np.empty(2 * m + 2)
    lo, hi = project(G[N], F[N], H[N], m, 0.0, math.inf)
    lower[N] = x_end
    upper[N] = x_end
    if not (lo <= x_end <= hi):
        return EMPTY, N
    for i in range(N - 1, -1, -1):
        r = _stage(G, F, H, i, s[i + 1] - s[i], lower[i + 1], upper[i + 1], g, f, h)
        lo, hi = project(g, f, h, r, 0.0, math.inf)
        if not (lo <= hi):
            return EMPTY, i
        lower[i] = lo
        upper[i] = hi
    return OK, -1


@njit(**_OPTS)
def greedy_rates(G, F, H, s, lower, upper, x_start, x, u):  # pragma: no cover - compiled
    """Forward pass: from ``x_0 = x_start`` take the largest ``u_i`` that keeps ``x_{i+1}`` in ``K_{i+1}``.

    Writes ``x`` (N+1,) and ``u`` (N,). Returns ``(status, stage)`` as :func:`controllable_sets`.
    """
    N = s.shape[0] - 1
    m = G.shape[1]
    g = np.empty(2 * m + 2)
    f = np.empty(2 * m + 2)
    h = np.empty(2 * m + 2)
    x[0] = x_start
    for i in range(N):
        delta = s[i + 1] - s[i]
        r = _stage(G, F, H, i, delta, lower[i + 1], upper[i + 1], g, f, h)
        ulo, uhi = -math.inf, math.inf
        for k in range(r):  # g u <= h - f x_i
            ulo, uhi = _cut(g[k], h[k] - f[k] * x[i], ulo, uhi)
        if not (uhi < math.inf):
            return EMPTY, i
        # Rounding may leave [ulo, uhi] empty by an ulp where K_{i+1} is a point: keep the set's bound.
        nxt = min(max(x[i] + 2.0 * delta * uhi, lower[i + 1]), upper[i + 1])
        x[i + 1] = max(nxt, 0.0)
        u[i] = (x[i + 1] - x[i]) / (2.0 * delta)
    return OK, -1
