"""Which tool directions a twist law controls, and what the remaining joints do.

Task directions
---------------
The tool's velocity is described, for the task selection, by its twist in
the *tool frame at the tool point* (the body twist ``V_b = Ad(g^-1) V``)::

    V_b = (R' omega, R' (v + omega x p))
        = (omega_x, omega_y, omega_z, v_x, v_y, v_z)   (tool axes)

with ``g = [[R, p], [0, 1]]`` the tool pose: ``R' omega`` is the angular
velocity in tool axes and ``R' (v + omega x p)`` the velocity of the tool
point ``p`` (not the raw ``v`` rows of the spatial twist, which are the
velocity of the point at the base origin). A task is a subset of these six
rows (``TASK_COMPONENTS``): the law enforces them and leaves the others free.
Since ``d/dt Ad(g^-1) = -Ad(g^-1) ad(V)`` and ``ad(V) V = 0``,
``dV_b/dt = Ad(g^-1) dV/dt``: holding the selected rows of the commanded
spatial twist rate is holding the selected rows of ``dV_b/dt``.

Named tasks (:data:`TASKS`):

- ``"full"``: all six rows (the spatial Jacobian itself is used);
- ``"position"``: ``v_x, v_y, v_z``: the tool point, orientation free;
- ``"position+axis"``: ``omega_x, omega_y, v_x, v_y, v_z``: the tool point
  and the approach axis (the tool's z axis, ``a = R e_z``, whose rate is
  ``omega x a``, fixed by the two angular rows normal to it); the rotation
  about the approach axis is free.

Any other selection is a sequence of component names (or row indices 0-5),
e.g. ``("omega_y", "omega_z", "v_x", "v_y", "v_z")`` for position and the
tool's x axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .. import caps, se3
from ..errors import ArgumentError

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = ["INVERSES", "TASKS", "TASK_COMPONENTS", "start_velocity", "task_map", "task_rows"]

#: The six tool-frame rows a task selects from, in order.
TASK_COMPONENTS = ("omega_x", "omega_y", "omega_z", "v_x", "v_y", "v_z")
#: Named tasks and the rows (indices into :data:`TASK_COMPONENTS`) they control.
TASKS = {
    "full": (0, 1, 2, 3, 4, 5),
    "position": (3, 4, 5),
    "position+axis": (0, 1, 3, 4, 5),
}
#: Generalised inverses of the controlled rows: ``"dynamic"`` (inertia-weighted,
#: ``A^-1 J' (J A^-1 J')^-1``) or ``"pseudo"`` (``J' (J J')^-1``).
INVERSES = ("dynamic", "pseudo")


def task_map(rows: tuple[int, ...], g: ArrayLike) -> np.ndarray:
    """``T``, shape (k, 6): the controlled rows of the tool-frame twist as rows on the spatial twist.

    Parameters
    ----------
    rows : tuple of int
        The controlled rows, indices into :data:`TASK_COMPONENTS` (from
        :func:`task_rows`).
    g : array_like, shape (4, 4)
        Tool pose of the model.

    Returns
    -------
    numpy.ndarray, shape (k, 6)
        The identity for the full task, else the selected rows of
        ``Ad(g^-1)`` (angular rows in tool axes; linear rows the tool
        point's velocity in tool axes).
    """
    if len(rows) == 6:
        return np.eye(6)
    return se3.Ad(se3.inverse(np.asarray(g, dtype=float)))[list(rows)]


def start_velocity(
    model: SerialRobot,
    q: ArrayLike,
    V: ArrayLike,
    rows: tuple[int, ...],
    threshold: float,
    weight: ArrayLike | None = None,
    name: str = "joint_velocity",
) -> np.ndarray:
    """Joint rates that give the tool the twist ``V`` in the controlled rows: ``qd = X (T J X)^-1 T V``.

    Parameters
    ----------
    model : SerialRobot
        The model.
    q : array_like, shape (n,)
        Joint coordinates, rad or m.
    V : array_like, shape (6,)
        Spatial twist ``(omega, v)``, rad/s and m/s.
    rows : tuple of int
        The controlled rows (:func:`task_rows`).
    threshold : float
        Smallest singular value of ``T J`` accepted.
    weight : array_like, shape (n, n), optional
        ``W`` of the solution with the smallest ``qd' W qd`` (``X = W^-1 (T J)'``);
        default the identity (the pseudo-inverse).
    name : str
        What is asking, for the message.

    Returns
    -------
    numpy.ndarray, shape (n,)
        rad/s (m/s); ``J^-1 V`` for six joints and the full task.

    Raises
    ------
    ValueError
        If ``V`` is not six finite numbers.
    SingularConfigurationError
        If the smallest singular value of ``T J`` is below ``threshold``: no
        joint rates give every controlled row of ``V`` (or only huge ones).
    """
    from ..errors import SingularConfigurationError

    q = model.check_configuration(q, bound=caps.JOINT_MAX_COORDINATE)
    V = se3.check_finite(se3.check_screw(V, "V"), "V", bound=caps.ARRAY_MAX_MAGNITUDE)
    threshold = se3.as_real(threshold, "threshold")
    if not 0.0 < threshold < np.inf:
        raise ArgumentError(f"threshold must be a positive finite singular value, got {threshold!r}")
    if V.shape != (6,) or q.shape != (model.n,):
        raise ArgumentError(f"q must have shape ({model.n},) and V shape (6,), got {q.shape} and {V.shape}")
    J = model.jacobian(q)
    T = task_map(rows, model.fk(q))
    B = T @ J
    sigma = float(np.linalg.svd(B, compute_uv=False)[-1])
    if not sigma >= threshold:
        what = "Jacobian" if len(rows) == 6 else f"Jacobian (rows {list(rows)} of the tool-frame twist)"
        raise SingularConfigurationError(
            f"{name}: the {what} of {model.name!r} is near-singular at q = {np.round(q, 6).tolist()}: "
            f"smallest singular value {sigma:.3g} < threshold {threshold:.3g}, so no joint rates give the "
            "twist; start from rest (qd = 0) or away from the singularity",
            sigma_min=sigma,
            q=q,
        )
    if B.shape[0] == B.shape[1] and weight is None:
        return np.linalg.solve(B, T @ V)
    X = B.T if weight is None else np.linalg.solve(np.asarray(weight), B.T)
    return X @ np.linalg.solve(B @ X, T @ V)


def task_rows(task: str | Sequence[str | int] | None, n: int) -> tuple[int, ...]:
    """The tool-frame rows a task controls, checked against the number of joints.

    Parameters
    ----------
    task : str, sequence of str or int, or None
        A name of :data:`TASKS`, or component names of
        :data:`TASK_COMPONENTS` / row indices 0-5. ``None``: ``"full"`` for
        ``n >= 6``, ``"position+axis"`` for ``n == 5``, ``"position"`` for
        ``n`` of 3 or 4.
    n : int
        Number of joints of the robot.

    Returns
    -------
    tuple of int
        Sorted, distinct row indices, at most ``n`` of them.

    Raises
    ------
    ValueError
        On an unknown name or index, a repeated row, no row, more rows than
        joints, or ``task=None`` for a robot of fewer than 3 joints.
    """
    if task is None:
        if n >= 6:
            task = "full"
        elif n == 5:
            task = "position+axis"
        elif n >= 3:
            task = "position"
        else:
            raise ArgumentError(
                f"a {n}-joint robot has no default task; pass task= as a sequence of at most {n} of {TASK_COMPONENTS}"
            )
    if isinstance(task, str):
        if task not in TASKS:
            raise ArgumentError(f"task must be one of {tuple(TASKS)} or a sequence of {TASK_COMPONENTS}, got {task!r}")
        rows: tuple[int, ...] | list[int] = TASKS[task]
    elif isinstance(task, Sequence):
        rows = []
        for item in task:
            if isinstance(item, str) and item in TASK_COMPONENTS:
                rows.append(TASK_COMPONENTS.index(item))
            elif isinstance(item, int | np.integer) and not isinstance(item, bool) and 0 <= item < 6:
                rows.append(int(item))
            else:
                raise ArgumentError(f"task components must be names of {TASK_COMPONENTS} or indices 0-5, got {item!r}")
        if len(set(rows)) != len(rows) or not rows:
            raise ArgumentError(f"task must name distinct components, at least one, got {tuple(task)!r}")
        rows = tuple(sorted(rows))
    else:
        raise ArgumentError(f"task must be a name of {tuple(TASKS)} or a sequence of {TASK_COMPONENTS}, got {task!r}")
    if len(rows) > n:
        names = tuple(TASK_COMPONENTS[i] for i in rows)
        raise ArgumentError(
            f"task {task!r} controls {len(rows)} directions {names}, but the robot has only {n} joints: "
            f"choose at most {n} (e.g. task='position+axis' for 5 joints, task='position' for 3)"
        )
    return tuple(rows)  # already a tuple (the identity); tuple() for the type checker
