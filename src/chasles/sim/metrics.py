"""How well a run followed its screw motion.

All functions take a :class:`~chasles.simulate.SimulationResult` and the
path (``pose(t)``, ``twist(t)``, ``screw``, ``start_pose``) and return arrays
over the result's samples, or, :func:`summary`, one dict of scalars.

Examples
--------
>>> import numpy as np
>>> from chasles import metrics
>>> R = np.eye(3); Rd = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])
>>> float(np.round(metrics.rotation_angle(R @ Rd.T), 9))   # 90 degrees
1.570796327
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .. import caps, se3
from .._docstrings import fill
from ..errors import ArgumentError, ArgumentTypeError

if TYPE_CHECKING:
    from chasles.motion.paths import ScrewPath
    from chasles.motion.programs import SequencePath
    from chasles.sim.closed_loop import SimulationResult

__all__ = [
    "axis_distance",
    "desired_poses",
    "desired_twists",
    "helix_distance",
    "orientation_error",
    "pose_error",
    "position_error",
    "rotation_angle",
    "summary",
    "task_error",
    "TaskError",
    "torque_peak",
    "torque_rms",
    "twist_error",
]


def rotation_angle(R: ArrayLike) -> np.ndarray:
    """Angle of rotation matrices, rad in [0, pi]; shape (..., 3, 3) -> (...).

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotation matrix (matrices); not checked.

    Returns
    -------
    numpy.ndarray, shape (...)
        The rotation angle, rad, in [0, pi]; accurate near 0 and near pi.
    """
    R = se3.check_finite(R, "R", bound=caps.ARRAY_MAX_MAGNITUDE)
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise ArgumentError(f"R must have shape (..., 3, 3), got shape {R.shape}")
    s = 0.5 * np.linalg.norm(se3.unskew(R) * 2.0, axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(s, c)


@fill
def desired_poses(result: SimulationResult, path: ScrewPath | SequencePath) -> np.ndarray:
    """``g_d(t)`` at the result's samples, shape (m, 4, 4).

    %(params_result_path)s

    Returns
    -------
    numpy.ndarray, shape (m, 4, 4)
        Desired tool poses, base frame, translation in m.
    """
    # A run with no samples (e.g. "ik_failed" at t = 0) gives shape (0, 4, 4),
    # not (0,), so that summary() reports NaNs.
    return np.array([path.pose(t) for t in result.t]).reshape(-1, 4, 4)


@fill
def desired_twists(result: SimulationResult, path: ScrewPath | SequencePath) -> np.ndarray:
    """``V_d(t)`` at the result's samples, shape (m, 6).

    %(params_result_path)s

    Returns
    -------
    numpy.ndarray, shape (m, 6)
        Desired spatial twists ``(omega, v)``, rad/s and m/s.
    """
    return np.array([path.twist(t) for t in result.t]).reshape(-1, 6)


@fill
def twist_error(result: SimulationResult, path: ScrewPath | SequencePath, relative: bool = False) -> np.ndarray:
    """``|V - V_d|`` per sample, shape (m,); rad/s and m/s mixed (Euclidean norm).

    With ``relative=True`` divided by ``|V_d|`` (where non-zero).

    %(params_result_path)s
    relative : bool
        Divide by ``|V_d|`` (left undivided where ``V_d = 0``).

    Returns
    -------
    numpy.ndarray, shape (m,)
        Norm of the spatial twist error, rad/s and m/s mixed; dimensionless when
        ``relative``.
    """
    Vd = desired_twists(result, path)
    err = np.linalg.norm(result.twists - Vd, axis=-1)
    if relative:
        scale = np.linalg.norm(Vd, axis=-1)
        err = err / np.where(scale > 0, scale, 1.0)
    return err


@fill
def position_error(result: SimulationResult, path: ScrewPath | SequencePath) -> np.ndarray:
    """Distance of the tool origin from the desired one, mm; shape (m,).

    %(params_result_path)s

    Returns
    -------
    numpy.ndarray, shape (m,)
        ``|p - p_d|`` per sample, mm.
    """
    return _position_error(result.poses, desired_poses(result, path))


@fill
def orientation_error(result: SimulationResult, path: ScrewPath | SequencePath) -> np.ndarray:
    """Angle between the tool orientation and the desired one, deg; shape (m,).

    %(params_result_path)s

    Returns
    -------
    numpy.ndarray, shape (m,)
        Rotation angle of ``R R_d'`` per sample, deg, in [0, 180].
    """
    return _orientation_error(result.poses, desired_poses(result, path))


@fill
def pose_error(result: SimulationResult, path: ScrewPath | SequencePath) -> tuple[np.ndarray, np.ndarray]:
    """``(position error mm, orientation error deg)`` per sample.

    %(params_result_path)s

    Returns
    -------
    position : numpy.ndarray, shape (m,)
        :func:`position_error`, mm.
    orientation : numpy.ndarray, shape (m,)
        :func:`orientation_error`, deg.
    """
    gd = desired_poses(result, path)  # once for both
    return _position_error(result.poses, gd), _orientation_error(result.poses, gd)


def _position_error(poses, gd):
    return 1e3 * np.linalg.norm(poses[:, :3, 3] - gd[:, :3, 3], axis=-1)


def _orientation_error(poses, gd):
    return np.degrees(rotation_angle(poses[:, :3, :3] @ np.swapaxes(gd[:, :3, :3], -1, -2)))


def axis_distance(result: SimulationResult, path: ScrewPath | SequencePath) -> np.ndarray:
    """Distance of the tool origin from the commanded screw axis, m; shape (m,).

    For a line (pitch inf) the axis is taken as the line the tool origin
    should travel.

    Parameters
    ----------
    result : SimulationResult
        The run, ``m`` samples of tool poses ``result.poses``.
    path : chasles.paths.ScrewPath
        The desired motion: its ``screw`` (6,), spatial, and ``start_pose``.

    Returns
    -------
    numpy.ndarray, shape (m,)
        Distance of each tool origin from the screw's axis, m.
    """
    if callable(getattr(path, "axis_distances", None)):  # a sequence: each segment's own axis
        return path.axis_distances(result.t, result.poses[:, :3, 3])  # type: ignore[union-attr]  # a SequencePath
    s = np.asarray(path.screw, dtype=float)  # type: ignore[union-attr]  # a ScrewPath
    p = result.poses[:, :3, 3]
    w, v = s[:3], s[3:]
    nw = np.linalg.norm(w)
    if nw == 0.0:
        d = v / np.linalg.norm(v)
        r = path.start_pose[:3, 3]
    else:
        d = w / nw
        r = np.cross(w, v) / nw**2  # the point of the axis nearest the origin
    rel = p - r
    return np.linalg.norm(rel - np.outer(rel @ d, d), axis=-1)


def helix_distance(result: SimulationResult, path: ScrewPath, window: float = np.pi) -> np.ndarray:
    """Distance of the tool origin from the commanded curve ``exp(u s) p0``, m; shape (m,).

    The nearest point of the curve is sought for ``u`` within ``window``
    radians (or, for a line, within the travel) of the sample's own parameter
    and refined by a bounded scalar minimisation, so the distance is to the
    whole helix, not to the point that should be there at time ``t``.

    Parameters
    ----------
    result : SimulationResult
        The run, ``m`` samples at times ``result.t`` (s).
    path : chasles.paths.ScrewPath
        The desired motion: its ``screw``, ``start_pose`` and ``progress(t)``.
    window : float
        Half-width of the search for the nearest point, rad of rotation about
        the screw (ignored for a line).

    Returns
    -------
    numpy.ndarray, shape (m,)
        Distance of each tool origin from the curve, m.
    """
    from scipy.optimize import minimize_scalar

    window = se3.as_real(window, "window")
    if not 0.0 < window <= caps.PATH_MAX_ANGLE:
        raise ArgumentError(f"window must be a positive angle, at most {caps.PATH_MAX_ANGLE:g} rad, got {window!r}")
    s = np.asarray(path.screw, dtype=float)
    p0 = np.append(path.start_pose[:3, 3], 1.0)
    omega = np.linalg.norm(s[:3])
    span = window / omega if omega > 0 else None
    out = np.empty(len(result.t))
    for k, (t, g) in enumerate(zip(result.t, result.poses, strict=True)):
        x = g[:3, 3]
        sigma = path.progress(t)[0]
        half = span if span is not None else 0.5 * max(abs(sigma), 1.0) + 1.0

        def f(u, x=x):
            return float(np.sum(((se3._exp(u * s) @ p0)[:3] - x) ** 2))

        grid = np.linspace(sigma - half, sigma + half, 33)
        u0 = grid[int(np.argmin([f(u) for u in grid]))]
        step = grid[1] - grid[0]
        res = minimize_scalar(
            f, bounds=(u0 - step, u0 + step), method="bounded", options={"xatol": 1e-12 * max(1.0, abs(u0))}
        )
        out[k] = np.sqrt(min(res.fun, f(u0)))
    return out


@fill
def torque_rms(result: SimulationResult) -> np.ndarray:
    """RMS torque per joint over the run, N m; shape (n,).

    %(params_result_joints)s

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``sqrt(mean(tau_i^2))`` over the samples with a torque, N m (N for
        prismatic joints); a failed run's last sample, the state at the
        failure, has none (NaN) and is left out.
    """
    return _per_joint(result, lambda tau: np.sqrt(np.mean(tau**2, axis=0)))


@fill
def torque_peak(result: SimulationResult) -> np.ndarray:
    """Peak absolute torque per joint, N m; shape (n,).

    %(params_result_joints)s

    Returns
    -------
    numpy.ndarray, shape (n,)
        ``max |tau_i|`` over the samples with a torque, N m (N for prismatic
        joints).
    """
    return _per_joint(result, lambda tau: np.max(np.abs(tau), axis=0))


def _per_joint(result, reduce) -> np.ndarray:
    """``reduce`` over the commanded torque samples, shape (n,); NaN per joint when there are none."""
    tau = _commanded(result)
    return reduce(tau) if len(tau) else np.full(result.tau.shape[1], np.nan)


def _commanded(result, keep=None) -> np.ndarray:
    """The torque samples that were commanded (a failed run ends on a state with no torque, NaN)."""
    tau = result.tau if keep is None else result.tau[keep]
    return tau[np.all(np.isfinite(tau), axis=1)]


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else float("nan")


def _peak(x):
    return float(np.max(x)) if len(x) else float("nan")


def summary(result: SimulationResult, path: ScrewPath | SequencePath, settle: float = 0.0) -> dict:
    """The headline numbers of a run, as a flat dict of floats (and its status).

    Parameters
    ----------
    result : SimulationResult
        The run.
    path : chasles.paths.ScrewPath
        The desired motion.
    settle : float
        Ignore samples before this time (s) in the RMS and peak figures.

    Returns
    -------
    dict
        ``position_rms_mm``, ``position_peak_mm``, ``orientation_rms_deg``,
        ``orientation_peak_deg``, ``twist_rms``, ``twist_peak``,
        ``axis_distance_rms_mm``, ``torque_rms`` (over joints and time),
        ``torque_peak``, ``sigma_min`` (lowest along the run),
        ``saturated_fraction``, ``cost_per_step_us``, ``final_position_mm``,
        ``final_orientation_deg``, ``duration`` (reached), ``status``.
    """
    keep = result.t >= settle
    pos, ori = pose_error(result, path)
    tw = twist_error(result, path)
    ax = 1e3 * axis_distance(result, path)
    return {
        "position_rms_mm": _rms(pos[keep]),
        "position_peak_mm": _peak(pos[keep]),
        "orientation_rms_deg": _rms(ori[keep]),
        "orientation_peak_deg": _peak(ori[keep]),
        "twist_rms": _rms(tw[keep]),
        "twist_peak": _peak(tw[keep]),
        "axis_distance_rms_mm": _rms(ax[keep]),
        "torque_rms": _rms(_commanded(result, keep).ravel()),
        "torque_peak": _peak(np.abs(_commanded(result, keep)).ravel()),
        "sigma_min": float(np.min(result.sigma_min)) if len(result.sigma_min) else float("nan"),
        "saturated_fraction": float(np.mean(result.saturated)) if len(result.saturated) else 0.0,
        "cost_per_step_us": 1e6 * result.cost_per_step,
        "final_position_mm": float(pos[-1]) if len(pos) else float("nan"),
        "final_orientation_deg": float(ori[-1]) if len(ori) else float("nan"),
        "duration": float(result.t[-1]) if len(result.t) else 0.0,
        "status": result.status,
    }


# ----------------------------------------------------------- programs (sequences)
__all__ += ["segment_errors"]


def segment_errors(result: SimulationResult, path: SequencePath, join_window: float = 0.01) -> dict:
    """Tracking errors per segment of a sequence, and the largest deviation at each join.

    Parameters
    ----------
    result : SimulationResult
        The run, ``m`` samples at times ``result.t`` (s).
    path : chasles.paths.SequencePath
        The program the run followed (``segments``, ``blends``, ``pose(t)``).
    join_window : float
        Half-width, s, of the window about a join without a blend (a stop, or
        two segments with the same twist) over which its deviation is taken; a
        blended join uses its blend window.

    Returns
    -------
    dict
        ``"segments"``: one dict per segment with ``index``, ``label``, ``kind``,
        ``t0``, ``t1`` (s), ``samples``, ``position_rms_mm``,
        ``position_peak_mm``, ``orientation_peak_deg`` (against the desired
        pose ``path.pose(t)``, blends included), ``twist_peak``;
        ``"joins"``: one dict per join with ``index`` (the segment it enters),
        ``t`` (s), ``window`` (s), ``position_peak_mm`` and
        ``orientation_peak_deg`` of the run over the window against
        ``path.pose``, ``programmed_position_peak_mm`` (against the segments
        themselves, without the blend: what the blend plus the tracking cost)
        and ``blend_deviation_mm`` (the blend's own largest deviation from the
        programmed segments, sampled at 17 points, 0 without a blend);
        ``"position_peak_mm"``: the largest over the run.
    """
    if not hasattr(path, "segments"):
        raise ArgumentTypeError(f"path must be a program (chasles.paths.sequence), got {type(path).__name__}")
    join_window = se3.as_real(join_window, "join_window")
    if not 0.0 <= join_window < np.inf:
        raise ArgumentError(f"join_window must be a finite time >= 0, s, got {join_window!r}")
    pos, ori = pose_error(result, path)
    tw = twist_error(result, path)
    t = np.asarray(result.t, dtype=float)
    segs = []
    for seg in path.segments:
        last = seg.index == len(path.segments) - 1
        mask = (t >= seg.t0) & ((t <= seg.t1) if last else (t < seg.t1))
        segs.append(
            {
                "index": seg.index,
                "label": seg.label,
                "kind": seg.kind,
                "t0": seg.t0,
                "t1": seg.t1,
                "samples": int(np.count_nonzero(mask)),
                "position_rms_mm": _rms(pos[mask]),
                "position_peak_mm": _peak(pos[mask]),
                "orientation_peak_deg": _peak(ori[mask]),
                "twist_peak": _peak(tw[mask]),
            }
        )
    blends = {j: h for j, _, h in path.blends}
    deviations = {d["join"]: d["position_m"] for d in path.blend_deviations(samples=17)} if path.blends else {}
    joins = []
    for seg in path.segments[1:]:
        h = blends.get(seg.index, float(join_window))
        mask = np.abs(t - seg.t0) <= h
        prog = np.array([path.programmed_pose(x)[:3, 3] for x in t[mask]]).reshape(-1, 3)
        joins.append(
            {
                "index": seg.index,
                "t": seg.t0,
                "window": h,
                "position_peak_mm": _peak(pos[mask]),
                "orientation_peak_deg": _peak(ori[mask]),
                "programmed_position_peak_mm": _peak(1e3 * np.linalg.norm(result.poses[mask, :3, 3] - prog, axis=-1)),
                "blend_deviation_mm": 1e3 * deviations.get(seg.index, 0.0),
            }
        )
    return {"segments": segs, "joins": joins, "position_peak_mm": _peak(pos)}


# ------------------------------------------------- errors per task direction
class TaskError(NamedTuple):
    """Pose error split into the directions a reduced task controls and the rest.

    Attributes
    ----------
    position_controlled, position_free : numpy.ndarray, shape (m,)
        Norm of the components of ``p - p_d`` along the controlled (free)
        linear rows, in the tool's axes, mm.
    angle_controlled, angle_free : numpy.ndarray, shape (m,)
        Orientation error in the controlled (free) angular directions, deg:
        all three rows controlled: the rotation angle of ``R R_d'`` (free 0);
        none: that angle is free; two (an axis ``a = R e_k`` controlled, ``k``
        the free row): the angle between ``a`` and ``a_d`` is controlled, the
        rotation about the axis left after aligning them is free; one row
        ``k``: ``|phi_k|`` and the norm of the other two components of the tool-
        frame rotation vector ``phi = log(R' R_d)``.
    """

    position_controlled: np.ndarray
    position_free: np.ndarray
    angle_controlled: np.ndarray
    angle_free: np.ndarray


def task_error(result: SimulationResult, path: ScrewPath | SequencePath, task: Any) -> TaskError:
    """The tracking error in the controlled tool directions, reported apart from the free ones.

    Parameters
    ----------
    result : SimulationResult
        The run, ``m`` samples of tool poses ``result.poses``.
    path : chasles.paths.ScrewPath
        The desired motion (anything with ``pose(t)``).
    task : str, sequence, or controller
        A task of :func:`chasles.control.task.task_rows` (``"full"``,
        ``"position"``, ``"position+axis"``, component names), or a twist law
        (its ``task_rows``).

    Returns
    -------
    TaskError
        Per-sample arrays, mm and deg.
    """
    from ..algorithms.task import task_rows

    rows = getattr(task, "task_rows", None)
    rows = tuple(rows) if rows is not None else task_rows(task, 6)
    g = np.asarray(result.poses, dtype=float).reshape(-1, 4, 4)
    gd = desired_poses(result, path)
    R, Rd = g[:, :3, :3], gd[:, :3, :3]
    dp = np.einsum("mji,mj->mi", R, g[:, :3, 3] - gd[:, :3, 3])  # tool axes
    lin = [i - 3 for i in rows if i >= 3]
    free_lin = [i for i in range(3) if i not in lin]
    pos_c = 1e3 * np.linalg.norm(dp[:, lin], axis=-1)
    pos_f = 1e3 * np.linalg.norm(dp[:, free_lin], axis=-1)
    ang = [i for i in rows if i < 3]
    total = rotation_angle(R @ np.swapaxes(Rd, -1, -2))
    zero = np.zeros(len(g))
    if len(ang) == 3:
        ang_c, ang_f = total, zero
    elif len(ang) == 0:
        ang_c, ang_f = zero, total
    elif len(ang) == 2:
        k = next(i for i in range(3) if i not in ang)
        a, ad = R[:, :, k], Rd[:, :, k]
        cross = np.cross(a, ad)
        s, c = np.linalg.norm(cross, axis=-1), np.einsum("mi,mi->m", a, ad)
        ang_c = np.arctan2(s, c)
        # the shortest rotation taking a onto a_d, then what is left is about a_d
        axis = cross / np.where(s > 0, s, 1.0)[:, None]
        align = se3._exp(np.concatenate([axis * ang_c[:, None], np.zeros_like(axis)], axis=-1))[:, :3, :3]
        ang_f = rotation_angle(np.swapaxes(align @ R, -1, -2) @ Rd)
    else:
        k = ang[0]
        phi = np.array([se3._log_rotation(Ri.T @ Rdi) for Ri, Rdi in zip(R, Rd, strict=True)]).reshape(-1, 3)
        ang_c = np.abs(phi[:, k])
        ang_f = np.linalg.norm(np.delete(phi, k, axis=-1), axis=-1)
    return TaskError(pos_c, pos_f, np.degrees(ang_c), np.degrees(ang_f))
