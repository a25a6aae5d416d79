"""``limits=`` on the adaptive law: its torque, then the constrained step of the twist laws.

The adaptive law's torque ``tau = Ya theta_hat + ...`` is the estimated model's inverse dynamics at
the acceleration it produces, ``qdd = FD_hat(q, qd, tau)`` (the estimate: the links and the payload
as the law currently holds them, its friction when adapted). That pair ``(tau, qdd)`` goes to
:func:`chasles.control.limits.constrained_step` with the estimated model in place of the law's
model, so the constrained acceleration is the one closest to the law's in the estimate's inertia
metric (task rows first, posture second) and the torque change ``A_hat (qdd' - qdd)`` realises it
for the plant the law believes in: with a converged estimate, for the plant itself.

Held at a limit, the self-motion cannot follow the law's null-space reference, so the sliding variable
keeps a null-space part that the Slotine-Li torque couples into the task (``C s_n``, ``dB s_n``): on a
step the limits change, that coupling is taken out first, so the task rows kept are those of the law
with ``s_n = 0`` (the free law's loop). The estimate adapts with the law's own gradient, except on a
step whose task the limits relax: ``s`` then carries the refused task, which says nothing about the
estimate's error (as a step clipped to ``torque_limits``, it does not adapt).
"""

from __future__ import annotations

import copy
from types import SimpleNamespace
from typing import Any

import numpy as np

from .. import se3
from .._compiled import api as fast
from ..se3 import _cross  # a x b without numpy.cross (tens of us on small vectors)
from .limits import DEFAULT_PERIOD, _obstacles_hold, constrained_step


class EstimatedModel:
    """The adaptive law's model with its current estimate, packed for the compiled kernels.

    A copy of the law's model whose packed arrays (what :mod:`chasles._compiled.api` computes with)
    are rewritten from the estimate before each limited step; its ``inertias`` field stays the
    model's (only the packed arrays are read by the constrained step).

    Parameters
    ----------
    law : AdaptiveScrewTrackingController
        The law whose estimate is packed.
    """

    def __init__(self, law: Any) -> None:
        model = law.model
        self.robot = copy.copy(model)
        self.packed = fast._pack(self.robot)  # its own arrays, cached on the copy
        k = fast._k()
        self._slots = (k.L_MASS, k.L_COM, k.L_IC, k.L_VISC, k.L_COUL, k.L_CVEL)
        # the payload's 10 parameters (tool frame) to the last link's (home base frame): a linear map
        from ..model.inertia import inertia_from_parameters, parameters_from_inertia

        A = se3.Ad_inv(np.asarray(model.home_pose, dtype=float))
        self._to_link = np.stack([parameters_from_inertia(A.T @ inertia_from_parameters(e) @ A) for e in np.eye(10)], 1)

    def update(self, law: Any) -> None:
        """Write the estimate of ``law`` into the packed arrays.

        Parameters
        ----------
        law : AdaptiveScrewTrackingController
            The law (its ``theta``, ``adapt``, ``adapt_friction``).
        """
        theta, n = law.theta, law.model.n
        if fast._cached(self.robot) is not self.packed:  # a copy or an unpickled law: pack its own again
            self.packed = fast._pack(self.robot)
        if law.adapt == "payload":  # the payload (tool frame) joined to the last link (home base frame)
            last = law._links[-10:] + self._to_link @ theta[:10]
            self._write(last[None, :], n - 1)
        else:
            self._write(theta[: law._n_inertial].reshape(n, 10), 0)
        if law.adapt_friction:
            visc, coul, cvel = self._slots[3:]
            links, ni = self.packed.links, law._n_inertial
            links[:, visc] = theta[ni : ni + n]
            links[:, coul] = theta[ni + n : ni + 2 * n]
            links[:, cvel] = law._cvel

    def _write(self, params: np.ndarray, first: int) -> None:
        """Links ``first, first + 1, ...`` from their 10 parameters (mass, centre of mass, inertia at it)."""
        mass, com, inertia = self._slots[:3]
        links = self.packed.links
        for i, row in enumerate(params.tolist()):  # floats: a few us a link, where numpy takes tens
            m, mx, my, mz, xx, xy, yy, xz, yz, zz = row
            cx, cy, cz = mx / m, my / m, mz / m
            link = links[first + i]
            link[mass] = m
            link[com : com + 3] = (cx, cy, cz)
            # Ic = Io - m (|c|^2 I - c c')
            link[inertia : inertia + 6] = (
                xx - m * (cy * cy + cz * cz),
                yy - m * (cx * cx + cz * cz),
                zz - m * (cx * cx + cy * cy),
                xy + m * cx * cy,
                xz + m * cx * cz,
                yz + m * cy * cz,
            )


def _task_map(law, q, qd):
    """``(B, dB)``: the controlled rows of the reference (``J`` and ``Jdot`` for the full task, else the
    tool-frame rows ``T J`` and their rate ``T (Jdot - ad(V) J)``), as the adaptive law's reference rates."""
    robot = law.model
    J = fast.jacobian(robot, q)
    # dJ_j/dt = [V_(j-1), J_j] (the spatial Jacobian: V_(j-1) the twist of the links before joint j)
    before = np.cumsum(J * qd, axis=1) - J * qd
    w, v = before[:3], before[3:]
    Jdot = np.hstack([_cross(w.T, J[:3].T), _cross(w.T, J[3:].T) + _cross(v.T, J[:3].T)]).T  # by rows of (n, 3)
    if law._full:
        return J, Jdot
    T = se3.Ad(se3.inverse(fast.fk(robot, q)))[law._rows]
    return T @ J, T @ (Jdot - se3.ad(J @ qd) @ J)


def _without_null_sliding(law, estimated, t, q, qd, tau, qdd):
    """The law's ``(tau, qdd)`` with the part of its task acceleration that the null-space sliding
    variable drives taken out.

    Held at a limit, the self-motion cannot follow the law's null-space reference, so ``s`` keeps a
    null-space part ``s_n`` (growing with the posture error) that the Slotine-Li step couples into the
    task through ``C s_n`` and ``dB s_n``; the free law has ``s -> 0`` and no such term. Adding
    ``c = A^-1 C s_n - B# dB s_n`` gives the task rows of the law with ``s_n = 0``.
    """
    s = law._terms_compiled(float(t), q, qd)[0]  # the state is checked: sliding_variable without the checks
    B, dB = _task_map(law, q, qd)
    s_null = s - B.T @ np.linalg.solve(B @ B.T, B @ s)
    robot = estimated.robot
    zero, still = np.zeros(3), np.zeros(q.shape[0])

    def h(v):
        return fast.inverse_dynamics(robot, q, v, still, gravity=zero, friction=False)

    coriolis = 0.5 * (h(qd + s_null) - h(qd) - h(s_null))  # C(q, qd) s_n, C by the Christoffel symbols
    A = fast.mass_matrix(robot, q)
    c = np.linalg.solve(A, coriolis) - B.T @ np.linalg.solve(B @ B.T, dB @ s_null)
    return tau + A @ c, qdd + c


def limited_torque(law: Any, t: float, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """The adaptive law's torque with its :attr:`limits` kept (the constrained step on the estimate).

    Parameters
    ----------
    law : AdaptiveScrewTrackingController
        The law, with ``limits``; its step at ``t`` already taken (``tau``, the estimate advanced to ``t``).
    t : float
        Time, s.
    q, qd : numpy.ndarray, shape (n,)
        The measured state, rad and rad/s (float64).
    tau : numpy.ndarray, shape (n,)
        The law's own torque, N m.

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``tau`` itself when the estimated model's acceleration of it keeps every limit, else the
        constrained step's torque (:func:`chasles.control.limits.constrained_step`) for the law's
        pair with its null-space sliding coupling taken out (:func:`_without_null_sliding`).
    """
    estimated = law._estimated
    if estimated is None:
        from .._compiled import jit_cache, limit_kernels

        estimated = law._estimated = EstimatedModel(law)
        law._limits_hold = jit_cache.compiled(limit_kernels, "limits_hold")
    estimated.update(law)
    robot = estimated.robot
    qdd = fast.forward_dynamics(robot, q, qd, tau, gravity=law.gravity, friction=law.friction or law.adapt_friction)
    h = law.limits.limits.period
    previous = law._limit_t
    if h is None:
        h = t - previous if previous is not None and t > previous else law._limit_h
        h = h if h > 0.0 else DEFAULT_PERIOD
    law._limit_t, law._limit_h = t, h
    bound = law.limits
    rate = bound.limits.damper_rate
    holds = law._limits_hold(bound.table, q, qd, qdd, tau, rate, h)
    if holds and bound.limits.obstacles:
        holds = _obstacles_hold(bound, q, qd, qdd, h)[0]
    if holds:  # the law's own step keeps every limit: its torque, unchanged
        law.limits_log.steps += 1
        return tau
    tau, qdd = _without_null_sliding(law, estimated, t, q, qd, tau, qdd)
    view = SimpleNamespace(
        limits_log=law.limits_log, limits=law.limits, model=robot, task_rows=law.task_rows,
        _limits_hold=law._limits_hold,
    )  # fmt: skip
    relaxed = law.limits_log.relaxed_steps
    out = constrained_step(view, t, q, qd, tau, qdd, h)
    if law.limits_log.relaxed_steps > relaxed:
        # The task relaxed: s then carries the part of the task the limits refuse, which says nothing
        # about theta~ (adapting on it drifts the estimate). As a clipped step: no adaptation.
        law._pending = None
    return out
