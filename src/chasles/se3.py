"""Screw algebra on SE(3): the group of proper rigid motions and its Lie algebra.

Conventions (see ``docs/architecture.md``):

- a screw, or twist, is a float array of shape ``(6,)`` ordered
  ``(omega, v)``, the angular part first;
- a pose is a homogeneous matrix of shape ``(4, 4)``;
- ``Ad(g) = [[R, 0], [X R, R]]`` with ``X`` the cross-product matrix of the
  translation, ``ad(s) = [[W, 0], [V, W]]`` and ``[a, b] = ad(a) b``.

Functions that say so accept stacks: leading axes are carried through, as
in :class:`scipy.spatial.transform.Rotation`.

Examples
--------
>>> import numpy as np
>>> from chasles import se3
>>> s = se3.screw(axis=[0, 0, 1], point=[1, 0, 0], pitch=0.1)
>>> float(se3.pitch(s))
0.1
>>> g = se3.exp(np.pi / 2 * s)
>>> np.allclose(se3.exp(se3.log(g)), g)
True
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._docstrings import fill
from .errors import ArgumentError, ArgumentTypeError, NonfiniteResultError

__all__ = [
    "GRAVITY",
    "Q0",
    "QINF",
    "Ad",
    "ad",
    "Ad_inv",
    "Ad_inv_T",
    "as_float",
    "as_real",
    "as_real_array",
    "bracket",
    "check_finite",
    "check_pose",
    "check_screw",
    "check_single_pose",
    "check_vector3",
    "exp",
    "hat",
    "inverse",
    "log",
    "pitch",
    "Qp",
    "screw",
    "skew",
    "translation",
    "unskew",
    "vee",
]

#: Default gravity, m/s^2, in the base frame: the convention of every dynamics function.
GRAVITY = np.array([0.0, 0.0, -9.81])
GRAVITY.setflags(write=False)

#: The reciprocal product ``[[0, I], [I, 0]]``, shape (6, 6).
Q0 = np.block([[np.zeros((3, 3)), np.eye(3)], [np.eye(3), np.zeros((3, 3))]])
Q0.setflags(write=False)
#: The Killing form ``[[I, 0], [0, 0]]``, shape (6, 6).
QINF = np.block([[np.eye(3), np.zeros((3, 3))], [np.zeros((3, 3)), np.zeros((3, 3))]])
QINF.setflags(write=False)

# Below this rotation angle (rad) exp and log switch to Taylor series; the
# truncation error of the series used is below 1e-17 there.
_SMALL_ANGLE = 1e-3
# log's coefficient d = (1 - (theta/2) cot(theta/2)) / theta^2 cancels to
# theta^2/12 in its numerator: below this angle its series (truncation error
# under 3e-15 relative) is used instead, which keeps exp(log g) = g to round-off.
_LOG_SERIES_ANGLE = 0.1
# Rotation log: above this angle the axis comes from the symmetric part of R,
# because the antisymmetric part, 2 sin(theta) n, loses its digits near pi.
_NEAR_PI = 2.5


# ----------------------------------------------------------------- validation
def _as_array(x, name: str) -> np.ndarray:
    """``x`` as a float64 array, refusing what is not an array of real numbers.

    ``np.asarray(x, float)`` alone would drop the imaginary part of a complex
    array (with only a warning) and read booleans as 0 and 1: both are refused
    here with a ``TypeError`` naming the argument. Integers are converted.
    """
    if type(x) is np.ndarray and x.dtype == np.float64:
        return x
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{name} must be an array of numbers, got {x!r}") from exc
    kind = a.dtype.kind
    if kind == "c":
        raise ArgumentTypeError(f"{name} must be real, got a complex array {a.tolist()!r}")
    if kind == "b":
        raise ArgumentTypeError(f"{name} must be an array of numbers, got booleans {a.tolist()!r}")
    if kind in "USV" or (kind == "O" and any(isinstance(v, str | bytes) for v in a.flat)):
        # astype(float) would read "1" as 1.0: text is not a number here.
        raise ArgumentError(f"{name} must be an array of numbers, got {x!r}")
    if kind == "O" and any(isinstance(v, complex | np.complexfloating) for v in a.flat):
        raise ArgumentTypeError(f"{name} must be real, got {x!r}")
    if kind == "O" and any(isinstance(v, bool | np.bool_) for v in a.flat):
        raise ArgumentTypeError(f"{name} must be an array of numbers, got booleans in {x!r}")
    if kind not in "iuf":
        try:
            a = a.astype(float)
        except (TypeError, ValueError, OverflowError) as exc:
            raise ArgumentError(f"{name} must be an array of numbers, got {x!r}") from exc
    return np.asarray(a, dtype=float)


@fill
def as_real_array(x: ArrayLike, name: str) -> np.ndarray:
    """Return ``x`` as a float64 array of real numbers or raise.

    Parameters
    ----------
    x : array_like
        Numbers (ints and floats); complex, boolean, string and object arrays
        are refused.
    %(name)s

    Returns
    -------
    numpy.ndarray
        ``x`` as float64 (``x`` itself when it already is); any shape.

    Raises
    ------
    TypeError
        If ``x`` is complex or boolean.
    ValueError
        If ``x`` is not an array of numbers (strings, ragged lists).
    """
    return _as_array(x, name)


@fill
def as_real(x: float | int, name: str) -> float:
    """Return a real scalar ``x`` as a float or raise naming ``name``.

    Parameters
    ----------
    x : float or int
        A real number (a numpy scalar or 0-d array is accepted; a bool,
        complex number or string is not). Not checked for finiteness.
    %(name)s

    Returns
    -------
    float

    Raises
    ------
    TypeError
        If ``x`` is a bool, a complex number or not a number.
    ValueError
        If ``x`` is an array with more than one element.
    """
    if isinstance(x, bool | np.bool_) or isinstance(x, complex | np.complexfloating):
        raise ArgumentTypeError(f"{name} must be a real number, got {x!r}")
    if isinstance(x, int | float | np.integer | np.floating):
        try:
            return float(x)
        except OverflowError:
            raise ArgumentError(f"{name} = {x!r} is too large for a float") from None
    a = _as_array(x, name) if not isinstance(x, str) else None
    if a is None:
        raise ArgumentTypeError(f"{name} must be a real number, got {x!r}")
    if a.shape != ():
        raise ArgumentError(f"{name} must be a single number, got shape {a.shape}")
    return float(a)


@fill
def as_float(x: float | int | str, name: str) -> float:
    """``float(x)`` as Python converts it (numbers, numeric strings), or raise naming ``name``.

    Parameters
    ----------
    x : float, int or str
        A number; not checked for finiteness.
    %(name)s

    Returns
    -------
    float

    Raises
    ------
    chasles.errors.ArgumentTypeError
        If ``float(x)`` fails (a list, a dict, a non-numeric string) or ``x`` is
        complex (numpy would drop its imaginary part); it is both a TypeError and
        a ValueError, the two that ``float`` raises.
    """
    if isinstance(x, complex | np.complexfloating):
        raise ArgumentTypeError(f"{name} must be a real number, got {x!r}")
    try:
        return float(x)
    except (TypeError, ValueError, OverflowError):
        raise ArgumentTypeError(f"{name} must be a number, got {x!r}") from None


@fill
def check_screw(s: ArrayLike, name: str = "s") -> np.ndarray:
    """Return ``s`` as a float array of shape ``(..., 6)`` or raise ``ValueError``.

    Parameters
    ----------
    s : array_like, shape (..., 6)
        Screw(s) in ``(omega, v)`` order.
    %(name)s

    Returns
    -------
    numpy.ndarray, shape (..., 6)

    Raises
    ------
    ValueError
        If the last axis is not of length 6 or a value is not finite.
    """
    a = _as_array(s, name)
    if a.ndim == 0 or a.shape[-1] != 6:
        raise ArgumentError(f"{name} must have shape (..., 6) (omega, v), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ArgumentError(f"{name} must be finite, got {a.tolist()}")
    return a


def check_vector3(x: ArrayLike, name: str = "x") -> np.ndarray:
    """Return ``x`` as a float array of shape ``(..., 3)``, finite, or raise.

    Parameters
    ----------
    x : array_like, shape (..., 3)
        A 3-vector or a stack of them.
    name : str, optional
        The argument's name, for the message.

    Returns
    -------
    numpy.ndarray, shape (..., 3)

    Raises
    ------
    ArgumentError
        For another shape or a non-finite entry.
    """
    a = _as_array(x, name)
    if a.ndim == 0 or a.shape[-1] != 3:
        raise ArgumentError(f"{name} must have shape (..., 3), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ArgumentError(f"{name} must be finite, got {a.tolist()}")
    return a


def check_finite(x: ArrayLike, name: str, shape: tuple | None = None, bound: float | None = None) -> np.ndarray:
    """Return ``x`` as a float array, finite (and within ``+-bound``), or raise naming ``name``.

    The one check of an array of numbers a public function takes (issue 29: a NaN or a 1e308 that
    overflowed later gave a non-finite result with no error).

    Parameters
    ----------
    x : array_like
        Numbers (see :func:`as_real_array` for the types refused).
    name : str
        The argument's name, for the message.
    shape : tuple of int, optional
        The shape ``x`` must have.
    bound : float, optional
        Largest ``|x|`` accepted (a bound that keeps the products the function forms finite).

    Returns
    -------
    numpy.ndarray
        ``x`` as float64, of its own shape.

    Raises
    ------
    ArgumentError
        For another shape, a non-finite entry or one beyond ``bound``.
    """
    a = _as_array(x, name)
    if shape is not None and a.shape != tuple(shape):
        raise ArgumentError(f"{name} must have shape {tuple(shape)}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ArgumentError(f"{name} must be finite, got {a.tolist()}")
    if bound is not None and not np.all(np.abs(a) <= bound):
        raise ArgumentError(f"{name} must be within +-{bound:g}, got {a.tolist()}")
    return a


@fill
def check_pose(g: ArrayLike, name: str = "g", atol: float = 1e-6) -> np.ndarray:
    """Return ``g`` as a float array of shape ``(..., 4, 4)`` or raise ``ValueError``.

    Parameters
    ----------
    g : array_like, shape (..., 4, 4)
        Homogeneous transform(s).
    %(name)s
    atol : float
        Tolerance on ``R' R = I``, ``det R = 1`` and the last row ``(0, 0, 0, 1)``.

    Returns
    -------
    numpy.ndarray, shape (..., 4, 4)

    Raises
    ------
    ValueError
        If the shape is wrong, a value is not finite, the rotation block is not
        a rotation or the last row is not ``(0, 0, 0, 1)``.
    """
    atol = as_float(atol, "atol")
    a = _as_array(g, name)
    if a.ndim < 2 or a.shape[-2:] != (4, 4):
        raise ArgumentError(f"{name} must have shape (..., 4, 4), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ArgumentError(f"{name} must be finite, got {a.tolist()}")
    if np.max(np.abs(a[..., 3, :] - [0.0, 0.0, 0.0, 1.0])) > atol:
        raise ArgumentError(f"{name} must have last row (0, 0, 0, 1), got {a[..., 3, :].tolist()}")
    R = a[..., :3, :3]
    err = np.max(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)))
    if err > atol or np.min(np.linalg.det(R)) < 0:
        raise ArgumentError(
            f"{name}[:3, :3] must be a rotation matrix (R'R = I, det R = 1); |R'R - I| = {err:.3g}, got {R.tolist()}"
        )
    return a


@fill
def check_single_pose(g: ArrayLike, name: str = "g") -> np.ndarray:
    """Return one pose ``g`` as a float array of shape ``(4, 4)`` or raise (a stack is refused).

    Parameters
    ----------
    g : array_like, shape (4, 4)
        Homogeneous transform, translation in m.
    %(name)s

    Returns
    -------
    numpy.ndarray, shape (4, 4)

    Raises
    ------
    ValueError
        As :func:`check_pose`, or if ``g`` is a stack of poses.
    """
    g = check_pose(g, name)
    if g.shape != (4, 4):
        raise ArgumentError(f"{name} must have shape (4, 4), got {g.shape}")
    return g


def _check_point(x, name: str) -> np.ndarray:
    """One finite 3-vector, shape ``(3,)`` (see :func:`check_vector3`)."""
    a = check_vector3(x, name)
    if a.shape != (3,):
        raise ArgumentError(f"{name} must have shape (3,), got shape {a.shape}")
    return a


# ------------------------------------------------------------ 3-vector helpers
def skew(w: ArrayLike) -> np.ndarray:
    """Cross-product matrix: ``skew(w) @ u == cross(w, u)``; shape (..., 3) -> (..., 3, 3).

    Parameters
    ----------
    w : array_like, shape (..., 3)
        Vector(s), e.g. an angular velocity in rad/s or a translation in m.

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        The antisymmetric matrix ``[[0, -w3, w2], [w3, 0, -w1], [-w2, w1, 0]]``.
    """
    return _skew(check_vector3(w, "w"))


def _skew(w: np.ndarray) -> np.ndarray:
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1] = -w[..., 2]
    out[..., 0, 2] = w[..., 1]
    out[..., 1, 0] = w[..., 2]
    out[..., 1, 2] = -w[..., 0]
    out[..., 2, 0] = -w[..., 1]
    out[..., 2, 1] = w[..., 0]
    return out


def unskew(W: ArrayLike) -> np.ndarray:
    """Inverse of :func:`skew` (of the antisymmetric part); shape (..., 3, 3) -> (..., 3).

    Parameters
    ----------
    W : array_like, shape (..., 3, 3)
        Matrix (matrices); only the antisymmetric part ``(W - W') / 2`` is used.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        The vector ``w`` with ``skew(w) == (W - W') / 2``.
    """
    W = _as_array(W, "W")
    if W.ndim < 2 or W.shape[-2:] != (3, 3):
        raise ArgumentError(f"W must have shape (..., 3, 3), got shape {W.shape}")
    if not np.all(np.isfinite(W)):
        raise ArgumentError(f"W must be finite, got {W.tolist()}")
    return _unskew(W)


def _unskew(W: np.ndarray) -> np.ndarray:
    return 0.5 * np.stack(
        [W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]],
        axis=-1,
    )


def _cross(a, b):
    # np.cross on small vectors costs tens of microseconds; this is a few.
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


# ----------------------------------------------------------------- hat / vee
@fill
def hat(s: ArrayLike) -> np.ndarray:
    """The 4x4 matrix of a screw: ``[[W, v], [0, 0]]``.

    %(params_s)s

    Returns
    -------
    numpy.ndarray, shape (..., 4, 4)
    """
    s = check_screw(s, "s")
    out = np.zeros(s.shape[:-1] + (4, 4))
    out[..., :3, :3] = _skew(s[..., :3])
    out[..., :3, 3] = s[..., 3:]
    return out


def vee(S: ArrayLike) -> np.ndarray:
    """Inverse of :func:`hat`; shape (..., 4, 4) -> (..., 6).

    Parameters
    ----------
    S : array_like, shape (..., 4, 4)
        Element(s) of the Lie algebra se(3), ``[[W, v], [0, 0]]``.

    Returns
    -------
    numpy.ndarray, shape (..., 6)
        The screw(s) ``(omega, v)`` with ``W = skew(omega)``.

    Raises
    ------
    ValueError
        If ``S`` is not of the form ``[[W, v], [0, 0]]`` with ``W`` antisymmetric.
    """
    S = _as_array(S, "S")
    if S.ndim < 2 or S.shape[-2:] != (4, 4):
        raise ArgumentError(f"S must have shape (..., 4, 4), got shape {S.shape}")
    if not np.all(np.isfinite(S)):
        raise ArgumentError(f"S must be finite, got {S.tolist()}")
    W = S[..., :3, :3]
    scale = max(1.0, float(np.max(np.abs(S))))
    if np.max(np.abs(W + np.swapaxes(W, -1, -2))) > 1e-9 * scale or np.max(np.abs(S[..., 3, :])) > 1e-9 * scale:
        raise ArgumentError(f"S must be [[W, v], [0, 0]] with W antisymmetric, got {S.tolist()}")
    return np.concatenate([_unskew(W), S[..., :3, 3]], axis=-1)


# ----------------------------------------------------------------- exp / log
def exp(s: ArrayLike) -> np.ndarray:
    """The exponential map, screw -> pose, in closed form (Rodrigues).

    Parameters
    ----------
    s : array_like, shape (..., 6)
        Screw(s) ``(omega, v)``; ``exp(t s)`` is the motion with constant
        spatial twist ``s`` for time ``t``.

    Returns
    -------
    numpy.ndarray, shape (..., 4, 4)

    Notes
    -----
    With ``theta = |omega|`` and ``W = skew(omega)``::

        R = I + a W + b W^2,      p = (I + b W + c W^2) v,
        a = sin(theta)/theta, b = (1 - cos theta)/theta^2, c = (theta - sin theta)/theta^3

    Below ``theta = 1e-3`` the coefficients are evaluated by their Taylor
    series, so a pure translation (``omega = 0``) gives exactly ``R = I``,
    ``p = v``.
    """
    s = check_screw(s, "s")
    with np.errstate(all="ignore"):  # an overflow is reported below, once
        out = _exp(s)
    if not np.all(np.isfinite(out)):
        raise NonfiniteResultError(f"exp overflows for s = {s.tolist()}: the screw is too large to exponentiate")
    return out


def _exp(s: np.ndarray) -> np.ndarray:
    w, v = s[..., :3], s[..., 3:]
    th2 = np.sum(w * w, axis=-1)
    th = np.sqrt(th2)
    small = th < _SMALL_ANGLE
    ths = np.where(small, 1.0, th)  # placeholder where the series is used
    a = np.where(small, 1.0 - th2 / 6.0 + th2 * th2 / 120.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th2 / 24.0 + th2 * th2 / 720.0, (1.0 - np.cos(ths)) / ths**2)
    c = np.where(small, 1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0, (ths - np.sin(ths)) / ths**3)
    W = _skew(w)
    W2 = W @ W
    eye = np.eye(3)
    R = eye + a[..., None, None] * W + b[..., None, None] * W2
    G = eye + b[..., None, None] * W + c[..., None, None] * W2
    out = np.zeros(s.shape[:-1] + (4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = np.einsum("...ij,...j->...i", G, v)
    out[..., 3, 3] = 1.0
    return out


def _log_rotation(R: np.ndarray) -> np.ndarray:
    """Rotation vector of a stack of rotations, angle in [0, pi]; (..., 3, 3) -> (..., 3)."""
    a = 2.0 * _unskew(R)  # = 2 sin(theta) n
    sin_th = 0.5 * np.linalg.norm(a, axis=-1)
    cos_th = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    th = np.arctan2(sin_th, cos_th)
    # Away from pi: omega = theta / (2 sin theta) * a, series near 0.
    small = th < _SMALL_ANGLE
    ths = np.where(small, 1.0, th)
    # Bug fix (tests/test_se3.py::test_log_at_pi_warns_nothing): at theta = pi
    # exactly sin_th is 0 and this branch, overwritten below, divided by zero
    # and emitted RuntimeWarnings; guard the denominator.
    factor = np.where(small, 0.5 + th**2 / 12.0, ths / (2.0 * np.where(small | (sin_th == 0.0), 1.0, sin_th)))
    omega = factor[..., None] * a
    near_pi = th > _NEAR_PI
    if np.any(near_pi):
        # (R + R')/2 - cos(theta) I = (1 - cos theta) n n'. Take the column of
        # the largest diagonal entry for n, and its sign from a = 2 sin n.
        Rp = R[near_pi]
        B = 0.5 * (Rp + np.swapaxes(Rp, -1, -2)) - cos_th[near_pi][:, None, None] * np.eye(3)
        k = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
        col = B[np.arange(len(k)), :, k]
        n = col / np.linalg.norm(col, axis=-1, keepdims=True)
        sign = np.sign(np.sum(n * a[near_pi], axis=-1))
        sign = np.where(sign == 0.0, 1.0, sign)
        omega[near_pi] = (sign * th[near_pi])[:, None] * n
    return omega


def log(g: ArrayLike) -> np.ndarray:
    """The principal logarithm, pose -> screw, rotation angle in [0, pi].

    Parameters
    ----------
    g : array_like, shape (..., 4, 4)
        Pose(s).

    Returns
    -------
    numpy.ndarray, shape (..., 6)
        ``s`` with ``exp(s) == g`` and ``|omega| <= pi``. At angle pi exactly
        both ``omega`` and ``-omega`` are logarithms; one of them is returned.

    Raises
    ------
    ValueError
        If ``g`` is not a pose (see :func:`check_pose`).
    """
    g = check_pose(g, "g")
    with np.errstate(all="ignore"):
        out = _log(g)
    if not np.all(np.isfinite(out)):
        raise NonfiniteResultError(f"log overflows for g = {g.tolist()}: the translation is too large")
    return out


def _log(g: np.ndarray) -> np.ndarray:
    R, p = g[..., :3, :3], g[..., :3, 3]
    w = _log_rotation(R)
    th2 = np.sum(w * w, axis=-1)
    th = np.sqrt(th2)
    small = th < _LOG_SERIES_ANGLE
    ths = np.where(small, 1.0, th)
    # G^-1 = I - W/2 + d W^2 with d = (1 - theta sin / (2 (1 - cos))) / theta^2.
    d = np.where(
        small,
        1.0 / 12.0 + th2 / 720.0 + th2 * th2 / 30240.0 + th2**3 / 1209600.0,
        (1.0 - ths * np.sin(ths) / (2.0 * (1.0 - np.cos(ths)))) / ths**2,
    )
    W = _skew(w)
    Ginv = np.eye(3) - 0.5 * W + d[..., None, None] * (W @ W)
    v = np.einsum("...ij,...j->...i", Ginv, p)
    return np.concatenate([w, v], axis=-1)


def inverse(g: ArrayLike) -> np.ndarray:
    """Inverse of pose(s) without a 4x4 inversion; shape (..., 4, 4).

    Parameters
    ----------
    g : array_like, shape (..., 4, 4)
        Pose(s) ``[[R, p], [0, 1]]``, translation in m; not checked (use
        :func:`check_pose` first on untrusted input).

    Returns
    -------
    numpy.ndarray, shape (..., 4, 4)
        ``g^-1 = [[R', -R' p], [0, 1]]``.
    """
    g = _as_array(g, "g")
    if g.ndim < 2 or g.shape[-2:] != (4, 4):
        raise ArgumentError(f"g must have shape (..., 4, 4), got shape {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ArgumentError(f"g must be finite, got {g.tolist()}")
    Rt = np.swapaxes(g[..., :3, :3], -1, -2)
    out = np.zeros(g.shape)
    out[..., :3, :3] = Rt
    with np.errstate(all="ignore"):  # an overflow is reported below, once
        out[..., :3, 3] = -(Rt @ g[..., :3, 3:4])[..., 0]
    out[..., 3, 3] = 1.0
    return _no_overflow(out, "inverse", g)


def _no_overflow(out: np.ndarray, what: str, g: np.ndarray) -> np.ndarray:
    """``out``, or a NonfiniteResultError if the finite pose ``g`` gave a non-finite result (a translation near 1e308)."""
    if not np.all(np.isfinite(out)):
        raise NonfiniteResultError(f"{what} overflows for g = {g.tolist()}: the translation is too large")
    return out


# ------------------------------------------------------------------- adjoints
@fill
def Ad(g: ArrayLike) -> np.ndarray:
    """Adjoint of pose(s): ``[[R, 0], [X R, R]]``; shape (..., 4, 4) -> (..., 6, 6).

    ``Ad(g) @ s`` is the screw ``s`` moved by ``g``: ``exp(Ad(g) s) = g exp(s) g^-1``.

    %(params_g)s

    Returns
    -------
    numpy.ndarray, shape (..., 6, 6)
        ``[[R, 0], [X R, R]]`` with ``X = skew(p)``; acts on screws ``(omega, v)``.

    Raises
    ------
    ValueError
        If ``g`` is not a valid pose (see :func:`check_pose`).
    """
    return _Ad(check_pose(g, "g"))


def _Ad(g: np.ndarray) -> np.ndarray:
    R = g[..., :3, :3]
    return _adjoint_blocks(R, _skew(g[..., :3, 3]), R, "Ad", g)


def _adjoint_blocks(R, A, B, what: str, g) -> np.ndarray:
    """``[[R, 0], [A B, R]]``, shape (..., 6, 6); an overflow in ``A B`` is reported once, as ``what`` of ``g``."""
    out = np.zeros(R.shape[:-2] + (6, 6))
    out[..., :3, :3] = R
    out[..., 3:, 3:] = R
    with np.errstate(all="ignore"):  # an overflow is reported below, once
        out[..., 3:, :3] = A @ B
    return _no_overflow(out, what, g)


@fill
def Ad_inv(g: ArrayLike) -> np.ndarray:
    """``Ad(g)^-1 = Ad(g^-1) = [[R', 0], [-R' X, R']]`` without a 6x6 inversion.

    %(params_g)s

    Returns
    -------
    numpy.ndarray, shape (..., 6, 6)
        ``Ad(g^-1)``, which acts on screws ``(omega, v)``.
    """
    g = check_pose(g, "g")
    Rt = np.swapaxes(g[..., :3, :3], -1, -2)
    return _adjoint_blocks(Rt, -Rt, _skew(g[..., :3, 3]), "Ad_inv", g)


@fill
def Ad_inv_T(g: ArrayLike) -> np.ndarray:
    """``Ad(g)^-T``, which moves wrenches ``(moment, force)`` by ``g``; shape (..., 6, 6).

    %(params_g)s

    Returns
    -------
    numpy.ndarray, shape (..., 6, 6)
        ``Ad(g)^-T = [[R, X R], [0, R]]``; acts on wrenches ``(moment about the
        origin, force)``.
    """
    return np.swapaxes(Ad_inv(g), -1, -2)


def ad(s: ArrayLike) -> np.ndarray:
    """Adjoint of screw(s) on the Lie algebra: ``[[W, 0], [V, W]]``; (..., 6) -> (..., 6, 6).

    Parameters
    ----------
    s : array_like, shape (..., 6)
        Screw(s) ``(omega, v)``, e.g. a spatial twist in rad/s and m/s.

    Returns
    -------
    numpy.ndarray, shape (..., 6, 6)
        ``ad(s)``, with ``W = skew(omega)`` and ``V = skew(v)``; ``ad(a) @ b`` is
        the Lie bracket ``[a, b]``.

    Raises
    ------
    ValueError
        If ``s`` is not a finite array of shape (..., 6).
    """
    return _ad(check_screw(s, "s"))


def _ad(s: np.ndarray) -> np.ndarray:
    out = np.zeros(s.shape[:-1] + (6, 6))
    W = _skew(s[..., :3])
    out[..., :3, :3] = W
    out[..., 3:, 3:] = W
    out[..., 3:, :3] = _skew(s[..., 3:])
    return out


def bracket(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Lie bracket ``[a, b] = (wa x wb, wa x vb + va x wb)``; broadcasts over leading axes.

    Parameters
    ----------
    a, b : array_like, shape (..., 6)
        Screws ``(omega, v)``; broadcast against each other.

    Returns
    -------
    numpy.ndarray, shape (..., 6)

    Raises
    ------
    ValueError
        If a screw is not finite, or finite screws give a bracket that overflows.
    """
    a, b = check_screw(a, "a"), check_screw(b, "b")
    with np.errstate(all="ignore"):  # an overflow is reported below, once
        out = _bracket(a, b)
    if not np.all(np.isfinite(out)):
        raise NonfiniteResultError(
            f"bracket overflows for a = {a.tolist()}, b = {b.tolist()}: the screws are too large"
        )
    return out


def _bracket(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    wa, va, wb, vb = a[..., :3], a[..., 3:], b[..., :3], b[..., 3:]
    return np.concatenate([_cross(wa, wb), _cross(wa, vb) + _cross(va, wb)], axis=-1)


# ---------------------------------------------------------------------- forms
def Qp(p: float) -> np.ndarray:
    """The pitch-``p`` form ``Q0 - 2 p QINF`` (``alpha = 1``, ``beta = -2 p``); shape (6, 6).

    ``s' Qp(p) s = 0`` for every screw of pitch ``p``. For ``p = inf`` the
    form is ``QINF``, the limit of ``Qp(p) / (-2 p)``, which vanishes on the
    translations.

    Parameters
    ----------
    p : float
        Pitch, m/rad, or ``inf``.

    Returns
    -------
    numpy.ndarray, shape (6, 6)

    Raises
    ------
    chasles.errors.ArgumentError
        If ``p`` is NaN, or finite with ``2 p`` beyond the largest float.
    """
    p = as_real(p, "p")
    if np.isnan(p):
        raise ArgumentError(f"p must be a pitch (a number or inf), got {p!r}")
    if np.isinf(p):
        return QINF.copy()
    beta = -2.0 * p
    if not np.isfinite(beta):  # |p| > 8.9e307: -2 p overflows (0 * inf was NaN in the other entries)
        raise ArgumentError(f"p must be a pitch with |2 p| finite (or inf for a translation), got {p!r}")
    out = Q0.copy()
    out[QINF != 0.0] += beta * QINF[QINF != 0.0]
    return out


@fill
def pitch(s: ArrayLike) -> np.ndarray:
    """Pitch ``s' Q0 s / (2 s' QINF s) = w.v / |w|^2`` (m/rad); ``inf`` for translations.

    %(params_s)s

    Returns
    -------
    float or numpy.ndarray, shape (...)

    Raises
    ------
    ValueError
        If a screw is zero (its pitch is undefined).
    """
    s = check_screw(s, "s")
    w, v = s[..., :3], s[..., 3:]
    with np.errstate(all="ignore"):  # an overflow is reported below, once
        ww = np.sum(w * w, axis=-1)
        wv = np.sum(w * v, axis=-1)
        vv = np.sum(v * v, axis=-1)
    if np.any((ww == 0.0) & (vv == 0.0)):
        raise ArgumentError(f"the pitch of the zero screw is undefined, got s = {s.tolist()}")
    if not (np.all(np.isfinite(ww)) and np.all(np.isfinite(wv))):
        raise NonfiniteResultError(f"the pitch of s = {s.tolist()} overflows: the screw is too large")
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # a pitch beyond 1e308 is inf
        out = np.where(ww > 0.0, wv / np.where(ww > 0.0, ww, 1.0), np.inf)
    return out[()] if out.ndim == 0 else out


# ------------------------------------------------------------------- builders
def screw(axis: ArrayLike, point: ArrayLike, pitch: float = 0.0) -> np.ndarray:
    """Unit screw about the line through ``point`` along ``axis``, with a pitch.

    Parameters
    ----------
    axis : array_like, shape (3,)
        Direction of the screw axis; normalised.
    point : array_like, shape (3,)
        Any point on the axis, m.
    pitch : float
        Advance along the axis per radian, m/rad. ``inf`` gives the pure
        translation along ``axis``.

    Returns
    -------
    numpy.ndarray, shape (6,)
        ``(w, r x w + p w)`` with ``|w| = 1``.
    """
    w = _unit(axis, "axis")
    r = _check_point(point, "point")
    p = as_real(pitch, "pitch")
    if np.isnan(p):
        raise ArgumentError(f"pitch must be a number or inf, got {pitch!r}")
    if np.isinf(p):
        return translation(w)
    with np.errstate(over="ignore", invalid="ignore"):  # reported below
        s = np.concatenate([w, _cross(r, w) + p * w])
    if not np.all(np.isfinite(s)):
        raise NonfiniteResultError(
            f"the screw of axis {w.tolist()} through {r.tolist()} with pitch {p!r} overflows: {s.tolist()}"
        )
    return s


def _unit(x, name: str) -> np.ndarray:
    """``x / |x|`` for a non-zero finite 3-vector, without overflow or underflow."""
    d = _check_point(x, name)
    # Divide by the largest component first: |d| of (1e200, 0, 0) overflows to
    # inf and of (1e-200, 0, 0) underflows to 0, which would give a zero screw.
    scale = float(np.max(np.abs(d)))
    if scale == 0.0:
        raise ArgumentError(f"{name} must be a non-zero vector, got {d.tolist()}")
    d = d / scale
    return d / float(np.linalg.norm(d))


def translation(direction: ArrayLike) -> np.ndarray:
    """Unit pure translation ``(0, d/|d|)`` (infinite pitch).

    Parameters
    ----------
    direction : array_like, shape (3,)
        Direction of the translation, base frame, non-zero (any length).

    Returns
    -------
    numpy.ndarray, shape (6,)
    """
    return np.concatenate([np.zeros(3), _unit(direction, "direction")])
