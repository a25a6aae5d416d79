"""Speed of chasles' compiled fast path, side by side with Pinocchio, MuJoCo,
Modern Robotics and the Robotics Toolbox, in one process.

Run::

    python benchmarks/bench_kernels.py            # full run (about 2 minutes)
    python benchmarks/bench_kernels.py --quick    # a few repetitions, for CI
    python benchmarks/bench_kernels.py --threads-only   # only "batches on all cores"

Arms: chasles' ``puma560()`` and the UR5 URDF of example-robot-data (loaded by
``chasles.load_urdf`` and by Pinocchio from the same file). Pinocchio and
MuJoCo get the *same* arm: the Puma through ``chasles.urdf.to_urdf`` and
``chasles.sim.plants.mjcf.mjcf_from_robot``, the UR5 from its URDF / through
``mjcf_from_robot``. Modern Robotics gets the same screws and inertias
(``Slist``, ``Mlist``, ``Glist`` built from the chasles robot). The Robotics
Toolbox has its own DH models ``Puma560`` (the same parameter set) and
``UR5``. Before timing, the script checks that each alternative computes the
same numbers (column ``agree``: max abs difference).

Each row: the chasles call, its median time per call, each alternative's
median and the ratio chasles / alternative (< 1: chasles is faster). Times
are medians of ``repeat`` runs of ``timeit`` with ``number`` calls each.
No time is asserted.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import platform
import statistics
import sys
import time
import timeit
from pathlib import Path

import numpy as np

import chasles
from chasles import dynamics, models
from chasles._compiled import api as fast

UR5_URDF = "robots/ur_description/urdf/ur5_robot.urdf"


# ------------------------------------------------------------------ helpers
def version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def find_ur5_urdf() -> Path | None:
    for base in map(Path, sys.path):
        p = base / "cmeel.prefix/share/example-robot-data" / UR5_URDF
        if p.exists():
            return p
    return None


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


class Slow:
    """A callable to time with fewer calls per run (Modern Robotics takes milliseconds)."""

    def __init__(self, fn):
        self.fn = fn


class Table:
    """Rows of the comparison. chasles and the alternative are timed in alternating runs,
    so that a change in machine load between them does not bias the ratio."""

    def __init__(self, number: int, repeat: int, slow_number: int):
        self.number, self.repeat, self.slow_number = number, repeat, slow_number
        self.rows = []

    def add(self, arm, op, chasles_fn, alt_name, alt_fn, agree="", per_call=1):
        number = self.number // per_call if per_call > 1 else self.number
        number = max(number, 1)
        alt_number = number
        if isinstance(alt_fn, Slow):
            alt_fn, alt_number = alt_fn.fn, self.slow_number
        runs_c, runs_a = [], []
        for _ in range(self.repeat):
            runs_c.append(timeit.timeit(chasles_fn, number=number) / number)
            runs_a.append(timeit.timeit(alt_fn, number=alt_number) / alt_number)
        chasles_us = statistics.median(runs_c) * 1e6 / per_call
        alt_us = statistics.median(runs_a) * 1e6 / per_call
        ratio = chasles_us / alt_us
        self.rows.append((arm, op, chasles_us, alt_name, alt_us, ratio, agree))
        print(
            f"| {arm} | {op} | {chasles_us:.2f} | {alt_name} | {alt_us:.2f} | {ratio:.3g} | {agree} |",
            flush=True,
        )


def header():
    print("| arm | operation | chasles (us) | alternative | alt (us) | ratio | agree |")
    print("|---|---|---:|---|---:|---:|---|")


# --------------------------------------------------------- alternatives setup
def pinocchio_model(robot, urdf_path=None, tip_frame="tool"):
    import pinocchio as pin

    from chasles import urdf

    if urdf_path is None:
        model = pin.buildModelFromXML(urdf.to_urdf(robot))
    else:
        model = pin.buildModelFromUrdf(str(urdf_path))
    model.armature = np.array(robot.armature)
    return model, model.createData(), model.getFrameId(tip_frame)


def mr_lists(robot):
    """Modern Robotics' Mlist, Glist, Slist of a chasles robot (link frames at the centres of mass)."""
    frames = [np.eye(4)]
    Glist = []
    for N in robot.inertias:
        m = N[3, 3]
        mC = N[:3, 3:]
        c = np.array([mC[2, 1], mC[0, 2], mC[1, 0]]) / m
        Cx = np.array([[0, -c[2], c[1]], [c[2], 0, -c[0]], [-c[1], c[0], 0]])
        Ic = N[:3, :3] + m * Cx @ Cx
        g = np.eye(4)
        g[:3, 3] = c
        frames.append(g)
        G = np.zeros((6, 6))
        G[:3, :3] = Ic
        G[3:, 3:] = m * np.eye(3)
        Glist.append(G)
    frames.append(np.array(robot.home_pose))
    Mlist = [np.linalg.inv(frames[i]) @ frames[i + 1] for i in range(len(frames) - 1)]
    return Mlist, Glist, np.array(robot.screws).T


def mujoco_model(robot):
    """MuJoCo model of the robot with its Coulomb friction as MuJoCo's own ``frictionloss``.

    (A regularised Coulomb friction is applied by ``MujocoPlant``, outside
    ``mj_inverse``; with ``coulomb_velocity = 0`` MuJoCo computes it itself.)
    """
    import mujoco

    from chasles.sim.plants.mjcf import mjcf_from_robot

    ideal = robot.replace(coulomb_velocity=np.zeros(robot.n))
    model = mujoco.MjModel.from_xml_string(mjcf_from_robot(ideal, timestep=1e-3, integrator="RK4", joint_limits=False))
    return model, mujoco.MjData(model)


# ---------------------------------------------------------------- the bench
def bench_arm(table, arm, robot, pin_setup, rtb_robot, rng):
    n = robot.n
    q = rng.uniform(-1.0, 1.0, n)
    qd = rng.uniform(-1.0, 1.0, n)
    qdd = rng.uniform(-1.0, 1.0, n)
    rate = rng.uniform(-1.0, 1.0, 6)

    def c_id():
        return fast.inverse_dynamics(robot, q, qd, qdd)

    def c_id_nf():
        return fast.inverse_dynamics(robot, q, qd, qdd, friction=False)

    def c_mass():
        return fast.mass_matrix(robot, q)

    def c_fk():
        return fast.fk(robot, q)

    def c_jac():
        return fast.jacobian(robot, q)

    def c_fd():
        return fast.forward_dynamics(robot, q, qd, qdd)

    def c_tc():
        return fast.twist_control_torque(robot, q, qd, rate)

    def c_rk4():
        return fast.rk4_step(robot, q, qd, qdd, 1e-3)

    # --- Pinocchio
    if pin_setup is not None:
        import pinocchio as pin

        model, data, fid = pin_setup
        jid = model.njoints - 1
        ref_id = dynamics.inverse_dynamics(robot, q, qd, qdd, friction=False)
        agree = np.max(np.abs(pin.rnea(model, data, q, qd, qdd) - ref_id))
        table.add(
            arm,
            "inverse_dynamics (no friction)",
            c_id_nf,
            "pin.rnea",
            lambda: pin.rnea(model, data, q, qd, qdd),
            f"{agree:.1e}",
        )
        agree = np.max(np.abs(pin.crba(model, data, q) - dynamics.mass_matrix(robot, q)))
        table.add(arm, "mass_matrix", c_mass, "pin.crba", lambda: pin.crba(model, data, q), f"{agree:.1e}")

        def pin_fk():
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, fid)
            return data.oMf[fid]

        agree = np.max(np.abs(pin_fk().homogeneous - robot.fk(q)))
        table.add(arm, "fk", c_fk, "pin fK+updateFramePlacement", pin_fk, f"{agree:.1e}")

        def pin_jac():
            pin.computeJointJacobians(model, data, q)
            return pin.getJointJacobian(model, data, jid, pin.WORLD)

        swap = [3, 4, 5, 0, 1, 2]  # pinocchio (v, omega) -> chasles (omega, v)
        agree = np.max(np.abs(pin_jac()[swap] - robot.jacobian(q)))
        table.add(arm, "jacobian", c_jac, "pin computeJointJacobians+get", pin_jac, f"{agree:.1e}")
        table.add(arm, "forward_dynamics (vs aba)", c_fd, "pin.aba", lambda: pin.aba(model, data, q, qd, qdd))

        visc, coul = np.array(robot.viscous), np.array(robot.coulomb)
        rate_pin = rate[swap]

        def pin_law():
            pin.computeJointJacobiansTimeVariation(model, data, q, qd)
            J = pin.getJointJacobian(model, data, jid, pin.WORLD)
            dJ = pin.getJointJacobianTimeVariation(model, data, jid, pin.WORLD)
            a = np.linalg.solve(J, rate_pin - dJ @ qd)
            return pin.rnea(model, data, q, qd, a) + visc * qd + coul * np.sign(qd)

        tau_c, _ = fast.twist_control_torque(robot, q, qd, rate)
        agree = np.max(np.abs(pin_law() - tau_c))
        table.add(arm, "twist_control_torque", c_tc, "Pinocchio law in Python", pin_law, f"{agree:.1e}")

    # --- MuJoCo
    try:
        import mujoco

        mj_model, mj_data = mujoco_model(robot)
    except Exception as exc:
        print(f"| {arm} | MuJoCo | skipped: {exc} |")
    else:
        mj_data.qpos[:] = q
        mj_data.qvel[:] = qd
        mj_data.qacc[:] = qdd

        def mj_inverse():
            mujoco.mj_inverse(mj_model, mj_data)
            return mj_data.qfrc_inverse

        ideal = robot.replace(coulomb_velocity=np.zeros(robot.n))  # the friction MuJoCo's model has
        agree = np.max(np.abs(mj_inverse() - dynamics.inverse_dynamics(ideal, q, qd, qdd)))
        table.add(arm, "inverse_dynamics", c_id, "mujoco.mj_inverse", mj_inverse, f"{agree:.1e}")

        def mj_step():
            mj_data.qpos[:] = q
            mj_data.qvel[:] = qd
            mj_data.ctrl[:] = 0.0
            mujoco.mj_step(mj_model, mj_data)

        table.add(arm, "rk4_step (1 ms)", c_rk4, "mujoco.mj_step (RK4, 1 ms)", mj_step)

    # --- Modern Robotics
    import modern_robotics as mr

    Mlist, Glist, Slist = mr_lists(robot)
    g = np.array(dynamics.GRAVITY)
    plain = robot.replace(armature=np.zeros(n), viscous=np.zeros(n), coulomb=np.zeros(n))
    ftip = np.zeros(6)
    agree = np.max(
        np.abs(mr.InverseDynamics(q, qd, qdd, g, ftip, Mlist, Glist, Slist) - fast.inverse_dynamics(plain, q, qd, qdd))
    )
    table.add(
        arm,
        "inverse_dynamics (no friction)",
        c_id_nf,
        "mr.InverseDynamics",
        Slow(lambda: mr.InverseDynamics(q, qd, qdd, g, ftip, Mlist, Glist, Slist)),
        f"{agree:.1e}",
    )
    agree = np.max(np.abs(mr.MassMatrix(q, Mlist, Glist, Slist) - fast.mass_matrix(plain, q)))
    table.add(
        arm, "mass_matrix", c_mass, "mr.MassMatrix", Slow(lambda: mr.MassMatrix(q, Mlist, Glist, Slist)), f"{agree:.1e}"
    )
    eint = np.zeros(n)
    gains = (np.full(n, 100.0), np.full(n, 1.0), np.full(n, 20.0))
    table.add(
        arm,
        "twist_control_torque",
        c_tc,
        "mr.ComputedTorque",
        Slow(lambda: mr.ComputedTorque(q, qd, eint, g, Mlist, Glist, Slist, q, qd, qdd, *gains)),
    )

    # --- Robotics Toolbox (its own DH model of the arm)
    if rtb_robot is not None:
        table.add(arm, "inverse_dynamics", c_id, "rtb DH rne (C)", lambda: rtb_robot.rne(q, qd, qdd))

    return q, qd


def bench_batch(table, arm, robot, pin_setup, rng, batch):
    n = robot.n
    Q = rng.uniform(-1.0, 1.0, (batch, n))
    QD = rng.uniform(-1.0, 1.0, (batch, n))
    QDD = rng.uniform(-1.0, 1.0, (batch, n))
    RATE = rng.uniform(-1.0, 1.0, (batch, 6))
    c_tc = lambda: fast.twist_control_torque(robot, Q, QD, RATE)  # noqa: E731
    c_id = lambda: fast.inverse_dynamics(robot, Q, QD, QDD)  # noqa: E731
    label = f"batch of {batch}, per state"
    if pin_setup is None:
        return
    import pinocchio as pin

    model, _data, _ = pin_setup
    qT, vT, aT = (np.asfortranarray(x.T) for x in (Q, QD, QDD))
    pool = pin.ModelPool(model, 2)
    tau = np.zeros((n, batch), order="F")
    agree = np.max(
        np.abs(pin.rneaInParallel(1, pool, qT, vT, aT) - fast.inverse_dynamics(robot, Q, QD, QDD, friction=False).T)
    )
    t_par1 = lambda: pin.rneaInParallel(1, pool, qT, vT, aT, tau)  # noqa: E731
    t_par2 = lambda: pin.rneaInParallel(2, pool, qT, vT, aT, tau)  # noqa: E731
    B = batch
    table.add(arm, f"twist_control_torque, {label}", c_tc, "pin.rneaInParallel, 1 thread", t_par1, per_call=B)
    table.add(arm, f"inverse_dynamics, {label}", c_id, "pin.rneaInParallel, 1 thread", t_par1, f"{agree:.1e}", B)
    table.add(arm, f"inverse_dynamics, {label}", c_id, "pin.rneaInParallel, 2 threads", t_par2, per_call=B)


def _thread_rows(arm, robot, pin_setup, rng, states, repeat, targets):
    """One arm's rows of :func:`bench_threads`; appends its target lines to ``targets``."""
    import numba

    before = numba.get_num_threads()
    n = robot.n
    Q, QD, X = (rng.uniform(-1.0, 1.0, (states, n)) for _ in range(3))
    calls = {
        "fk": lambda: fast.fk(robot, Q),
        "jacobian": lambda: fast.jacobian(robot, Q),
        "jacobian_rate_qd": lambda: fast.jacobian_rate_qd(robot, Q, QD),
        "inverse_dynamics": lambda: fast.inverse_dynamics(robot, Q, QD, X),
        "inverse_dynamics (no friction)": lambda: fast.inverse_dynamics(robot, Q, QD, X, friction=False),
        "mass_matrix": lambda: fast.mass_matrix(robot, Q),
        "forward_dynamics": lambda: fast.forward_dynamics(robot, Q, QD, X),
        "rk4_step (1 ms)": lambda: fast.rk4_step(robot, Q, QD, X, 1e-3),
        "twist_control_torque (the batched law)": lambda: fast.twist_control_torque(robot, Q, QD, X),
    }
    if pin_setup is not None:
        import pinocchio as pin

        model = pin_setup[0]
        pool = pin.ModelPool(model, 2)
        qT, vT, aT = (np.asfortranarray(x.T) for x in (Q, QD, X))
        tau = np.zeros((n, states), order="F")
        for t in (1, 2):
            calls[f"pin.rneaInParallel, {t} thread(s)"] = lambda t=t: pin.rneaInParallel(t, pool, qT, vT, aT, tau)
    per_state = {}
    for name, fn in calls.items():
        fn()  # compiles the batch kernel if the cache is cold
        runs = {1: [], 2: []}
        ratios = []
        for _ in range(max(repeat, 15) if states >= 10_000 else repeat):  # alternating runs: the ratio of each pair
            for t in (1, 2):
                numba.set_num_threads(t)
                number = 3
                runs[t].append(timeit.timeit(fn, number=number) / number / states * 1e6)
            ratios.append(runs[1][-1] / runs[2][-1])
        numba.set_num_threads(before)
        one, two = statistics.median(runs[1]), statistics.median(runs[2])
        per_state[name] = (one, two)
        if name.startswith("pin."):
            continue
        scaling = statistics.median(ratios)
        print(f"| {arm} | {name} | {one:.3f} | {two:.3f} | {scaling:.2f} |", flush=True)
        if name != "inverse_dynamics (no friction)":
            targets.append((f"{arm}: `fast.{name.split(' ')[0]}` stack scales >= 1.7x on 2 threads", scaling))
    for t in (1, 2):
        key = f"pin.rneaInParallel, {t} thread(s)"
        if key in per_state:
            us = per_state[key][0]
            print(f"| {arm} | {key} | {us:.3f} (its own threads; numba's setting ignored) | | |")
    key = "pin.rneaInParallel, 2 thread(s)"
    if key in per_state:
        ours = per_state["inverse_dynamics (no friction)"][1]
        theirs = per_state[key][0]
        targets.append(
            (
                f"{arm}: batched inverse_dynamics (no friction) with 2 threads no slower than "
                f"pin.rneaInParallel(2, ...) ({ours:.3f} vs {theirs:.3f} us/state)",
                ours / theirs,
            )
        )


def bench_threads(arms, pin_setups, rng, states: int, repeat: int):
    """Batches on all cores: per-state time of each ``fast.*`` stack with 1 and 2 numba threads.

    Runs alternate between the thread counts (a change in machine load biases
    neither); each figure is the median of ``repeat`` runs. Returns the target
    lines: (target, measured, met).
    """
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        print(f"\nbatches on all cores: skipped, numba has {numba.config.NUMBA_NUM_THREADS} thread")
        return []
    print(f"\nbatches on all cores: {states} states a call")
    targets = []
    print("| arm | function | 1 thread (us/state) | 2 threads (us/state) | scaling (1 / 2) |")
    print("|---|---|---:|---:|---:|")
    for (arm, robot), pin_setup in zip(arms, pin_setups, strict=True):
        _thread_rows(arm, robot, pin_setup, rng, states, repeat, targets)
    print(f"\nthreading layer: {numba.threading_layer()}")
    print("\n| target | measured | |\n|---|---:|---|")
    for target, measured in targets:
        ok = measured <= 1.0 if "no slower" in target else measured >= 1.7
        print(f"| {target} | {measured:.2f} | {'met' if ok else 'missed'} |")
    return targets


def closed_loop(robot, ticks: int, friction: bool = True, dt: float = 1e-3):
    """Wall time of ``ticks`` steps of the stabilised geodesic law on the fast path, plant = fast.rk4_step.

    Law and plant share the model (with or without friction). Returns the wall
    time, s, and the final tool twist error ``|V - s_d|``.
    """
    q = np.array(robot.configurations.get("qn", np.full(robot.n, 0.5)))
    qd = np.zeros(robot.n)
    s_d = np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.006])  # helix about the base z axis, pitch 0.02 m/rad
    lam = 20.0
    t0 = time.perf_counter()
    for _ in range(ticks):
        V = fast.jacobian(robot, q) @ qd
        tau, _sigma = fast.twist_control_torque(robot, q, qd, lam * (s_d - V), friction=friction)
        q, qd = fast.rk4_step(robot, q, qd, tau, dt, friction=friction)
    wall = time.perf_counter() - t0
    twist_error = np.linalg.norm(fast.jacobian(robot, q) @ qd - s_d)
    return wall, twist_error


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a few repetitions, to check the script runs (CI)")
    parser.add_argument("--threads-only", action="store_true", help="only the section 'batches on all cores'")
    args = parser.parse_args(argv)
    number, repeat, mr_number, batch = (20, 3, 1, 200) if args.quick else (5000, 7, 5, 10_000)
    rng = np.random.default_rng(6)

    print(f"CPU: {cpu_model()}; {os.cpu_count()} cores; Python {platform.python_version()}")
    print(
        "versions: "
        + ", ".join(
            f"{d} {version(d)}"
            for d in ("chasles", "numpy", "numba", "pin", "mujoco", "modern_robotics", "roboticstoolbox-python")
        )
    )
    print(f"command: python {' '.join(sys.argv)}")

    t0 = time.perf_counter()
    puma = models.puma560()
    fast.twist_control_torque(puma, np.full(6, 0.3), np.zeros(6), np.zeros(6))
    print(f"first fast call in this process (numba import + cache load or compile): {time.perf_counter() - t0:.2f} s")

    try:
        import roboticstoolbox as rtb

        rtb_puma, rtb_ur5 = rtb.models.DH.Puma560(), rtb.models.DH.UR5()
    except Exception as exc:
        print(f"roboticstoolbox unavailable: {exc}")
        rtb_puma = rtb_ur5 = None

    arms = [("puma560", puma, lambda: pinocchio_model(puma), rtb_puma)]
    path = find_ur5_urdf()
    if path is not None:
        ur5 = chasles.load_urdf(path, tip_link="ee_link")
        arms.append(("UR5 URDF", ur5, lambda: pinocchio_model(ur5, path, "ee_link"), rtb_ur5))
    else:
        print("example-robot-data's UR5 URDF not found: UR5 rows skipped")

    if args.threads_only:
        pin_setups = []
        for _name, _robot, pin_factory, _rtb in arms:
            try:
                pin_setups.append(pin_factory())
            except Exception:
                pin_setups.append(None)
        bench_threads([(a[0], a[1]) for a in arms], pin_setups, rng, 2000 if args.quick else 10_000, repeat)
        return

    table = Table(number, repeat, mr_number)
    header()
    pin_setups = []
    for name, robot, pin_factory, rtb_robot in arms:
        try:
            pin_setup = pin_factory()
        except Exception as exc:
            print(f"| {name} | Pinocchio | skipped: {exc} |")
            pin_setup = None
        pin_setups.append(pin_setup)
        bench_arm(table, name, robot, pin_setup, rtb_robot, rng)
        bench_batch(table, name, robot, pin_setup, rng, batch)

    bench_threads([(a[0], a[1]) for a in arms], pin_setups, rng, 2000 if args.quick else 10_000, repeat)

    ticks = 200 if args.quick else 10_000
    wall, err = closed_loop(puma, ticks)
    _, err_no_friction = closed_loop(puma, ticks, friction=False)
    print(
        f"\nclosed loop, puma560, stabilised geodesic law (lambda = 20/s) on a helix, fast.rk4_step plant at 1 kHz: "
        f"{ticks} ticks ({ticks / 1000:g} s simulated) in {wall:.3f} s wall ({wall / ticks * 1e6:.1f} us/tick); "
        f"final twist error {err:.2e} with friction, "
        f"{err_no_friction:.2e} without"
    )


if __name__ == "__main__":
    main()
