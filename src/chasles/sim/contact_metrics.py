"""Contact metrics of a run in a scene: forces, torques, the nut's turns and seating.

Computed from the run's samples (``result.wrench``, the contact wrench the
scene applied on the tool, and ``result.poses``) and the scene's *true*
placement. With ``a`` the bolt's true axis or the plane's true normal, ``f``
the contact force and ``m`` its moment about the tool point (``moment about the
base origin - x x f``):

- the *axial* force of a bolt is ``-f . a``: what the tool pushes the nut along
  the axis with; the *normal* force of a plane is ``f . n``: what the tool
  presses on it with;
- *lateral* is ``|f - (f . a) a|``; the contact torque is ``|m|``;
- *first contact* is the first sample with ``|f| >`` :data:`CONTACT_FORCE`;
  the force error is taken from there on, against the law's set force
  (its attribute ``force_setpoint``, N) or 0 N for a law without one (a
  motion law: its error is then the force it loads the part with);
- for a bolt, ``turns`` is the nut's turn about the true axis from engagement
  (:class:`~chasles.plants.scene_physics.Thread`'s rule) to the end, and it is
  ``seated`` once within :data:`~chasles.plants.scene_physics.SEATED_GAP` of
  the shoulder.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .plants.scene_physics import SEATED_GAP, twist_angle
from .plants.scenes import BoltScene, PlaneScene

__all__ = ["CONTACT_FORCE", "contact_summary", "contact_torques", "first_over"]

#: N: a contact force above this is contact (the first such sample is "first contact").
CONTACT_FORCE = 0.1


def contact_torques(wrench: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """The contact wrench's moment about the tool point at each sample, N m, shape (m, 3).

    Parameters
    ----------
    wrench : numpy.ndarray, shape (m, 6)
        ``(moment about the base origin, force)``, N m and N, base frame.
    poses : numpy.ndarray, shape (m, 4, 4)
        The tool's poses, m.

    Returns
    -------
    numpy.ndarray, shape (m, 3)
        ``moment - x x force``.
    """
    return wrench[:, :3] - np.cross(poses[:, :3, 3], wrench[:, 3:])


def first_over(values: np.ndarray, limit: float) -> int | None:
    """The first index where ``values > limit``, or None.

    Parameters
    ----------
    values : numpy.ndarray, shape (m,)
        Any numbers.
    limit : float
        The bound.

    Returns
    -------
    int or None
    """
    over = np.flatnonzero(values > limit)
    return int(over[0]) if over.size else None


def _bolt_progress(scene: BoltScene, t: np.ndarray, poses: np.ndarray) -> dict:
    p, a = scene.true_point, scene.true_axis
    r = poses[:, :3, 3] - p
    s = r @ a
    off = np.linalg.norm(r - s[:, None] * a, axis=1)
    start = first_over(((s >= 0) & (s <= scene.length) & (off <= scene.capture_radius)).astype(float), 0.5)
    seated_at = first_over(s, scene.length - SEATED_GAP)
    turn = 0.0
    if start is not None:
        for k in range(start + 1, len(t)):
            turn += twist_angle(poses[k - 1, :3, :3], poses[k, :3, :3], a)
    return {
        "turns": abs(turn) / (2 * math.pi),
        "turns_to_seat": scene.turns_to_seat,
        "engaged_time_s": math.nan if start is None else float(t[start]),
        "seated": seated_at is not None,
        "seated_time_s": math.nan if seated_at is None else float(t[seated_at]),
    }


def contact_summary(
    result: Any, scene: BoltScene | PlaneScene, force_setpoint: float | None = None, path: Any = None
) -> dict:
    """The contact metrics of a run in ``scene`` (see the module's notes).

    Parameters
    ----------
    result : SimulationResult
        With ``wrench`` (m, 6), ``poses`` (m, 4, 4) and ``t`` (m,).
    scene : BoltScene or PlaneScene
        The scene as the plant simulated it (absolute ``point``).
    force_setpoint : float, optional
        N: the law's set axial (normal) force; None for a law without one (0 N).
    path : chasles.paths.ScrewPath, optional
        The commanded motion: with it, a plane's ``tangential_error_rms_mm`` and
        ``tangential_error_peak_mm`` (the tool point's distance from the path across
        the true normal, after first contact).

    Returns
    -------
    dict
        ``contact_force_peak_N``, ``lateral_force_peak_N``,
        ``contact_torque_peak_Nm``, ``first_contact_s``, and
        ``axial_force_rms_error_N`` with ``axial_force_mean_N`` (bolt) or
        ``normal_force_rms_error_N`` with ``normal_force_mean_N`` (plane),
        ``force_setpoint_N``; for a bolt also ``turns``, ``turns_to_seat``,
        ``engaged_time_s``, ``seated`` and ``seated_time_s``. ``nan`` where
        there is no contact or no sample. A bolt also has ``axis_offset_peak_mm``, the nut
        centre's largest distance from the true axis after engagement, and
        ``axis_offset_final_mm`` its distance at the end.
    """
    t = np.asarray(result.t, dtype=float)
    poses = np.asarray(result.poses, dtype=float)
    w = np.asarray(result.wrench, dtype=float) if result.wrench is not None else np.zeros((len(t), 6))
    bolt = isinstance(scene, BoltScene)
    a = scene.true_axis if bolt else scene.true_normal  # type: ignore[union-attr]  # by the kind
    f = w[:, 3:]
    along = f @ a
    push = -along if bolt else along
    force = np.linalg.norm(f, axis=1)
    lateral = np.linalg.norm(f - along[:, None] * a, axis=1)
    torque = np.linalg.norm(contact_torques(w, poses), axis=1) if len(t) else np.zeros(0)
    first = first_over(force, CONTACT_FORCE)
    setpoint = 0.0 if force_setpoint is None else float(force_setpoint)
    error = math.nan if first is None else float(np.sqrt(np.mean((push[first:] - setpoint) ** 2)))
    mean = math.nan if first is None else float(np.mean(push[first:]))

    def peak(x):
        return float(np.max(x)) if len(x) else math.nan

    name = "axial" if bolt else "normal"
    out = {
        "contact_force_peak_N": peak(force),
        "lateral_force_peak_N": peak(lateral),
        "contact_torque_peak_Nm": peak(torque),
        "first_contact_s": math.nan if first is None else float(t[first]),
        f"{name}_force_rms_error_N": error,
        f"{name}_force_mean_N": mean,
        "force_setpoint_N": setpoint,
    }
    if bolt:
        out.update(_bolt_progress(scene, t, poses))  # type: ignore[arg-type]  # a bolt
        r = poses[:, :3, 3] - scene.true_point
        off = 1e3 * np.linalg.norm(r - (r @ a)[:, None] * a, axis=1)
        start = out["engaged_time_s"]
        after = off[t >= start] if math.isfinite(start) else off[:0]
        out["axis_offset_peak_mm"] = peak(after)
        out["axis_offset_final_mm"] = float(after[-1]) if len(after) else math.nan
    elif path is not None:
        from .metrics import desired_poses

        d = poses[:, :3, 3] - desired_poses(result, path)[:, :3, 3]
        across = 1e3 * np.linalg.norm(d - (d @ a)[:, None] * a, axis=1)
        after = across[first:] if first is not None else across[:0]
        out["tangential_error_rms_mm"] = float(np.sqrt(np.mean(after**2))) if len(after) else math.nan
        out["tangential_error_peak_mm"] = peak(after)
    return out
