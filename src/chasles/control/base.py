"""The controller protocol and the one torque computation every twist law shares.

A twist law commands a rate of change ``dV*/dt`` of the tool's spatial twist.
Its torque is the model's inverse dynamics at a joint acceleration that
realises it, ``tau = ID(q, qd, qdd*)``.

Six joints, full task (the paper's case)::

    qdd* = J^-1 (dV*/dt - Jdot qd)

(O(n) recursive Newton-Euler plus one solve: the ``"compiled"`` method with
the kernels of :mod:`chasles.fast`, the ``"numpy"`` method with the
readable ones), or, the same number written as in the paper (the ``"tensor"``
method)::

    tau = B[qd, qd] + C + friction + A (J^-1 dV*/dt - Gamma[qd, qd])

Any number of joints, any task (:mod:`chasles.control.task`): with ``T`` the
k x 6 map to the controlled rows (``T = I`` for the full task, else the
selected rows of ``Ad(g^-1)``: the tool-frame twist at the tool point),
``J_t = T J`` (k x n, k <= n)::

    qdd* = J# T (dV*/dt - Jdot qd) + N qdd0,    N = I - J# J_t
    J#   = A^-1 J_t' (J_t A^-1 J_t')^-1          (inverse="dynamic", default)
    J#   = J_t' (J_t J_t')^-1                    (inverse="pseudo")

Why the task loop is unaffected by the null-space term: ``J_t J# = I`` and
hence ``J_t N = J_t - J_t J# J_t = 0``, so ``T (J qdd* + Jdot qd) =
T dV*/dt`` whatever ``qdd0`` is; with a perfect model the closed loop is
``T dV/dt = T dV*/dt`` exactly (``dV/dt = dV*/dt`` for the full task). With
the inertia-weighted ``J#`` the null-space motion is moreover *dynamically*
consistent: the torque it needs, ``A N qdd0``, lies in the null space of
``J#'`` (``J#' A N = 0``), so it exerts no force on the tool. For ``n = 6``
with the full task ``J#`` is ``J^-1`` and ``N = 0``, and the six-joint
kernel above is used unchanged. ``"tensor"`` for any other case evaluates
``B[qd, qd] + C + friction + A qdd*`` (the Christoffel form needs ``J^-1``).

Singularities: ``sigma_min`` is the smallest singular value of ``J_t`` (the
6 x n ``J`` for the full task), compared with
:data:`chasles.geometry.SINGULAR_THRESHOLD`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from .. import se3
from .._compiled import api as fast
from .._compiled.layout import at
from .._docstrings import fill
from ..algorithms import dynamics, geometry
from ..algorithms.geometry import SINGULAR_THRESHOLD
from ..algorithms.task import INVERSES, TASK_COMPONENTS, TASKS, start_velocity, task_map, task_rows
from ..errors import ArgumentError, SingularConfigurationError
from ..model.robot import METHODS as MODEL_METHODS
from ..model.robot import SerialRobot
from . import gains
from ._checks import check_choice, check_gain, check_law_state, check_law_time, check_model, refuse_nonfinite_torque
from .limits import DEFAULT_PERIOD, LimitsLog, check_limits, compiled_step, constrained_step
from .posture import Posture, check_null_space

__all__ = [
    "METHODS",
    "SINGULARITY_MODES",
    "SINGULAR_THRESHOLD",
    "Controller",
    "Diagnostics",
    "TaskLaw",
    "TwistLaw",
]

#: How a twist law computes its torque: the model's methods (:data:`chasles.model.robot.METHODS`),
#: ``"compiled"`` (the kernels of :mod:`chasles.fast`, the default) and ``"numpy"`` (the same steps
#: with the readable numpy functions), plus ``"tensor"`` (the paper's ``A``, ``B``, ``C``, ``Gamma`` form).
METHODS = (*MODEL_METHODS, "tensor")
#: What a twist law does near a singular Jacobian.
SINGULARITY_MODES = ("raise", "damped")


@runtime_checkable
class Controller(Protocol):
    """The protocol of every controller: ``torque(t, q, qd) -> tau`` and ``reset()``."""

    model: SerialRobot

    @fill
    def torque(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Joint torques for the measured state at time ``t``.

        %(params_t)s
        q : array_like, shape (n,)
            Measured joint coordinates, rad or m.
        qd : array_like, shape (n,)
            Measured joint rates, rad/s or m/s.

        %(returns_torques)s

        Raises
        ------
        SingularConfigurationError
            For a law on the tool's twist with ``singularity="raise"``, when
            the smallest singular value of the controlled rows of ``J(q)`` is
            below its ``threshold``.
        ValueError
            If ``t``, ``q`` or ``qd`` is not finite or has the wrong shape.
        """
        ...

    def reset(self) -> None:
        """Forget any state kept between calls, before a new run."""
        ...


class Diagnostics:
    """What a controller saw, updated on every ``torque`` call.

    The counts live in a small float array that the compiled control step
    updates in place (no Python work per step).

    Attributes
    ----------
    steps : int
        Calls of ``torque`` since the last ``reset``.
    sigma_min : float
        Smallest singular value of the controlled rows ``J_t`` (``J`` for the
        full task) at the last call.
    lowest_sigma_min : float
        The lowest seen since ``reset``.
    damped_steps : int
        Calls that used damped least squares (``singularity="damped"``).
    """

    def __init__(self) -> None:
        # (steps, sigma_min, lowest, damped steps, last sigma seen): chasles._law_kernels' D_* slots
        self.counts = np.array([0.0, np.nan, np.inf, 0.0, np.nan])

    # the counts as the Attributes above, read from their D_* slots
    steps = property(lambda self: int(self.counts[0]))
    sigma_min = property(lambda self: float(self.counts[1]))
    lowest_sigma_min = property(lambda self: float(self.counts[2]))
    damped_steps = property(lambda self: int(self.counts[3]))

    def __repr__(self):
        return (
            f"Diagnostics(steps={self.steps}, sigma_min={self.sigma_min}, "
            f"lowest_sigma_min={self.lowest_sigma_min}, damped_steps={self.damped_steps})"
        )

    def record(self, sigma: float, damped: bool) -> None:
        """Count one ``torque`` call.

        Parameters
        ----------
        sigma : float
            Smallest singular value of ``J`` at that call.
        damped : bool
            Whether the call used damped least squares.
        """
        c = self.counts
        sigma = float(sigma)
        c[0] += 1
        c[1] = c[4] = sigma
        c[2] = min(c[2], sigma)
        c[3] += bool(damped)


class TaskLaw(Controller):
    """What every law on the tool's task rows shares: model, task, null space, singularities, diagnostics.

    The base of :class:`TwistLaw` (the laws that command ``dV*/dt``) and of
    :class:`~chasles.control.adaptive.AdaptiveScrewTrackingController`: the
    checks of the model and of the options below, the controlled rows and
    their task map (:mod:`chasles.algorithms.task`), a start velocity matched
    to a path (:meth:`joint_velocity`), the null-space secondary task, the
    singularity test and its damped least squares, :attr:`diagnostics` and
    :meth:`reset`.

    Parameters
    ----------
    model : SerialRobot
        The controller's model of the robot, any number of joints, with inertias.
    gravity : array_like, shape (3,)
        The gravity the model assumes, m/s^2, base frame.
    friction : bool
        Cancel the model's friction, for the period the torque is held
        (:func:`chasles.dynamics.held_friction_torque`): the time since the previous call, once two
        consecutive calls are that far apart (to 0.1 %: sampled control); otherwise (the first two calls,
        or a law evaluated inside an integrator, ``control_period=None``) the friction at ``qd``.
    method : str
        How the torque is computed, one of the class's :attr:`methods`
        (:data:`METHODS` for a twist law; they agree to round-off):
        ``"compiled"`` (default), ``"numpy"``, ``"tensor"``.
    singularity : {"raise", "damped"}
        Below ``threshold``: raise :class:`~chasles.SingularConfigurationError`,
        or solve by damped least squares with damping
        ``damping * sqrt(1 - (sigma_min / threshold)^2)`` (zero at the
        threshold, so the law is continuous) and count it in
        :attr:`diagnostics`.
    threshold : float
        Singular-value threshold, default
        :data:`chasles.geometry.SINGULAR_THRESHOLD`.
    damping : float
        Largest damping of the damped mode (default
        :data:`chasles.control.gains.DAMPING`).
    task : str or sequence, optional
        The tool directions controlled (:mod:`chasles.control.task`):
        ``"full"`` (default for ``n >= 6``), ``"position"``,
        ``"position+axis"`` (default for ``n = 5``; ``"position"`` for 3 or 4
        joints), or a sequence of names of
        :data:`~chasles.control.task.TASK_COMPONENTS`. At most ``n`` rows.
    inverse : {"dynamic", "pseudo"}
        Generalised inverse of the controlled rows when joints are left over:
        inertia-weighted ``A^-1 J' (J A^-1 J')^-1`` (default) or the plain
        pseudo-inverse ``J' (J J')^-1``.
    null_space : "posture", "none", Posture or callable
        The secondary task ``qdd0`` (rad/s^2) projected by ``N = I - J# J_t``
        when ``n`` exceeds the number of controlled rows:
        ``"posture"`` (default) a :class:`~chasles.control.task.Posture`
        spring (``kp = 25 1/s^2``, ``kd = 10 1/s``) toward ``q_rest``;
        ``"none"``: zero; or a callable ``qdd0(t, q, qd) -> (n,)``. Not called
        when nothing is left over.
    q_rest : array_like, shape (n,), optional
        The posture of ``null_space="posture"`` (default: the configuration
        at the first ``torque`` call after ``reset``).
    limits : None, "robot" or Limits
        Limits kept inside each control step (:mod:`chasles.control.limits`): ``None`` (default,
        the unconstrained step), ``"robot"`` (the robot's position, velocity and torque limits with
        the default margins) or a :class:`~chasles.control.Limits`. Needs ``method="compiled"``.

    Attributes
    ----------
    task_rows : tuple of int
        The controlled rows, indices into
        :data:`~chasles.control.task.TASK_COMPONENTS`.
    controlled_directions, free_directions : tuple of str
        Names of the controlled and of the uncontrolled tool-frame directions.
    redundancy : int
        ``n - k``: joint directions left to the null-space task.
    diagnostics : Diagnostics
        What the law saw since the last :meth:`reset`.
    limits_log : LimitsLog
        What the limits did since the last :meth:`reset` (``None`` without limits).
    """

    #: Whether the law needs the tool pose ``g``.
    needs_pose = False
    #: Named in the singularity error message.
    law_name = "twist law"
    #: The values ``method`` may take.
    methods: tuple[str, ...] = METHODS

    def __init__(
        self,
        model: SerialRobot,
        *,
        gravity: ArrayLike = dynamics.GRAVITY,
        friction: bool = True,
        method: str = "compiled",
        singularity: str = "raise",
        threshold: float = SINGULAR_THRESHOLD,
        damping: float = gains.DAMPING,
        task: str | Sequence[Any] | None = None,
        inverse: str = "dynamic",
        null_space: str | Posture | Callable[..., Any] = "posture",
        q_rest: ArrayLike | None = None,
        limits: Any = None,
    ) -> None:
        self.model = check_model(model)
        self.gravity = dynamics._check_gravity(gravity)
        self.friction = bool(friction)
        self.method = check_choice(method, self.methods, "method")
        self.singularity = check_choice(singularity, SINGULARITY_MODES, "singularity")
        self.inverse = self._check_inverse(inverse)
        self.threshold = check_gain(threshold, "threshold", allow_zero=False)
        self.damping = check_gain(damping, "damping", allow_zero=False)
        n = self.model.n
        self.task_rows = task_rows(task, n)
        self.task = next((name for name, r in TASKS.items() if r == self.task_rows), self.task_rows)
        self.controlled_directions = tuple(TASK_COMPONENTS[i] for i in self.task_rows)
        self.free_directions = tuple(c for i, c in enumerate(TASK_COMPONENTS) if i not in self.task_rows)
        self.redundancy = n - len(self.task_rows)
        if q_rest is not None:
            if not (isinstance(null_space, str) and null_space == "posture"):
                raise ArgumentError("q_rest applies to null_space='posture' only; give a Posture(q_rest=...) instead")
            null_space = Posture(q_rest=q_rest)
        self.null_space = self._null_task(null_space)
        # The paper's case: six joints, six rows; the six-joint kernel, unchanged.
        self._square = n == 6 and len(self.task_rows) == 6
        self._full = len(self.task_rows) == 6
        self._rows = np.array(self.task_rows, dtype=np.int64)
        self._zero = np.zeros(n)
        self._n = n
        self.diagnostics = Diagnostics()
        self.limits = check_limits(limits, self.model)
        if self.limits is not None and self.method != "compiled":
            raise ArgumentError(f"limits need method='compiled', got method={self.method!r}")
        self.limits_log = None if self.limits is None else LimitsLog()
        self._limit_t = None  # the previous limited step's time (the measured control period)

    def _check_inverse(self, inverse) -> str:
        """The ``inverse`` option, checked (a law that offers fewer inverses overrides this)."""
        return check_choice(inverse, INVERSES, "inverse")

    def _null_task(self, null_space):
        """The ``null_space`` option as the law uses it (a law with another kind of secondary task overrides this)."""
        return check_null_space(null_space, self.model)

    def reset(self) -> None:
        """Forget the diagnostics and a measured rest posture, before a new run."""
        self.diagnostics = Diagnostics()
        self.limits_log = None if getattr(self, "limits", None) is None else LimitsLog()
        self._limit_t, self._limit_h = None, 0.0
        # the previous call's time, the interval before it and the held period (for the friction)
        self._held = (None, 0.0, 0.0)
        if getattr(self, "_law", None) is not None:
            from .._compiled import law_kernels as lk

            self._law[lk.HOLD_SET] = 0.0  # type: ignore[attr-defined]  # a TaskLaw's, checked above
        reset = getattr(self.null_space, "reset", None)
        if callable(reset):
            reset()

    def task_map(self, g: ArrayLike) -> np.ndarray:
        """``T`` of this law's :attr:`task_rows` at the tool pose ``g``: :func:`chasles.algorithms.task.task_map`.

        Parameters
        ----------
        g : array_like, shape (4, 4)
            Tool pose of the model.

        Returns
        -------
        numpy.ndarray, shape (k, 6)
            ``task_map(self.task_rows, g)``: the identity for the full task,
            else the controlled rows of ``Ad(g^-1)``.
        """
        return task_map(self.task_rows, g)

    def joint_velocity(self, q: ArrayLike, V: ArrayLike) -> np.ndarray:
        """Joint rates that give the tool the twist ``V`` in the controlled rows: ``qd = J# T V``.

        A start state matched to a path (``V = path.twist(0)``) begins a run
        without the transient of a start from rest.

        Parameters
        ----------
        q : array_like, shape (n,)
            Joint coordinates, rad or m.
        V : array_like, shape (6,)
            Spatial twist ``(omega, v)``, rad/s and m/s.

        Returns
        -------
        numpy.ndarray, shape (n,)
            ``J^-1 V`` on six joints with the full task, else the solution
            with the smallest ``qd' W qd`` (``W`` the mass matrix for
            ``inverse="dynamic"``, else ``I``), rad/s (m/s).

        Raises
        ------
        ValueError
            If ``q`` or ``V`` is malformed.
        SingularConfigurationError
            If the controlled rows of the Jacobian are near-singular at ``q``
            (smallest singular value below ``threshold``).
        """
        q = self.model.check_configuration(q)
        weight = dynamics.mass_matrix(self.model, q) if self.inverse == "dynamic" and not self._square else None
        return start_velocity(
            self.model, q, V, self.task_rows, self.threshold, weight, f"{type(self).__name__}.joint_velocity"
        )

    def _state(self, q, qd):
        """``(q, qd)`` as writable float64 copies, shape ``(n,)``, within their bounds, else the error naming them."""
        return check_law_state(self.model, q, qd)

    @staticmethod
    def _time(t) -> float:
        """``t`` as a finite float within ``caps.CONTROL_MAX_TIME``, else the error that names it."""
        return check_law_time(t)

    def _refuse_overflow(self, code, t, q, qd) -> None:
        """Raise the :class:`~chasles.errors.NonfiniteResultError` of a compiled step that returned ``OVERFLOW``."""
        from .._compiled import law_layout

        if code == law_layout.OVERFLOW:
            refuse_nonfinite_torque(self.law_name, t, q, qd)

    def _check_singular(self, q, sigma):
        if self.singularity == "raise":
            rows = "" if self._full else f" (rows {self.controlled_directions} of the tool-frame twist)"
            raise SingularConfigurationError(
                f"{self.law_name}: the Jacobian{rows} of {self.model.name!r} is near-singular at "
                f"q = {np.round(q, 6).tolist()}: smallest singular value {sigma:.3g} < threshold "
                f"{self.threshold:.3g} (pass singularity='damped' to continue with damped least squares)",
                sigma_min=sigma,
                q=q,
            )

    def _damping2(self, q, sigma: float) -> float:
        """The damped least squares' ``lambda^2`` at ``sigma_min`` (0 at or above the threshold); raises there."""
        if not sigma < self.threshold:
            return 0.0
        self._check_singular(q, sigma)
        return self.damping**2 * (1.0 - (sigma / self.threshold) ** 2)


class TwistLaw(TaskLaw):
    """Base of every controller that commands ``dV*/dt`` (see the module docstring).

    Its parameters and attributes are those of :class:`TaskLaw`, with
    ``method`` one of :data:`METHODS` (``"compiled"``, the default,
    ``"numpy"`` or ``"tensor"``). A subclass writes :meth:`twist_rate` (and,
    for the compiled step, :meth:`affine_twist_rate` or :meth:`compiled_law`).

    :meth:`torque` is ``ID(q, qd, qdd*)`` of the model. With
    ``method="compiled"`` the whole step (kinematics, the law's ``dV*/dt``,
    the solve, Newton-Euler, the singular-value check and
    :attr:`diagnostics`) is one compiled call; the law's parameters are
    packed at the first call after construction or :meth:`reset`.
    """

    _law: Any = None  # the compiled step's packed law (a float array), made at the first torque call
    _convert = False  # convert q, qd before the compiled call (set when numba refused their types)
    _limits_only = False  # limits and no other per-call hook: torque() goes straight to their step

    def reset(self) -> None:
        """Forget the diagnostics and a measured rest posture; repack the law at the next call."""
        super().reset()
        self._law, self._limits_only = None, False

    @fill
    def twist_rate(self, t: float, g: np.ndarray | None, V: np.ndarray) -> np.ndarray:
        """The commanded ``dV*/dt`` (6,) at time ``t``, tool pose ``g``, twist ``V``.

        %(params_t)s
        g : numpy.ndarray, shape (4, 4), or None
            Tool pose of the model at the measured ``q``; ``None`` when the law
            does not need it (class attribute ``needs_pose`` false).
        V : numpy.ndarray, shape (6,)
            Tool spatial twist ``J(q) qd``, ``(omega, v)``, rad/s and m/s.

        Returns
        -------
        numpy.ndarray, shape (6,)
            Commanded rate of the spatial twist, rad/s^2 and m/s^2.
        """
        raise NotImplementedError

    @fill
    def affine_twist_rate(self, t: float) -> Any:
        """``(r, k)`` with ``dV*/dt = r - k V`` if the law is affine in ``V`` alone, else ``None``.

        The compiled path then forms ``V`` inside the kernel, in one call.

        %(params_t)s

        Returns
        -------
        tuple of (numpy.ndarray, float), or None
            ``r``, shape (6,), rad/s^2 and m/s^2, and the gain ``k``, 1/s;
            ``None`` for a law that needs the pose or is not affine in ``V``.
        """
        return None

    def _qdd0(self, t, q, qd) -> np.ndarray:
        if self.redundancy == 0 or self.null_space is None:
            return self._zero
        x = self.null_space(t, q, qd)
        if type(x) is not np.ndarray or x.dtype != np.float64:
            x = np.array(x, dtype=float)
        if x.shape != (self.model.n,) or not np.isfinite(x).all():
            raise ArgumentError(
                f"the null-space task must return {self.model.n} finite joint accelerations, got {x.tolist()}"
            )
        return x

    # ------------------------------------------------------------ compiled step
    def compiled_law(self, law: np.ndarray) -> Callable[..., Any] | None:
        """Write the law's own block of the compiled step's ``law`` array; return its per-call update.

        Subclasses with a closed form override this (see
        :mod:`chasles._law_kernels` for the layout). The default evaluates
        :meth:`affine_twist_rate` or :meth:`twist_rate` in Python on every
        call and hands the rate to the compiled step.

        Parameters
        ----------
        law : numpy.ndarray
            The array being packed, header already written.

        Returns
        -------
        callable or None
            ``update(t, q, qd)``, run before each compiled step to write what
            changes with time into ``self._law`` (``None`` when nothing does).
            A bound method, not a closure: a copied or unpickled controller
            then updates its own array.
        """
        from .._compiled import law_kernels as lk

        law[lk.KIND] = lk.AFFINE
        return self._update_rate

    def compiled_law_tail(self) -> np.ndarray:
        """What the compiled step's ``law`` array carries after the law's own slots (default nothing).

        A law that follows a program packs the program there (see :meth:`compiled_law`).

        Returns
        -------
        numpy.ndarray, shape (m,)
            Appended to the ``law`` array before :meth:`compiled_law` writes its block.
        """
        return np.zeros(0)

    def _update_rate(self, t, q, qd) -> None:
        """Write the law's ``dV*/dt`` evaluated in Python (``r0``; gain 0 unless affine)."""
        from .._compiled import law_kernels as lk

        law = self._law
        affine = self.affine_twist_rate(t)
        if affine is None:
            q, qd = self._state(q, qd)
            g = fast.fk(self.model, q) if (self.needs_pose or not self._full) else None
            law[lk.R0 : lk.R0 + 6] = self.twist_rate(t, g, fast.jacobian(self.model, q) @ qd)
            law[lk.GAIN] = 0.0
        else:
            law[lk.R0 : lk.R0 + 6], law[lk.GAIN] = affine

    def _update_null(self, t, q, qd) -> None:
        """Write the null-space acceleration of a task the step does not compute."""
        from .._compiled import law_kernels as lk

        n = self._n
        q, qd = self._state(q, qd)
        qdd0 = at(lk.QDD0, n)
        self._law[qdd0 : qdd0 + n] = self._qdd0(t, q, qd)

    def _update_rate_and_null(self, t, q, qd) -> None:
        self._rate_update(t, q, qd)
        self._update_null(t, q, qd)

    def __getstate__(self):
        # The compiled entry point is found again on unpickling or copying (see __setstate__).
        state = self.__dict__.copy()
        state.pop("_fast", None)
        state.pop("_step", None)
        state.pop("_step_qdd", None)
        state.pop("_limits_hold", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self.__dict__.get("_law") is not None:
            self._step = self._step_kernel()
            self._fast = (self._step, self._links, self._home, self._law, self.diagnostics.counts, self._n)
            if self.__dict__.get("limits") is not None:
                from .._compiled import limit_kernels

                # the step in parts, for arrays limited_step refuses: compiled on first use
                self._step_qdd, self._limits_hold = limit_kernels.law_step_qdd, limit_kernels.limits_hold

    def _step_kernel(self):
        """The compiled step of this law: the six-joint full-task one (which does not compile the reduced
        task's solve nor the programs' kernels) when it applies."""
        from .._compiled import law_layout

        square = self._square and int(self._law[law_layout.KIND]) != law_layout.PROGRAM
        kernels = fast._k_law(square)
        return getattr(kernels, kernels.step_kernel_name(square))

    def _compile(self) -> None:
        """Pack the law for :func:`chasles._law_kernels.law_step_one` (at the first ``torque`` call)."""
        from .._compiled import law_kernels as lk

        model = self.model
        n = model.n
        p = fast._packed(model)
        tail = self.compiled_law_tail()
        law = np.zeros(lk.law_width(n) + len(tail))
        law[lk.law_width(n) :] = tail
        law[lk.GRAVITY : lk.GRAVITY + 3] = self.gravity
        law[lk.FRICTION] = float(self.friction)
        law[lk.THRESHOLD] = self.threshold
        law[lk.DAMPING] = self.damping
        law[lk.DAMPED_MODE] = float(self.singularity == "damped")
        law[lk.SQUARE] = float(self._square)
        law[lk.TOOL_FRAME] = float(not self._full)
        law[lk.WEIGHTED] = float(self.inverse == "dynamic")
        law[lk.N_ROWS] = len(self.task_rows)
        law[lk.ROWS : lk.ROWS + len(self.task_rows)] = self.task_rows
        ns = self.null_space
        null_given = False
        self._posture = None
        if self.redundancy == 0 or ns is None:
            law[lk.NULL] = lk.NULL_NONE
        elif isinstance(ns, Posture) and ns.limit_gain == 0.0:
            law[lk.NULL] = lk.NULL_POSTURE
            law[lk.POSTURE_KP], law[lk.POSTURE_KD] = ns.kp, ns.kd
            if ns.q_rest is not None:
                law[lk.JOINTS : lk.JOINTS + n] = ns.q_rest
                law[lk.REST_SET] = 1.0
            else:
                self._posture = ns  # given the q_rest the step takes from the first q
        else:
            law[lk.NULL] = lk.NULL_GIVEN
            null_given = True
        update = self.compiled_law(law)
        if null_given:
            self._rate_update: Callable[..., None] = update  # type: ignore[assignment]  # not None: compiled_law gave one
            update = self._update_null if update is None else self._update_rate_and_null
        self._law, self._law_update = law, update
        self._links, self._home = p.links, p.home
        self._rest_slice = slice(lk.JOINTS, lk.JOINTS + n)
        self._step = self._step_kernel()
        # What the common case needs, in one tuple (attribute reads cost ~40 ns each here).
        self._fast = (self._step, p.links, p.home, law, self.diagnostics.counts, n)
        self._hooks = update is not None or self._posture is not None or self.limits is not None
        self._limits_only = self.limits is not None and update is None
        if self.limits is not None:
            from .._compiled import limit_kernels

            # the step in parts, for arrays limited_step refuses: compiled on first use
            self._step_qdd, self._limits_hold = limit_kernels.law_step_qdd, limit_kernels.limits_hold

    def torque(self, t: float, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        # ID(q, qd, qdd*) of the model; with method="compiled" one compiled call (see the class docstring)
        if self._law is not None and not self._hooks:  # the common case: one compiled call
            step, links, home, law, counts, n = self._fast
            tau = np.empty(n)
            try:
                code = step(links, home, law, t, q, qd, tau, counts)
            except TypeError:
                # numba refused the types (a list, float32, a read-only array): its refusal costs
                # 0.1-0.5 ms, so from now on convert first, as the general path does
                self._convert = self._hooks = True
                return self._torque_general(t, q, qd)
            if code:
                self._compiled_failure(code, t, q, qd)
            return tau
        if self._limits_only and not self._convert:  # the step with limits, in one compiled call
            return self._torque_limited(t, q, qd, np.empty(self._n))
        return self._torque_general(t, q, qd)

    def _torque_general(self, t, q, qd):
        """:meth:`torque` with the per-call hooks, input conversion and the other methods."""
        if self._law is None:
            if self.method != "compiled":
                return self._torque_numpy(t, q, qd)
            self._compile()
        step, links, home, law, counts, n = self._fast
        if self._convert:
            q = np.array(se3.as_real_array(q, "q"), dtype=float)
            qd = np.array(se3.as_real_array(qd, "qd"), dtype=float)
        if self._law_update is not None:
            self._law_update(t, q, qd)
        tau = np.empty(n)
        if self.limits is not None:
            return self._torque_limited(t, q, qd, tau)
        try:
            code = step(links, home, law, t, q, qd, tau, counts)
        except TypeError:  # not float64 arrays (or read-only ones): convert, check, and call again
            t = se3.as_real(t, "t")
            q, qd = self._state(q, qd)
            code = step(links, home, law, t, q, qd, tau, counts)
        if code:
            self._compiled_failure(code, t, q, qd)
        if self._posture is not None:  # the posture taken from the first q, for the user to see
            self._posture.q_rest = law[self._rest_slice].copy()
            self._posture = None
            self._hooks = self._law_update is not None or self._convert
        return tau

    def _torque_limited(self, t, q, qd, tau):
        """The step with :attr:`limits`: the law's own torque and acceleration, then the constrained step."""
        _, links, home, law, counts, n = self._fast
        if not isinstance(t, float):  # (numpy's float64 is one)
            t = se3.as_real(t, "t")  # raises naming a t that is not a real number
        h = self.limits.limits.period  # type: ignore[union-attr]  # only called with limits bound
        previous = self._limit_t
        if h is None:
            h = t - previous if previous is not None and t > previous else getattr(self, "_limit_h", 0.0)
            h = h if h > 0.0 else DEFAULT_PERIOD
        self._limit_t, self._limit_h = t, h
        qdd = np.empty(n)
        out = compiled_step(self, t, q, qd, tau, qdd, h)  # the whole step in one compiled call
        if out is not None:
            if self._posture is not None:
                self._posture.q_rest = law[self._rest_slice].copy()
                self._posture = None
            return out
        try:
            code = self._step_qdd(links, home, law, t, q, qd, tau, counts, qdd)
        except TypeError:  # not float64 arrays (or read-only ones): convert, check, and call again
            self._convert = True  # and convert first from now on (torque() then takes the general path)
            q, qd = self._state(q, qd)
            code = self._step_qdd(links, home, law, t, q, qd, tau, counts, qdd)
        if code:
            self._compiled_failure(code, t, q, qd)
        if self._posture is not None:
            self._posture.q_rest = law[self._rest_slice].copy()
            self._posture = None
        return constrained_step(self, t, q, qd, tau, qdd, h)

    def _compiled_failure(self, code, t, q, qd):
        """Raise the error that says why the compiled step returned ``code``."""
        from .._compiled import law_kernels as lk

        t = self._time(t)
        q, qd = self._state(q, qd)  # raises, naming a bad q or qd
        if code == lk.SINGULAR:
            self._check_singular(q, float(self.diagnostics.counts[lk.D_LAST]))
        self._refuse_overflow(code, t, q, qd)
        raise RuntimeError(f"the compiled step of {self.law_name} failed with code {code} at t = {t}")

    def _torque_numpy(self, t, q, qd):
        """The ``"numpy"`` and ``"tensor"`` methods: the readable reference of the compiled step."""
        q, qd = self._state(q, qd)
        t = self._time(t)
        J = self.model.jacobian(q)
        g = self.model.fk(q) if (self.needs_pose or not self._full) else None
        dV = self.twist_rate(t, g, J @ qd)
        qdd0 = None if self._square else self._qdd0(t, q, qd)
        previous, last, _ = getattr(self, "_held", (None, 0.0, 0.0))
        dt = t - previous if previous is not None and t > previous else 0.0
        self._held = (t, dt, dt if dt > 0 and last > 0 and abs(dt - last) <= 1e-3 * last else 0.0)
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused below, naming the inputs
            tau = self.torque_for_twist_rate(q, qd, J, dV, qdd0=qdd0, g=g)
        if not np.all(np.isfinite(tau)):
            refuse_nonfinite_torque(self.law_name, t, q, qd)
        return tau

    @fill
    def torque_for_twist_rate(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        J: np.ndarray,
        dV: np.ndarray,
        qdd0: np.ndarray | None = None,
        g: np.ndarray | None = None,
    ) -> np.ndarray:
        """The torque that makes ``T dV/dt = T dV`` for the model at ``(q, qd)``, by numpy.

        The readable reference of the ``"numpy"`` and ``"tensor"`` methods.

        Parameters
        ----------
        q : numpy.ndarray, shape (n,)
            Joint coordinates, rad or m.
        qd : numpy.ndarray, shape (n,)
            Joint rates, rad/s or m/s.
        J : numpy.ndarray, shape (6, n)
            Spatial Jacobian of the model at ``q``.
        dV : numpy.ndarray, shape (6,)
            Commanded rate of the tool's spatial twist, rad/s^2 and m/s^2.
        qdd0 : numpy.ndarray, shape (n,), optional
            Null-space joint acceleration (default zero); unused when no
            joint is left over.
        g : numpy.ndarray, shape (4, 4), optional
            Tool pose at ``q``, for a reduced task (computed when omitted).

        %(returns_torques)s

        Raises
        ------
        SingularConfigurationError
            With ``singularity="raise"``, when the smallest singular value of
            the controlled rows ``J_t`` is below ``threshold``.
        """
        model = self.model
        jdqd = model.jacobian_rate(q, qd) @ qd
        if self._square:
            Jt, rhs = J, dV - jdqd
        else:
            T = self.task_map(model.fk(q) if g is None else g)
            Jt, rhs = T @ J, T @ (dV - jdqd)
        k = Jt.shape[0]
        sigma = float(np.linalg.svd(Jt, compute_uv=False)[-1])
        lam2 = self._damping2(q, sigma)  # raises below the threshold with singularity="raise"
        damped = sigma < self.threshold
        self.diagnostics.record(sigma, damped)
        A = dynamics.mass_matrix(model, q) if (self.method == "tensor" or not self._square) else None
        if self._square:
            if damped:
                qdd = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), rhs)
            else:
                qdd = np.linalg.solve(J, rhs)
        else:
            X = np.linalg.solve(A, Jt.T) if self.inverse == "dynamic" else Jt.T  # type: ignore[arg-type]  # A: not square
            x0 = np.zeros(model.n) if qdd0 is None else np.asarray(qdd0, dtype=float)
            # qdd = J# rhs + (I - J# J_t) qdd0 = qdd0 + J# (rhs - J_t qdd0)
            qdd = x0 + X @ np.linalg.solve(Jt @ X + lam2 * np.eye(k), rhs - Jt @ x0)
        # the friction for the period the torque is held (0 outside a sampled run: the friction at qd)
        held: np.ndarray | float = dynamics.held_friction_torque(
            model, q, qd, qdd, getattr(self, "_held", (None, 0.0, 0.0))[2]
        )
        held = held if self.friction else 0.0
        if self.method == "numpy":
            return dynamics.inverse_dynamics(model, q, qd, qdd, gravity=self.gravity, friction=False) + held
        # The paper's form: B[qd, qd] + C + A (J^-1 dV - Gamma[qd, qd]). Damped,
        # or without a square J, there is no J^-1 and no Gamma; A qdd* is the
        # same term by definition.
        B = dynamics.coriolis_tensor(model, q)
        C = dynamics.gravity_torque(model, q, gravity=self.gravity)
        if damped or not self._square:
            inertial = A @ qdd
        else:
            Gamma = geometry.christoffel(model, q, tol=0.0)
            inertial = A @ (np.linalg.solve(J, dV) - np.einsum("ijk,j,k->i", Gamma, qd, qd))
        return np.einsum("ijk,j,k->i", B, qd, qd) + C + inertial + held
