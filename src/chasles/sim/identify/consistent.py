"""Physically consistent least squares: the pseudo-inertia kept positive semi-definite.

Wensing, Kim & Slotine (IEEE RA-L 2018): the 10 inertial parameters of a rigid body are those of a
mass distribution if and only if the pseudo-inertia ``J = [[Sigma, h], [h', m]]``, with
``Sigma = tr(I)/2 1 - I`` (``I`` about the frame origin) and ``h = m c``, is positive semi-definite.
The constraint is met by construction with ``J = L L'`` (``L`` lower triangular, 10 numbers: the
Cholesky parametrisation of Rucker & Wensing 2022); the quadratic cost ``|R (x - x_ls)|^2`` of the
least squares is then minimised over ``L`` by ``scipy.optimize.least_squares``, started from the
nearest positive semi-definite ``J`` to the unconstrained solution.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ... import caps, se3
from ...errors import ArgumentError
from ...model.inertia import _INERTIA_ENTRIES

__all__ = ["consistent_least_squares", "parameters_from_pseudo_inertia", "pseudo_inertia"]

_TRIL = np.tril_indices(4)


def pseudo_inertia(theta: ArrayLike) -> np.ndarray:
    """The 4x4 pseudo-inertia of 10 inertial parameters.

    Parameters
    ----------
    theta : array_like, shape (10,)
        ``(m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``, inertia about the frame
        origin (:data:`chasles.inertia.PARAMETER_NAMES`).

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        ``[[tr(I)/2 1 - I, m c], [m c', m]]``, kg m^2, kg m, kg.
    """
    p = se3.check_finite(theta, "theta", shape=(10,), bound=caps.ARRAY_MAX_MAGNITUDE)
    inertia = np.zeros((3, 3))
    for k, (i, j) in enumerate(_INERTIA_ENTRIES):
        inertia[i, j] = inertia[j, i] = p[4 + k]
    J = np.empty((4, 4))
    J[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    J[:3, 3] = J[3, :3] = p[1:4]
    J[3, 3] = p[0]
    return J


def parameters_from_pseudo_inertia(J: ArrayLike) -> np.ndarray:
    """The 10 inertial parameters of a pseudo-inertia (inverse of :func:`pseudo_inertia`).

    Parameters
    ----------
    J : array_like, shape (4, 4)
        Pseudo-inertia, kg m^2, kg m, kg.

    Returns
    -------
    numpy.ndarray, shape (10,)
        ``(m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``.
    """
    J = se3.check_finite(J, "J", shape=(4, 4), bound=caps.ARRAY_MAX_MAGNITUDE)
    sigma = 0.5 * (J[:3, :3] + J[:3, :3].T)
    inertia = np.trace(sigma) * np.eye(3) - sigma
    rows, cols = zip(*_INERTIA_ENTRIES, strict=True)
    return np.concatenate([[J[3, 3]], J[:3, 3], inertia[rows, cols]])


def _nearest_factor(theta) -> np.ndarray:
    """The Cholesky factor (lower triangle, 10 numbers) of the PSD matrix nearest ``J(theta)``."""
    J = pseudo_inertia(theta)
    w, V = np.linalg.eigh(J)
    floor = 1e-9 * max(1.0, np.abs(w).max())
    J = (V * np.maximum(w, floor)) @ V.T
    return np.linalg.cholesky(0.5 * (J + J.T))[_TRIL]


def _parameters(factor) -> np.ndarray:
    L = np.zeros((4, 4))
    L[_TRIL] = factor
    return parameters_from_pseudo_inertia(L @ L.T)


def consistent_least_squares(R: ArrayLike, x_ls: ArrayLike, body: slice = slice(0, 10)) -> tuple[np.ndarray, bool]:
    """Minimise ``|R (x - x_ls)|^2`` with ``x[body]`` a physically consistent body.

    Parameters
    ----------
    R : array_like, shape (p, p)
        The weighted regressor's triangular factor (``A = Q R``), so that the
        cost ``|A x - b|^2`` is ``|R (x - x_ls)|^2`` plus a constant.
    x_ls : array_like, shape (p,)
        A least-squares solution.
    body : slice
        Where the 10 inertial parameters sit in ``x``; the others are free.

    Returns
    -------
    x : numpy.ndarray, shape (p,)
        The minimiser; ``pseudo_inertia(x[body])`` is positive semi-definite.
    active : bool
        Whether the constraint moved the solution (``x_ls`` was inconsistent).
    """
    from scipy.optimize import least_squares

    R = se3.check_finite(R, "R", bound=caps.ARRAY_MAX_MAGNITUDE)
    x_ls = se3.check_finite(x_ls, "x_ls", bound=caps.ARRAY_MAX_MAGNITUDE)
    if x_ls.ndim != 1 or R.shape != (len(x_ls), len(x_ls)):
        raise ArgumentError(f"R must have shape (p, p) and x_ls shape (p,), got {R.shape} and {x_ls.shape}")
    if np.linalg.eigvalsh(pseudo_inertia(x_ls[body])).min() >= 0:
        return x_ls.copy(), False
    others = np.setdiff1d(np.arange(len(x_ls)), np.arange(len(x_ls))[body])

    def assemble(y):
        x = np.empty_like(x_ls)
        x[body] = _parameters(y[:10])
        x[others] = y[10:]
        return x

    y0 = np.concatenate([_nearest_factor(x_ls[body]), x_ls[others]])
    found = least_squares(lambda y: R @ (assemble(y) - x_ls), y0, method="trf", xtol=1e-14, ftol=1e-14, gtol=1e-14)
    return assemble(found.x), True
