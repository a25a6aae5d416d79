"""Numba-compiled batch of closed loops: N runs of a twist law on chasles' rigid-body plant.

Private: :func:`chasles.batch.simulate_batch` checks and packs the inputs and
calls :func:`run_batch`. Each run is the zero-order-hold loop of
:func:`chasles.simulate.simulate` on a :class:`~chasles.plants.RigidBodyPlant`
with the ``"rk4"`` integrator, written with the same cores
(:func:`chasles._law_kernels.law_step` for the torque,
:func:`chasles._kernels._rk4` for the plant), so a run's numbers are those of
``simulate`` to round-off. Runs are spread over threads by ``numba.prange``,
each with its own workspace.

Per sample ``k`` (``t = k dt``): a non-finite state ends the run
(:data:`NONFINITE`, no sample); a joint outside ``[lower, upper]``
(:data:`JOINT_LIMIT`) or faster than ``speed`` (:data:`VELOCITY_LIMIT`) ends it
with the state kept and no torque; the law's step may end it
(:data:`SINGULAR`), as may a non-finite torque (:data:`NONFINITE_TORQUE`) or a state beyond the
law's bounds (:data:`STATE_BOUND`: ``|q| <= JOINT_MAX_COORDINATE``, ``|qd| <= JOINT_MAX_RATE``, as the
Python laws refuse; the law is not evaluated there, so no NaN torque comes from it); else the
torque is clipped to ``[-torque_max, torque_max]`` and the plant advances.

The running summary of a run (``summary`` row, the ``S_*`` columns) holds sums
and extremes that :mod:`chasles.batch` turns into the figures of
:func:`chasles.metrics.summary`: position (mm) and orientation (deg) errors
against ``g_d(t_k)`` (from ``t >= settle`` on), commanded torques (from
``settle`` on), the plant Jacobian's smallest singular value (all samples),
clipped samples, final errors and the largest ``|qd_i| / velocity_limit_i``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from . import jit_cache as _jit_cache
from . import kernels as _kernels
from . import law_kernels as _law_kernels
from . import law_layout as _law_layout
from . import layout as _layout
from . import program_kernels as _program_kernels
from . import program_layout as _program_layout
from . import se3_kernels as _se3_kernels
from .kernels import (
    _JACOBI_TOL,
    _OPTS,
    _SQUARING_LIMIT,
    SVD_ROWS,
    _all_finite,
    _jacobi_sigma_min_rows,
    _kinematics,
    _rk4,
    _smallest_eigenvalue_spd,
    clip_torque,
    new_work,
)
from .law_kernels import _MAX_Q, _MAX_QD, D_SIGMA, GD, KIND, REFERENCE, _all_within, law_step, new_law_scratch
from .layout import Layout


def _anchor():
    """Locates this module's numba cache (see :func:`chasles._jit_cache.drop_if_dependencies_changed`)."""


_jit_cache.drop_if_dependencies_changed(
    _anchor, (_kernels, _law_kernels, _se3_kernels, _law_layout, _layout, _program_kernels, _program_layout)
)

# ------------------------------------------------------------ status codes
OK, SINGULAR, JOINT_LIMIT, VELOCITY_LIMIT, NONFINITE, NONFINITE_TORQUE, STATE_BOUND = 0, 1, 2, 3, 4, 5, 6

# ------------------------------------------------------- summary columns
SUMMARY = Layout("summary row")
S_POS_SQ = SUMMARY.field("S_POS_SQ")  # sum of squared position errors, mm^2 (t >= settle)
S_POS_PEAK = SUMMARY.field("S_POS_PEAK")  # mm
S_ORI_SQ = SUMMARY.field("S_ORI_SQ")  # deg^2
S_ORI_PEAK = SUMMARY.field("S_ORI_PEAK")  # deg
S_KEPT = SUMMARY.field("S_KEPT")  # samples with t >= settle
S_TAU_SQ = SUMMARY.field("S_TAU_SQ")  # sum of tau_i^2 over commanded samples with t >= settle, (N m)^2
S_TAU_PEAK = SUMMARY.field("S_TAU_PEAK")  # N m
S_TAU_COUNT = SUMMARY.field("S_TAU_COUNT")  # commanded samples with t >= settle
S_SIGMA = SUMMARY.field("S_SIGMA")  # lowest smallest singular value of the plant's J, all samples
S_SATURATED = SUMMARY.field("S_SATURATED")  # samples with a clipped torque
S_POS_FINAL = SUMMARY.field("S_POS_FINAL")  # mm, last sample
S_ORI_FINAL = SUMMARY.field("S_ORI_FINAL")  # deg, last sample
S_SPEED_RATIO = SUMMARY.field("S_SPEED_RATIO")  # largest |qd_i| / velocity limit_i over the samples
SUMMARY_WIDTH = SUMMARY.close()
SUMMARY.check(globals())

_DEG = 180.0 / math.pi


@njit(**_OPTS)
def _errors(pose, home, gd):
    """``(position error mm, orientation error deg)`` of ``pose home`` against ``gd`` (3, 4)."""
    # g = pose home
    g00 = pose[0, 0] * home[0, 0] + pose[0, 1] * home[1, 0] + pose[0, 2] * home[2, 0]
    g01 = pose[0, 0] * home[0, 1] + pose[0, 1] * home[1, 1] + pose[0, 2] * home[2, 1]
    g02 = pose[0, 0] * home[0, 2] + pose[0, 1] * home[1, 2] + pose[0, 2] * home[2, 2]
    g10 = pose[1, 0] * home[0, 0] + pose[1, 1] * home[1, 0] + pose[1, 2] * home[2, 0]
    g11 = pose[1, 0] * home[0, 1] + pose[1, 1] * home[1, 1] + pose[1, 2] * home[2, 1]
    g12 = pose[1, 0] * home[0, 2] + pose[1, 1] * home[1, 2] + pose[1, 2] * home[2, 2]
    g20 = pose[2, 0] * home[0, 0] + pose[2, 1] * home[1, 0] + pose[2, 2] * home[2, 0]
    g21 = pose[2, 0] * home[0, 1] + pose[2, 1] * home[1, 1] + pose[2, 2] * home[2, 1]
    g22 = pose[2, 0] * home[0, 2] + pose[2, 1] * home[1, 2] + pose[2, 2] * home[2, 2]
    p0 = pose[0, 0] * home[0, 3] + pose[0, 1] * home[1, 3] + pose[0, 2] * home[2, 3] + pose[0, 3]
    p1 = pose[1, 0] * home[0, 3] + pose[1, 1] * home[1, 3] + pose[1, 2] * home[2, 3] + pose[1, 3]
    p2 = pose[2, 0] * home[0, 3] + pose[2, 1] * home[1, 3] + pose[2, 2] * home[2, 3] + pose[2, 3]
    d0, d1, d2 = p0 - gd[0, 3], p1 - gd[1, 3], p2 - gd[2, 3]
    pos = 1e3 * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    # M = R Rd': the angle atan2(|vee(M - M')| / 2, (tr M - 1) / 2), as chasles.metrics.rotation_angle
    m00 = g00 * gd[0, 0] + g01 * gd[0, 1] + g02 * gd[0, 2]
    m11 = g10 * gd[1, 0] + g11 * gd[1, 1] + g12 * gd[1, 2]
    m22 = g20 * gd[2, 0] + g21 * gd[2, 1] + g22 * gd[2, 2]
    m01 = g00 * gd[1, 0] + g01 * gd[1, 1] + g02 * gd[1, 2]
    m10 = g10 * gd[0, 0] + g11 * gd[0, 1] + g12 * gd[0, 2]
    m02 = g00 * gd[2, 0] + g01 * gd[2, 1] + g02 * gd[2, 2]
    m20 = g20 * gd[0, 0] + g21 * gd[0, 1] + g22 * gd[0, 2]
    m12 = g10 * gd[2, 0] + g11 * gd[2, 1] + g12 * gd[2, 2]
    m21 = g20 * gd[1, 0] + g21 * gd[1, 1] + g22 * gd[1, 2]
    v0, v1, v2 = m21 - m12, m02 - m20, m10 - m01
    s = 0.5 * math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    c = 0.5 * (m00 + m11 + m22 - 1.0)
    return pos, _DEG * math.atan2(s, c)


@njit(**_OPTS)
def _sigma_min(work, n, G, v, p, B):
    """Smallest singular value of the Jacobian in ``work[:, 0:6]`` (after ``_kinematics``)."""
    k = 6 if n >= 6 else n  # J J' (6 x 6) or J' J (n x n)
    for r in range(k):
        for c in range(r + 1):
            x = 0.0
            if n >= 6:
                for i in range(n):
                    x += work[i, r] * work[i, c]
            else:
                for a in range(6):
                    x += work[r, a] * work[c, a]
            G[r, c] = x
            G[c, r] = x
    Gk = G[:k, :k]
    lam, mean = _smallest_eigenvalue_spd(Gk, v, p)
    if lam > _SQUARING_LIMIT * mean:
        return math.sqrt(lam)
    # rows of J (6 x n) or of J' (n x 6): k <= columns either way
    m = n if n >= 6 else 6
    Bk = B[:k, :m]
    for r in range(k):
        for c in range(m):
            Bk[r, c] = work[c, r] if n >= 6 else work[r, c]
    return _jacobi_sigma_min_rows(Bk, _JACOBI_TOL)


@njit(**_OPTS)
def _record(summary, k, t, settle, pos, ori, sigma, qd, speed_limit):
    """Add one sample's errors, singular value and speed to the running summary."""
    if t >= settle:
        summary[S_POS_SQ] += pos * pos
        summary[S_ORI_SQ] += ori * ori
        if not pos <= summary[S_POS_PEAK]:  # NaN propagates, as numpy's max
            summary[S_POS_PEAK] = pos
        if not ori <= summary[S_ORI_PEAK]:
            summary[S_ORI_PEAK] = ori
        summary[S_KEPT] += 1.0
    if sigma < summary[S_SIGMA]:
        summary[S_SIGMA] = sigma
    summary[S_POS_FINAL] = pos
    summary[S_ORI_FINAL] = ori
    for i in range(qd.shape[0]):
        lim = speed_limit[i]
        if lim > 0.0 and math.isfinite(lim):
            r = abs(qd[i]) / lim
            if r > summary[S_SPEED_RATIO]:
                summary[S_SPEED_RATIO] = r


@njit(**_OPTS)
def _write_reference(law, row):
    """``law[GD : GD + 24] = row``: the desired pose's rows, twist and twist rate of one step."""
    for c in range(24):
        law[GD + c] = row[c]


@njit(**_OPTS)
def run_one(
    plant_links, plant_home, links, home, law, diag, gravity, substeps, q0, qd0, lower, upper, speed_stop,
    speed_limit, torque_max, dt, steps, settle, gd, has_path, ref, reuse, keep, q_out, qd_out, tau_out, sat_out,
    summary, last,
):  # fmt: skip
    """One closed loop; returns ``(status code, samples kept)``.

    ``plant_links`` (n, LINK_WIDTH), ``plant_home`` (4, 4): the plant;
    ``links``, ``home``: the law's model; ``law``, ``diag``: the law (a copy
    of its own, updated in place) and its counts; ``gravity`` (3,) m/s^2;
    ``q0``, ``qd0``, ``lower``, ``upper``, ``speed_stop``, ``speed_limit``,
    ``torque_max`` (n,); ``gd`` (steps + 1, 3, 4) the desired poses (read
    when ``has_path``); ``ref`` (steps + 1, 24) the ``g_d`` rows, ``V_d``, ``dV_d`` written into a
    ``REFERENCE`` law before each step (one dummy row when no law needs them); ``reuse``: the plant's kinematics are the model's and
    the law controls the full task (its pose and ``sigma_min`` are the
    plant's); ``q_out``, ``qd_out``, ``tau_out`` (steps + 1, n) and
    ``sat_out`` (steps + 1,) written when ``keep``; ``summary``
    (SUMMARY_WIDTH,) and ``last`` (2 n,: the last sample's q, qd) written.
    """
    n = plant_links.shape[0]
    work, square, vecs, pose, svd, scratch, G, ev, ep, B = _loop_scratch(n)
    tau = np.empty(n)
    q = q0.copy()
    qd = qd0.copy()
    q_new = np.empty(n)
    qd_new = np.empty(n)
    _reset_summary(summary)
    nan = np.nan
    status = OK
    samples = 0
    for k in range(steps + 1):
        t = k * dt
        if not (_all_finite(q) and _all_finite(qd)):
            status = NONFINITE
            break
        stop = _stop(q, qd, lower, upper, speed_stop)
        if stop == OK and not (_all_within(q, _MAX_Q) and _all_within(qd, _MAX_QD)):
            stop = STATE_BOUND
        elif stop == OK:
            if ref.shape[0] > k and law[KIND] == REFERENCE:  # a path evaluated beforehand, step by step
                _write_reference(law, ref[k])
            code = law_step(links, home, law, t, q, qd, work, square, vecs, pose, svd, scratch, tau, diag)
            if code != 0:
                stop = SINGULAR
            elif not _all_finite(tau):
                stop = NONFINITE_TORQUE
        for i in range(n):
            last[i] = q[i]
            last[n + i] = qd[i]
        samples = k + 1
        if stop != OK:
            # the state at the failure, no torque from it
            _kinematics(plant_links, q, work, False, pose)
            pos, ori = _errors(pose, plant_home, gd[k]) if has_path else (nan, nan)
            _record(summary, k, t, settle, pos, ori, _sigma_min(work, n, G, ev, ep, B), qd, speed_limit)
            if keep:
                tau[:] = nan
                _keep(k, q, qd, tau, False, q_out, qd_out, tau_out, sat_out)
            status = stop
            break
        clipped = clip_torque(tau, torque_max)
        if reuse:
            sigma = diag[D_SIGMA]
        else:
            _kinematics(plant_links, q, work, False, pose)
            sigma = _sigma_min(work, n, G, ev, ep, B)
        pos, ori = _errors(pose, plant_home, gd[k]) if has_path else (nan, nan)
        _record(summary, k, t, settle, pos, ori, sigma, qd, speed_limit)
        _record_torque(summary, t, settle, tau, clipped)
        if keep:
            _keep(k, q, qd, tau, clipped, q_out, qd_out, tau_out, sat_out)
        if k == steps:
            break
        _rk4(plant_links, q, qd, tau, dt, substeps, gravity, True, work, square, vecs, pose, q_new, qd_new)
        if not (_all_finite(q_new) and _all_finite(qd_new)):
            status = NONFINITE
            break
        for i in range(n):
            q[i] = q_new[i]
            qd[i] = qd_new[i]
    return status, samples


@njit(inline="always", **_OPTS)
def _loop_scratch(n):
    """The workspaces of one loop: the law step's (``work``, ``square``, ``vecs``, ``pose``, ``svd``,
    ``scratch``) and the plant's singular value's (``G``, ``ev``, ``ep``, ``B``)."""
    work, square, vecs = new_work(n)
    return (
        work, square, vecs, np.empty((3, 4)), np.empty((SVD_ROWS, 6)), new_law_scratch(n),
        np.empty((6, 6)), np.empty(6), np.empty(6), np.empty((6, max(n, 6))),
    )  # fmt: skip


@njit(inline="always", **_OPTS)
def _reset_summary(summary):
    for c in range(SUMMARY_WIDTH):
        summary[c] = 0.0
    summary[S_POS_PEAK] = -np.inf
    summary[S_ORI_PEAK] = -np.inf
    summary[S_TAU_PEAK] = -np.inf
    summary[S_SIGMA] = np.inf


@njit(inline="always", **_OPTS)
def _stop(q, qd, lower, upper, speed_stop):
    """:data:`JOINT_LIMIT`, :data:`VELOCITY_LIMIT` or :data:`OK`."""
    for i in range(q.shape[0]):
        if q[i] < lower[i] or q[i] > upper[i]:
            return JOINT_LIMIT
    for i in range(q.shape[0]):
        if abs(qd[i]) > speed_stop[i]:
            return VELOCITY_LIMIT
    return OK


@njit(inline="always", **_OPTS)
def _record_torque(summary, t, settle, tau, clipped):
    """Add one commanded sample's torques to the running summary."""
    if clipped:
        summary[S_SATURATED] += 1.0
    if t >= settle:
        for i in range(tau.shape[0]):
            a = abs(tau[i])
            summary[S_TAU_SQ] += a * a
            if not a <= summary[S_TAU_PEAK]:
                summary[S_TAU_PEAK] = a
        summary[S_TAU_COUNT] += 1.0


@njit(inline="always", **_OPTS)
def _keep(k, q, qd, tau, clipped, q_out, qd_out, tau_out, sat_out):
    for i in range(q.shape[0]):
        q_out[k, i] = q[i]
        qd_out[k, i] = qd[i]
        tau_out[k, i] = tau[i]
    sat_out[k] = clipped


@njit(parallel=True, **_OPTS)
def run_batch(
    plant_links, plant_home, links, home, model_index, laws, diags, gravity, substeps, q0, qd0, lower, upper,
    speed_stop, speed_limit, torque_max, dt, steps, settle, gd, has_path, ref, reuse, keep, q_out, qd_out, tau_out,
    sat_out, status, samples, summary, last,
):  # fmt: skip
    """:func:`run_one` on each of ``N`` runs, in parallel.

    Per run (leading axis ``N``): ``plant_links`` (N, n, LINK_WIDTH),
    ``plant_home`` (N, 4, 4), ``model_index`` (N,) into the models'
    ``links`` (M, n, LINK_WIDTH) and ``home`` (M, 4, 4), ``laws`` (N, L),
    ``diags`` (N, 5), ``gravity`` (N, 3), ``substeps`` (N,), ``q0``, ``qd0``,
    ``lower``, ``upper``, ``speed_stop``, ``speed_limit``, ``torque_max``
    (N, n), ``reuse`` (N,); outputs ``status``, ``samples`` (N,),
    ``summary`` (N, SUMMARY_WIDTH), ``last`` (N, 2 n), and with ``keep``
    ``q_out``, ``qd_out``, ``tau_out`` (N, steps + 1, n), ``sat_out``
    (N, steps + 1) (else one dummy row each, never written).
    """
    N = q0.shape[0]
    for r in prange(N):
        j = model_index[r]
        s = r % q_out.shape[0]  # one dummy row when not keeping
        code, m = run_one(
            plant_links[r], plant_home[r], links[j], home[j], laws[r], diags[r], gravity[r], substeps[r], q0[r],
            qd0[r], lower[r], upper[r], speed_stop[r], speed_limit[r], torque_max[r], dt, steps, settle, gd,
            has_path, ref, reuse[r], keep, q_out[s], qd_out[s], tau_out[s], sat_out[s], summary[r], last[r],
        )  # fmt: skip
        status[r] = code
        samples[r] = m
