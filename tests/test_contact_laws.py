"""The contact laws: screw impedance, the hybrid force/motion law and the energy tank (issue 24).

Oracles: Pinocchio's forward dynamics (ABA), Jacobian, its time variation, mass matrix and SE(3)
log for the closed-loop equation; the spring wall's own force law and the plane's geometry for the
hybrid and tank runs (the law never sees the wall's position or stiffness).
"""

import numpy as np
import pytest

import chasles
from chasles import models, paths
from chasles.control import EnergyTank, HybridScrewController, ScrewImpedanceController
from chasles.errors import ArgumentError, ArgumentTypeError
from chasles.estimate import MomentumObserver, observed
from chasles.plants import RigidBodyPlant

from .conftest import PUMA_CIRCLE_SCENARIO, pinocchio_contact_samples, swap_rows

Q0 = np.array([0.1, -0.4, 0.3, 0.2, 0.5, -0.1])
#: Torque limits of the Puma 560 (N m; Corke's values), for the saturation check of the stiff wall.
PUMA_LIMITS = np.array([97.6, 186.4, 89.4, 24.2, 20.1, 21.3])


def _frictionless(robot):
    return robot.replace(viscous=np.zeros(robot.n), coulomb=np.zeros(robot.n))


class _Still:
    """A path that stays at one pose (the screw paths refuse a zero twist)."""

    def __init__(self, g):
        self.g = np.array(g, float)

    def pose(self, t):
        return self.g.copy()

    def twist(self, t):
        return np.zeros(6)

    def twist_rate(self, t):
        return np.zeros(6)


@pytest.mark.parametrize(("arm", "shaped"), [("puma560", False), ("puma560", True), ("panda", False), ("panda", True)])
def test_impedance_closed_loop_obeys_its_equation(arm, shaped, tmp_path):
    """Lambda or M (dV - dV_d) + D_s u + K_s x = w_ext, with dV from Pinocchio's ABA of tau + J' w_ext."""
    robot = _frictionless(getattr(models, arm)())
    pin = pytest.importorskip("pinocchio")
    rng = np.random.default_rng(24)
    n = robot.n
    q_start = rng.uniform(-0.5, 0.5, n) + (Q0 if n == 6 else 0.0)
    g0 = robot.fk(q_start)
    path = paths.pose_to_pose(g0, g0 @ chasles.se3.exp([0.2, -0.1, 0.3, 0.05, 0.02, -0.04]), 2.0)
    K = np.diag([40.0, 60.0, 50.0, 1500.0, 2500.0, 2000.0])
    D = np.diag([4.0, 5.0, 6.0, 150.0, 200.0, 250.0])
    M = (0.2, 3.0) if shaped else None
    law = ScrewImpedanceController(robot, path, K, D, inertia=M, null_space="none")
    for t, w, _, terms in pinocchio_contact_samples(robot, tmp_path, law, q_start, 4, rng):
        J, V, dV, g = terms["J"], terms["V"], terms["dV"], terms["g"]
        gd = path.pose(t)
        x = swap_rows(pin.log6(g @ np.linalg.inv(gd)).vector)
        Ai = np.linalg.inv(chasles.se3.Ad(gd))
        inertia = Ai.T @ np.diag([0.2] * 3 + [3.0] * 3) @ Ai if shaped else None
        if not shaped:
            inertia = np.linalg.inv(J @ np.linalg.solve(terms["A"], J.T))
        u = V - path.twist(t)
        lhs = inertia @ (dV - path.twist_rate(t)) + Ai.T @ D @ Ai @ u + Ai.T @ K @ Ai @ x
        np.testing.assert_allclose(lhs, w, rtol=0, atol=2e-11)  # 3e-12 measured


@pytest.mark.slow
@pytest.mark.parametrize("shaped", [False, True])
def test_a_constant_wrench_deflects_the_tool_by_k_inverse_w(shaped):
    """At rest under a constant w_ext: log(g_d^-1 g) = K^-1 Ad(g_d)' w_ext (the plant equal to the model)."""
    robot = models.puma560()
    g0 = robot.fk(Q0)
    force = np.array([3.0, -2.0, 5.0])
    w = np.concatenate([np.cross(g0[:3, 3] + [0.0, 0.0, 0.05], force), force])
    law = ScrewImpedanceController(robot, _Still(g0), inertia=(0.05, 5.0) if shaped else None)
    result = chasles.simulate(RigidBodyPlant(robot, external_wrench=w), law, Q0, duration=3.0 if not shaped else 2.0)
    assert result.ok, result.message
    eps = chasles.se3.log(np.linalg.inv(g0) @ robot.fk(result.q[-1]))
    expected = np.linalg.solve(law.stiffness, chasles.se3.Ad(g0).T @ w)
    # shaped: exact to the integrator's round-off (3e-13 measured). The arm's own inertia (task inertia up to 25 kg and
    # 1.5 kg m^2 here, against the default dampers) has slow modes: 2.6e-5 rad or m left after 3 s
    np.testing.assert_allclose(eps, expected, rtol=0, atol=3e-12 if shaped else 5e-5)
    np.testing.assert_allclose(law.last["wrench"], -w, rtol=0, atol=5e-10 if shaped else 3e-2)


@pytest.mark.slow
def test_with_no_contact_the_impedance_law_tracks_the_path():
    """Started 2 mm and 0.01 rad off a circle, without contact, the tool converges onto it."""
    robot = models.puma560()
    g0 = robot.fk(Q0)
    path = paths.circle(g0, axis=g0[:3, 2], centre=g0[:3, 3] + [0.03, 0.0, 0.0], rate=1.0)
    law = ScrewImpedanceController(robot, path, (100.0, 4000.0), (8.0, 250.0), inertia=(0.05, 4.0))
    q_off = Q0 + np.array([0.002, -0.003, 0.002, 0.01, -0.01, 0.01])
    result = chasles.simulate(
        RigidBodyPlant(robot, external_wrench=np.zeros(6)), law, q_off, law.joint_velocity(q_off, path.twist(0)), 2.0
    )
    assert result.ok, result.message
    error = [
        np.linalg.norm(chasles.se3.log(path.pose(t) @ np.linalg.inv(g)))
        for t, g in zip(result.t, result.poses, strict=True)
    ]
    assert error[0] > 1e-3
    assert error[-1] < 1e-6  # 1.2e-7 measured: what the 1 ms hold of the torque leaves on a moving path


def _plane(robot, stiffness, gap, q0=Q0):
    """A spring wall ``gap`` m beyond the start pose along its tool z, pushing back along -z."""
    g0 = robot.fk(q0)
    normal, p0 = g0[:3, 2], g0[:3, 3]
    surface = p0 + gap * normal

    def wall(q, qd):
        p = robot.fk(q)[:3, 3]
        force = -stiffness * max((p - surface) @ normal, 0.0) * normal
        return np.concatenate([np.cross(p, force), force])  # moment about the base origin

    side = np.cross(normal, [1.0, 0.0, 0.0])
    path = paths.circle(g0, axis=normal, centre=p0 + 0.03 * side / np.linalg.norm(side), rate=1.0)
    return wall, path, surface, normal


@pytest.mark.slow
@pytest.mark.parametrize(
    ("arm", "q0"), [("puma560", Q0), ("panda", np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]))]
)
def test_the_hybrid_law_presses_at_the_set_force_and_tracks_the_path_tangentially(arm, q0):
    """A plane 2 mm beyond the path: the normal force reaches 10 N; the tangential motion follows the circle."""
    robot = getattr(models, arm)()
    wall, path, surface, normal = _plane(robot, 1e4, 0.002, q0)
    law = HybridScrewController(robot, path, "force_z", 10.0)  # the Panda: posture in the null space
    result = chasles.simulate(
        RigidBodyPlant(robot, external_wrench=wall), law, q0, law.joint_velocity(q0, path.twist(0)), 2.0
    )
    assert result.ok, result.message
    # the wall's force along the normal, from the recorded wrench (the wall's own law)
    pressed = -result.wrench[:, 3:] @ normal
    after = result.t > 1.0
    rms = np.sqrt(np.mean((pressed[after] - 10.0) ** 2))
    assert rms < {"puma560": 0.02, "panda": 0.004}[arm]  # 0.004 N (PUMA), 0.0005 N (Panda) measured
    offsets = np.array([p[:3, 3] - path.pose(t)[:3, 3] for t, p in zip(result.t, result.poses, strict=True)])
    tangential = offsets - np.outer(offsets @ normal, normal)
    assert np.abs(tangential[after]).max() < 2e-5  # 2.6e-6 m (PUMA), 2.7e-6 m (Panda) measured
    depth = (result.poses[-1][:3, 3] - surface) @ normal
    assert depth == pytest.approx(10.0 / 1e4, rel=2e-5)  # the wall's spring: 10 N at 1 mm (2.2e-6 measured)


def test_the_tank_on_a_stiff_wall_approached_at_speed():
    """A 1e5 N/m wall 5 mm away, hit at 0.3 m/s: tank >= 0, at most 3 contact losses, no saturation."""
    robot = models.puma560()
    wall, path, surface, normal = _plane(robot, 1e5, 0.005)
    tank = EnergyTank(energy=0.05, capacity=0.5)
    law = HybridScrewController(robot, path, "force_z", 20.0, tank=tank)
    V0 = path.twist(0) + np.concatenate([np.zeros(3), 0.3 * normal])
    result = chasles.simulate(
        RigidBodyPlant(robot, external_wrench=wall),
        law,
        Q0,
        law.joint_velocity(Q0, V0),
        1.0,
        torque_limits=PUMA_LIMITS,
    )
    assert result.ok, result.message
    log = tank.log()
    assert len(log["energy"]) == len(result.t) and log["energy"].min() >= 0.0
    assert ((log["scale"] >= 0) & (log["scale"] <= 1)).all()
    in_contact = np.array([(g[:3, 3] - surface) @ normal > 0 for g in result.poses])
    losses = int(np.sum(in_contact[:-1] & ~in_contact[1:]))
    assert 1 <= losses <= 3  # 2 measured: the first impact bounces once
    assert not result.saturated.any()
    assert -result.wrench[-1, 3:] @ normal == pytest.approx(20.0, abs=0.05)  # 0.009 N off after 1 s


@pytest.mark.slow
def test_the_tank_keeps_the_set_force_from_slamming_the_tool_into_a_stiff_wall():
    """From rest 5 mm off a 1e5 N/m wall, the set force alone carries the tool: the tank removes the bounce."""
    robot = models.puma560()
    wall, path, surface, normal = _plane(robot, 1e5, 0.005)
    runs = {}
    for name, tank in (("none", None), ("tank", EnergyTank(energy=0.01, capacity=0.5))):
        law = HybridScrewController(robot, path, "force_z", 20.0, tank=tank)
        result = chasles.simulate(
            RigidBodyPlant(robot, external_wrench=wall), law, Q0, law.joint_velocity(Q0, path.twist(0)), 1.0
        )
        assert result.ok, result.message
        in_contact = np.array([(g[:3, 3] - surface) @ normal > 0 for g in result.poses])
        pressed = -result.wrench[:, 3:] @ normal
        runs[name] = (int(np.sum(in_contact[:-1] & ~in_contact[1:])), pressed.max(), pressed[-1])
    # 1 loss, 73.5 N peak measured (113.5 N while the integral wound up over the approach)
    assert runs["none"][0] == 1 and runs["none"][1] > 60.0
    assert runs["tank"][0] == 0 and runs["tank"][1] < 40.0  # 0 losses, 33.3 N peak measured
    assert runs["tank"][2] == pytest.approx(20.0, abs=0.05)  # 0.007 N off after 1 s
    assert min(law.tank.energies) >= 0.0 and min(law.tank.scales) < 0.5  # it did scale (0.29 measured)


def test_the_tank_lends_its_energy_at_a_bounded_rate_and_never_goes_negative():
    """The non-passive part draws at most P_in + E / tau; nothing drawn: scale 1 even when empty."""
    tank = EnergyTank(energy=0.0, capacity=1.0, time_constant=0.05)
    assert tank.step(0.0, 0.0, 5.0) == 0.0  # empty, nothing dissipated: nothing lent
    assert tank.step(0.001, 0.0, 0.0) == 1.0  # no work asked (a force held at rest): not scaled
    assert tank.step(0.002, 1.0, 5.0) == pytest.approx(0.2)  # 1 W dissipated pays 1 W of the 5
    assert tank.energy == pytest.approx(0.0, abs=1e-15)
    tank = EnergyTank(energy=1.0, capacity=1.0, time_constant=0.05)
    tank.step(0.0, 0.0, 0.0)
    assert tank.step(0.001, 0.0, 100.0) == pytest.approx(0.2)  # 1 J / 0.05 s = 20 W of the 100
    assert tank.energy == pytest.approx(0.98)
    assert tank.step(1.001, 0.0, 100.0) == pytest.approx(0.98 / 100.0)  # a period past tau: E / dt
    assert tank.energy == pytest.approx(0.0, abs=1e-12) and min(tank.energies) >= 0.0
    tank.step(1.002, 3000.0, -50.0)  # dissipation and braking refill it, up to its capacity
    assert tank.energy == 1.0


@pytest.mark.parametrize(
    ("build", "error", "match"),
    [
        (lambda r, p: ScrewImpedanceController(r, p, stiffness=[1.0, 2.0, 3.0]), ArgumentError, "stiffness must be"),
        (lambda r, p: ScrewImpedanceController(r, p, damping=0.0), ArgumentError, "damping must be positive definite"),
        (lambda r, p: ScrewImpedanceController(r, p, stiffness=-1.0), ArgumentError, "semi-definite"),
        (lambda r, p: ScrewImpedanceController(r, p, tank="yes"), ArgumentTypeError, "tank must be"),
        (lambda r, p: ScrewImpedanceController(r, p, task="sideways"), ArgumentError, "task must be one of"),
        (lambda r, p: HybridScrewController(r, p, "force_w"), ArgumentError, "force_directions must be"),
        (lambda r, p: HybridScrewController(r, p, "force_z", [1.0, 2.0]), ArgumentError, "force must be"),
        (lambda r, p: HybridScrewController(r, p, ki=-1.0), ArgumentError, "ki must be"),
        (lambda r, p: HybridScrewController(r, p, inertia=1.0), ArgumentError, "inertia must be None"),
        (lambda r, p: EnergyTank(energy=2.0, capacity=1.0), ArgumentError, "at most its capacity"),
        (lambda r, p: EnergyTank(time_constant=0.0), ArgumentError, "time_constant must be"),
    ],
)
def test_bad_options_are_refused(build, error, match):
    robot = models.puma560()
    with pytest.raises(error, match=match):
        build(robot, _Still(robot.fk(Q0)))


def test_the_hybrid_law_refuses_to_run_without_a_wrench():
    robot = models.puma560()
    law = HybridScrewController(robot, _Still(robot.fk(Q0)))
    with pytest.raises(ArgumentError, match="needs the measured external wrench"):
        law.torque(0.0, Q0, np.zeros(6))


class _Recording(MomentumObserver):
    """An observer that records what it is given and reads a fixed wrench."""

    def __init__(self, robot, w):
        super().__init__(robot, gain=1.0)
        self.w, self.calls = np.asarray(w, float), []

    def update(self, t, q, qd, tau):
        self.calls.append((t, np.array(tau)))
        return np.zeros(self.robot.n)

    def wrench(self, strict=False):
        return self.w


def test_an_observed_law_updates_its_observer_with_the_held_torque_and_reads_it():
    robot = models.puma560()
    source = _Recording(robot, [0, 0, 0, 0, 0, -5.0])
    law = observed(HybridScrewController(robot, _Still(robot.fk(Q0))), source)
    tau0 = law.torque(0.0, Q0, np.zeros(6))
    law.torque(0.001, Q0, np.zeros(6))
    assert [c[0] for c in source.calls] == [0.0, 0.001]
    np.testing.assert_array_equal(source.calls[0][1], np.zeros(6))
    np.testing.assert_array_equal(source.calls[1][1], tau0)
    assert law.last["applied"] == pytest.approx([5.0 * robot.fk(Q0)[2, 2]])


# --------------------------------------------------------------- scenario keys
_SCENARIO = PUMA_CIRCLE_SCENARIO


def _with_controller(table):
    from chasles.scenario import parse_scenario

    return parse_scenario(_SCENARIO + "\n[[controller]]\n" + table)


def test_the_scenario_keys_build_the_contact_laws():
    from chasles.scenario import run_scenario
    from chasles.scenario.laws import LAWS, compare_laws

    scenario = _with_controller(
        'law = "hybrid"\nforce_directions = ["force_z", "moment_z"]\nforce = [8.0, 0.0]\nki = 5.0\n'
        "stiffness = [40.0, 1500.0]\ntank = true\n"
    )
    (spec,) = scenario.controllers
    assert spec.law == "hybrid" and spec.kwargs["force"] == (8.0, 0.0) and spec.kwargs["tank"] is True
    assert _with_controller('law = "hybrid"\nforce = [8.0]\n').controllers[0].kwargs["force"] == (8.0,)
    assert "hybrid" not in [x.name for x in compare_laws("circle", False)]
    robot = models.puma560()
    g0 = robot.fk(Q0)
    law = LAWS["hybrid"].build(robot, _Still(g0), {"force_directions": ("force_z",), "force": 8.0, "tank": True})
    assert isinstance(law, HybridScrewController) and law.force.tolist() == [8.0] and law.tank is not None
    (run,) = run_scenario(_with_controller('law = "impedance"\nstiffness = 500.0\ndamping = [5.0, 100.0]\n'))
    assert run.status == "ok", run.message


@pytest.mark.parametrize(
    ("table", "key"),
    [
        ('law = "impedance"\nstiffness = [1.0, 2.0, 3.0]\n', "stiffness"),
        ('law = "impedance"\ndamping = 0.0\n', "damping"),
        ('law = "impedance"\ninertia = -1.0\n', "inertia"),
        ('law = "hybrid"\nforce_directions = "force_w"\n', "force_directions"),
        ('law = "hybrid"\nforce = "ten"\n', "force"),
        ('law = "hybrid"\nforce_directions = ["force_z"]\nforce = [1.0, 2.0]\n', "force"),
        ('law = "hybrid"\ntank = 1\n', "tank"),
    ],
)
def test_bad_scenario_keys_are_named(table, key):
    from chasles.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=rf"controller.*{key}"):
        _with_controller(table)


def test_the_tank_scales_the_shaping_part_of_the_impedance_law():
    """w_c = w_pd + s w_np: between the arm's own inertia (s = 0) and the shaped one (s = 1)."""
    robot = models.puma560()
    g0 = robot.fk(Q0)
    rng = np.random.default_rng(13)  # a state where the shaping part would draw more than the damper gives
    tank = EnergyTank(0.0, 1.0)
    scaled = ScrewImpedanceController(robot, _Still(g0), inertia=(0.05, 2.0), tank=tank)
    shaped = ScrewImpedanceController(robot, _Still(g0), inertia=(0.05, 2.0))
    plain = ScrewImpedanceController(robot, _Still(g0))
    q, qd, w = Q0 + rng.uniform(-0.01, 0.01, 6), rng.uniform(-0.2, 0.2, 6), rng.uniform(-30, 30, 6)
    torques = []
    for law in (scaled, shaped, plain):
        law.observe_wrench(w)
        torques.append(law.torque(0.0, q, qd))
    s = scaled.last["scale"]
    assert 0.0 < s < 1.0 and tank.energy == 0.0  # the empty tank lent what the damper dissipated, no more
    w_pd, w_np = plain.last["wrench"], shaped.last["wrench"] - plain.last["wrench"]
    np.testing.assert_allclose(scaled.last["wrench"], w_pd + s * w_np, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(torques[0], torques[2] + s * (torques[1] - torques[2]), rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("method", ["numpy", "tensor"])
def test_the_contact_laws_agree_across_methods(method):
    """The feedforward step by the compiled kernels, by numpy and in the paper's tensor form: the same torque."""
    robot = models.puma560()
    g0 = robot.fk(Q0)
    path = paths.circle(g0, axis=g0[:3, 2], centre=g0[:3, 3] + [0.03, 0.0, 0.0], rate=1.0)
    rng = np.random.default_rng(5)
    q, qd, w = Q0 + rng.uniform(-0.01, 0.01, 6), rng.uniform(-0.2, 0.2, 6), rng.uniform(-3, 3, 6)
    for cls in (ScrewImpedanceController, HybridScrewController):
        torques = []
        for m in ("compiled", method):
            law = cls(robot, path, method=m)
            law.observe_wrench(w)
            torques.append(law.torque(0.3, q, qd))
        np.testing.assert_allclose(torques[1], torques[0], rtol=0, atol=1e-13)  # 1.4e-14 N m measured


def _contact_law_twins(kind, robot, path):
    """Two copies of one contact law: the compiled wrench step and the Python reference (``_command``); the
    tanks' laws lightly damped, so that they dissipate little and the tank scales."""
    laws = []
    for compiled in (True, False):
        if kind == "impedance":
            law = ScrewImpedanceController(robot, path, stiffness=(30.0, 3000.0), damping=(3.0, 150.0))
        elif kind == "shaped":
            tank = EnergyTank(energy=1e-3, capacity=2e-3, time_constant=0.01)  # small: it scales often
            law = ScrewImpedanceController(robot, path, damping=(0.01, 1.0), inertia=(0.05, 3.0), tank=tank)
        else:
            tank = EnergyTank(energy=1e-3, capacity=2e-3, time_constant=0.01)
            law = HybridScrewController(
                robot, path, ["force_x", "force_z", "moment_z"], [0.0, 30.0, 1.0], damping=(0.01, 1.0), kf=0.5,
                ki=20.0, integral_limit=0.3, tank=tank,
            )  # fmt: skip
        law._wrench_kernel = compiled
        laws.append(law)
    return laws


@pytest.mark.parametrize("kind", ["impedance", "shaped", "hybrid"])
def test_the_compiled_wrench_step_matches_the_python_one(kind):
    """The contact laws' compiled wrench step against their Python one (the reference) over 200 seeded calls:
    the same torques, diagnostics, tank account and log, and integral, to round-off. The tank scales and the
    integral clamps along the way, so both branches are compared."""
    robot = models.by_name("ur5")
    q0 = np.array([0.0, -1.2, 1.4, -1.7, -1.5, 0.3])
    g0 = robot.fk(q0)
    path = paths.helix(g0, point=g0[:3, 3] + [0.01, 0.0, 0.0], axis=[0.0, 0.0, -1.0], pitch=2e-4, rate=2.0)
    fast_law, reference = _contact_law_twins(kind, robot, path)
    rng = np.random.default_rng(11)
    worst = 0.0
    for k in range(200):
        q, qd, w = q0 + rng.normal(0, 0.03, 6), rng.normal(0, 0.3, 6), rng.normal(0, 3.0, 6)
        t = 1e-3 * (k - k % 7)  # some calls repeat the time: the integral and the tank take dt = 0 then
        torques = []
        for law in (fast_law, reference):
            law.observe_wrench(w)
            torques.append(law.torque(t, q, qd))
        worst = max(worst, float(np.max(np.abs(torques[0] - torques[1])) / np.max(np.abs(torques[1]))))
        for key in ("x", "u", "wrench", "scale") + (("applied", "error") if kind == "hybrid" else ()):
            np.testing.assert_allclose(fast_law.last[key], reference.last[key], rtol=1e-11, atol=1e-12)
    # measured 1.4e-14 (impedance), 2.8e-13 (shaped: two 6 x 6 solves), 8.5e-15 (hybrid), relative
    assert worst < {"impedance": 1e-13, "shaped": 2e-12, "hybrid": 1e-13}[kind]
    if kind != "impedance":
        a, b = fast_law.tank.log(), reference.tank.log()
        assert 0.0 < a["scale"].min() < 1.0  # the tank scaled
        for key in ("t", "energy", "scale"):
            np.testing.assert_allclose(a[key], b[key], rtol=1e-10, atol=1e-15)
    if kind == "hybrid":
        assert np.max(np.abs(reference.integral)) == pytest.approx(0.3 / 20.0)  # the clamp was reached
        np.testing.assert_allclose(fast_law.integral, reference.integral, rtol=1e-12, atol=1e-15)


def test_a_copied_contact_law_finds_its_compiled_step_again():
    """copy.deepcopy (as a sweep or a pickle does) drops the compiled step; the copy packs it again."""
    import copy

    robot = models.puma560()
    g0 = robot.fk(Q0)
    path = paths.circle(g0, axis=g0[:3, 2], centre=g0[:3, 3] + [0.03, 0.0, 0.0], rate=1.0)
    law = HybridScrewController(robot, path, tank=True)
    law.observe_wrench(np.ones(6))
    tau = law.torque(0.1, Q0, np.zeros(6))
    twin = copy.deepcopy(law)
    twin.reset()
    law.reset()
    for c in (law, twin):
        c.observe_wrench(np.ones(6))
    np.testing.assert_array_equal(twin.torque(0.1, Q0, np.zeros(6)), law.torque(0.1, Q0, np.zeros(6)))
    assert np.all(np.isfinite(tau))
