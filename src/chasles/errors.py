"""Exceptions raised by chasles.

Every error chasles raises on bad input is a :class:`ChaslesError`, a
:class:`ValueError`, so ``except ValueError`` catches them all; the subclasses
carry the numbers a caller may want to act on. A bad argument of a function
is an :class:`ArgumentError` (its value) or an :class:`ArgumentTypeError`
(its type, also a :class:`TypeError`); a bad file is a :class:`ScenarioError`
or :class:`URDFError` naming the key or line. The command line maps them to
its exit codes in one place (:func:`chasles.cli.main`): a ``ChaslesError`` is
bad input (exit 2); :class:`InterruptedSweepError` (a ``RuntimeError``) is a
sweep that lost its workers (exit 1, rows kept); anything else is a bug
(exit 1, with the way to see the traceback).
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "ArgumentError",
    "ArgumentTypeError",
    "ArmConditionError",
    "ChaslesError",
    "InfeasibleTimingError",
    "InterruptedSweepError",
    "MissingExtraError",
    "NonfiniteResultError",
    "OutputError",
    "PrecheckError",
    "ScenarioError",
    "SingularConfigurationError",
    "SweepLockedError",
    "URDFError",
]


class ChaslesError(ValueError):
    """Base class of chasles' own errors (a :class:`ValueError`)."""


class ArgumentError(ChaslesError):
    """An argument has a value chasles cannot take: out of range, not finite, wrong shape, unknown name.

    The message names the argument, the value (or its shape) and what was expected.
    """


class ArgumentTypeError(ChaslesError, TypeError):
    """An argument has the wrong type (also a :class:`TypeError`, so ``except TypeError`` still works)."""


class SingularConfigurationError(ChaslesError):
    """The Jacobian is singular, or too close to it, at a configuration.

    Parameters
    ----------
    message : str
        What was being computed and why it failed.
    sigma_min : float
        The smallest singular value of the Jacobian (for a spatial Jacobian
        in the ``(omega, v)`` order; mixed units of 1 and m).
    q : array_like, optional
        The configuration, shape ``(n,)``.

    Attributes
    ----------
    sigma_min : float
    q : numpy.ndarray or None
    """

    def __init__(self, message: str, sigma_min: float, q: np.ndarray | None = None) -> None:
        super().__init__(message)
        self.sigma_min = float(sigma_min)
        self.q = None if q is None else tuple(float(x) for x in q)


class InfeasibleTimingError(ChaslesError):
    """No timing along a path meets the joint limits (:func:`chasles.paths.time_optimal`).

    The reachable rates at some point of the path are empty, or the largest rate there is zero (a
    singular point of the path, or a limit that cannot be met even at rest).

    Parameters
    ----------
    message : str
        Where and why.
    sigma : float
        The path parameter where it happens.

    Attributes
    ----------
    sigma : float
    """

    def __init__(self, message: str, sigma: float) -> None:
        super().__init__(message)
        self.sigma = float(sigma)


class NonfiniteResultError(ChaslesError):
    """Finite inputs gave a non-finite result: a computation overflowed (e.g. a huge torque or state)."""


class URDFError(ChaslesError):
    """A URDF file cannot be turned into a serial robot."""


class ScenarioError(ChaslesError):
    """A scenario or sweep file is malformed or asks for something that cannot run."""


class PrecheckError(ChaslesError):
    """The path of a scenario cannot be followed: unreachable, singular or outside a joint's limits.

    Raised before any simulation (``chasles run --no-precheck`` skips the check).
    """


class SweepLockedError(ChaslesError):
    """Another sweep is writing the same table (its lock file is held)."""


class MissingExtraError(ChaslesError):
    """An optional dependency a feature needs is not installed; the message names the extra."""


class InterruptedSweepError(RuntimeError):
    """A sweep stopped before every run was done: a worker process or the Dask scheduler was lost.

    The rows already finished are in the table; running the sweep again resumes.
    """


class ArmConditionError(ChaslesError):
    """The arm or the machine is not in a condition to run (refused before anything moved).

    No real-time kernel, no connection, the arm in a reflex or the wrong mode,
    its brakes closed, the user stop pressed: the message names the condition
    and the remedy.
    """


class OutputError(ChaslesError):
    """An output file cannot be written or moved into place (a full disk, a read-only folder); the message names it.

    The earlier outputs in the folder are left as they were (see :mod:`chasles.output.writer`).
    """
