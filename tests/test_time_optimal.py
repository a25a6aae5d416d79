"""The time-optimal timing of screw paths (chasles.paths.time_optimal) against independent oracles.

- toppra 0.6 (TOPP-RA by its authors): the same joint path, limits and grid; its duration is the
  reference (chasles may not take more than 0.5 % longer).
- Pinocchio: the joint path is integrated here from Pinocchio's Jacobian (``J(q) q' = S`` with scipy's
  ``solve_ivp``), its second derivative by central differences, and the torque at each 1 kHz sample
  of the timed path by ``pin.rnea``: velocities and torques stay within 100.5 % of their limits and
  one of them reaches 99 %.
- Closed loop: screw tracking on chasles' own plant and on MuJoCo with the robot's torque limits
  follows the timed helix within 0.1 mm (planned at 0.9 of the limits).

The PUMA helix passes near the wrist singularity and leaves the model's position limits of joints 5 and 6
(the timing does not take position limits into account): a numerical case, not a motion the arm can make.

The robots are written to URDF by chasles and read by Pinocchio (tests/test_pinocchio.py checks that
the two agree to 1e-9). Friction is left out on both sides (Pinocchio's rnea has none; the timing
bounds the rigid-body torque). The PUMA 560 model has no limits of its own, so it is given some.
"""

from __future__ import annotations

import numpy as np
import pytest

from chasles import models, paths, se3, simulate
from chasles.control import ScrewTrackingController
from chasles.errors import ArgumentError, ArgumentTypeError, InfeasibleTimingError, SingularConfigurationError
from chasles.urdf import to_urdf

pin = pytest.importorskip("pinocchio")
ta = pytest.importorskip("toppra")
from scipy.integrate import solve_ivp  # noqa: E402

GRID = 500
# PUMA 560: joint speed limits of the order of the arm's (rad/s) and the peak torques of Armstrong,
# Khatib & Burdick's model (N m).
PUMA_VELOCITY = np.array([2.0, 2.0, 2.5, 4.0, 4.0, 4.0])
PUMA_TORQUE = np.array([97.6, 186.4, 89.4, 24.2, 20.1, 21.3])


class PinArm:
    """A chasles robot as Pinocchio sees it (written to URDF, read back)."""

    def __init__(self, robot, tmp):
        path = tmp / f"{robot.name.replace(' ', '_')}.urdf"
        to_urdf(robot, path)
        self.model = pin.buildModelFromUrdf(str(path))
        self.model.armature[:] = robot.armature
        self.data = self.model.createData()
        self.frame = self.model.getFrameId("tool")

    def config(self, q):
        out = np.empty(self.model.nq)
        for joint in self.model.joints[1:]:
            a = q[joint.idx_v]
            if joint.nq == 2:
                out[joint.idx_q : joint.idx_q + 2] = np.cos(a), np.sin(a)
            else:
                out[joint.idx_q] = a
        return out

    def jacobian(self, q):
        J = pin.computeFrameJacobian(self.model, self.data, self.config(q), self.frame, pin.WORLD)
        return np.vstack([J[3:], J[:3]])  # Pinocchio's (v, omega) -> (omega, v)

    def rnea(self, q, qd, qdd):
        return pin.rnea(self.model, self.data, self.config(q), qd, qdd)


class JointPath:
    """``q(sigma)`` of ``J(q) q' = S`` integrated with Pinocchio's Jacobian."""

    def __init__(self, arm, S, q0, span):
        self.arm, self.S = arm, S
        rates = self.rates
        self.sol = solve_ivp(
            lambda _s, q: rates(q), (0, span), q0, method="DOP853", rtol=1e-11, atol=1e-11, dense_output=True
        ).sol

    def rates(self, q):
        return np.linalg.solve(self.arm.jacobian(q), self.S)

    def at(self, s, h=1e-4):
        q = self.sol(s)
        qp = self.rates(q)
        qpp = (self.rates(self.sol(s + h)) - self.rates(self.sol(s - h))) / (2 * h)
        return q, qp, qpp


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("urdf")
    return {name: (r, PinArm(r, tmp)) for name, r in (("ur5", models.ur5()), ("puma560", models.puma560()))}


def _case(name):
    """(robot name, path, q0, span, limits) of each case."""
    if name == "ur5-helix":  # one turn, 5 cm radius, 2 cm/rad: the velocity limits bind
        q0 = np.array([0.3, -1.2, 1.5, -1.9, -1.5, 0.4])
        g0 = models.ur5().fk(q0)
        h = paths.helix(g0, axis=[0, 0, 1], point=g0[:3, 3] - [0.05, 0, 0], pitch=0.02, rate=1.0)
        return "ur5", h, q0, 2 * np.pi, {"velocity": "robot", "torque": "robot"}
    if name == "ur5-line":  # 30 cm at 0.1 m/s; a third of the robot's torques: the torques bind
        q0 = np.array([0.2, -1.0, 1.4, -1.9, -1.6, 0.3])
        line = paths.line(models.ur5().fk(q0), direction=[1, 0.5, -0.3], speed=0.1)
        return "ur5", line, q0, 3.0, {"velocity": "robot", "torque": models.ur5().effort_limits / 3}
    q0 = np.array([0.2, 0.6, -2.6, 0.3, 0.9, 0.2])
    g0 = models.puma560().fk(q0)
    if name == "puma-pose":  # a 40 cm, 60 deg screw
        g1 = se3.exp(se3.screw([0.3, 0.4, 1.0], g0[:3, 3] + [0.1, 0, 0], 0.1) * np.pi / 3) @ g0
        p = paths.pose_to_pose(g0, g1, duration=1.0)
        return "puma560", p, q0, None, {"velocity": PUMA_VELOCITY, "torque": PUMA_TORQUE}
    h = paths.helix(g0, axis=[0, 0, 1], point=g0[:3, 3] + [0.0, 0.08, 0], pitch=0.01, rate=1.0)
    return "puma560", h, q0, 2 * np.pi, {"velocity": PUMA_VELOCITY, "torque": PUMA_TORQUE}


CASES = ["ur5-helix", "ur5-line", "puma-pose", "puma-helix"]


def _toppra_duration(robot, arm, joint, span, limits, grid):
    ta.setup_logging("WARNING")
    ss = np.linspace(0, span, 2001)
    spline = ta.SplineInterpolator(ss, joint.sol(ss).T)
    v = robot.velocity_limits if isinstance(limits["velocity"], str) else limits["velocity"]
    t = robot.effort_limits if isinstance(limits["torque"], str) else limits["torque"]
    cons = [
        ta.constraint.JointVelocityConstraint(np.vstack([-v, v]).T),
        ta.constraint.JointTorqueConstraint(
            arm.rnea,
            np.vstack([-t, t]).T,
            np.zeros(robot.n),
            discretization_scheme=ta.constraint.DiscretizationType.Interpolation,
        ),
    ]
    inst = ta.algorithm.TOPPRA(cons, spline, gridpoints=grid, solver_wrapper="seidel")
    return inst.compute_trajectory(0, 0).duration, v, t


@pytest.mark.slow
@pytest.mark.parametrize("name", CASES)
def test_duration_and_limits_against_toppra_and_pinocchio(name, arms):
    robot_name, path, q0, span, limits = _case(name)
    robot, arm = arms[robot_name]
    timed = paths.time_optimal(path, robot, q0, span=span, grid=GRID, **limits)
    sigma_end = span if span is not None else 1.0
    joint = JointPath(arm, path.screw, q0, sigma_end)
    # toppra on the same grid: chasles' grid after its refinement (the 500 points, and 154 more about the
    # PUMA's near-singular wrist on the helix, where toppra on 500 points exceeds a velocity limit by
    # 10 % between grid points and ends 1.7 % sooner).
    ref, vlim, tlim = _toppra_duration(robot, arm, joint, sigma_end, limits, timed.knots)
    # Measured: ratio 1.000010, 1.000011, 1.000009 (the 1e-5 margin at the grid points) and 1.000323 (the PUMA
    # helix, tightened about its wrist).
    assert ref / 1.005 <= timed.duration <= 1.005 * ref, (timed.duration, ref)
    print(f"{name}: chasles {timed.duration:.6f} s, toppra {ref:.6f} s, ratio {timed.duration / ref:.6f}")
    np.testing.assert_allclose(timed.pose(timed.duration), path.pose(sigma_end) if span else path.pose(1.0), atol=1e-9)
    t = np.arange(0.0, timed.duration, 1e-3)
    vel, tau = [], []
    for tk in t:
        s, sd, sdd = timed.progress(tk)
        q, qp, qpp = joint.at(min(max(s, 1e-4), sigma_end - 1e-4))
        qd, qdd = qp * sd, qp * sdd + qpp * sd**2
        vel.append(np.abs(qd) / vlim)
        tau.append(np.abs(arm.rnea(q, qd, qdd)) / tlim)
    vel, tau = np.max(vel), np.max(tau)
    assert vel <= 1.005 and tau <= 1.005, (vel, tau)
    assert max(vel, tau) >= 0.99, (vel, tau)
    print(f"{name}: peak velocity {vel:.6f}, peak torque {tau:.6f} of the limits")


def test_the_torque_limits_bind_where_they_are_tight(arms):
    """With a third of the UR5's torques the torque is what limits the line (not only the velocity)."""
    robot_name, path, q0, span, limits = _case("ur5-line")
    timed = paths.time_optimal(path, arms[robot_name][0], q0, span=span, grid=GRID, **limits)
    assert timed.peaks["torque"] >= 0.99
    assert timed.peaks["torque"] <= 1.0 + 1e-9 and timed.peaks["velocity"] <= 1.0 + 1e-9
    # Measured: the torques of joints 2 and 3 bind as the line speeds up and slows down, joint 3's speed between.
    assert timed.binding[0].startswith("torque") and timed.binding[-1].startswith("torque")
    assert timed.binding[len(timed.binding) // 2] == "velocity 3"


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["chasles", "mujoco"])
def test_time_optimal_helix_is_tracked_in_closed_loop(arms, engine):
    """Screw tracking on chasles' plant and on MuJoCo with ``torque_limits = "robot"`` follows the turn within 0.1 mm.

    The timing is planned at ``scale = 0.9`` of the UR5's velocity and torque limits and of a joint
    acceleration limit of 50 rad/s^2 (the model has none of its own). Without one, nothing but the
    torques bounds the start and the stop, which are far from binding on this turn (40 %): the
    timing then jumps to the velocity limit within one grid interval (sigma_ddot = 271 1/s^2 for
    10 ms) and the 1 kHz loop lags that step by 0.18 mm at the stop (measured on both plants).
    """
    robot, _ = arms["ur5"]
    _, h, q0, span, _ = _case("ur5-helix")
    timed = paths.time_optimal(h, robot, q0, span=span, acceleration=50.0, scale=0.9)
    assert timed.peaks["velocity"] >= 0.99 and timed.peaks["acceleration"] >= 0.99
    law = ScrewTrackingController(robot, timed, kp=400.0, kv=40.0)
    if engine == "mujoco":
        pytest.importorskip("mujoco")
        from chasles import plants  # the project's own module: imported, never skipped

        plant = plants.MujocoPlant(robot, timestep=1e-3, substeps=4)
    else:
        plant = robot
    run = simulate(plant, law, q0, np.zeros(6), duration=timed.duration + 0.2, torque_limits="robot")
    assert run.status == "ok", run.message
    err = np.array([np.linalg.norm(g[:3, 3] - timed.pose(t)[:3, 3]) for t, g in zip(run.t, run.poses, strict=True)])
    # Measured on both plants: 0.030 mm at most, no saturated step, joint speeds at most 91 % of the limits.
    assert err.max() < 1e-4
    assert np.mean(run.saturated) <= 0.01
    assert np.max(np.abs(run.qd) / robot.velocity_limits) <= 0.95


def test_simulate_batch_runs_a_time_optimal_path_as_simulate_does():
    """The batch tabulates the timed path's reference per step: each run equals ``simulate`` of its plant exactly.

    Two payloads on the UR5 (a PlantStack) and a controller shared by both; the run without payload is
    ``simulate`` on the robot itself (measured: identical states and torques, 0.0 apart) and follows
    the turn within 0.1 mm. Two controllers on different such paths are refused.
    """
    from chasles.sim.batch import PlantStack, batchable, simulate_batch

    robot = models.ur5()
    _, h, q0, span, _ = _case("ur5-helix")
    timed = paths.time_optimal(h, robot, q0, span=span, acceleration=50.0, scale=0.9)
    law = ScrewTrackingController(robot, timed, kp=400.0, kv=40.0)
    assert batchable(law) is None
    T = timed.duration + 0.2
    single = simulate(robot, law, q0, np.zeros(6), duration=T, torque_limits="robot")
    stack = PlantStack(robot, payload_mass=[0.0, 0.3])
    runs = simulate_batch(stack, law, q0, duration=T, torque_limits="robot", keep="trajectories")
    assert list(runs.status) == ["ok", "ok"]
    first = runs.result(0)
    assert np.abs(first.q - single.q).max() <= 1e-12
    assert np.abs(first.tau - single.tau).max() <= 1e-9
    # Measured: 0.030 mm without payload, 5.0 mm with the 0.3 kg the law's model does not know.
    assert runs.position_peak_mm[0] < 0.1 and 1.0 < runs.position_peak_mm[1] < 20.0
    other = paths.time_optimal(h, robot, q0, span=span, acceleration=40.0, scale=0.9)
    with pytest.raises(ArgumentError, match="must share one path object"):
        simulate_batch(robot, [law, ScrewTrackingController(robot, other, kp=400.0, kv=40.0)], q0, duration=0.01)


def _law_joint_path(plan, run, end):
    """``(sigma, q)`` of a closed-loop run along a timed path (the samples where sigma rises)."""
    sig = np.array([plan.progress(t)[0] for t in run.t])
    keep = np.concatenate([[True], np.diff(sig) > 1e-9])
    sig, q = sig[keep], run.q[keep]
    sig[-1] = end
    return sig, q


def test_a_redundant_arm_is_timed_on_its_law_joint_path():
    """The Panda's screw tracking (inertia-weighted inverse, posture) leaves the least-norm joint path the
    timing plans: re-timed on the joint path the law took, its closed loop keeps the velocity limits.

    Measured (half a helix turn, planned at 0.9 of the limits): on the least-norm plan (1.207 s) the run
    reaches 1.266 of a joint velocity limit; timed on that run's joint path, 1.336 s and 0.990; once more
    on the next run's, 1.336 s and 0.974, the joint path moving by 1e-4 rad between the rounds.
    """
    panda = models.panda()
    q0 = panda.configurations["qr"]
    g0 = panda.fk(q0)
    h = paths.helix(g0, axis=[0, 0, 1], point=g0[:3, 3] + [0.05, 0, 0], pitch=0.02, rate=1.0)
    span = np.pi

    def run(plan):
        law = ScrewTrackingController(panda, plan, kp=400.0, kv=40.0)
        out = simulate(panda, law, q0, np.zeros(7), plan.duration, torque_limits="robot", stop_at_velocity_limits=False)
        return out, np.max(np.abs(out.qd) / panda.velocity_limits)

    plan = paths.time_optimal(h, panda, q0, span=span, scale=0.9)
    closed, peak = run(plan)
    assert peak > 1.1
    for _ in range(2):
        plan = paths.time_optimal(h, panda, q0, span=span, scale=0.9, joint_path=_law_joint_path(plan, closed, span))
        closed, peak = run(plan)
    assert closed.status == "ok" and peak <= 1.0, peak
    assert plan.peaks["velocity"] >= 0.99
    with pytest.raises(ArgumentError, match="joint_path must be sigma"):
        paths.time_optimal(h, panda, q0, span=span, joint_path=(np.array([0.0, 1.0]), np.zeros((2, 7))))


def _law_case(name):
    """(robot, q0, helix, span, law options, extra limits) of the closed-loop re-timing cases."""
    if name == "so100":  # five joints, tool point and approach axis (the roll is free)
        import warnings
        from pathlib import Path

        from chasles import load_urdf

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            urdf = Path(__file__).resolve().parents[1] / "examples" / "urdf" / "so100.urdf"
            robot = load_urdf(urdf).locked({"gripper": 0.0})
        q0 = np.array([-1.114, 1.556, -0.844, -1.053, 1.571])
        g0 = robot.fk(q0)
        h = paths.helix(g0, point=g0[:3, 3] + [0.02, 0, 0], axis=[0, 0, 1], pitch=0.003, rate=0.5)
        # The URDF's 35 N m on links of grams leaves the acceleration free: a bound keeps the ramps
        # within the law's bandwidth (without it the plan reaches full speed in 20 ms, and the closed
        # loop lags by 5 mm and overshoots the joint speeds 3.3x).
        return robot, q0, h, 2 * np.pi, {"task": "position+axis"}, {"acceleration": 10.0}
    robot = models.panda()
    q0 = robot.configurations["qr"]
    g0 = robot.fk(q0)
    h = paths.helix(g0, axis=[0, 0, 1], point=g0[:3, 3] + [0.05, 0, 0], pitch=0.02, rate=1.0)
    return robot, q0, h, np.pi, {}, {}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda", "so100"])
def test_the_closed_loop_follows_the_timing_planned_on_its_law_joint_path(name, tmp_path):
    """time_optimal_closed_loop: screw tracking on a 7-joint arm (posture in the null space) and on a
    5-joint one (reduced task) follows the planned joint path, its joint speeds, accelerations and
    Pinocchio's inverse-dynamics torques within the planned limits (0.9 of the robot's).

    Measured: Panda 5 rounds (1.3361 -> 1.3357 s; the joint path moves 5.6e-5 rad in the last), peak
    joint speed 0.9030 of the limits, Pinocchio's torque 0.725, joint path 1.7e-4 rad from the plan (0.83
    rad from the least-norm plan, on which the loop reaches 1.266 of a speed limit); SO-100 3 rounds,
    0.9020 of the speeds, acceleration 9.096 rad/s^2 against 9.0 planned, 3.8e-5 rad from the plan; both
    within 0.03 mm of the path.
    """
    from chasles import time_optimal_closed_loop

    robot, q0, h, span, options, extra = _law_case(name)
    arm = PinArm(robot, tmp_path)

    def law(p):
        return ScrewTrackingController(robot, p, kp=400.0, kv=40.0, **options)

    plan, report = time_optimal_closed_loop(h, robot, q0, law, span=span, scale=0.9, rounds=6, **extra)
    assert report[-1]["joint_path_change"] < 1e-4 and len(report) <= 5
    run = simulate(
        robot, law(plan), q0, np.zeros(robot.n), plan.duration, torque_limits="robot", stop_at_velocity_limits=False
    )
    assert run.status == "ok"
    qdd = np.gradient(run.qd, run.t, axis=0)[1:-1]
    tau = np.array([arm.rnea(q, qd, a) for q, qd, a in zip(run.q[1:-1], run.qd[1:-1], qdd, strict=True)])
    speed = np.max(np.abs(run.qd) / robot.velocity_limits)
    assert 0.89 <= speed <= 0.9 * 1.005, speed  # a speed limit binds, as planned
    assert np.max(np.abs(tau) / robot.effort_limits) <= 0.9
    if "acceleration" in extra:
        assert np.max(np.abs(qdd)) <= 0.9 * extra["acceleration"] * 1.02
    at_knots = np.array([np.interp(plan.knot_times, run.t, run.q[:, j]) for j in range(robot.n)]).T
    assert np.max(np.abs(at_knots - plan.joint_knots)) < 1e-3
    err = np.linalg.norm(run.poses[:, :3, 3] - plan.poses(run.t)[:, :3, 3], axis=1)
    assert np.max(err) < 1e-4
    with pytest.raises(ArgumentError, match="rounds must be"):
        time_optimal_closed_loop(h, robot, q0, law, span=span, rounds=0)


PROGRAM = """G21 G90 G17
G1 X40 F6000
G3 X40 Y0 I-10 J0 Z-10 P2
G1 X0 Y40 F12000
G1 X0 Y0
"""


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["blended", "stop_and_go"])
def test_a_gcode_program_is_timed_under_its_feeds_and_the_joint_limits(arms, mode):
    """A program re-timed: within the joint limits by Pinocchio at 1 kHz, never faster than its feeds.

    The oracle integrates the program's joint path ``J(q) q' = V(sigma)`` with Pinocchio's Jacobian
    (``sigma`` the program's own time, ``q''`` by central differences) and takes the torque from
    ``pin.rnea``. With 15 % of the UR5's joint speeds the velocity binds on part of the program
    (measured 2.5953 s against the program's 2.5185 s blended, 2.6704 against 2.5935 stop-and-go);
    elsewhere the tool moves at the program's own pace (``dsigma/dt = 1``).
    """
    from chasles import gcode

    robot, arm = arms["ur5"]
    q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.5708, 0.7])
    program = gcode.parse(PROGRAM, frame="tool", start_pose=robot.fk(q0), max_acceleration=2.0, mode=mode)
    vlim, tlim = 0.15 * robot.velocity_limits, robot.effort_limits / 2
    timed = paths.time_optimal(program, robot, q0, velocity=vlim, torque=tlim)
    assert timed.timing == "time-optimal"
    assert program.duration < timed.duration < 1.05 * program.duration
    assert np.max(timed.knot_rates) <= 1.0 + 1e-12  # the feeds: never faster than the program
    np.testing.assert_allclose(timed.pose(timed.duration), program.pose(program.duration), atol=1e-12)

    def rates(s, q):
        return np.linalg.solve(arm.jacobian(q), program.twist(s))

    sol = solve_ivp(rates, (0, program.duration), q0, method="DOP853", rtol=1e-10, atol=1e-11, dense_output=True).sol
    h = 1e-5
    vel, tau = [], []
    for tk in np.arange(0.0, timed.duration, 1e-3):
        s, sd, sdd = timed.progress(tk)
        s = min(max(s, h), program.duration - h)
        q, qp = sol(s), rates(s, sol(s))
        qpp = (rates(s + h, sol(s + h)) - rates(s - h, sol(s - h))) / (2 * h)
        qd, qdd = qp * sd, qp * sdd + qpp * sd**2
        vel.append(np.max(np.abs(qd) / vlim))
        tau.append(np.max(np.abs(arm.rnea(q, qd, qdd)) / tlim))
    # Measured: velocity 1.00002 (blended) and 0.99999 (stop-and-go) of its limit at most, torque 0.5005.
    assert max(vel) <= 1.005 and max(tau) <= 1.005, (max(vel), max(tau))
    assert max(vel) >= 0.99
    print(f"{mode}: {timed.duration:.4f} s (program {program.duration:.4f} s), peaks {max(vel):.5f} {max(tau):.4f}")


def test_a_scenario_times_its_program_under_its_limits():
    """``[path] kind = "program"`` with ``timing = "time-optimal"``: the program re-timed as time_optimal does it,
    the run's default duration the re-timed one, tracked to a fraction of a mm (inline segments: two lines)."""
    from chasles.scenario import parse_scenario, run_scenario
    from chasles.scenario.build import build_path

    text = """
[robot]
model = "ur5"
start = [0.2, -1.0, 1.4, -1.9, -1.6, 0.3]
[path]
kind = "program"
segments = [{ kind = "line", to = [0.1, 0.0, 0.0], speed = 0.5 }, { kind = "line", to = [0.1, 0.1, 0.0], speed = 0.5 }]
max_acceleration = 5.0
timing = "time-optimal"
[limits]
velocity_scale = 0.2
[[controller]]
law = "tracking"
kp = 400.0
kv = 40.0
"""
    sc = parse_scenario(text)
    robot = models.ur5()
    timed = build_path(sc.path, robot, sc.robot.q0)
    program = build_path(
        parse_scenario(text.replace('timing = "time-optimal"\n[limits]\nvelocity_scale = 0.2', "")).path,
        robot,
        sc.robot.q0,
    )
    direct = paths.time_optimal(program, robot, sc.robot.q0, velocity=0.2 * robot.velocity_limits)
    assert timed.timing == "time-optimal" and timed.duration == pytest.approx(direct.duration, rel=1e-12)
    assert timed.duration > program.duration  # the joint speeds bind: slower than the feeds somewhere
    assert sc.simulation.duration == pytest.approx(timed.duration, abs=1e-3)
    (run,) = run_scenario(sc)
    # Measured: the program 0.700 s, time-optimal 0.966 s, tracked within 0.047 mm.
    assert run.summary["status"] == "ok"
    assert run.summary["position_peak_mm"] < 0.2


def test_a_retimed_program_lists_its_segments_at_their_retimed_times(tmp_path):
    """segments.csv of a time-optimal program: one row a segment, t0/t1 the instants the re-timed timing
    reaches the segment's ends (found by a root finder on ``progress``), tiling the re-timed duration."""
    import csv

    from scipy.optimize import brentq

    from chasles.output.writer import write_run_outputs
    from chasles.scenario import parse_scenario, run_scenario

    text = """
[robot]
model = "ur5"
start = [0.2, -1.0, 1.4, -1.9, -1.6, 0.3]
[path]
kind = "program"
segments = [{ kind = "line", to = [0.1, 0.0, 0.0], speed = 0.5 }, { kind = "line", to = [0.1, 0.1, 0.0], speed = 0.5 }]
max_acceleration = 5.0
timing = "time-optimal"
[limits]
velocity_scale = 0.2
[[controller]]
law = "tracking"
kp = 400.0
kv = 40.0
"""
    sc = parse_scenario(text)
    runs = run_scenario(sc)
    write_run_outputs(tmp_path / "o", sc, runs, {}, pictures=False)
    rows = list(csv.DictReader((tmp_path / "o" / "segments.csv").open()))
    timed = runs[0].path
    assert [r["kind"] for r in rows] == ["line", "line"]
    for r, (s0, s1) in zip(rows, timed.source.spans, strict=True):
        for key, sigma in (("t0", s0), ("t1", s1)):

            def reached(t, sigma=sigma):
                return timed.progress(t)[0] - sigma

            expected = 0.0 if sigma == 0.0 else brentq(reached, 0.0, timed.duration, xtol=1e-12)
            assert float(r[key]) == pytest.approx(expected, abs=1e-9)
        assert int(r["samples"]) > 0 and float(r["position_peak_mm"]) < 0.2
    assert float(rows[1]["t0"]) == float(rows[0]["t1"]) and float(rows[1]["t1"]) == pytest.approx(timed.duration)
    assert timed.segment_index(0.5 * (float(rows[1]["t0"]) + timed.duration)) == 1


def test_end_rate_and_start_rate_are_met():
    _, path, q0, span, limits = _case("ur5-helix")
    robot = models.ur5()
    timed = paths.time_optimal(path, robot, q0, span=span, start_rate=0.5, end_rate=0.3, **limits)
    assert timed.knot_rates[0] == pytest.approx(0.5, rel=1e-12)
    assert timed.knot_rates[-1] == pytest.approx(0.3, rel=1e-9)
    assert timed.progress(1e-9)[1] == pytest.approx(0.5, rel=1e-6)


def test_a_path_through_a_singularity_is_refused():
    """A line that pulls the UR5 out to full stretch (the elbow straightens: J singular)."""
    robot = models.ur5()
    q0 = np.array([0.0, -1.0, 1.0, -1.6, -1.5, 0.0])
    g0 = robot.fk(q0)
    line = paths.line(g0, direction=g0[:3, 3] * [1, 1, 0], speed=1.0)
    with pytest.raises(SingularConfigurationError, match="singular"):
        paths.time_optimal(line, robot, q0, span=2.0)


def test_a_torque_limit_below_gravity_is_infeasible():
    _, path, q0, span, _ = _case("ur5-helix")
    with pytest.raises(InfeasibleTimingError, match="no timing meets the limits") as info:
        paths.time_optimal(path, models.ur5(), q0, span=span, torque=1.0)
    assert 0.0 <= info.value.sigma <= span


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"span": None}, "runs forever: give span"),
        ({"q0": np.zeros(6)}, "not at the path's start pose"),
        ({"velocity": -1.0}, "velocity must be 6 positive limits"),
        ({"scale": 0.0}, "scale must be positive"),
        ({"grid": 2}, "grid must be 3..100000"),
        ({"end_rate": -1.0}, "end_rate must be a finite"),
        ({"velocity": None, "torque": None}, "no finite velocity, acceleration or torque limit"),
    ],
)
def test_bad_arguments_are_refused(change, match):
    _, path, q0, span, _ = _case("ur5-helix")
    kwargs = {"span": span, "q0": q0, **change}
    q = kwargs.pop("q0")
    with pytest.raises(ArgumentError, match=match):
        paths.time_optimal(path, models.ur5(), q, **kwargs)


def test_a_path_that_is_not_a_screw_path_is_refused():
    with pytest.raises(ArgumentTypeError, match="ScrewPath or a timed program"):
        paths.time_optimal("helix", models.ur5(), np.zeros(6))


# ------------------------------------------------------------------------------ scenario files
SCENARIO = """
[robot]
model = "ur5"
start = [0.2, -1.0, 1.4, -1.9, -1.6, 0.3]
[path]
kind = "pose_to_pose"
translation = [0.1, 0.15, -0.1]
rotation = [0.0, 0.0, 0.5]
duration = 2.0
timing = "time-optimal"
{limits}
[[controller]]
law = "tracking"
kp = 400.0
kv = 40.0
[simulation]
duration = 1.5
"""


@pytest.mark.slow
def test_a_scenario_times_its_pose_to_pose_path_under_its_limits():
    from chasles.scenario import parse_scenario, run_scenario
    from chasles.scenario.build import build_path

    sc = parse_scenario(SCENARIO.format(limits="[limits]\nvelocity_scale = 0.5\ntorque_scale = 0.8"))
    robot = models.ur5()
    timed = build_path(sc.path, robot, sc.robot.q0)
    g0 = robot.fk(np.array(sc.robot.q0))
    g1 = np.eye(4)
    g1[:3, :3] = se3.exp(np.array([0, 0, 0.5, 0, 0, 0]))[:3, :3] @ g0[:3, :3]
    g1[:3, 3] = g0[:3, 3] + [0.1, 0.15, -0.1]
    direct = paths.time_optimal(
        paths.pose_to_pose(g0, g1, 2.0),
        robot,
        sc.robot.q0,
        velocity=robot.velocity_limits / 2,
        torque=0.8 * robot.effort_limits,
    )
    assert timed.timing == "time-optimal"
    assert timed.duration == pytest.approx(direct.duration, rel=1e-12)
    (run,) = run_scenario(sc)
    # Measured: ok, 0.39 mm at most while moving (0.47 s), the tool on the goal to 2e-9 mm at the end.
    assert run.summary["status"] == "ok"
    assert run.summary["position_peak_mm"] < 1.0
    assert run.summary["final_position_mm"] < 2e-8


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (SCENARIO.replace('timing = "time-optimal"', 'timing = "quintic"').format(limits="[limits]"), "belongs to"),
        (SCENARIO.format(limits="[limits]\nspeed = 2.0"), "limits"),
        (SCENARIO.format(limits="[limits]\nvelocity_scale = -1.0"), "limits.velocity_scale"),
        (SCENARIO.format(limits="[limits]\nacceleration = [1.0, 2.0]"), "limits.acceleration.*6 positive numbers"),
        (
            SCENARIO.format(limits="")
            .replace('"ur5"', '"puma560"')
            .replace("[0.2, -1.0, 1.4, -1.9, -1.6, 0.3]", '"qn"'),
            "a timing the robot's limits allow",
        ),
    ],
)
def test_a_scenario_with_bad_limits_is_refused(text, match):
    from chasles.scenario import ScenarioError, parse_scenario

    with pytest.raises(ScenarioError, match=match):
        parse_scenario(text)


HELIX_SCENARIO = """
[robot]
model = "ur5"
start = [0.3, -1.2, 1.5, -1.9, -1.5, 0.4]
[path]
kind = "helix"
point = [-0.05, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
pitch = 0.02
rate = 1.0
{timing}
[limits]
velocity_scale = 0.9
torque_scale = 0.9
[[controller]]
law = "{law}"
{gains}
[simulation]
duration = 2.4
"""


@pytest.mark.slow
def test_a_scenario_times_a_helix_turn():
    """One turn (span = 2 pi s at 1 rad/s) timed under 90 % of the UR5's limits: the README's helix."""
    from chasles.scenario import parse_scenario, run_scenario
    from chasles.scenario.build import build_path

    text = HELIX_SCENARIO.format(
        timing='timing = "time-optimal"\nspan = 6.283185307179586', law="tracking", gains="kp = 400.0\nkv = 40.0"
    )
    sc = parse_scenario(text)
    robot = models.ur5()
    timed = build_path(sc.path, robot, sc.robot.q0)
    _, h, q0, span, _ = _case("ur5-helix")
    direct = paths.time_optimal(h, robot, q0, span=span, scale=0.9)
    assert timed.duration == pytest.approx(direct.duration, rel=1e-12)
    (run,) = run_scenario(sc)
    # Measured: ok, 0.18 mm at most, no saturated sample.
    assert run.summary["status"] == "ok"
    assert run.summary["position_peak_mm"] < 0.5


@pytest.mark.parametrize(
    ("timing", "law", "match"),
    [
        ('timing = "time-optimal"', "tracking", "span = the stretch of the path"),
        ("span = 2.0", "tracking", "no span: it belongs to timing"),
        ('timing = "time-optimal"\nspan = 2.0', "stabilized", "a law that follows a time-optimal helix path"),
    ],
)
def test_a_helix_scenario_with_a_bad_timing_is_refused(timing, law, match):
    from chasles.scenario import ScenarioError, parse_scenario

    gains = "gain = 10.0" if law == "stabilized" else "kp = 400.0\nkv = 40.0"
    with pytest.raises(ScenarioError, match=match):
        parse_scenario(HELIX_SCENARIO.format(timing=timing, law=law, gains=gains))


@pytest.mark.slow
def test_friction_counted_keeps_the_torque_with_friction_within_the_limits(arms):
    """PUMA 560 (viscous and Coulomb friction): Pinocchio's rnea plus the friction, written out here."""
    robot, arm = arms["puma560"]
    _, path, q0, _, limits = _case("puma-pose")
    timed = paths.time_optimal(path, robot, q0, grid=GRID, friction=True, **limits)
    rigid = paths.time_optimal(path, robot, q0, grid=GRID, **limits)
    assert timed.duration > rigid.duration  # friction takes torque from the motion
    joint = JointPath(arm, path.screw, q0, 1.0)
    cv = robot.coulomb_velocity
    ratios = []
    for tk in np.arange(0.0, timed.duration, 1e-3):
        s, sd, sdd = timed.progress(tk)
        q, qp, qpp = joint.at(min(max(s, 1e-4), 1 - 1e-4))
        qd, qdd = qp * sd, qp * sdd + qpp * sd**2
        shape = np.where(cv > 0, np.tanh(qd / np.where(cv > 0, cv, 1.0)), np.sign(qd))
        tau = arm.rnea(q, qd, qdd) + robot.viscous * qd + robot.coulomb * shape
        ratios.append(np.abs(tau) / PUMA_TORQUE)
    peak = np.max(ratios)
    # Measured: 0.9994 (the bounds on the smooth Coulomb and the viscous terms are a little conservative).
    print(f"peak {peak:.6f}")
    assert 0.99 <= peak <= 1.005, peak


@pytest.mark.slow
def test_inspect_shows_the_time_optimal_timing(tmp_path, capsys):
    from chasles.cli import main

    f = tmp_path / "helix.toml"
    f.write_text(
        HELIX_SCENARIO.format(
            timing='timing = "time-optimal"\nspan = 6.283185307179586', law="tracking", gains="kp = 400.0\nkv = 40.0"
        )
    )
    assert main(["inspect", str(f)]) == 0
    out = capsys.readouterr().out
    # Measured: 2.232 s, joint 6's speed nearest its limit on every interval.
    assert "timing: time-optimal, 2.232 s; the limit that binds, share of the intervals: velocity 6 100 %" in out


def test_a_time_optimal_path_can_be_timed_again():
    """Re-timing keeps the geometry and the stretch of the path: at scale 0.5 the velocity-bound turn takes 2x."""
    _, h, q0, span, limits = _case("ur5-helix")
    robot = models.ur5()
    fast = paths.time_optimal(h, robot, q0, span=span, **limits)
    slow = paths.time_optimal(fast, robot, q0, velocity=robot.velocity_limits / 2, torque=None)
    np.testing.assert_allclose(slow.pose(slow.duration), h.pose(span), atol=1e-9)
    # Velocity-bound only: x scales by 1/4, so the duration by 2 (measured 2.00000x).
    assert slow.duration == pytest.approx(
        2 * paths.time_optimal(h, robot, q0, span=span, torque=None).duration, rel=1e-6
    )
