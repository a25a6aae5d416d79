"""Payload identification: the excitation, the consistent estimate and payload.json.

Oracles: the payload each test draws (seeded) and puts in the plant (MuJoCo or chasles' own rigid-body
plant, built from the arm with the payload added, independently of the estimator), finite differences
for the excitation's derivatives, point masses for the pseudo-inertia, and an SLSQP solve of the
constrained least squares in the plain parameters for the consistent solver.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from chasles import dynamics, identify, models, plants
from chasles.errors import ArgumentError, ArgumentTypeError
from chasles.model.inertia import SpatialInertia, parameters_from_inertia

#: Franka's published joint acceleration limits of the FR3, rad/s^2 (the model carries none).
FR3_ACCELERATION = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
TORQUE_NOISE = 0.05  # N m RMS on every measured joint torque


def draw_payload(rng):
    """0.3-2 kg, centre of mass up to 8 cm from the flange, a box's inertia turned by a random rotation."""
    m = rng.uniform(0.3, 2.0)
    c = rng.standard_normal(3)
    c *= rng.uniform(0.0, 0.08) / np.linalg.norm(c)
    d = rng.uniform(0.02, 0.15, 3)
    principal = m / 12 * np.array([d[1] ** 2 + d[2] ** 2, d[0] ** 2 + d[2] ** 2, d[0] ** 2 + d[1] ** 2])
    R = Rotation.random(random_state=rng).as_matrix()
    return m, c, R @ np.diag(principal) @ R.T


def noisy(result, rng):
    return dataclasses.replace(result, tau=result.tau + rng.normal(0.0, TORQUE_NOISE, result.tau.shape))


def assert_consistent(estimate):
    eig = estimate.pseudo_inertia_eigenvalues
    assert eig.min() >= -1e-12 * eig.max()


def covered(estimate, m, c, Ic) -> bool:
    """The true error within 3 reported standard deviations, every quantity (inertia where identified)."""
    ok = abs(estimate.mass - m) <= 3 * estimate.mass_std and np.all(np.abs(estimate.com - c) <= 3 * estimate.com_std)
    if estimate.inertia_identified:
        ok = ok and np.all(np.abs(estimate.inertia - Ic) <= 3 * estimate.inertia_std)
    return bool(ok)


def check_accuracy(estimate, m, c, Ic):
    assert_consistent(estimate)
    assert abs(estimate.mass - m) <= 0.01 * m
    assert np.linalg.norm(estimate.com - c) <= 2e-3
    if estimate.inertia_identified:
        assert np.linalg.norm(estimate.inertia - Ic) <= 0.15 * np.linalg.norm(Ic)


# ------------------------------------------------------------------ excitation
@pytest.fixture(scope="module")
def fr3_excitation():
    robot = models.fr3()
    return robot, identify.excitation(
        robot,
        robot.configurations["qr"],
        duration=15.0,
        harmonics=5,
        periods=3,
        limits={"acceleration": FR3_ACCELERATION},
    )


@pytest.mark.slow
def test_the_excitation_starts_and_ends_at_rest_at_q0(fr3_excitation):
    _, ex = fr3_excitation
    for t in (0.0, ex.period, ex.duration):
        q, qd, qdd = ex.state(t)
        assert np.allclose(q, ex.q0, atol=1e-12) and np.allclose(qd, 0, atol=1e-12) and np.allclose(qdd, 0, atol=1e-11)
    q, qd, qdd = ex.state(ex.duration + 1.0)  # held at rest after the motion
    assert np.array_equal(q, ex.q0) and not np.any(qd) and not np.any(qdd)


@pytest.mark.slow  # the module's fr3_excitation fixture takes seconds to build
def test_the_excitation_derivatives_match_finite_differences(fr3_excitation):
    _, ex = fr3_excitation
    t = np.linspace(0.3, ex.duration - 0.3, 50)
    h = 1e-5
    q_p, qd_p, _ = ex.state(t + h)
    q_m, qd_m, _ = ex.state(t - h)
    _, qd, qdd = ex.state(t)
    assert np.allclose((q_p - q_m) / (2 * h), qd, atol=1e-7)
    assert np.allclose((qd_p - qd_m) / (2 * h), qdd, atol=1e-6)


@pytest.mark.slow  # the module's fr3_excitation fixture takes seconds to build
def test_the_excitation_stays_inside_the_limits_with_their_margins(fr3_excitation):
    robot, ex = fr3_excitation
    q, qd, qdd = ex.state(np.linspace(0.0, ex.duration, 30001))
    torque = dynamics.inverse_dynamics(robot, q, qd, qdd)  # the model's torque, no payload
    assert np.all(q >= robot.lower + 0.1 - 1e-9) and np.all(q <= robot.upper - 0.1 + 1e-9)
    assert np.all(np.abs(qd) <= 0.8 * robot.velocity_limits + 1e-9)
    assert np.all(np.abs(qdd) <= 0.8 * FR3_ACCELERATION + 1e-9)
    assert np.all(np.abs(torque) <= 0.8 * robot.effort_limits + 1e-9)
    # It uses the room it has: some bound is reached (the motion is enlarged to it).
    peaks = [np.abs(qd).max(0) / (0.8 * robot.velocity_limits), np.abs(qdd).max(0) / (0.8 * FR3_ACCELERATION)]
    assert max(p.max() for p in peaks) > 0.95


@pytest.mark.slow
def test_the_optimiser_lowers_the_condition_number(fr3_excitation):
    robot, ex = fr3_excitation
    start = identify.excitation(
        robot, ex.q0, duration=15.0, harmonics=5, periods=3, limits={"acceleration": FR3_ACCELERATION}, iterations=0
    )

    # Recomputed here from the regressor (equal to Pinocchio's, tests/test_regressor.py) on a fine grid.
    def condition(e):
        Y = dynamics.payload_regressor(robot, *e.state(np.linspace(0, e.period, 400))).reshape(-1, 10)
        return np.linalg.cond(Y)

    assert condition(ex) < 0.7 * condition(start)
    assert condition(ex) == pytest.approx(ex.condition_number, rel=0.2)


# ----------------------------------------------------------- the estimate (FR3 in MuJoCo)
def _fr3_mujoco_estimate(fr3_excitation, seed):
    pytest.importorskip("mujoco")
    robot, ex = fr3_excitation
    rng = np.random.default_rng(seed)
    m, c, Ic = draw_payload(rng)
    plant = plants.MujocoPlant(models.with_payload(robot, m, c, Ic), timestep=1e-3)
    # The payload is in the simulated arm: MuJoCo's last body weighs the link plus the payload.
    assert plant.model.body_mass[-1] == pytest.approx(SpatialInertia.from_matrix(robot.inertias[-1]).mass + m)
    result = identify.run_excitation(plant, robot, ex)
    assert result.ok, result.message
    return identify.payload(robot, noisy(result, rng), friction="model"), (m, c, Ic)


@pytest.mark.slow
def test_fr3_in_mujoco_one_payload(fr3_excitation):
    estimate, truth = _fr3_mujoco_estimate(fr3_excitation, 0)
    check_accuracy(estimate, *truth)
    assert estimate.inertia_identified  # a 1.4 kg payload, well excited
    assert covered(estimate, *truth)
    assert estimate.condition_number < 10
    assert np.all(estimate.residual_rms < 0.05)


@pytest.mark.slow
def test_fr3_in_mujoco_ten_payloads_and_their_standard_deviations(fr3_excitation):
    hits, identified = 0, 0
    for seed in range(10):
        estimate, truth = _fr3_mujoco_estimate(fr3_excitation, seed)
        check_accuracy(estimate, *truth)
        hits += covered(estimate, *truth)
        identified += estimate.inertia_identified
    assert hits >= 9
    assert identified >= 5  # the light payloads' inertias are reported as not identified


# --------------------------------------------------- chasles' own plant, friction in the plant
def _own_plant_estimates(robot, truth_arm, q0, limits, seeds):
    """Identify the payloads of ``seeds`` on chasles' own plant of ``truth_arm`` (its friction included)."""
    ex = identify.excitation(robot, q0, duration=15.0, harmonics=5, periods=3, limits=limits)
    for seed in seeds:
        rng = np.random.default_rng(seed)
        m, c, Ic = draw_payload(rng)
        result = identify.run_excitation(plants.RigidBodyPlant(models.with_payload(truth_arm, m, c, Ic)), robot, ex)
        assert result.ok, result.message
        yield identify.payload(robot, noisy(result, rng), friction="identify"), (m, c, Ic)


def _check_own_plant(estimates, viscous, coulomb):
    hits = 0
    for estimate, truth in estimates:
        check_accuracy(estimate, *truth)
        hits += covered(estimate, *truth)
        assert np.allclose(estimate.friction["viscous"], viscous, atol=0.03)
        assert np.allclose(estimate.friction["coulomb"], coulomb, atol=0.03)
    assert hits >= 9  # of 10


@pytest.mark.slow
def test_ur5_with_friction_the_model_lacks():
    robot = models.ur5()  # no friction in the model
    viscous, coulomb = np.array([1.0, 1.0, 0.8, 0.3, 0.3, 0.3]), np.array([3.0, 3.0, 2.0, 0.8, 0.8, 0.8])
    arm = robot.replace(viscous=viscous, coulomb=coulomb)
    estimates = _own_plant_estimates(robot, arm, robot.configurations["qr"], {"acceleration": 10.0}, range(10))
    _check_own_plant(estimates, viscous, coulomb)


@pytest.mark.slow
def test_puma560_with_its_own_friction():
    robot = models.puma560()  # viscous and (regularised) Coulomb friction, in the plant too
    limits = {"acceleration": 10.0, "velocity": 2.0, "torque": [97.6, 186.4, 89.4, 24.2, 20.1, 21.3]}
    estimates = _own_plant_estimates(robot, robot, robot.configurations["qn"], limits, range(10))
    _check_own_plant(estimates, robot.viscous, robot.coulomb)


@pytest.mark.slow
def test_a_poor_excitation_leaves_the_inertia_unidentified_and_the_estimate_consistent():
    robot = models.fr3()
    ex = identify.excitation(
        robot,
        robot.configurations["qr"],
        duration=4.0,
        harmonics=3,
        amplitude=0.01,
        iterations=5,
        limits={"acceleration": FR3_ACCELERATION},
    )
    rng = np.random.default_rng(3)
    m, c, Ic = draw_payload(rng)
    result = identify.run_excitation(plants.RigidBodyPlant(models.with_payload(robot, m, c, Ic)), robot, ex)
    for method in ("consistent", "least_squares"):
        estimate = identify.payload(robot, noisy(result, rng), friction="model", method=method, still=0.0)
        assert not estimate.inertia_identified
        if method == "consistent":
            assert_consistent(estimate)
    assert abs(estimate.mass - m) < 0.05 * m  # gravity alone still weighs it


# ------------------------------------------------------------------- the pieces
def test_the_pseudo_inertia_of_point_masses():
    rng = np.random.default_rng(5)
    points, masses = rng.normal(0, 0.1, (6, 3)), rng.uniform(0.1, 1.0, 6)
    N = sum(SpatialInertia.from_mass_com_inertia(mi, p).matrix for mi, p in zip(masses, points, strict=True))
    J = identify.pseudo_inertia(parameters_from_inertia(N))
    expected = sum(mi * np.outer(np.append(p, 1), np.append(p, 1)) for mi, p in zip(masses, points, strict=True))
    assert np.allclose(J, expected, atol=1e-14)
    assert np.allclose(identify.parameters_from_pseudo_inertia(J), parameters_from_inertia(N), atol=1e-14)


@pytest.mark.slow
def test_the_consistent_least_squares_matches_a_constrained_solve_in_the_parameters():
    rng = np.random.default_rng(7)
    A = rng.standard_normal((60, 10)) * np.array([1, 1, 1, 1, 5, 5, 5, 5, 5, 5])
    # A point mass 0.1 m out, and data that pull its inertia negative.
    theta = parameters_from_inertia(SpatialInertia.from_mass_com_inertia(1.0, [0.1, 0, 0]).matrix)
    b = A @ (theta - np.array([0, 0, 0, 0, 0.02, 0, 0.02, 0, 0, 0.02])) + 0.01 * rng.standard_normal(60)
    x_ls = np.linalg.lstsq(A, b, rcond=None)[0]
    _, R = np.linalg.qr(A)
    x, active = identify.consistent_least_squares(R, x_ls)
    assert active
    assert np.linalg.eigvalsh(identify.pseudo_inertia(x)).min() >= -1e-12
    reference = minimize(
        lambda p: np.sum((A @ p - b) ** 2),
        theta,
        method="SLSQP",
        constraints=[{"type": "ineq", "fun": lambda p: np.linalg.eigvalsh(identify.pseudo_inertia(p))}],
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert np.sum((A @ x - b) ** 2) <= reference.fun * (1 + 1e-6)
    assert np.allclose(x, reference.x, atol=2e-4)


@pytest.mark.slow
def test_payload_json_round_trip_and_with_payload(tmp_path, fr3_excitation):
    robot = models.fr3()
    rng = np.random.default_rng(11)
    m, c, Ic = draw_payload(rng)
    ex = identify.excitation(
        robot,
        robot.configurations["qr"],
        duration=6.0,
        harmonics=4,
        iterations=5,
        limits={"acceleration": FR3_ACCELERATION},
    )
    result = identify.run_excitation(plants.RigidBodyPlant(models.with_payload(robot, m, c, Ic)), robot, ex)
    estimate = identify.payload(robot, result, friction="model", inertia_tolerance=10.0)
    path = identify.save(estimate, tmp_path / "payload.json")
    record = json.loads(path.read_text())
    for key in ("mass", "com", "inertia", "mass_std", "com_std", "inertia_std", "condition_number", "residual_rms"):
        assert key in record
    franka = record["franka_set_load"]
    assert franka["mass"] == pytest.approx(estimate.mass)
    assert franka["F_x_Cload"] == pytest.approx(list(estimate.com))
    inertia = np.array(franka["load_inertia"]).reshape(3, 3).T  # column-major
    assert np.allclose(inertia, estimate.inertia)
    loaded = identify.load(path)
    a = models.with_payload(robot, loaded)
    b = models.with_payload(robot, estimate.mass, estimate.com, estimate.inertia)
    assert np.allclose(a.inertias, b.inertias, atol=1e-15)


@pytest.mark.slow
def test_an_unidentified_inertia_is_written_as_null_and_loads_as_a_point_mass(tmp_path):
    robot = models.fr3()
    ex = identify.excitation(
        robot,
        robot.configurations["qr"],
        duration=3.0,
        harmonics=2,
        amplitude=0.01,
        iterations=2,
        limits={"acceleration": FR3_ACCELERATION},
    )
    result = identify.run_excitation(plants.RigidBodyPlant(models.with_payload(robot, 1.0, [0, 0, 0.05])), robot, ex)
    estimate = identify.payload(robot, result, friction="model", still=0.0)
    assert not estimate.inertia_identified
    path = identify.save(estimate, tmp_path / "payload.json")
    assert json.loads(path.read_text())["inertia"] is None
    assert not np.any(identify.load(path).inertia)
    assert not any(estimate.franka_set_load()["load_inertia"])


# ------------------------------------------------------------------- refusals
@pytest.mark.slow  # the module's fr3_excitation fixture takes seconds to build
def test_bad_input_is_refused_naming_it(tmp_path, fr3_excitation):
    robot, ex = fr3_excitation
    q0 = robot.configurations["qr"]
    with pytest.raises(ArgumentError, match="harmonics must be an integer >= 2"):
        identify.excitation(robot, q0, duration=5.0, harmonics=1)
    with pytest.raises(ArgumentError, match="duration must be a positive"):
        identify.excitation(robot, q0, duration=-1.0)
    with pytest.raises(ArgumentError, match="unknown limits"):
        identify.excitation(robot, q0, duration=5.0, limits={"jerk": 1.0})
    with pytest.raises(ArgumentError, match="velocity limits must be positive finite"):
        identify.excitation(models.puma560(), models.puma560().configurations["qn"], duration=5.0)
    with pytest.raises(ArgumentError, match=r"q0 = .* inside the joint limits"):
        identify.excitation(robot, robot.upper, duration=5.0)
    result = identify.run_excitation(robot, robot, ex)  # a bare robot: chasles' own plant, no payload
    with pytest.raises(ArgumentError, match="friction must be one of"):
        identify.payload(robot, result, friction="guess")
    with pytest.raises(ArgumentError, match="bandwidth must be positive and below half"):
        identify.payload(robot, result, bandwidth=600.0)
    with pytest.raises(ArgumentTypeError, match="must have t, q, qd and tau"):
        identify.payload(robot, object())
    (tmp_path / "bad.json").write_text('{"mass": 1}')
    with pytest.raises(ArgumentError, match="not a payload file"):
        identify.load(tmp_path / "bad.json")
    with pytest.raises(ArgumentError, match="cannot read the payload file"):
        identify.load(tmp_path / "missing.json")


# ------------------------------------------------------------------- the command line
_SCENARIO = """
[robot]
model = "fr3"
start = "qr"

[path]
kind = "line"
direction = [0.0, 0.0, 1.0]
speed = 0.02

[[controller]]
law = "tracking"

[[plant]]
payload_mass = 0.8
payload_com = [0.02, 0.0, 0.05]

[identify]
duration = 6.0
harmonics = 4
periods = 2
acceleration = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
"""


@pytest.mark.slow
def test_chasles_identify_writes_the_payload_of_the_plant(tmp_path, capsys):
    from chasles.cli import main

    scenario = tmp_path / "identify.toml"
    scenario.write_text(_SCENARIO)
    assert main(["identify", str(scenario), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    record = json.loads((tmp_path / "out" / "payload.json").read_text())
    assert record["mass"] == pytest.approx(0.8, rel=0.01)  # the plant's payload, unknown to the model
    assert np.linalg.norm(np.array(record["com"]) - [0.02, 0.0, 0.05]) < 2e-3
    assert record["franka_set_load"]["mass"] == record["mass"]
    assert (tmp_path / "out" / "identify.png").stat().st_size > 10_000  # the excitation, the fit, the residuals


def test_an_unknown_identify_key_is_refused(tmp_path, capsys):
    from chasles.cli import main

    scenario = tmp_path / "identify.toml"
    scenario.write_text(_SCENARIO.replace("periods = 2", "periodz = 2"))
    assert main(["identify", str(scenario), "--out", str(tmp_path / "out")]) == 2
    assert "periodz" in capsys.readouterr().err
    scenario.write_text(_SCENARIO.replace("harmonics = 4", "harmonics = 1"))
    assert main(["identify", str(scenario), "--out", str(tmp_path / "out")]) == 2
    assert "identify.harmonics" in capsys.readouterr().err
    puma = _SCENARIO.replace('model = "fr3"', 'model = "puma560"').replace('start = "qr"', 'start = "qn"')
    scenario.write_text(puma.replace("acceleration = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]", ""))
    assert main(["identify", str(scenario), "--out", str(tmp_path / "out")]) == 2
    assert "give identify.velocity" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


_HELIX = """
[robot]
model = "fr3"
start = "qr"
PAYLOAD
[path]
kind = "helix"
point = [0.0, 0.0, -0.05]
axis = [0.0, 0.0, 1.0]
pitch = 0.01
rate = 1.0

[[controller]]
law = "tracking"
kp = 100.0
kv = 20.0

[[plant]]
engine = "mujoco"
payload_mass = 1.5
payload_com = [0.02, 0.01, 0.06]

[simulation]
duration = 3.0

[identify]
acceleration = [15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0]
torque_noise = 0.05
"""


@pytest.mark.slow
def test_the_identified_payload_in_robot_payload_holds_the_helix(tmp_path):
    pytest.importorskip("mujoco")
    from chasles.cli import main
    from chasles.scenario import parse_scenario, run_scenario

    (tmp_path / "helix.toml").write_text(_HELIX.replace("PAYLOAD", ""))
    assert main(["identify", str(tmp_path / "helix.toml"), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    without = run_scenario(parse_scenario(_HELIX.replace("PAYLOAD", ""), base_dir=tmp_path))[0]
    text = _HELIX.replace("PAYLOAD", 'payload = "out/payload.json"')
    scenario = parse_scenario(text, base_dir=tmp_path)
    assert scenario.robot.payload[0] == pytest.approx(1.5, rel=0.01)
    with_it = run_scenario(scenario)[0]
    # Measured: 43.9 mm RMS without the payload in the model, 0.0066 mm with the identified one (the
    # plant carries the true payload once: a model's payload is not added to the plants built from it).
    assert without.summary["position_rms_mm"] > 10.0
    assert with_it.ok and with_it.summary["position_rms_mm"] < 0.05


def test_a_bad_robot_payload_file_is_refused(tmp_path):
    from chasles.errors import ScenarioError
    from chasles.scenario import parse_scenario

    (tmp_path / "payload.json").write_text('{"weight": 1}')
    text = _HELIX.replace("PAYLOAD", 'payload = "payload.json"')
    with pytest.raises(ScenarioError, match=r"robot\.payload"):
        parse_scenario(text, base_dir=tmp_path)
    (tmp_path / "payload.txt").write_text("{}")
    with pytest.raises(ScenarioError, match=r"robot.payload = .*expected a payload file"):
        parse_scenario(_HELIX.replace("PAYLOAD", 'payload = "payload.txt"'), base_dir=tmp_path)


def test_the_adaptive_law_starts_from_a_loaded_payload(tmp_path):
    from chasles import paths
    from chasles.control.adaptive import AdaptiveScrewTrackingController

    robot = models.fr3()
    m, c, Ic = draw_payload(np.random.default_rng(2))
    record = {"mass": m, "com": c.tolist(), "inertia": Ic.tolist(), "inertia_identified": True}
    (tmp_path / "payload.json").write_text(json.dumps(record))
    q0 = robot.configurations["qr"]
    g0 = robot.fk(q0)
    path = paths.helix(g0, point=g0[:3, 3] + [0, 0, -0.05], axis=[0, 0, 1], pitch=0.01, rate=1.0)
    loaded = identify.load(tmp_path / "payload.json")
    law = AdaptiveScrewTrackingController(robot, path, kp=100.0, kv=20.0, payload_estimate=loaded)
    assert law.estimate.mass == pytest.approx(m, rel=1e-12)
    assert np.allclose(law.estimate.com, c, atol=1e-12) and np.allclose(law.estimate.inertia, Ic, atol=1e-12)
