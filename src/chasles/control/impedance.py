"""Geometric impedance along a screw path: a spring and a damper on the SE(3) error of the path.

The law makes the tool behave, about the moving pose ``g_d(t)`` of the path,
like a body of inertia ``M`` held by a spring ``K`` and a damper ``D``; the
wrench the environment applies (``w_ext``) deflects it, and the wrench the arm
applies at the tool when held off the path is ``K`` times the deflection.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from .. import caps, se3
from .._compiled import api as fast
from .._compiled import contact_layout as cl
from ..algorithms import dynamics
from ..errors import ArgumentError, ArgumentTypeError
from ..se3 import _cross  # a x b without numpy.cross (tens of us on small vectors)
from . import gains
from ._checks import check_choice, check_gain, check_path
from .base import TwistLaw
from .tank import EnergyTank

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.paths import ScrewPath

__all__ = ["ScrewImpedanceController", "check_wrench", "screw_frame_matrix"]

_NO_INERTIA = np.zeros((6, 6))  # the kernel's inv_lambda when there is no inertia to shape (not read)
_NO_WRENCH = np.zeros(6)


def screw_frame_matrix(value: Any, name: str, positive: bool = True) -> np.ndarray:
    """A 6 x 6 symmetric matrix on the screw frame's ``(rotation, translation)`` coordinates.

    Parameters
    ----------
    value : float, pair, sequence of 6 or array_like (6, 6)
        One number for all six directions; a pair ``(rotation, translation)``
        (e.g. N m/rad and N/m); six diagonal entries; or a symmetric 6 x 6 matrix.
    name : str
        The option's name, for the error message.
    positive : bool
        Whether the matrix must be positive definite (else positive semi-definite).

    Returns
    -------
    numpy.ndarray, shape (6, 6)
        The matrix.

    Raises
    ------
    ArgumentError
        If ``value`` has another shape, is not finite, not symmetric or not
        positive (semi-)definite.
    """
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentTypeError(f"{name} must be numbers, got {value!r}") from None
    if a.ndim == 0:
        a = np.full(6, float(a))
    elif a.shape == (2,):
        a = np.repeat(a, 3)
    if a.shape == (6,):
        a = np.diag(a)
    if a.shape != (6, 6) or not np.isfinite(a).all():
        raise ArgumentError(
            f"{name} must be a number, a pair (rotation, translation), 6 diagonal entries "
            f"or a 6 x 6 matrix of finite numbers, got {value!r}"
        )
    if not np.allclose(a, a.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(a).max())):
        raise ArgumentError(f"{name} must be symmetric, got {value!r}")
    smallest = float(np.linalg.eigvalsh(a)[0])
    if smallest < 0 or (positive and smallest <= 0):
        kind = "positive definite" if positive else "positive semi-definite"
        raise ArgumentError(f"{name} must be {kind} (smallest eigenvalue {smallest:g}), got {value!r}")
    return a


def check_wrench(w: ArrayLike, name: str = "wrench") -> np.ndarray:
    """A wrench ``(moment about the base origin, force)``, 6 finite numbers, as a float array.

    Parameters
    ----------
    w : array_like, shape (6,)
        N m and N.
    name : str
        Named in the error.

    Returns
    -------
    numpy.ndarray, shape (6,)

    Raises
    ------
    ArgumentError
        If ``w`` is not 6 finite numbers.
    """
    a = np.array(se3.as_real_array(w, name), dtype=float)
    if a.shape != (6,) or not np.isfinite(a).all():
        raise ArgumentError(f"{name} must be 6 finite numbers (moment N m, force N), got {w!r}")
    return a


def _adjoint_of_inverse(g: np.ndarray) -> np.ndarray:
    """``Ad(g^-1) = [[R', 0], [-R' [p], R']]`` (6, 6), written out (``g`` a checked pose or the model's)."""
    Rt = g[:3, :3].T
    Ai = np.zeros((6, 6))
    Ai[:3, :3] = Ai[3:, 3:] = Rt
    Ai[3:, :3] = -Rt @ se3.skew(g[:3, 3])
    return Ai


def _task_feedforward(path: Any, t: float, g: np.ndarray, V: np.ndarray, rows: tuple) -> np.ndarray:
    """``dV*`` (6,) whose task rows give the controlled quantities the path's acceleration (screw tracking's
    reduced feedforward): the tool point ``pdd = pdd_d`` and, for two angular rows, the axis ``add = add_d``,
    with the measured ``omega``; other angular selections take the path's ``dV_d`` rows."""
    gd, Vd, dVd = path.pose(t), path.twist(t), path.twist_rate(t)
    w, v, p, R = V[:3], V[3:], g[:3, 3], g[:3, :3]
    wd, vd, dwd, dvd, pd = Vd[:3], Vd[3:], dVd[:3], dVd[3:], gd[:3, 3]
    angular = [r for r in rows if r < 3]
    dw = dVd[:3]
    if len(angular) == 2:
        k = next(j for j in range(3) if j not in rows)  # the free tool axis
        a, ad = R[:, k], gd[:3, k]
        dad = _cross(wd, ad)
        dw = _cross(a, _cross(dwd, ad) + _cross(wd, dad) - _cross(w, _cross(w, a)))
    dp, dpd = v + _cross(w, p), vd + _cross(wd, pd)
    ddpd = dvd + _cross(dwd, pd) + _cross(wd, dpd)  # pdd = dv + dw x p + w x pd
    return np.concatenate([dw, ddpd - _cross(w, dp) - _cross(dw, p)])


class ScrewImpedanceController(TwistLaw):
    """Geometric impedance about a screw path: ``M (dV - dV_d) + D (V - V_d) + K x = w_ext``.

    The error is the path's left-invariant pose error of screw tracking, read
    as the tool's displacement from the path: ``x = log(g g_d^-1)`` (spatial,
    ``-log(g_d g^-1)``), with ``u = V - V_d`` the tool's twist relative to the
    path's. ``K``, ``D`` and ``M`` are given in the *screw frame*, the frame of
    the path's pose ``g_d(t)`` (origin at the path's tool point, axes those of
    the desired tool frame; coordinates ``(rotation, translation)``), and act in
    spatial coordinates as ``K_s = Ad(g_d)^-T K Ad(g_d)^-1`` (the same for
    ``D``, ``M``): so a translational stiffness ``k`` holds the tool point with
    ``k`` N/m along each of the path frame's axes, and a rotational one holds its
    attitude, whatever the pose in the base.

    Two forms (``inertia``):

    - ``inertia=None`` (default): the arm keeps its own task inertia, no force
      feedback. ``tau = ID(q, qd, qdd_ff) + J' w_c`` with ``qdd_ff`` the joint
      acceleration that realises the path's ``dV_d`` (the feedforward of the
      twist laws, any joint count, null-space posture) and
      ``w_c = -K_s x - D_s u``. With a perfect model the closed loop is exactly
      ``Lambda(q) (dV - dV_d) + D_s u + K_s x = w_ext``, ``Lambda = (J A^-1
      J')^-1`` the spatial task inertia (the inertia-weighted inverse makes the
      null-space motion exert no wrench at the tool).
    - ``inertia=M``: the inertia is shaped to ``M_s``, which needs the measured
      wrench (:meth:`observe_wrench`; an estimate through
      :func:`chasles.estimate.observed`):
      ``w_c = Lambda M_s^-1 (-K_s x - D_s u + w_ext) - w_ext``, so that
      ``M_s (dV - dV_d) + D_s u + K_s x = w_ext``.

    The commanded wrench ``w_c`` (spatial: moment about the base origin, force)
    is what the arm applies at the tool when it is held off the path; at rest
    on a still path its screw-frame form is ``-K eps``, ``eps = log(g_d^-1 g)``,
    and under a constant external wrench the tool settles at ``eps = K^-1 F``,
    ``F = Ad(g_d)' w_ext`` the external wrench in the screw frame.

    Reduced tasks (``task="position"``, ``"position+axis"``, ...; any joint
    count the task allows): the law acts on the task's rows of the tool-frame
    twist, ``V_T = T V`` with ``T`` those rows of ``Ad(g^-1)``, ``J_T = T J``,
    on the controlled quantities as screw tracking's reduced task does (the
    free directions do not follow ``g_d``): the tool point ``p`` and, for two
    angular rows, the axis ``a = R e_k`` (``k`` the free tool axis), in tool
    axes ``x_T = (R' (a_d x a), R' (p - p_d))``, ``u_T = (R' (a x (da -
    da_d)), R' (dp - dp_d))`` on the task's rows (other angular selections:
    the rows of ``log(g_d^-1 g)`` and ``T u``). The feedforward gives them
    the path's acceleration with the measured ``omega``; ``a_T`` is their
    error's acceleration ``(R' (a x (dda - dda_d)), R' (ddp - ddp_d))``. The
    commanded wrench is ``w_c = T' f_c`` (no component in the free
    directions), ``K_T``, ``D_T``, ``M_T`` the task's rows and columns of
    ``K``, ``D``, ``M``: ``f_c = -K_T x_T - D_T u_T`` (own inertia), or
    ``f_c = Lambda_T M_T^-1 (-K_T x_T - D_T u_T + w_ext,T) - w_ext,T``
    (shaped). With a perfect model the closed loop in the task rows is::

        Lambda_T a_T + D_T u_T + K_T x_T = w_ext,T    (M_T for Lambda_T: shaped)
        Lambda_T = (J_T A^-1 J_T')^-1,   w_ext,T = Lambda_T J_T A^-1 J' w_ext

    (``w_ext,T`` is the task rows of the tool-frame wrench when ``w_ext`` has
    none in the free directions). A reduced task's wrench step is the Python
    one; the full task's is compiled with ``method="compiled"``.

    Passivity (regulation, ``g_d`` still, ``inertia`` constant in the screw
    frame): with the storage ``E = 1/2 u' M_s u + 1/2 x' K_s x``,
    ``dE/dt = -u' D_s u + u' w_ext + r``, where ``r = (K_s x)' (dexp^-1(x) - I)
    u`` is of order ``|x|^2 |u|`` (the exponential coordinates of SE(3) are not
    flat); so near the path the map ``w_ext -> u`` is passive and with no
    contact ``E`` decreases (Lyapunov), the tool converging to the path. With
    ``inertia=None``, ``Lambda(q)`` varies and ``1/2 u' dLambda/dt u`` enters
    the balance as well; a moving path adds the spring's work on ``V_d``. Those
    terms are the non-passive part that the optional ``tank``
    (:class:`~chasles.control.tank.EnergyTank`) pays for in the shaped form:
    there the part ``w_c - (-K_s x - D_s u)`` is scaled down when it would
    draw more than the tank lends. See the theory page *Contact laws*.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, with inertias: at least as many joints as the
        task has rows (six for the full task).
    path : chasles.paths.ScrewPath
        ``pose(t)``, ``twist(t)``, ``twist_rate(t)`` of the desired motion.
    stiffness : float, pair, sequence of 6 or array_like (6, 6)
        ``K`` in the screw frame: a pair ``(N m/rad, N/m)`` (default
        :data:`chasles.control.gains.IMPEDANCE_STIFFNESS`), six diagonal
        entries, or a symmetric positive semi-definite 6 x 6 matrix.
    damping : float, pair, sequence of 6 or array_like (6, 6)
        ``D`` in the screw frame, ``(N m s/rad, N s/m)``, positive definite
        (default :data:`chasles.control.gains.IMPEDANCE_DAMPING`).
    inertia : float, pair, sequence of 6 or array_like (6, 6), optional
        ``M`` in the screw frame, ``(kg m^2, kg)``, positive definite; ``None``
        (default) keeps the arm's own task inertia.
    tank : EnergyTank or bool, optional
        The passivity guard of the non-passive part; ``True`` for
        ``EnergyTank()``.
    ls_damping : float
        The largest damping of the damped least squares near a singular
        Jacobian (``damping`` of :class:`~chasles.control.base.TaskLaw`).
    **options
        ``task``, ``gravity``, ``friction``, ``method``, ``singularity``,
        ``threshold``, ``null_space``, ``q_rest`` of
        :class:`~chasles.control.base.TwistLaw` (``task`` default by joint
        count: ``"full"`` for six or more); the inverse is the
        inertia-weighted one.

    Attributes
    ----------
    last : dict
        The last call's ``x``, ``u`` (spatial, (6,)), the commanded wrench
        ``wrench`` (6,), the measured ``measured`` (6,) or None, and ``scale``
        (the tank's factor, 1 without a tank).
    """

    needs_pose = True
    law_name = "the impedance law"
    #: Whether the law always needs the measured wrench.
    needs_wrench = False

    def __init__(
        self,
        model: SerialRobot,
        path: ScrewPath,
        stiffness: Any = gains.IMPEDANCE_STIFFNESS,
        damping: Any = gains.IMPEDANCE_DAMPING,
        *,
        inertia: Any = None,
        tank: EnergyTank | bool | None = None,
        ls_damping: float = gains.DAMPING,
        **options: Any,
    ) -> None:
        check_gain(ls_damping, "ls_damping", allow_zero=False)  # named as here (the base class calls it damping)
        super().__init__(model, damping=ls_damping, **options)
        self.path = check_path(path)
        self.stiffness = screw_frame_matrix(stiffness, "stiffness", positive=False)
        self.damping_matrix = screw_frame_matrix(damping, "damping")
        self.inertia = None if inertia is None else screw_frame_matrix(inertia, "inertia")
        self._task_gains = self._gains_on_rows(self.stiffness)
        if tank is True:
            tank = EnergyTank()
        if tank is not None and tank is not False and not isinstance(tank, EnergyTank):
            raise ArgumentTypeError(f"tank must be an EnergyTank, True or None, got {tank!r}")
        self.tank = tank or None
        self._measured: np.ndarray | None = None
        self.last: dict = {}
        # the compiled wrench step (method "compiled"): (kernel, params, state, diag), packed at the first call
        # (the full task only: a reduced task's wrench is the Python reference, _command_task)
        self._wrench_kernel = self.method == "compiled" and self._full
        self._contact: tuple | None = None

    def _state(self, q, qd):
        # The common case in a few checks (the general one costs ~10 us a call): float64 vectors of the
        # model's length within the caps (a NaN fails the comparison and goes to the general check, which names it).
        n = self.model.n
        if (
            type(q) is np.ndarray
            and type(qd) is np.ndarray
            and q.dtype == np.float64
            and qd.dtype == np.float64
            and q.shape == (n,)
            and qd.shape == (n,)
            and np.abs(q).max() <= caps.JOINT_MAX_COORDINATE
            and np.abs(qd).max() <= caps.JOINT_MAX_RATE
        ):
            return q.copy(), qd.copy()
        return super()._state(q, qd)

    def _check_inverse(self, inverse) -> str:
        return check_choice(inverse, ("dynamic",), "inverse")

    def reset(self) -> None:
        """Forget the diagnostics, the measured wrench and the tank's account, before a new run."""
        super().reset()
        self._measured = None
        self.last = {}
        self._contact = None
        if self.tank is not None:
            self.tank.reset()

    def observe_wrench(self, w: ArrayLike) -> None:
        """Take the measured external wrench for the next :meth:`torque` call.

        Parameters
        ----------
        w : array_like, shape (6,)
            The wrench the environment applies at the tool: moment about the
            base origin, N m, and force, N, base frame.
        """
        self._measured = check_wrench(w, "the measured wrench")

    # the feedforward dV_d of the path: the twist-law machinery turns it into qdd_ff and ID(q, qd, qdd_ff)
    def affine_twist_rate(self, t: float) -> Any:
        return (self.path.twist_rate(t), 0.0) if self._full else None

    def twist_rate(self, t: float, g: np.ndarray | None, V: np.ndarray) -> np.ndarray:
        if self._full:
            return self.path.twist_rate(t)
        return _task_feedforward(self.path, t, g, V, self.task_rows)  # type: ignore[arg-type]  # g: needs_pose

    def torque(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        t = self._time(t)
        q, qd = self._state(q, qd)
        g = fast.fk(self.model, q)
        J = fast.jacobian(self.model, q)
        V = J @ qd
        measured = self._measured
        if measured is None and (self.needs_wrench or self.inertia is not None):
            raise ArgumentError(
                f"{self.law_name} needs the measured external wrench: a plant with external_wrench() in a sampled "
                "loop (observe_wrench), or an estimate (chasles.estimate.observed)"
            )
        w = self.command_wrench(t, np.asarray(q), g, J, V, measured)
        tau = super().torque(t, q, qd) + J.T @ w
        return tau

    def _path_error(self, t, g, V):
        """``(gd, x, u, Ai)``: the path's pose, the spatial displacement and relative twist, ``Ad(g_d)^-1``."""
        gd = self.path.pose(t)
        Rt = gd[:3, :3].T
        inverse = np.eye(4)
        inverse[:3, :3], inverse[:3, 3] = Rt, -Rt @ gd[:3, 3]
        x = fast.log(g @ inverse)
        return gd, x, V - self.path.twist(t), _adjoint_of_inverse(gd)

    def command_wrench(
        self,
        t: float,
        q: np.ndarray,
        g: np.ndarray,
        J: np.ndarray,
        V: np.ndarray,
        measured: np.ndarray | None,
    ) -> np.ndarray:
        """The wrench ``w_c`` the arm applies at the tool (class docstring), and the tank's step.

        Parameters
        ----------
        t : float
            Time, s.
        q : numpy.ndarray, shape (n,)
            Joint coordinates, rad or m.
        g : numpy.ndarray, shape (4, 4)
            Tool pose of the model at ``q``.
        J : numpy.ndarray, shape (6, n)
            Spatial Jacobian at ``q``.
        V : numpy.ndarray, shape (6,)
            Tool spatial twist, rad/s and m/s.
        measured : numpy.ndarray, shape (6,), or None
            The measured external wrench (N m about the base origin, N).

        Returns
        -------
        numpy.ndarray, shape (6,)
            ``w_c``: moment about the base origin, N m, and force, N.
        """
        if self._wrench_kernel:
            return self._command_compiled(t, q, g, J, V, measured)
        if not self._full:
            return self._command_task(t, q, g, J, V, measured)
        gd, x, u, Ai = self._path_error(t, g, V)
        return self._command(t, q, J, V, measured, gd, x, u, Ai)

    def __getstate__(self):
        state = super().__getstate__()
        state["_contact"] = None  # the compiled kernel is found again at the next call
        return state

    def _contact_params(self) -> np.ndarray:
        """The packed ``params`` of :func:`chasles._compiled.contact_kernels.contact_wrench_one`."""
        p = np.zeros(cl.PARAMS_WIDTH)
        p[cl.STIFFNESS : cl.STIFFNESS + 36] = self.stiffness.ravel()
        p[cl.DAMPING : cl.DAMPING + 36] = self.damping_matrix.ravel()
        if self.inertia is not None:
            p[cl.INERTIA : cl.INERTIA + 36] = self.inertia.ravel()
            p[cl.HAS_INERTIA] = 1.0
        if self.tank is not None:
            p[cl.HAS_TANK] = 1.0
            p[cl.TANK_CAPACITY], p[cl.TANK_TAU] = self.tank.capacity, self.tank.time_constant
        return p

    def _contact_state_in(self, state: np.ndarray) -> None:
        """Write the tank's account into the kernel's ``state`` (the tank may have been reset or replaced)."""
        tank = self.tank
        if tank is not None:
            state[cl.TANK_E] = tank.energy
            state[cl.TANK_HAS_T] = float(tank._t is not None)
            state[cl.TANK_T] = 0.0 if tank._t is None else tank._t

    def _contact_state_out(self, t: float, state: np.ndarray, diag: np.ndarray, w, measured) -> float:
        """Read the kernel's ``state`` back into the tank (its log too) and set :attr:`last`; the tank's scale."""
        scale = 1.0
        tank = self.tank
        if tank is not None:
            scale = float(state[cl.TANK_SCALE])
            tank.energy, tank.scale = float(state[cl.TANK_E]), scale
            tank._t = float(state[cl.TANK_T])
            tank.times.append(float(t))
            tank.energies.append(tank.energy)
            tank.scales.append(scale)
        self.last = {"x": diag[:6].copy(), "u": diag[6:12].copy(), "wrench": w, "measured": measured, "scale": scale}
        return scale

    def _command_compiled(self, t, q, g, J, V, measured):
        """:meth:`command_wrench` by the compiled kernel (the same numbers as :meth:`_command`, to round-off)."""
        if self._contact is None:
            from .._compiled import contact_kernels, jit_cache

            kernel = jit_cache.compiled(contact_kernels, "contact_wrench_one")
            state = np.zeros(cl.STATE_WIDTH)
            self._contact = (kernel, self._contact_params(), state, np.empty(24))
        kernel, params, state, diag = self._contact
        self._contact_state_in(state)
        inv_lambda = _NO_INERTIA
        if self.inertia is not None:
            A = fast.mass_matrix(self.model, q)
            inv_lambda = np.ascontiguousarray(J @ np.linalg.solve(A, J.T))
        gd = np.ascontiguousarray(self.path.pose(t), dtype=float)
        Vd = np.ascontiguousarray(self.path.twist(t), dtype=float)
        has = measured is not None
        w = np.empty(6)
        kernel(gd, Vd, g, V, measured if has else _NO_WRENCH, has, inv_lambda, float(t), params, state, w, diag)
        self._contact_state_out(t, state, diag, w, measured)
        return w

    def _command(self, t, q, J, V, measured, gd, x, u, Ai):
        """:meth:`command_wrench` given the path's error (the hybrid law overrides this)."""
        K_s = Ai.T @ self.stiffness @ Ai
        D_s = Ai.T @ self.damping_matrix @ Ai
        w_pd = -K_s @ x - D_s @ u
        w_np = np.zeros(6)
        if self.inertia is not None:
            M_s = Ai.T @ self.inertia @ Ai
            A = dynamics.mass_matrix(self.model, q)
            inv_lambda = J @ np.linalg.solve(A, J.T)
            w_ext = measured if measured is not None else np.zeros(6)
            w_np = np.linalg.solve(inv_lambda, np.linalg.solve(M_s, w_pd + w_ext)) - w_ext - w_pd
        scale = 1.0
        if self.tank is not None:
            scale = self.tank.step(t, float(u @ D_s @ u), float(w_np @ V))
        w = w_pd + scale * w_np
        self.last = {"x": x, "u": u, "wrench": w, "measured": measured, "scale": scale}
        return w

    def _gains_on_rows(self, stiffness: np.ndarray) -> tuple:
        """``K_T``, ``D_T``, ``M_T`` (or None): the task rows and columns of the screw-frame matrices."""
        rows = np.ix_(self.task_rows, self.task_rows)
        M = None if self.inertia is None else self.inertia[rows]
        return stiffness[rows], self.damping_matrix[rows], M

    def _command_task(self, t, q, g, J, V, measured):
        """:meth:`command_wrench` of a reduced task: ``w_c = T' f_c`` on the task rows (class docstring)."""
        gd, x, u, _ = self._path_error(t, g, V)
        Ag = _adjoint_of_inverse(g)
        T = Ag[list(self.task_rows)]  # the task's rows of Ad(g^-1): tool frame at the tool point
        xT, uT = self._task_error(t, g, gd, T @ x, V, T @ u)
        f = self._task_wrench(t, q, Ag, J, T, T @ V, measured, xT, uT)
        w = T.T @ f
        self.last.update({"x": x, "u": u, "wrench": w, "measured": measured})
        return w

    def _task_error(self, t, g, gd, eps_rows, V, u_rows):
        """``(x_T, u_T)`` (k,) each: the controlled quantities' error and its rate in tool axes (class docstring)."""
        rows, R = self.task_rows, g[:3, :3]
        Vd = self.path.twist(t)
        e, de = eps_rows.copy(), u_rows.copy()
        p, pd, w, wd = g[:3, 3], gd[:3, 3], V[:3], Vd[:3]
        offset = R.T @ (p - pd)  # the tool point's offset from the path's, and its rate, tool axes
        rate = R.T @ (V[3:] + _cross(w, p) - Vd[3:] - _cross(wd, pd))
        angular = [i for i, r in enumerate(rows) if r < 3]
        for i, r in enumerate(rows):
            if r >= 3:
                e[i], de[i] = offset[r - 3], rate[r - 3]
        if len(angular) == 2:  # an axis: R' (a_d x a) and R' (a x (ad - ad_d)), 0 about the free axis k
            k = next(j for j in range(3) if j not in rows)
            a, ad = g[:3, k], gd[:3, k]
            tilt, turn = R.T @ _cross(ad, a), R.T @ _cross(a, _cross(w, a) - _cross(wd, ad))
            e[angular], de[angular] = tilt[[rows[i] for i in angular]], turn[[rows[i] for i in angular]]
        return e, de

    def _task_inertia_inverse(self, q, J, T):
        """``Lambda_T^-1 = J_T A^-1 J_T'`` (k, k) and ``J_T A^-1 J'`` (k, 6), ``J_T = T J``."""
        A = dynamics.mass_matrix(self.model, q)
        AiJ = np.linalg.solve(A, J.T)
        Jt = T @ J
        return Jt @ AiJ @ T.T, Jt @ AiJ

    def _task_wrench(self, t, q, Ag, J, T, VT, measured, xT, uT):
        """``f_c`` (k,), the task rows' wrench: ``-K_T x_T - D_T u_T`` (+ the shaping part), with the tank's step."""
        K, D, M = self._task_gains
        f_pd = -K @ xT - D @ uT
        f_np = np.zeros(len(xT))
        if M is not None:
            inv_lambda, coupling = self._task_inertia_inverse(q, J, T)
            w_ext = measured if measured is not None else np.zeros(6)
            f_ext = np.linalg.solve(inv_lambda, coupling @ w_ext)  # w_ext,T = J#' J' w_ext
            f_np = np.linalg.solve(inv_lambda, np.linalg.solve(M, f_pd + f_ext)) - f_ext - f_pd
        scale = 1.0
        if self.tank is not None:
            scale = self.tank.step(t, float(uT @ D @ uT), float(f_np @ VT))
        self.last = {"scale": scale}
        return f_pd + scale * f_np
