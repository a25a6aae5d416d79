"""The Franka arm's own external-wrench estimate (O_F_ext_hat_K) in chasles' convention, and the drive feeding it.

The conversion is checked by mechanics that do not use it: a point force at K has moment p_K x f about the
base origin, and the power of a wrench on any twist is the same computed at K (f . v_K + m_K . omega) or
at the origin (chasles' pairing). The drive is checked in its dry run (the rehearsal arm reports zero) and
on franka-sim (slow), which sends the field in every state.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from chasles import models
from chasles.errors import ArgumentError
from chasles.hardware.franka import driver as franka
from chasles.hardware.franka.wrench import franka_wrench, from_franka_wrench, state_wrench

from .conftest import HoldRecordingWrench

QR = np.array(models.fr3().configurations["qr"])
BOX = [[-1.0, -1.0, -0.2], [1.0, 1.0, 1.5]]


def _pose(rng):
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng.integers(1 << 31)).as_matrix()
    T[:3, 3] = rng.uniform(-0.8, 0.8, 3)
    return T


def test_a_point_force_at_k_has_the_lever_arm_moment_and_the_environments_sign():
    rng = np.random.default_rng(2401)
    for _ in range(5):
        O_T_K = _pose(rng)
        f_env = rng.uniform(-20, 20, 3)  # the environment pushes the arm with f_env at K
        reported = np.concatenate([-f_env, np.zeros(3)])  # libfranka: the robot's push on the environment
        w = from_franka_wrench(reported, O_T_K)
        np.testing.assert_allclose(w[3:], f_env, rtol=0, atol=1e-12)
        np.testing.assert_allclose(w[:3], np.cross(O_T_K[:3, 3], f_env), rtol=0, atol=1e-12)


def test_the_power_on_any_twist_is_the_same_at_k_and_at_the_origin_and_the_inverse_round_trips():
    rng = np.random.default_rng(2402)
    for _ in range(5):
        O_T_K = _pose(rng)
        F = rng.uniform(-10, 10, 6)  # (force, moment about K), robot on environment
        w = from_franka_wrench(F, O_T_K)
        omega, v_origin = rng.normal(size=3), rng.normal(size=3)  # a spatial twist (omega, v at the origin)
        v_K = v_origin + np.cross(omega, O_T_K[:3, 3])
        power_at_K = -(F[:3] @ v_K + F[3:] @ omega)  # the environment's wrench on the arm, at K
        assert w @ np.concatenate([omega, v_origin]) == pytest.approx(power_at_K, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(franka_wrench(w, O_T_K), F, rtol=0, atol=1e-12)


def test_a_state_places_k_by_ee_t_k():
    rng = np.random.default_rng(2403)
    O_T_EE, EE_T_K = _pose(rng), _pose(rng)
    F = rng.uniform(-10, 10, 6)

    pose = {"O_T_EE": list(O_T_EE.T.ravel()), "EE_T_K": list(EE_T_K.T.ravel())}  # column-major, as sent
    state = SimpleNamespace(O_F_ext_hat_K=list(F), **pose)
    np.testing.assert_allclose(state_wrench(state), from_franka_wrench(F, O_T_EE @ EE_T_K), atol=1e-12)
    assert np.all(np.isnan(state_wrench(SimpleNamespace(**pose))))  # a state without the field
    with pytest.raises(ArgumentError, match="O_F_ext_hat_K must be 6 numbers"):
        from_franka_wrench([1.0, 2.0], np.eye(4))


def test_the_dry_run_feeds_and_records_the_rehearsal_arms_zero_wrench():
    model = models.fr3()
    law = HoldRecordingWrench(model, QR, 0.2)
    limits = franka.SafetyLimits(workspace=BOX, deadline=0.05, max_consecutive_misses=100)
    res = franka.drive(law, dry_run=True, pace=False, q_start=QR, duration=0.2, limits=limits)
    assert res.status == "ok", res.message
    assert res.wrench is not None and res.wrench.shape == (len(res.t), 6)
    assert len(law.seen) == len(res.t)  # once per cycle of the law
    np.testing.assert_array_equal(np.array(law.seen), 0.0)
    np.testing.assert_array_equal(res.wrench, 0.0)


@pytest.mark.slow
def test_franka_sim_sends_o_f_ext_hat_k_and_the_drive_feeds_it_each_cycle(franka_sim):
    """franka-sim reports the field in every state (as zeros: it does not estimate contact); the drive reads,
    converts, records and feeds it every cycle."""
    pylibfranka = pytest.importorskip("pylibfranka")
    state = pylibfranka.Robot("127.0.0.1", pylibfranka.RealtimeConfig.kIgnore).read_once()
    assert len(state.O_F_ext_hat_K) == 6 and len(state.EE_T_K) == 16
    expected = state_wrench(state)
    assert np.all(np.isfinite(expected))
    model = models.fr3()
    q_now = np.array(state.q)
    law = HoldRecordingWrench(model, q_now, 0.5)
    # The loop's pace is not what is tested: a compute deadline and a state-stream watchdog loose enough for a
    # loaded machine (franka-sim stalls its stream up to ~30 ms there, over the default 20 cycles: "arm_lost")
    limits = franka.SafetyLimits(workspace=BOX, deadline=0.05, max_consecutive_misses=100, max_missing_states=100)
    res = franka.drive(law, "127.0.0.1", duration=0.5, q_start=q_now, realtime=False, limits=limits)
    assert res.status == "ok", res.message
    assert res.wrench.shape == (len(res.t), 6) and np.all(np.isfinite(res.wrench))
    assert len(law.seen) >= len(res.t)
    np.testing.assert_allclose(res.wrench, np.broadcast_to(expected, res.wrench.shape), atol=1e-9)


def test_the_drive_runs_a_law_fed_by_a_momentum_observer_instead_of_the_arms_estimate():
    """observed(law, observer) in the drive: the warm-up and reset pass, the law is fed the observer's wrench
    every cycle (zero here: the rehearsal arm, held still, touches nothing), never the arm's."""
    from chasles.estimate import MomentumObserver, observed

    model = models.fr3()
    law = HoldRecordingWrench(model, QR, 0.2)
    observer = MomentumObserver(model, gain=100.0, friction=False)  # the rehearsal arm has no friction
    limits = franka.SafetyLimits(workspace=BOX, deadline=0.05, max_consecutive_misses=100)
    res = franka.drive(observed(law, observer), dry_run=True, pace=False, q_start=QR, duration=0.2, limits=limits)
    assert res.status == "ok", res.message
    assert len(law.seen) == len(res.t)
    np.testing.assert_allclose(np.array(law.seen), 0.0, atol=1e-9)
