"""The geodesic laws run segment by segment along a sequence of screw motions.

:class:`SequenceController` follows a :class:`chasles.paths.SequencePath`.
On segment ``k``, with the segment's screw ``s_k`` and time scaling
``sigma_k(t)``, the twist laws command

    dV*/dt = sigma_k'' s_k + gain (sigma_k' s_k - V)

so with a perfect model and a tool that starts the segment at rest on its
start pose ``g_k``, the closed loop keeps ``V = sigma_k'(t) s_k`` and the tool
moves on ``g(t) = exp(sigma_k(t) s_k) g_k``: no inverse kinematics, the screw
changed at each join. On a stop-and-go sequence with ``ramp="constant"`` the
first phase of each segment is exactly the paper's accelerating law
(``sigma'' = a``: ``dV/dt = a s_k + gain (a t s_k - V)``), the cruise the
stabilised law (``dV/dt = gain (c s_k - V)``), and ``gain = 0`` the geodesic
law ``dV/dt = 0`` on the cruise. Inside a blend the desired twist is the
blend's (not on one screw). ``segment_law="tracking"`` adds pose feedback along the
whole sequence (the :class:`~chasles.control.ScrewTrackingController` law). The compiled step of
every law evaluates the program itself (:mod:`chasles._compiled.program_kernels`).

The commanded twist rate is continuous wherever the path's is (smooth ramps,
blends), so the torque has no jump at the joins; with ``ramp="constant"`` it
jumps by ``A J^-1 (Delta a) s`` where the acceleration does, as the timing
implies.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from .._compiled import api as fast
from .._compiled import program_layout as pl
from .._docstrings import fill
from ..errors import ArgumentError, ArgumentTypeError
from . import gains
from ._checks import check_choice, check_gain
from .base import TwistLaw

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot
    from chasles.motion.programs import SequencePath

__all__ = ["SEQUENCE_LAWS", "SequenceController"]

#: Laws of :class:`SequenceController`.
SEQUENCE_LAWS = ("geodesic", "stabilized", "tracking")


class SequenceController(TwistLaw):
    """Twist laws switched segment by segment along a sequence of screw motions.

    Parameters
    ----------
    model : SerialRobot
        The controller's model, 6 joints, with inertias.
    path : chasles.paths.SequencePath
        The program (from :func:`chasles.paths.sequence` or :mod:`chasles.gcode`).
    segment_law : {"stabilized", "geodesic", "tracking"}
        ``"stabilized"``: ``dV*/dt = dV_d/dt + gain (V_d - V)`` with
        ``V_d = sigma_k' s_k`` on segment ``k``; ``"geodesic"``: the same with
        ``gain = 0`` (pure feed-forward; ``dV/dt = 0`` on the cruise);
        ``"tracking"``: ``dV*/dt = dV_d/dt + kv (V_d - V) + kp log(g_d g^-1)``.
    gain : float
        ``lambda`` of the stabilised law, 1/s, positive (default
        :data:`chasles.control.gains.GAIN`).
    kp : float
        Pose gain of the tracking law, 1/s^2, non-negative (default
        :data:`chasles.control.gains.KP`).
    kv : float
        Twist gain of the tracking law, 1/s, positive (default
        :data:`chasles.control.gains.KV`).
    **options
        ``gravity``, ``friction``, ``method``, ``singularity``, ``threshold``,
        ``damping`` of :class:`~chasles.control.base.TwistLaw`.

    Attributes
    ----------
    segment : int
        Index of the segment of the last ``torque`` call.
    switches : int
        How many times the segment changed since ``reset``.

    Raises
    ------
    ValueError
        For a law other than :data:`SEQUENCE_LAWS`; for ``"geodesic"`` or
        ``"stabilized"`` on a sequence with a segment that is not a screw motion
        (e.g. an arc translation, ``orientation="fixed"`` in G-code), naming it;
        for a path that leaves the roll free (``task == "position+axis"``),
        which this controller, holding all six directions, cannot honour.
    TypeError
        If ``path`` is not a :class:`~chasles.paths.SequencePath`.
    """

    def __init__(
        self,
        model: SerialRobot,
        path: SequencePath,
        segment_law: str = "stabilized",
        gain: float = gains.GAIN,
        kp: float = gains.KP,
        kv: float = gains.KV,
        **options: Any,
    ) -> None:
        super().__init__(model, **options)
        if not callable(getattr(path, "segment_progress", None)) or not hasattr(path, "segments"):
            raise ArgumentTypeError(f"path must be a chasles.paths.SequencePath, got {type(path).__name__}")
        law = check_choice(segment_law, SEQUENCE_LAWS, "segment_law")
        if getattr(path, "task", "pose") != "pose":
            raise ArgumentError(
                f"the path leaves the roll about the tool axis free (task={path.task!r}); this controller holds all "
                "six directions: build the program with orientation='screw' or 'fixed', or use a law with the "
                "task='position+axis' option"
            )
        if law != "tracking":
            bad = np.flatnonzero(path.table[:, pl.MOTION] != pl.SCREW_MOTION)
            if len(bad):
                s = path.segments[int(bad[0])]
                raise ArgumentError(
                    f"the {law} law follows screw motions only; segment {s.index} ({s.kind}"
                    f"{', ' + s.label if s.label else ''}) is not one (a circular translation keeps the "
                    "orientation fixed): use segment_law='tracking', or orientation='screw' for G-code"
                )
        self.path = path
        self.law = law
        self.gain = 0.0 if law == "geodesic" else check_gain(gain, "gain", allow_zero=False)
        self.kp = check_gain(kp, "kp")
        self.kv = check_gain(kv, "kv", allow_zero=False)
        self.needs_pose = law == "tracking"
        self.segment = 0
        self.switches = 0

    def reset(self) -> None:
        """Forget the diagnostics and the segment count."""
        super().reset()
        self.segment = 0
        self.switches = 0

    def _note(self, k: int) -> None:
        if k != self.segment:
            self.switches += 1
            self.segment = k

    @fill
    def desired(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(V_d, dV_d/dt)`` at ``t``: on a segment ``sigma' s_k`` and ``sigma'' s_k``, in a blend the blend's.

        %(params_t)s

        Returns
        -------
        V_d : numpy.ndarray, shape (6,)
            Desired spatial twist, rad/s and m/s.
        dV_d : numpy.ndarray, shape (6,)
            Its rate, rad/s^2 and m/s^2.
        """
        path = self.path
        k, _, ds, dds = path.segment_progress(t)
        self._note(k)
        row = path.table[k]
        if row[pl.MOTION] == pl.SCREW_MOTION and 0.0 < t < path.duration and path._blend_near(k, float(t)) is None:
            screw = row[pl.SCREW : pl.SCREW + 6]
            return ds * screw, dds * screw
        _, V, dV = path.state(t)
        return V, dV

    def compiled_law_tail(self) -> np.ndarray:
        """The program, evaluated inside the compiled step (the full task); else nothing."""
        if self._full:
            return self.path._compiled_form()
        return super().compiled_law_tail()

    def compiled_law(self, law: np.ndarray) -> Callable[..., Any] | None:
        if not self._full:
            return super().compiled_law(law)
        from .._compiled import law_kernels as lk

        # On a screw segment outside the blends (sigma' s_k, sigma'' s_k) is the path's own twist and rate,
        # so every law here is screw tracking of the program, evaluated inside the step: the tracking law
        # with its gains, the stabilised law with kp = 0 and kv = gain, the geodesic law with both 0.
        tracking = self.law == "tracking"
        law[lk.KP], law[lk.KV] = (self.kp, self.kv) if tracking else (0.0, self.gain)
        law[lk.KIND] = lk.PROGRAM
        return self._note_segment

    def _note_segment(self, t, q, qd) -> None:
        """Count the segment of a compiled step (:attr:`segment`, :attr:`switches`)."""
        starts, k = self.path._t0, self.segment  # the segments' start times, then the duration
        if not (starts[k] <= t < starts[k + 1]):  # a loop mostly stays on its segment: look up only when not
            k = self.path.segment_index(t)
        self._note(k)

    def affine_twist_rate(self, t: float) -> Any:
        if self.law == "tracking":
            return None
        Vd, dVd = self.desired(t)
        return dVd + self.gain * Vd, self.gain

    def twist_rate(self, t: float, g: np.ndarray | None, V: np.ndarray) -> np.ndarray:
        Vd, dVd = self.desired(t)
        dV = dVd + (self.kv if self.law == "tracking" else self.gain) * (Vd - V)
        if self.law == "tracking" and self.kp:
            gd = self.path.state(t)[0]
            Rt = g[:3, :3].T  # type: ignore[index]  # needs_pose: g given
            ginv = np.eye(4)
            ginv[:3, :3], ginv[:3, 3] = Rt, -Rt @ g[:3, 3]  # type: ignore[index]  # as above
            dV = dV + self.kp * fast.log(gd @ ginv)
        return dV
