"""The physically consistent bodies of the adaptive law: their sets, metric and projection (private).

A body's 10 parameters ``theta = (m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` (inertia
about the frame origin) are kept in ``{J_l >= low I, trace J_l <= total}``, a
convex, compact set of scaled pseudo-inertias ``J_l``; with the adaptation
gain ``Gamma = gamma (L' L)^-1`` the Euclidean projection in the metric of
the Lyapunov function is an eigenvalue clip (``docs/theory/adaptive.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import se3
from ..model.inertia import inertia_from_parameters, parameters_from_inertia

__all__: list[str] = []  # private: chasles.control.adaptive uses these


def _pseudo_inertia_map(length: float) -> np.ndarray:
    """``L`` (10, 10): ``x = L theta`` has ``|x|^2 = |J_l|_F^2`` for the scaled pseudo-inertia.

    ``J = [[S, h], [h', m]]`` with ``S = tr(Io)/2 I - Io`` (the second moment
    of the mass distribution), scaled to ``J_l = D J D``, ``D = diag(1/l, 1/l,
    1/l, 1)``: every entry in kg.
    """
    cols = [_pseudo_inertia(theta, length) for theta in np.eye(10)]
    r2 = np.sqrt(2.0)
    idx = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2), (0, 3), (1, 3), (2, 3), (3, 3)]
    w = [1, 1, 1, r2, r2, r2, r2, r2, r2, 1]
    return np.array([[wk * Jc[i, j] for Jc in cols] for (i, j), wk in zip(idx, w, strict=True)])


def _pseudo_inertia(theta: np.ndarray, length: float) -> np.ndarray:
    m, h = theta[0], theta[1:4]
    Io = inertia_from_parameters(theta)[:3, :3]
    S = 0.5 * np.trace(Io) * np.eye(3) - Io
    J = np.empty((4, 4))
    J[:3, :3] = S / length**2
    J[:3, 3] = J[3, :3] = h / length
    J[3, 3] = m
    return J


def _parameters_of_pseudo_inertia(J: np.ndarray, length: float) -> np.ndarray:
    S = J[:3, :3] * length**2
    Io = np.trace(S) * np.eye(3) - S
    theta = np.empty(10)
    theta[0] = J[3, 3]
    theta[1:4] = J[:3, 3] * length
    theta[4:] = Io[[0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2]]
    return theta


def _project_eigenvalues(lam: np.ndarray, low: float, total: float) -> np.ndarray:
    """Euclidean projection of ``lam`` onto ``{x >= low, sum(x) <= total}``."""
    x = np.maximum(lam, low)
    if x.sum() <= total:
        return x
    # x_i = max(lam_i - nu, low) with sum = total: water-filling on the sorted values.
    u = np.sort(lam)[::-1]
    for k in range(1, len(u) + 1):
        nu = (u[:k].sum() + (len(u) - k) * low - total) / k
        if k == len(u) or u[k] - nu <= low:
            break
    return np.maximum(lam - nu, low)


@dataclass(frozen=True)
class _Body:
    """One adapted rigid body: its slice of the estimate and its consistent set."""

    start: int
    length: float  # m: the length scale of its pseudo-inertia
    low: float  # kg: smallest eigenvalue of J_l allowed
    total: float  # kg: largest trace of J_l allowed
    L: np.ndarray  # (10, 10)
    gamma: np.ndarray  # (10, 10): gamma (L' L)^-1

    def project(self, theta: np.ndarray, method: str = "numpy") -> bool:
        """Project ``theta[start:start+10]`` in place onto the consistent set; whether it moved."""
        if method == "compiled":
            from .._compiled import regressor_kernels as rk

            return bool(rk.project_body(theta, self.start, self.length, self.low, self.total))
        sl = slice(self.start, self.start + 10)
        J = _pseudo_inertia(theta[sl], self.length)
        lam, U = np.linalg.eigh(J)
        if lam[0] >= self.low and lam.sum() <= self.total:
            return False
        lam = _project_eigenvalues(lam, self.low, self.total)
        theta[sl] = _parameters_of_pseudo_inertia((U * lam) @ U.T, self.length)
        return True


def payload_body(payload0, radius: float, max_payload: float, gamma: float):
    """``adapt="payload"``: one body, the payload (tool frame), and its initial parameters."""
    L = _pseudo_inertia_map(radius)
    body = _Body(0, radius, 0.0, 2.0 * max_payload, L, gamma * np.linalg.inv(L.T @ L))
    return [body], payload0


def link_bodies(links, payload0, tool, gamma: float, max_payload: float, payload_radius: float, mass_factor: float):
    """``adapt="all"``: one body per link, and the links' parameters with the payload joined to the last."""
    n = len(links) // 10
    bodies = []
    theta0 = links.copy()
    # The payload estimate joins the last link, moved from the tool frame to the link frame.
    A = se3.Ad_inv(tool)
    theta0[-10:] += parameters_from_inertia(A.T @ inertia_from_parameters(payload0) @ A)
    for i in range(n):
        th = links[10 * i : 10 * i + 10]
        m = th[0]
        second = float(np.trace(_pseudo_inertia(th, 1.0)[:3, :3]))  # int |r|^2 dm about the origin
        length = max(np.sqrt(second / m), 0.05)
        total = 2.0 * mass_factor * m
        if i == n - 1:
            reach = np.linalg.norm(tool[:3, 3]) + payload_radius
            total += max_payload * (1.0 + (reach / length) ** 2)
        L = _pseudo_inertia_map(length)
        bodies.append(_Body(10 * i, length, 1e-6 * m, total, L, gamma * np.linalg.inv(L.T @ L)))
    return bodies, theta0


def gain_matrices(bodies, m: int, n_inertial: int, friction_gain=None):
    """``(Gamma, L)``, each (m, m): the adaptation gain and the map to the bodies' scaled pseudo-inertias (kg).

    Block diagonal over the bodies; ``friction_gain`` times the identity on
    the friction parameters after the ``n_inertial`` inertial ones, when given.
    """
    G = np.zeros((m, m))
    Lall = np.zeros((m, m))
    for body in bodies:
        sl = slice(body.start, body.start + 10)
        G[sl, sl], Lall[sl, sl] = body.gamma, body.L
    if friction_gain is not None:
        G[n_inertial:, n_inertial:] = friction_gain * np.eye(m - n_inertial)
    return G, Lall
