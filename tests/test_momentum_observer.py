"""chasles.estimate.MomentumObserver: the external joint torque and tool wrench from q, qd and tau.

Oracles: Pinocchio's Coriolis matrix and finite differences of the mass matrix (dA/dt = C + C^T),
the closed-form step response of a first-order lag, the wrench a RigidBodyPlant is given, and MuJoCo's
own dynamics under a force it applies (xfrc_applied) from a compliant wall at its tool site.
"""

import numpy as np
import pytest

import chasles
from chasles import models
from chasles.errors import ArgumentError, ArgumentTypeError, SingularConfigurationError
from chasles.estimate import MomentumObserver, observed
from chasles.estimate.momentum import coriolis_transpose_rate
from chasles.plants import RigidBodyPlant

Q0 = np.array([0.1, -0.4, 0.3, 0.2, 0.5, -0.1])


class _Press:
    """Gravity and a joint PD towards q_goal; records the wrenches it is given (a stand-in force law)."""

    def __init__(self, robot, q_goal, kp=50.0, kd=10.0):
        self.model, self.q_goal, self.kp, self.kd, self.seen = robot, np.asarray(q_goal, float), kp, kd, []

    def reset(self):
        self.seen = []

    def observe_wrench(self, w):
        self.seen.append(np.array(w))

    def torque(self, t, q, qd):
        return chasles.dynamics.gravity_torque(self.model, q) - self.kp * (q - self.q_goal) - self.kd * qd


def _wall(robot, height, stiffness):
    """A spring floor under the tool point at z = height (N/m), as (moment about the origin, force)."""

    def wrench(q, qd):
        p = robot.fk(q)[:3, 3]
        force = np.array([0.0, 0.0, stiffness * max(0.0, height - p[2])])
        return np.concatenate([np.cross(p, force), force])

    return wrench


def test_coriolis_matrix_is_pinocchios_and_its_sum_with_its_transpose_is_the_mass_matrix_rate(tmp_path):
    """The C^T qd the observer uses: C is Pinocchio's, and dA/dt = C + C^T (central differences)."""
    pin = pytest.importorskip("pinocchio")
    robot = models.puma560()
    path = tmp_path / "puma.urdf"
    chasles.urdf.to_urdf(robot, path)
    model = pin.buildModelFromUrdf(str(path))
    model.armature[:] = robot.armature
    data = model.createData()
    rng = np.random.default_rng(2405)
    for _ in range(4):
        q, qd = rng.uniform(-1.5, 1.5, 6), rng.uniform(-2, 2, 6)
        C = chasles.dynamics.coriolis_matrix(robot, q, qd)
        C_pin = pin.computeCoriolisMatrix(model, data, q, qd)
        np.testing.assert_allclose(C, C_pin, rtol=0, atol=1e-12)
        np.testing.assert_allclose(coriolis_transpose_rate(robot, q, qd), C_pin.T @ qd, rtol=0, atol=1e-12)
        e = 1e-6
        A_rate = (chasles.dynamics.mass_matrix(robot, q + e * qd) - chasles.dynamics.mass_matrix(robot, q - e * qd)) / (
            2 * e
        )
        np.testing.assert_allclose(C + C.T, A_rate, rtol=0, atol=1e-8)


@pytest.mark.parametrize("gain", [50.0, [20.0, 40.0, 60.0, 80.0, 100.0, 120.0]])
def test_a_constant_wrench_on_a_still_arm_is_seen_through_the_first_order_lag(gain):
    """Held still against gravity and a constant push: r(t) = (1 - exp(-K t)) J^T w to round-off."""
    robot = models.puma560()
    w = np.array([0.3, -0.2, 0.5, 4.0, -3.0, 6.0])
    J = robot.jacobian(Q0)
    tau = chasles.dynamics.gravity_torque(robot, Q0) - J.T @ w  # balances gravity and the push: qdd = 0
    plant = RigidBodyPlant(robot, external_wrench=w)
    plant.reset(Q0, np.zeros(6))
    observer = MomentumObserver(robot, gain=gain, period=1e-3)
    observer.update(0.0, Q0, np.zeros(6), tau)
    K, worst = np.broadcast_to(gain, (6,)), 0.0
    for k in range(1, 301):
        plant.advance(tau, 1e-3)
        q, qd = plant.state()
        r = observer.update(k * 1e-3, q, qd, tau)
        worst = max(worst, np.abs(r - (1 - np.exp(-K * k * 1e-3)) * (J.T @ w)).max())
    assert worst < 1e-12  # measured 4e-15
    lagged = np.linalg.solve(J.T, (1 - np.exp(-K * 0.3)) * (J.T @ w))  # the wrench the lagged r explains
    np.testing.assert_allclose(observer.wrench(), lagged, rtol=0, atol=1e-12)
    assert not observer.singular


def test_a_moving_arm_without_contact_has_a_residual_near_zero():
    """Friction, Coriolis and gravity are all subtracted: a free motion leaves r at discretisation level."""
    robot = models.puma560()
    plant = RigidBodyPlant(robot)
    law = _Press(robot, Q0 + 0.4)
    observer = MomentumObserver(robot, gain=100.0)
    result = chasles.simulate(plant, observed(law, observer), Q0, duration=0.5, control_period=1e-3)
    assert result.ok, result.message
    assert np.abs(result.qd).max() > 0.5  # it moves
    assert np.abs(observer.joint_torque()).max() < 1e-3  # N m; measured 1e-5 with a 1 kHz trapezoid
    without = MomentumObserver(robot, gain=100.0, friction=False)
    chasles.simulate(plant, observed(law, without), Q0, duration=0.5, control_period=1e-3)
    friction = chasles.dynamics.friction_torque(robot, result.qd[-1])
    np.testing.assert_allclose(without.joint_torque(), -friction, atol=0.05 * np.abs(friction).max())


def test_a_spring_wall_is_estimated_through_the_lag_and_fed_to_the_law():
    """Pressed into a spring floor: the law is fed the observer's wrench; it tracks the plant's wrench
    within the lag (5 % of the peak force, RMS) and settles on it."""
    robot = models.puma560()
    z = robot.fk(Q0)[2, 3]
    plant = RigidBodyPlant(robot, external_wrench=_wall(robot, z - 0.01, 3000.0))
    goal = Q0 + np.array([0.0, -0.3, 0.0, 0.0, 0.0, 0.0])
    assert robot.fk(goal)[2, 3] < z - 0.02  # the goal is below the floor
    law = _Press(robot, goal)
    observer = MomentumObserver(robot, gain=200.0)
    result = chasles.simulate(plant, observed(law, observer), Q0, duration=1.0, control_period=1e-3)
    assert result.ok, result.message
    seen = np.array(law.seen)
    true = result.wrench[: len(seen)]
    peak = np.abs(true[:, 3:]).max()
    assert peak > 5.0
    rms = np.sqrt(np.mean(np.sum((seen[:, 3:] - true[:, 3:]) ** 2, axis=1)))
    assert rms < 0.05 * peak, (rms, peak)
    print(f"observer vs truth: RMS {rms:.4g} N, peak {peak:.4g} N, ratio {rms / peak:.4f}")
    np.testing.assert_allclose(seen[-1], true[-1], atol=5e-3 * peak)  # measured 1e-3: still settling


def test_mujoco_compliant_wall_against_the_observer():
    """MuJoCo runs the arm and pushes its tool body with xfrc_applied from a spring-damper floor at the
    tool site, re-evaluated every MuJoCo step; the observer (chasles' model only) follows that wrench
    within 5 % of the peak force, RMS over the contact run."""
    pytest.importorskip("mujoco")
    import mujoco

    from chasles.plants import MujocoPlant

    robot = models.puma560().replace(coulomb=np.zeros(6))

    class _Floor(MujocoPlant):
        measures_wrench = True

        def __init__(self, robot, height, stiffness, damping):
            super().__init__(robot, timestep=1e-3, substeps=4, joint_limits=False)
            self.height, self.k, self.c = height, stiffness, damping
            self.site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "tool")
            self.body = self.model.nbody - 1

        def _floor_wrench(self):
            p = self.data.site_xpos[self.site].copy()
            vel = np.zeros(6)
            mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self.site, vel, 0)
            depth = self.height - p[2]
            fz = max(0.0, self.k * depth - self.c * vel[5]) if depth > 0 else 0.0
            force = np.array([0.0, 0.0, fz])
            return p, force

        def external_wrench(self):
            mujoco.mj_forward(self.model, self.data)
            p, force = self._floor_wrench()
            return np.concatenate([np.cross(p, force), force])

        def advance(self, tau, duration):
            for _ in range(self.steps_in(duration)):
                mujoco.mj_forward(self.model, self.data)
                p, force = self._floor_wrench()
                com = self.data.xipos[self.body]
                self.data.xfrc_applied[self.body] = np.concatenate([force, np.cross(p - com, force)])
                self.data.qfrc_applied[:] = tau
                mujoco.mj_step(self.model, self.data)

    z = robot.fk(Q0)[2, 3]
    plant = _Floor(robot, z - 0.01, 5000.0, 50.0)
    law = _Press(robot, Q0 + np.array([0.0, -0.3, 0.0, 0.0, 0.0, 0.0]))
    observer = MomentumObserver(robot, gain=200.0)
    result = chasles.simulate(plant, observed(law, observer), Q0, duration=1.0, control_period=1e-3)
    assert result.ok, result.message
    seen, true = np.array(law.seen), result.wrench[: len(law.seen)]
    peak = np.linalg.norm(true[:, 3:], axis=1).max()
    assert peak > 5.0
    rms = np.sqrt(np.mean(np.sum((seen[:, 3:] - true[:, 3:]) ** 2, axis=1)))
    assert rms < 0.05 * peak, (rms, peak)
    print(f"observer vs truth: RMS {rms:.4g} N, peak {peak:.4g} N, ratio {rms / peak:.4f}")


def _box_plant(robot, top, centre, radius=0.02):
    """A MujocoPlant with contacts on, a sphere at the tool site and a box whose top is at z = top (m).

    ``external_wrench()`` is MuJoCo's contact wrench on the tip from ``mj_contactForce`` (the contact frame
    turned to the world; MuJoCo's force acts on geom2), moment about the base origin at each contact point.
    """
    import mujoco

    from chasles.plants import MujocoPlant

    class _Box(MujocoPlant):
        measures_wrench = True

        def __init__(self):
            super().__init__(robot, timestep=1e-3, substeps=4, joint_limits=False)
            xml = self.xml.replace('<flag contact="disable" autoreset="disable" />', '<flag autoreset="disable" />')
            assert xml != self.xml
            i = xml.index('<site name="tool"')
            pos = xml[i:].split('pos="')[1].split('"')[0]
            tip = (
                f'<geom name="tip" type="sphere" size="{radius}" pos="{pos}" mass="0" contype="1" '
                'conaffinity="1" condim="3" friction="0.5 0.005 0.0001"/>\n'
            )
            box = (
                f'<geom name="box" type="box" size="0.2 0.2 0.05" pos="{centre[0]} {centre[1]} {top - 0.05}" '
                'contype="1" conaffinity="1" condim="3"/>'
            )
            self.xml = (xml[:i] + tip + xml[i:]).replace("<worldbody>", "<worldbody>\n" + box, 1)
            self.model = mujoco.MjModel.from_xml_string(self.xml)
            self.data = mujoco.MjData(self.model)
            self.tip = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "tip")

        def external_wrench(self):
            mujoco.mj_forward(self.model, self.data)
            w, f6 = np.zeros(6), np.zeros(6)
            for i in range(self.data.ncon):
                c = self.data.contact[i]
                if self.tip not in (c.geom1, c.geom2):
                    continue
                mujoco.mj_contactForce(self.model, self.data, i, f6)
                f = c.frame.reshape(3, 3).T @ f6[:3]  # on geom2, world frame
                f = -f if c.geom1 == self.tip else f
                w += np.concatenate([np.cross(c.pos, f), f])
            return w

    return _Box()


def test_mujoco_contact_on_a_box_against_mj_contact_force():
    """The issue's check: the tool tip pressed on a box in MuJoCo (impact, then a steady push with friction);
    the observer's force against MuJoCo's contact force is within 5 % of the peak force, RMS over the run."""
    pytest.importorskip("mujoco")
    robot = models.puma560().replace(coulomb=np.zeros(6))
    tool = robot.fk(Q0)[:3, 3]
    plant = _box_plant(robot, top=tool[2] - 0.03, centre=tool)  # the tip's sphere (2 cm) 1 cm above the box
    law = _Press(robot, Q0 + np.array([0.0, -0.3, 0.0, 0.0, 0.0, 0.0]))
    observer = MomentumObserver(robot, gain=500.0)  # a 2 ms time constant: the impact lasts a few ms
    result = chasles.simulate(plant, observed(law, observer), Q0, duration=1.0, control_period=1e-3)
    assert result.ok, result.message
    seen, true = np.array(law.seen), result.wrench[: len(law.seen)]
    touching = np.linalg.norm(true[:, 3:], axis=1) > 0
    assert 0.05 < result.t[np.argmax(touching)] < 0.3 and true[-1, 5] > 10.0  # it lands, then pushes down
    peak = np.linalg.norm(true[:, 3:], axis=1).max()
    rms = np.sqrt(np.mean(np.sum((seen[:, 3:] - true[:, 3:]) ** 2, axis=1)))
    print(f"observer vs mj_contactForce: RMS {rms:.4g} N, peak {peak:.4g} N, ratio {rms / peak:.4f}")
    assert rms < 0.05 * peak, (rms, peak)  # measured 2.9 %: the impact's peak, seen through the 2 ms lag
    np.testing.assert_allclose(seen[-1], true[-1], atol=1e-4 * peak)  # steady push: measured 9e-6 of the peak


def test_a_redundant_arm_gets_the_least_squares_wrench_and_a_singular_one_is_reported():
    """Panda (7 joints): a residual J^T w gives back w; the PUMA at its wrist singularity is reported."""
    robot = models.panda()
    rng = np.random.default_rng(7)
    q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.3]) + rng.uniform(-0.1, 0.1, 7)
    w = rng.uniform(-3, 3, 6)
    observer = MomentumObserver(robot, gain=10.0)
    observer.reset(0.0, q, np.zeros(7))
    observer._r = robot.jacobian(q).T @ w  # a residual that a tool wrench explains exactly
    np.testing.assert_allclose(observer.wrench(), w, rtol=0, atol=1e-12)
    assert not observer.singular
    puma = models.puma560()
    wrist = np.array([0.1, -0.4, 0.3, 0.2, 0.0, -0.1])  # q5 = 0: joints 4 and 6 aligned
    observer = MomentumObserver(puma, gain=10.0)
    observer.reset(0.0, wrist, np.zeros(6))
    assert np.all(np.isfinite(observer.wrench()))
    assert observer.singular and observer.smallest_singular_value < 1e-9
    with pytest.raises(SingularConfigurationError, match="singular"):
        observer.wrench(strict=True)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"gain": 0.0}, ArgumentError, "gain must be positive"),
        ({"gain": [1.0, 2.0]}, ArgumentError, "gain must be a positive number or 6"),
        ({"gain": 1.0, "period": -1e-3}, ArgumentError, "period must be None or a positive"),
        ({"gain": 1.0, "friction": "yes"}, ArgumentTypeError, "friction must be True or False"),
        ({"gain": 1.0, "gravity": [0, 0]}, ArgumentError, "gravity must be 3 finite"),
    ],
)
def test_bad_arguments_are_refused(kwargs, error, match):
    with pytest.raises(error, match=match):
        MomentumObserver(models.puma560(), **kwargs)


def test_bad_updates_are_refused():
    robot = models.puma560()
    observer = MomentumObserver(robot, gain=10.0)
    observer.update(0.0, Q0, np.zeros(6), np.zeros(6))
    with pytest.raises(ArgumentError, match="t must increase"):
        observer.update(0.0, Q0, np.zeros(6), np.zeros(6))
    observer.update(1e-3, Q0, np.zeros(6), np.ones(6))
    assert np.any(observer.joint_torque() != 0)
    observer.update(0.0, Q0, np.zeros(6), np.ones(6))  # the clock went back: a new run, from rest
    np.testing.assert_array_equal(observer.joint_torque(), 0.0)
    with pytest.raises(ArgumentError, match="tau must be 6 finite"):
        observer.update(1e-3, Q0, np.zeros(6), [np.nan] * 6)
    with pytest.raises(ArgumentTypeError, match="robot must be"):
        MomentumObserver("puma", gain=1.0)
    with pytest.raises(ArgumentTypeError, match="observe_wrench"):
        observed(object(), observer)


def test_the_observed_law_shows_the_laws_attributes_but_not_its_observe_wrench():
    robot = models.puma560()
    law = _Press(robot, Q0)
    wrapped = observed(law, MomentumObserver(robot, gain=10.0))
    assert wrapped.q_goal is law.q_goal and wrapped.model is robot
    assert not hasattr(wrapped, "observe_wrench")  # simulate feeds it no sensor
    with pytest.raises(AttributeError):
        wrapped.no_such_attribute  # noqa: B018


# ------------------------------------------------------------ the compiled step
def _fr3_pinocchio(robot, tmp_path):
    pin = pytest.importorskip("pinocchio")
    path = tmp_path / "arm.urdf"
    chasles.urdf.to_urdf(robot, path)
    model = pin.buildModelFromUrdf(str(path))
    model.armature[:] = robot.armature
    return pin, model, model.createData()


def test_the_compiled_coriolis_transpose_rate_is_the_references_and_pinocchios(tmp_path):
    from chasles._compiled.observer import coriolis_transpose_rate as compiled_rate

    robot = models.fr3()
    pin, model, data = _fr3_pinocchio(robot, tmp_path)
    rng = np.random.default_rng(2433)
    for _ in range(5):
        q, qd = rng.uniform(-1.5, 1.5, robot.n), rng.uniform(-2, 2, robot.n)
        fast = compiled_rate(robot, q, qd)
        reference = coriolis_transpose_rate(robot, q, qd)
        scale = np.abs(reference).max()
        np.testing.assert_allclose(fast, reference, rtol=0, atol=1e-14 * scale)  # measured: 1.4e-15 relative
        pinocchio = pin.computeCoriolisMatrix(model, data, q, qd).T @ qd
        np.testing.assert_allclose(fast, pinocchio, rtol=0, atol=2e-14 * scale)  # measured: 2.8e-15 relative
    with pytest.raises(ArgumentError, match="qd must be finite"):
        compiled_rate(robot, q, [np.inf] + [0.0] * 6)


def _run(observer, qs, qds, taus, times):
    return np.array([observer.update(t, q, qd, tau) for t, q, qd, tau in zip(times, qs, qds, taus, strict=True)])


@pytest.mark.parametrize("name", ["puma560", "fr3"])
@pytest.mark.parametrize(("period", "friction"), [(1e-3, True), (None, False)])
def test_the_compiled_update_is_the_python_reference(name, period, friction):
    """A wandering trajectory with arbitrary torques, an irregular clock and a restart: 1e-12 relative."""
    robot = models.puma560() if name == "puma560" else models.fr3()
    rng = np.random.default_rng(24)
    m = 60
    times = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, m))
    times[40:] -= times[39]  # the clock starts again: a new run
    qs = np.cumsum(rng.normal(0, 0.02, (m, robot.n)), axis=0)
    qds, taus = rng.normal(0, 1.0, (m, robot.n)), rng.normal(0, 20.0, (m, robot.n))
    fast = MomentumObserver(robot, gain=[50.0 + 10 * i for i in range(robot.n)], period=period, friction=friction)
    reference = MomentumObserver(robot, gain=fast.gain, period=period, friction=friction, compiled=False)
    r_fast, r_reference = _run(fast, qs, qds, taus, times), _run(reference, qs, qds, taus, times)
    assert np.abs(r_reference).max() > 1.0  # the torques are far from the model's: a large residual
    np.testing.assert_allclose(r_fast, r_reference, rtol=0, atol=1e-12 * np.abs(r_reference).max())
    np.testing.assert_array_equal(r_fast[40], 0.0)
    np.testing.assert_allclose(fast.wrench(), reference.wrench(), rtol=0, atol=1e-12 * np.abs(reference.wrench()).max())
    for observer in (fast, reference):  # start from a given state
        observer.reset(0.0, qs[0], qds[0])
    np.testing.assert_allclose(
        fast.update(1e-3, qs[1], qds[1], taus[1]), reference.update(1e-3, qs[1], qds[1], taus[1]), rtol=1e-12
    )


def test_the_compiled_update_takes_lists_and_read_only_arrays_and_refuses_what_is_not_finite():
    robot = models.puma560()
    rng = np.random.default_rng(5)
    q, qd, tau = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-5, 5, 6)
    reference = MomentumObserver(robot, gain=20.0, compiled=False)
    reference.update(0.0, Q0, np.zeros(6), tau)
    expected = reference.update(1e-3, q, qd, tau)
    frozen = q.copy()
    frozen.flags.writeable = False
    for q_in, qd_in, tau_in in ((list(q), list(qd), list(tau)), (frozen, qd[None, :][0], tau.astype(np.float32))):
        observer = MomentumObserver(robot, gain=20.0)
        observer.update(0, list(Q0), [0] * 6, [0] * 6)  # an int time and int lists
        np.testing.assert_allclose(observer.update(1e-3, q_in, qd_in, tau_in), expected, rtol=1e-6)  # float32 tau
    observer = MomentumObserver(robot, gain=20.0)
    observer.update(0.0, Q0, np.zeros(6), tau)
    for bad, match in (((np.full(6, np.nan), qd, tau), "q must be finite"), ((q, qd, np.full(6, np.inf)), "tau")):
        with pytest.raises(ArgumentError, match=match):
            observer.update(1e-3, *bad)
    with pytest.raises(ArgumentError, match="shape"):
        observer.update(1e-3, q[:5], qd, tau)
    np.testing.assert_allclose(observer.update(1e-3, q, qd, tau), expected, rtol=1e-12)  # the refusals changed nothing
    with pytest.raises(ArgumentTypeError, match="compiled must be True or False"):
        MomentumObserver(robot, gain=1.0, compiled=1)


def test_an_observed_force_laws_reset_resets_its_observer():
    from chasles.control import ScrewImpedanceController

    robot = models.puma560()

    class Still:
        def __init__(self, g):
            self.g = g

        def pose(self, t):
            return self.g.copy()

        def twist(self, t):
            return np.zeros(6)

        def twist_rate(self, t):
            return np.zeros(6)

    observer = MomentumObserver(robot, gain=50.0)
    law = observed(ScrewImpedanceController(robot, Still(robot.fk(Q0))), observer)
    law.torque(0.0, Q0, np.zeros(6))
    law.torque(1e-3, Q0 + 0.01, np.ones(6))
    assert np.any(observer.joint_torque() != 0)
    law.reset()
    np.testing.assert_array_equal(observer.joint_torque(), 0.0)
    np.testing.assert_array_equal(observer.wrench(), 0.0)  # no state: the next update starts it
