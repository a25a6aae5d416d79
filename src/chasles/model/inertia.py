"""Spatial inertia of a rigid body in the ``(omega, v)`` convention.

For a body of mass ``m`` whose centre of mass is at ``c`` and whose rotational
inertia about the centre of mass is ``Ic`` (all in one frame), the spatial
inertia in that frame is::

    N = [[Ic - m C C,  m C],
         [-m C,        m I]],      C = skew(c)

so that the momentum ``(angular about the origin, linear) = N V`` for a spatial
twist ``V = (omega, v)`` and the kinetic energy is ``V' N V / 2``. Moved to a
frame in which the body frame has pose ``g``: ``Ad(g)^-T N Ad(g)^-1``.

Examples
--------
>>> import numpy as np
>>> from chasles import SpatialInertia
>>> link = SpatialInertia.from_mass_com_inertia(2.0, [0.1, 0, 0], np.diag([0.01, 0.02, 0.02]))
>>> float(link.mass), link.com.tolist()
(2.0, [0.1, 0.0, 0.0])
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .. import caps, se3
from ..errors import ArgumentError, NonfiniteResultError

__all__ = [
    "PARAMETER_NAMES",
    "check_inertia_matrix",
    "check_rotational_inertia",
    "inertia_from_parameters",
    "parameters_from_inertia",
    "SpatialInertia",
]

# Relative tolerance of the physical-consistency checks (symmetry, positive
# definiteness, triangle inequality): rounding in published tables and in
# URDF files is far above machine precision.
_RTOL = 1e-6


def _label(name) -> str:
    return f" of {name}" if name else ""


def check_rotational_inertia(inertia: ArrayLike, name: str | None = None, _scale: float = 0.0) -> np.ndarray:
    """Check a 3x3 rotational inertia about the centre of mass and return it.

    Parameters
    ----------
    inertia : array_like, shape (3, 3)
        kg m^2.
    name : str, optional
        The link, used in the error message.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        The matrix, made exactly symmetric (the mean of it and its transpose).

    Raises
    ------
    ValueError
        If the matrix is not symmetric, not positive semi-definite, or its
        principal moments break the triangle inequality ``I1 + I2 >= I3``.
    """
    Ic = se3.as_real_array(inertia, f"rotational inertia{_label(name)}")
    if Ic.shape != (3, 3) or not np.all(np.abs(Ic) <= caps.ARRAY_MAX_MAGNITUDE):
        raise ArgumentError(
            f"rotational inertia{_label(name)} must be a finite 3x3 matrix, entries within "
            f"+-{caps.ARRAY_MAX_MAGNITUDE:g} kg m^2, got {Ic.tolist()}"
        )
    # _scale: the size of the spatial inertia this block came from, whose
    # rounding (m |c|^2 - m |c|^2 for a point mass) sets the tolerance.
    scale = max(float(np.max(np.abs(Ic))), _scale, 1e-300)
    if np.max(np.abs(Ic - Ic.T)) > _RTOL * scale:
        raise ArgumentError(f"rotational inertia{_label(name)} must be symmetric, got {Ic.tolist()}")
    Ic = 0.5 * (Ic + Ic.T)
    moments = np.linalg.eigvalsh(Ic)
    if moments[0] < -_RTOL * scale:
        raise ArgumentError(
            f"rotational inertia{_label(name)} must be positive semi-definite; principal moments {moments.tolist()}"
        )
    if moments[0] + moments[1] < moments[2] - _RTOL * scale:
        raise ArgumentError(
            f"rotational inertia{_label(name)} breaks the triangle inequality I1 + I2 >= I3; "
            f"principal moments {moments.tolist()}"
        )
    return Ic


def check_inertia_matrix(matrix: ArrayLike, name: str | None = None) -> np.ndarray:
    """Check that a 6x6 array is a physically consistent spatial inertia.

    Parameters
    ----------
    matrix : array_like, shape (6, 6)
        Spatial inertia in the ``(omega, v)`` convention.
    name : str, optional
        The link, used in the error message.

    Returns
    -------
    numpy.ndarray, shape (6, 6)
        The matrix as read, unchanged.

    Raises
    ------
    ValueError
        If it is not of the form of a rigid body's spatial inertia with
        positive mass and a consistent rotational inertia.
    """
    N = se3.as_real_array(matrix, f"spatial inertia{_label(name)}")
    if N.shape != (6, 6) or not np.all(np.isfinite(N)):
        raise ArgumentError(f"spatial inertia{_label(name)} must be a finite 6x6 matrix, got shape {N.shape}")
    m = N[3, 3]
    if not m > 0:
        # Bug fix (tests/test_robot.py::test_bad_inertias_raise_naming_the_link):
        # {m!r} of a numpy scalar printed "np.float64(-1.0)"; print the number.
        raise ArgumentError(f"mass{_label(name)} must be positive, got {float(m)!r}")
    scale = max(float(np.max(np.abs(N))), 1e-300)
    if np.max(np.abs(N - N.T)) > _RTOL * scale or np.max(np.abs(N[3:, 3:] - m * np.eye(3))) > _RTOL * scale:
        raise ArgumentError(f"spatial inertia{_label(name)} is not of the form [[I, mC], [-mC, mI]]: {N.tolist()}")
    mC = N[:3, 3:]
    if np.max(np.abs(mC + mC.T)) > _RTOL * scale:
        raise ArgumentError(f"spatial inertia{_label(name)} has a non-antisymmetric mC block: {mC.tolist()}")
    c = se3.unskew(mC) / m
    C = se3.skew(c)
    check_rotational_inertia(N[:3, :3] + m * C @ C, name, _scale=scale)
    return N


@dataclass(frozen=True, eq=False)
class SpatialInertia:
    """The spatial inertia of a rigid body, a 6x6 matrix in one frame.

    Build with :meth:`from_mass_com_inertia` or :meth:`from_matrix`; read with
    :attr:`mass`, :attr:`com`, :attr:`rotational_inertia` or :attr:`matrix`.

    Attributes
    ----------
    matrix : numpy.ndarray, shape (6, 6)
        ``[[Ic - m C C, m C], [-m C, m I]]``; read-only.
    """

    matrix: np.ndarray

    def __post_init__(self):
        # Checked like from_matrix: SpatialInertia(matrix) is public too.
        N = np.array(check_inertia_matrix(self.matrix), dtype=float)
        N.setflags(write=False)
        object.__setattr__(self, "matrix", N)

    @classmethod
    def from_mass_com_inertia(
        cls, mass: float, com: ArrayLike, inertia: ArrayLike | None = None, name: str | None = None
    ) -> SpatialInertia:
        """Spatial inertia from mass, centre of mass and rotational inertia.

        Parameters
        ----------
        mass : float
            kg, positive.
        com : array_like, shape (3,)
            Centre of mass in the frame, m.
        inertia : array_like, shape (3, 3), optional
            Rotational inertia about the centre of mass, axes of the frame,
            kg m^2. Default zero (a point mass).
        name : str, optional
            The link, used in error messages.

        Returns
        -------
        SpatialInertia
            ``[[Ic - m C C, m C], [-m C, m I]]`` with ``C = skew(com)``.

        Raises
        ------
        ValueError
            Non-positive mass, or an inconsistent rotational inertia; the
            message names the link.
        """
        m = se3.as_real(mass, f"mass{_label(name)}")
        if not np.isfinite(m) or m <= 0:
            raise ArgumentError(f"mass{_label(name)} must be positive and finite, got {mass!r}")
        c = se3.check_vector3(com, f"com{_label(name)}")
        if c.shape != (3,):
            raise ArgumentError(f"com{_label(name)} must have shape (3,), got {c.shape}")
        Ic = np.zeros((3, 3)) if inertia is None else check_rotational_inertia(inertia, name)
        C = se3.skew(c)
        with np.errstate(all="ignore"):  # an overflow is reported below, naming the body
            N = np.block([[Ic - m * C @ C, m * C], [-m * C, m * np.eye(3)]])
        if not np.all(np.isfinite(N)):
            raise NonfiniteResultError(
                f"the spatial inertia{_label(name)} overflows: mass {m!r} kg and com {c.tolist()} m are too large"
            )
        return cls(N)

    @classmethod
    def from_matrix(cls, matrix: ArrayLike, name: str | None = None) -> SpatialInertia:
        """Spatial inertia from its 6x6 matrix, checked for physical consistency.

        Parameters
        ----------
        matrix : array_like, shape (6, 6)
            Spatial inertia in the ``(omega, v)`` convention, kg, kg m, kg m^2.
        name : str, optional
            The link, used in the error message.

        Returns
        -------
        SpatialInertia

        Raises
        ------
        ValueError
            If it is not a rigid body's spatial inertia (see
            :func:`check_inertia_matrix`).
        """
        return cls(check_inertia_matrix(matrix, name))

    @property
    def mass(self) -> float:
        """Mass, kg."""
        return float(self.matrix[3, 3])

    @property
    def com(self) -> np.ndarray:
        """Centre of mass, m, shape (3,)."""
        return se3.unskew(self.matrix[:3, 3:]) / self.mass

    @property
    def rotational_inertia(self) -> np.ndarray:
        """Rotational inertia about the centre of mass, kg m^2, shape (3, 3)."""
        C = se3.skew(self.com)
        return self.matrix[:3, :3] + self.mass * C @ C

    def transformed(self, g: ArrayLike) -> SpatialInertia:
        """The same body expressed in a frame where this frame has pose ``g``.

        Parameters
        ----------
        g : array_like, shape (4, 4)
            Pose of the current frame in the new one.

        Returns
        -------
        SpatialInertia
            ``Ad(g)^-T N Ad(g)^-1``.
        """
        A = se3.Ad_inv(g)
        with np.errstate(all="ignore"):  # an overflow is reported below
            N = A.T @ self.matrix @ A
        if not np.all(np.isfinite(N)):
            raise NonfiniteResultError(
                f"{self!r} moved by g = {np.asarray(g).tolist()} overflows: the translation is too large"
            )
        return SpatialInertia(N)

    def __add__(self, other: SpatialInertia) -> SpatialInertia:
        """Two bodies rigidly joined, both expressed in the same frame."""
        if not isinstance(other, SpatialInertia):
            return NotImplemented
        return SpatialInertia(self.matrix + other.matrix)

    def __repr__(self) -> str:
        return f"SpatialInertia(mass={self.mass:.6g}, com={np.round(self.com, 6).tolist()})"


# ------------------------------------------------------- inertial parameters
#: Names of the 10 inertial parameters of one body, in the order of
#: :func:`chasles.dynamics.regressor`: mass, first moments ``m c``, and the rotational inertia
#: about the frame's origin (not the centre of mass), lower triangle row by
#: row, as Pinocchio orders them.
PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

# Entries (row, column) of the 3x3 inertia for parameters 4..9.
_INERTIA_ENTRIES = ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))


def parameters_from_inertia(matrix: ArrayLike) -> np.ndarray:
    """The 10 inertial parameters of a spatial inertia, in its own frame.

    Parameters
    ----------
    matrix : array_like, shape (..., 6, 6)
        Spatial inertia ``[[Io, m C], [-m C, m I]]`` (``(omega, v)`` order), kg,
        kg m, kg m^2.

    Returns
    -------
    numpy.ndarray, shape (..., 10)
        ``(m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` with ``Io`` the
        rotational inertia about the frame's origin (see
        :data:`PARAMETER_NAMES`).
    """
    N = se3.check_finite(matrix, "matrix", bound=caps.ARRAY_MAX_MAGNITUDE)
    if N.shape[-2:] != (6, 6):
        raise ArgumentError(f"a spatial inertia must have shape (..., 6, 6), got {N.shape}")
    mC = N[..., :3, 3:]
    h = 0.5 * np.stack(
        [mC[..., 2, 1] - mC[..., 1, 2], mC[..., 0, 2] - mC[..., 2, 0], mC[..., 1, 0] - mC[..., 0, 1]], -1
    )
    Io = 0.5 * (N[..., :3, :3] + np.swapaxes(N[..., :3, :3], -1, -2))
    rows, cols = zip(*_INERTIA_ENTRIES, strict=True)
    return np.concatenate([N[..., 3:4, 3], h, Io[..., rows, cols]], axis=-1)


def inertia_from_parameters(theta: ArrayLike) -> np.ndarray:
    """The spatial inertia of 10 inertial parameters (inverse of :func:`parameters_from_inertia`).

    Parameters
    ----------
    theta : array_like, shape (..., 10)
        ``(m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``, inertia about the origin.

    Returns
    -------
    numpy.ndarray, shape (..., 6, 6)
        ``[[Io, m C], [-m C, m I]]``; not checked for physical consistency.
    """
    p = se3.check_finite(theta, "theta", bound=caps.ARRAY_MAX_MAGNITUDE)
    if p.shape[-1:] != (10,):
        raise ArgumentError(f"inertial parameters must have shape (..., 10), got {p.shape}")
    N = np.zeros(p.shape[:-1] + (6, 6))
    for k, (i, j) in enumerate(_INERTIA_ENTRIES):
        N[..., i, j] = N[..., j, i] = p[..., 4 + k]
    H = se3.skew(p[..., 1:4])
    N[..., :3, 3:] = H
    N[..., 3:, :3] = -H
    for i in range(3, 6):
        N[..., i, i] = p[..., 0]
    return N
