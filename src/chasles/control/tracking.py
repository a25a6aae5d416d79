"""Screw tracking: pose and twist feedback on SE(3), beyond the paper."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import api as fast
from ._checks import check_gain, check_path
from .base import TwistLaw

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath

__all__ = ["ScrewTrackingController"]


def _tracking_law(law, path, kp, kv, n) -> bool:
    """Pack ``dV* = dV_d + kv (V_d - V) + kp log(g_d g^-1)`` for the compiled step.

    A :class:`~chasles.paths.ScrewPath` and a program (:class:`~chasles.paths.SequencePath`, packed
    after the law's slots by :meth:`ScrewTrackingController.compiled_law_tail`) are evaluated inside
    the step (returns False); any other path needs ``g_d``, ``V_d``, ``dV_d`` written before each call
    (returns True).
    """
    from .._compiled import law_kernels as lk

    law[lk.KP], law[lk.KV] = kp, kv
    if _pack_screw_path(law, path, lk.TIMING, lk.DURATION, lk.ACCELERATION, lk.SCREW, lk.START):
        law[lk.KIND] = lk.SCREW_PATH
        return False
    if len(law) > lk.law_width(n):  # a program, packed after the law's slots (compiled_law_tail)
        law[lk.KIND] = lk.PROGRAM
        return False
    law[lk.KIND] = lk.REFERENCE
    return True


def _program_form(path):
    """The compiled form of a program (header and segment rows, a flat array), or None for another path."""
    from ..motion.programs import SequencePath

    return path._compiled_form() if isinstance(path, SequencePath) else None


def _pack_screw_path(law, path, timing, duration, acceleration, screw, start) -> bool:
    """Write a :class:`~chasles.paths.ScrewPath` with a compiled timing into ``law`` at the given slots; whether it was one.

    The slots are those of the law's layout (``law_layout`` or ``adaptive_layout``):
    the timing's code, the duration (0 for an endless path), the acceleration,
    the screw (6 slots) and the first three rows of the start pose (12 slots).
    """
    from .._compiled.law_layout import TIMING_CODES
    from ..motion.paths import ScrewPath

    if type(path) is not ScrewPath or path.timing not in TIMING_CODES:
        return False
    law[timing] = TIMING_CODES[path.timing]
    law[duration] = path.duration if np.isfinite(path.duration) else 0.0
    law[acceleration] = path.acceleration
    law[screw : screw + 6] = path.screw
    law[start : start + 12] = path.start_pose[:3].ravel()
    return True


class ScrewTrackingController(TwistLaw):
    """Track the screw motion itself: ``dV/dt = dV_d/dt + kv (V_d - V) + kp log(g_d g^-1)``.

    The pose error ``e = log(g_d g^-1)`` is the spatial screw that carries the
    tool onto ``g_d``; feeding it back makes the tool converge to ``g_d(t)``
    and not only to its twist (the paper's stabilised law leaves a parallel
    helix after a disturbance). On a constant-twist path with ``kp = 0`` this
    is exactly :class:`~chasles.control.StabilizedGeodesicController` with
    ``gain = kv``.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, any number of joints, with inertias.
    path : chasles.paths.ScrewPath
        ``pose(t)``, ``twist(t)``, ``twist_rate(t)`` of the desired motion.
    kp : float
        Pose gain, 1/s^2, non-negative.
    kv : float
        Twist gain, 1/s, positive.
    **options
        ``gravity``, ``friction``, ``method``, ``singularity``, ``threshold``,
        ``damping``, ``task``, ``inverse``, ``null_space``, ``q_rest`` of
        :class:`~chasles.control.base.TwistLaw`.

    Notes
    -----
    *Reduced tasks* (fewer than six controlled rows). The free directions do
    not follow ``g_d``, so the pose error ``log(g_d g^-1)`` (which mixes
    them in) and the feedforward ``dV_d/dt`` (which assumes the whole twist
    follows ``V_d``) would disturb the controlled ones. The law then tracks
    the controlled quantities themselves, with the same gains:

    - the tool point ``p``: ``pdd* = pdd_d + kv (pd_d - pd) + kp (p_d - p)``,
      commanded exactly through ``pdd = v' + omega' x p + omega x pd`` with
      the *measured* ``omega`` (``pd = v + omega x p``), so the point's error
      obeys ``e'' + kv e' + kp e = 0`` whatever the free rotation does;
    - the approach axis ``a = R e_k`` (``k`` the tool axis whose angular row is
      the one left free, ``z`` for ``"position+axis"``): ``add* = add_d +
      kv (ad_d - ad) + kp (a_d - a)``, commanded through
      ``omega'_perp = a x (add* - omega x ad)`` (from ``ad = omega x a``);
    - other selections: the rows of the full law above.

    Full task:

    Linearised about the path, with ``u = V_d - V``: ``de/dt = u + ad(V_d) e``,
    ``du/dt = -kv u - kp e``. The eigenvalues of ``ad(V_d)`` are ``0`` and
    ``+-i |omega_d|``, and the closed loop is exponentially stable for every
    ``kp, kv > 0``; its slowest rate is about ``kp kv / (kv^2 + |omega_d|^2)``,
    so choose ``kv`` well above the path's turning rate and ``kp ~ kv^2 / 4``
    (critical damping).
    """

    needs_pose = True

    def __init__(self, model: SerialRobot, path: ScrewPath, kp: float, kv: float, **options: Any) -> None:
        super().__init__(model, **options)
        self.path = check_path(path)
        self.kp = check_gain(kp, "kp")
        self.kv = check_gain(kv, "kv", allow_zero=False)

    def pose_error(self, t: float, g: ArrayLike) -> np.ndarray:
        """``log(g_d(t) g^-1)``, shape (6,): the screw from the tool pose to the desired one.

        Parameters
        ----------
        t : float
            Time, s.
        g : array_like, shape (4, 4)
            Tool pose, base frame, translation in m.

        Returns
        -------
        numpy.ndarray, shape (6,)
            Spatial screw ``(omega, v)`` with ``exp(e) g = g_d(t)``: rad, and m.
        """
        return fast.log(self.path.pose(t) @ se3.inverse(g))

    def compiled_law(self, law: np.ndarray) -> Callable[..., Any] | None:
        if not self._full:  # the reduced law's rate is evaluated in Python (see Notes)
            return super().compiled_law(law)
        return self._update_reference if _tracking_law(law, self.path, self.kp, self.kv, self.model.n) else None

    def compiled_law_tail(self) -> np.ndarray:
        """A program's header and segment rows (evaluated inside the compiled step), else nothing."""
        form = _program_form(self.path) if self._full else None
        return np.zeros(0) if form is None else form

    def _update_reference(self, t, q, qd) -> None:
        """Write ``g_d(t)``, ``V_d``, ``dV_d`` of a path without a compiled form."""
        from .._compiled import law_kernels as lk

        law, path = self._law, self.path
        law[lk.GD : lk.GD + 12] = path.pose(t)[:3].ravel()
        law[lk.VD : lk.VD + 6] = path.twist(t)
        law[lk.DVD : lk.DVD + 6] = path.twist_rate(t)

    def twist_rate(self, t: float, g: np.ndarray | None, V: np.ndarray) -> np.ndarray:
        if self._full:
            dV = self.path.twist_rate(t) + self.kv * (self.path.twist(t) - V)
            if self.kp:
                dV = dV + self.kp * self.pose_error(t, g)  # type: ignore[arg-type]  # needs_pose: g given
            return dV
        return self._reduced_twist_rate(t, g, V)

    def _reduced_twist_rate(self, t, g, V):
        gd, Vd, dVd = self.path.pose(t), self.path.twist(t), self.path.twist_rate(t)
        kp, kv = self.kp, self.kv
        angular = [i for i in self.task_rows if i < 3]
        if len(angular) == 3 or len(angular) == 1:
            dV = dVd + kv * (Vd - V)
            if kp:
                dV = dV + kp * self.pose_error(t, g)
            dw = dV[:3]
        else:
            dw = np.zeros(3)
        w, v, p, R = V[:3], V[3:], g[:3, 3], g[:3, :3]
        wd, vd, dwd, dvd, pd = Vd[:3], Vd[3:], dVd[:3], dVd[3:], gd[:3, 3]
        if len(angular) == 2:
            k = next(i for i in range(3) if i not in angular)  # the free tool axis
            a, ad = R[:, k], gd[:3, k]
            da, dad = np.cross(w, a), np.cross(wd, ad)
            ddad = np.cross(dwd, ad) + np.cross(wd, dad)
            dda = ddad + kv * (dad - da) + kp * (ad - a)
            dw = np.cross(a, dda - np.cross(w, da))
        # tool point: pd = v + w x p, pdd = dv + dw x p + w x pd
        dp, dpd = v + np.cross(w, p), vd + np.cross(wd, pd)
        ddpd = dvd + np.cross(dwd, pd) + np.cross(wd, dpd)
        ddp = ddpd + kv * (dpd - dp) + kp * (pd - p)
        dv = ddp - np.cross(w, dp) - np.cross(dw, p)
        return np.concatenate([dw, dv])
