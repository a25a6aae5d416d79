"""The hybrid force/motion screw law: force along chosen directions of the screw frame, motion along the others."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import contact_layout as cl
from ..errors import ArgumentError
from . import gains
from ._checks import check_gain
from .impedance import ScrewImpedanceController

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath

__all__ = ["OUT_OF_CONTACT", "WRENCH_DIRECTIONS", "HybridScrewController"]

#: The directions of the screw frame a hybrid law may regulate in force, in wrench order
#: ``(moment, force)``: moments about the path's tool point and forces along the path frame's axes.
WRENCH_DIRECTIONS = ("moment_x", "moment_y", "moment_z", "force_x", "force_y", "force_z")

#: N (N m): the law is out of contact while every measured ``|F_app_j|`` in ``S`` is below this; the
#: integral then holds (it would wind up over the approach and overshoot the set force after the impact).
OUT_OF_CONTACT = cl.OUT_OF_CONTACT


def _directions(value) -> tuple[int, ...]:
    names = (value,) if isinstance(value, str) else tuple(value) if isinstance(value, Sequence) else None
    if not names or any(n not in WRENCH_DIRECTIONS for n in names) or len(set(names)) != len(names):
        raise ArgumentError(
            f"force_directions must be one or more distinct names of {', '.join(WRENCH_DIRECTIONS)}, got {value!r}"
        )
    return tuple(WRENCH_DIRECTIONS.index(n) for n in names)


class HybridScrewController(ScrewImpedanceController):
    """Force along chosen screw-frame directions, impedance motion along the path in the others.

    The screw frame is the path's pose ``g_d(t)`` (see
    :class:`~chasles.control.impedance.ScrewImpedanceController`). In the
    directions ``S`` of ``force_directions`` (e.g. ``"force_z"``, the tool axis
    of a nut or a tap, the surface normal for polishing; ``"moment_z"``, the
    moment about it) the law regulates the wrench the tool applies to the
    environment, ``F_app = -Ad(g_d)' w_ext`` (screw-frame components), to the
    set values ``force``; in the others it is the impedance law (spring ``K``
    and damper ``D`` on the path's pose error), so the rotation about the axis
    and the tangential motion follow the path. In screw-frame coordinates
    (``eps = Ad(g_d)^-1 x``, ``u_b = Ad(g_d)^-1 u``), the commanded wrench is::

        F_c = -P K P eps - D u_b + P (F_d + kf e + ki z),   e = F_d - F_app,
        dz/dt = e   (rows of S; |ki z_j| <= integral_limit: clamped, anti-windup)

    ``P`` the selection of ``S`` (its complement ``P'`` keeps the stiffness
    rows and columns of the motion directions), and ``tau = ID(q, qd, qdd_ff) +
    J' Ad(g_d)^-T F_c`` with the path's feedforward as the impedance law's.

    At rest in contact the arm's wrench balances the environment's, ``F_c =
    F_app``, and in the rows of ``S`` the integral makes ``e = 0``: the force
    converges to ``F_d`` (rate about ``ki / (1 + kf)``; with the arm's task
    inertia ``Lambda``, contact stiffness ``k_c`` and damping ``d`` on the axis
    the loop ``Lambda p'' + d p' + (1 + kf) k_c p = (1 + kf) F_d + ki z`` is
    stable for ``ki < d (1 + kf) / Lambda``, a Routh bound). Out of contact
    ``F_app = 0`` and the set force drives the tool along ``S`` at about
    ``F_d (1 + kf) / d`` until it touches; the integral holds while every
    ``|F_app_j|`` is below :data:`OUT_OF_CONTACT` (and is clamped).

    Reduced tasks (``task=``, as the impedance law's): the same law on the
    task's rows of the tool frame at the tool point (``T`` the rows of
    ``Ad(g^-1)``; ``x_T``, ``u_T``, ``a_T`` the impedance law's):
    ``f_c = -P'K_T P' x_T - D_T u_T + P (F_d + kf e + ki z)``,
    ``w_c = T' f_c``, ``F_app = -(Ad(g)' w_ext)_S``; the closed loop in the
    task rows is ``Lambda_T a_T = f_c + w_ext,T``. Every
    direction of ``S`` must be in the task (a free direction exerts no
    wrench); its measured wrench is not fed back.

    The force part ``P (F_d + kf e + ki z)`` is the non-passive part: with a
    ``tank`` it is scaled by the tank's factor (and the integral holds while
    the factor is below 1), so a stiff contact cannot be pumped with energy the
    damper has not dissipated.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, with inertias: at least as many joints as the
        task has rows.
    path : chasles.paths.ScrewPath
        The desired motion (its pose sets the screw frame).
    force_directions : str or sequence of str
        Names of :data:`WRENCH_DIRECTIONS` regulated in force (default
        ``"force_z"``), each in the task's rows (``"force_z"`` is
        ``"v_z"``'s dual, ``"moment_z"`` ``"omega_z"``'s).
    force : float or sequence of float
        The set wrench the tool applies in those directions, N (or N m), one
        value or one per direction (default 10 N).
    stiffness : float, pair, sequence of 6 or array_like (6, 6)
        ``K`` in the screw frame, ``(N m/rad, N/m)``; its rows and columns of
        ``S`` are not used.
    damping : float, pair, sequence of 6 or array_like (6, 6)
        ``D`` in the screw frame, ``(N m s/rad, N s/m)``, positive definite:
        it damps the force directions too.
    kf : float
        Proportional gain on the force error, dimensionless (default
        :data:`chasles.control.gains.FORCE_KP`).
    ki : float
        Integral gain, 1/s (default :data:`chasles.control.gains.FORCE_KI`).
    integral_limit : float
        The clamp on each ``|ki z_j|``, N or N m (default
        :data:`chasles.control.gains.FORCE_INTEGRAL_LIMIT`).
    **options
        ``tank``, ``ls_damping`` and the twist-law options of
        :class:`~chasles.control.impedance.ScrewImpedanceController` (no
        ``inertia``: the arm keeps its own task inertia).

    Attributes
    ----------
    integral : numpy.ndarray, shape (len(S),)
        ``z``, N s (N m s).
    last : dict
        As the impedance law's, plus ``applied`` (``F_app`` in ``S``, N) and
        ``error`` (``e``, N).
    """

    law_name = "the hybrid screw law"
    needs_wrench = True

    def __init__(
        self,
        model: SerialRobot,
        path: ScrewPath,
        force_directions: str | Sequence[str] = "force_z",
        force: float | ArrayLike = 10.0,
        stiffness: Any = gains.IMPEDANCE_STIFFNESS,
        damping: Any = gains.IMPEDANCE_DAMPING,
        *,
        kf: float = gains.FORCE_KP,
        ki: float = gains.FORCE_KI,
        integral_limit: float = gains.FORCE_INTEGRAL_LIMIT,
        **options: Any,
    ) -> None:
        if options.get("inertia") is not None:
            raise ArgumentError(f"{self.law_name} keeps the arm's own task inertia: inertia must be None")
        options.pop("inertia", None)
        super().__init__(model, path, stiffness, damping, **options)
        self.rows = _directions(force_directions)
        outside = [WRENCH_DIRECTIONS[r] for r in self.rows if r not in self.task_rows]
        if outside:
            raise ArgumentError(
                f"force_directions {outside} are not in the task {self.controlled_directions} of {self.law_name}: "
                "a free direction exerts no wrench"
            )
        self.force_directions = tuple(WRENCH_DIRECTIONS[i] for i in self.rows)
        f = np.array(se3.as_real_array(force, "force"), dtype=float).ravel()
        if f.size == 1:
            f = np.repeat(f, len(self.rows))
        if f.shape != (len(self.rows),) or not np.isfinite(f).all():
            raise ArgumentError(f"force must be finite numbers, one or one per direction, got {force!r}")
        self.force = f.copy()
        self.kf = check_gain(kf, "kf")
        self.ki = check_gain(ki, "ki")
        self.integral_limit = check_gain(integral_limit, "integral_limit")
        motion = np.ones(6)
        motion[list(self.rows)] = 0.0
        self._motion_stiffness = self.stiffness * np.outer(motion, motion)
        self._task_gains = self._gains_on_rows(self._motion_stiffness)
        self._force_in_task = [self.task_rows.index(r) for r in self.rows]
        self.integral = np.zeros(len(self.rows))
        self._t_previous: float | None = None

    @property
    def force_setpoint(self) -> float | None:
        """The set force along the screw frame's z axis (``"force_z"``), N; None if not regulated.

        The contact metrics read it (``force_setpoint_N``): the axial (or
        normal) force error of a run is taken against it.
        """
        if "force_z" not in self.force_directions:
            return None
        return float(self.force[self.force_directions.index("force_z")])

    def reset(self) -> None:
        """Forget the integral, the measured wrench and the tank's account, before a new run."""
        super().reset()
        self.integral = np.zeros(len(self.rows))
        self._t_previous = None

    def _contact_params(self) -> np.ndarray:
        p = super()._contact_params()
        p[cl.STIFFNESS : cl.STIFFNESS + 36] = self._motion_stiffness.ravel()
        p[cl.HYBRID], p[cl.KF], p[cl.KI] = 1.0, self.kf, self.ki
        p[cl.INTEGRAL_BOUND] = self.integral_limit / self.ki if self.ki > 0 else np.inf
        for row, value in zip(self.rows, self.force, strict=True):
            p[cl.SELECT + row], p[cl.FORCE + row] = 1.0, value
        return p

    def _contact_state_in(self, state: np.ndarray) -> None:
        super()._contact_state_in(state)
        state[cl.Z : cl.Z + 6] = 0.0
        state[[cl.Z + r for r in self.rows]] = self.integral
        state[cl.T_HAS] = float(self._t_previous is not None)
        state[cl.T_PREV] = 0.0 if self._t_previous is None else self._t_previous

    def _contact_state_out(self, t: float, state: np.ndarray, diag: np.ndarray, w, measured) -> float:
        scale = super()._contact_state_out(t, state, diag, w, measured)
        rows = list(self.rows)
        self.integral = state[[cl.Z + r for r in rows]]
        self._t_previous = float(state[cl.T_PREV]) if state[cl.T_HAS] else None
        self.last["applied"] = diag[12:18][rows]
        self.last["error"] = diag[18:24][rows]
        return scale

    def _step_time(self, t: float) -> float:
        """The time since the last call, s (0 at the first call or when ``t`` does not advance)."""
        dt = 0.0 if self._t_previous is None or not t > self._t_previous else t - self._t_previous
        if self._t_previous is None or t > self._t_previous:
            self._t_previous = t
        return dt

    def _integrate(self, dt: float, applied: np.ndarray, error: np.ndarray, scale: float) -> None:
        """The integral's step: held while the tank scales or out of contact, clamped to ``integral_limit``."""
        touching = bool(np.any(np.abs(applied) >= OUT_OF_CONTACT))
        if dt > 0 and scale == 1.0 and touching:
            z = self.integral + dt * error
            if self.ki > 0:
                bound = self.integral_limit / self.ki
                z = np.clip(z, -bound, bound)
            self.integral = z

    def _task_wrench(self, t, q, Ag, J, T, VT, measured, xT, uT):
        """``F_c`` on a reduced task's rows (class docstring, in the tool frame), with the tank's and integral's step."""
        applied = -np.linalg.solve(Ag.T, measured)[list(self.rows)]  # Ad(g)' w: the tool-frame wrench, in S
        error = self.force - applied
        dt = self._step_time(t)
        K, D, _ = self._task_gains
        f_pd = -K @ xT - D @ uT
        f_np = np.zeros(len(xT))
        f_np[self._force_in_task] = self.force + self.kf * error + self.ki * self.integral
        scale = 1.0
        if self.tank is not None:
            scale = self.tank.step(t, float(uT @ D @ uT), float(f_np @ VT))
        self._integrate(dt, applied, error, scale)
        self.last = {"scale": scale, "applied": applied, "error": error}
        return f_pd + scale * f_np

    def _command(self, t, q, J, V, measured, gd, x, u, Ai):
        """The commanded wrench of the class docstring (spatial), with the tank's and the integral's step."""
        eps, ub = Ai @ x, Ai @ u
        rows = list(self.rows)
        applied = -np.linalg.solve(Ai.T, measured)[rows]  # Ad(g_d)' w: the wrench in the screw frame
        error = self.force - applied
        dt = self._step_time(t)
        F_pd = -self._motion_stiffness @ eps - self.damping_matrix @ ub
        F_np = np.zeros(6)
        F_np[rows] = self.force + self.kf * error + self.ki * self.integral
        scale = 1.0
        if self.tank is not None:
            scale = self.tank.step(t, float(ub @ self.damping_matrix @ ub), float((Ai.T @ F_np) @ V))
        self._integrate(dt, applied, error, scale)
        w = Ai.T @ (F_pd + scale * F_np)
        self.last = {"x": x, "u": u, "wrench": w, "measured": measured, "scale": scale, "applied": applied}
        self.last["error"] = error
        return w
