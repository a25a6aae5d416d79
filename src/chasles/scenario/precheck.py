"""Check before work: can the robot follow the path at all?

Before simulating, :func:`precheck` samples the commanded motion through
inverse kinematics (warm-started from the start configuration, so it stays
on the start's branch) and refuses, with a
:class:`~chasles.errors.PrecheckError` naming the time, the joint and the
limit, a path that is

- unreachable (the inverse kinematics does not converge),
- singular (the smallest singular value of ``J`` falls below
  :data:`chasles.control.SINGULAR_THRESHOLD`),
- outside a joint's position limits, or
- faster than a joint's velocity limit (``qd = J^-1 V_d``).

The samples are at the control period, but at most :data:`MAX_SAMPLES` per
path (``duration / MAX_SAMPLES`` apart for longer runs), which bounds the
cost to a few thousand inverse-kinematics solves (about a second). The
command line runs it unless ``--no-precheck`` is given.
"""

from __future__ import annotations

import numpy as np

from ..caps import PRECHECK_MAX_SAMPLES
from ..errors import ChaslesError, PrecheckError

__all__ = ["MAX_SAMPLES", "precheck", "precheck_runs"]

#: Largest number of samples of one path (:data:`chasles.caps.PRECHECK_MAX_SAMPLES`).
MAX_SAMPLES = PRECHECK_MAX_SAMPLES


def precheck(model, path, q0, duration: float, period: float, sigma_threshold: float | None = None) -> int:
    """Check that ``path`` can be followed from ``q0`` for ``duration``; raise naming the first violation.

    Parameters
    ----------
    model : SerialRobot
        The controllers' model (its limits).
    path : chasles.paths.ScrewPath
        The commanded motion.
    q0 : array_like, shape (n,)
        Start configuration, rad (m).
    duration : float
        s.
    period : float
        Control period, s: the sampling, unless that gives more than
        :data:`MAX_SAMPLES` samples.
    sigma_threshold : float, optional
        Smallest allowed singular value of ``J``; default
        :data:`chasles.control.SINGULAR_THRESHOLD`.

    Returns
    -------
    int
        The number of samples checked.

    Raises
    ------
    PrecheckError
        ``t = ... s: ...`` naming the joint and the limit, or the inverse
        kinematics' failure.
    """
    from ..algorithms.ik import joint_state
    from ..control import SINGULAR_THRESHOLD

    threshold = SINGULAR_THRESHOLD if sigma_threshold is None else sigma_threshold
    step = max(period, duration / MAX_SAMPLES)
    times = np.arange(0.0, duration + 0.5 * step, step)
    times = times[times <= duration + 1e-12]
    q = np.asarray(q0, dtype=float)
    vel = np.asarray(model.velocity_limits, dtype=float)
    for t in times:
        t = float(t)
        try:
            q, qd, _ = joint_state(model, path, t, q)
        except ChaslesError as exc:
            raise PrecheckError(f"t = {t:.4f} s: the path is not reachable: {exc}") from None
        sigma = float(model.smallest_singular_value(q))
        if sigma < threshold:
            raise PrecheckError(
                f"t = {t:.4f} s: the path passes a singular configuration (smallest singular value of J "
                f"{sigma:.3g} < {threshold:g}) at q = {np.round(q, 4).tolist()}"
            )
        out = np.flatnonzero((q < model.lower) | (q > model.upper))
        if out.size:
            j = int(out[0])
            raise PrecheckError(
                f"t = {t:.4f} s: joint {j} ({model.joint_names[j]!r}) at {q[j]:.4g} is outside its limits "
                f"[{model.lower[j]:.4g}, {model.upper[j]:.4g}]"
            )
        fast = np.flatnonzero(np.abs(qd) > vel)
        if fast.size:
            j = int(fast[0])
            raise PrecheckError(
                f"t = {t:.4f} s: joint {j} ({model.joint_names[j]!r}) must move at {qd[j]:.4g} rad/s, beyond its "
                f"velocity limit {vel[j]:.4g} rad/s"
            )
    return len(times)


def precheck_runs(specs, source: str = "") -> None:
    """:func:`precheck` every distinct motion of a list of runs, at the finest control rate among them.

    Parameters
    ----------
    specs : sequence of RunSpec
        The runs (one robot and path; the laws may have motions of their own).
    source : str
        The scenario file, for the message.

    Raises
    ------
    PrecheckError
        Naming the file, the law whose motion fails, the time, the joint and
        the limit; and how to run anyway.
    """
    from . import laws
    from .build import build_path, build_robot, law_path

    finest = {}  # one check per distinct motion, at the finest control rate that drives it
    for s in specs:
        own = s.controller.options if laws.LAWS[s.controller.law].own_path else None
        key = (s.robot, s.path, own)
        if key not in finest or s.simulation.control_period < finest[key].simulation.control_period:
            finest[key] = s
    for s in finest.values():
        model = build_robot(s.robot)
        q0 = np.asarray(s.robot.q0, dtype=float)
        path = law_path(s.controller, build_path(s.path, model, q0))
        sim = s.simulation
        try:
            precheck(model, path, q0, sim.duration, sim.control_period, sim.tolerance.sigma_min)
        except PrecheckError as exc:
            prefix = f"{source}: " if source else ""
            raise PrecheckError(
                f"{prefix}precheck of the {path.kind} path of {s.controller.label!r}: {exc} "
                "(--no-precheck to run anyway)"
            ) from None
