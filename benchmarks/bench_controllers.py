"""Per-step cost of every controller, side by side with the same law assembled from other libraries.

    python benchmarks/bench_controllers.py            # full run (RESULTS.md)
    python benchmarks/bench_controllers.py --quick    # a few repetitions, for CI

What is timed is the public call a user's loop makes, ``controller.torque(t, q,
qd)``, input checks included:

- ``StabilizedGeodesicController.torque`` against the same law written with
  Pinocchio calls from Python (its WORLD Jacobian and Jacobian time
  variation, a numpy solve, ``rnea``, friction) and against Modern Robotics'
  ``ComputedTorque`` step;
- every controller of chasles.control, and for the baselines the share of
  the step that their inverse kinematics takes (the work the geodesic laws
  avoid);
- the speed targets of the second round (issue 16), each printed with its
  measured ratio and "met" or "missed": ``torque()`` of every twist law
  against its compiled step called directly (at most 1.25x), screw tracking
  and its integral and adaptive variants against the stabilised law (at most
  1.3x), the adaptive law against screw tracking (at most 2x, issue 11; estimating
  the payload, every link's parameters reported), the 7-joint Panda's law against the six-joint arms' (at most 1.5x)
  and against a quoted C++ operational-space step (7.2 us);
- the contact laws (impedance, inertia shaping with a tank, hybrid with a
  tank): ``torque()`` with the compiled wrench step against the same law with
  its Python wrench step (the reference), and against screw tracking
  (``--contact-only`` runs this table alone);
- the law over a stack of 10^4 states in one call;
- a whole closed loop: ``chasles.simulate`` of 10 s at 1 kHz with chasles'
  own plant.

Nothing is asserted: the figures are printed (and recorded in RESULTS.md).
"""

from __future__ import annotations

import argparse
import functools
import itertools
import statistics
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_kernels as bk

import chasles
from chasles import control, ik, models, paths
from chasles._compiled import api as fast
from chasles.control.adaptive import AdaptiveScrewTrackingController
from chasles.plants import RigidBodyPlant
from chasles.scenario.laws import LAWS


def median_us(fn, number, repeat):
    return statistics.median(timeit.repeat(fn, number=number, repeat=repeat)) / number * 1e6


def helix_for(robot, q0, rate=1.0):
    g0 = robot.fk(q0)
    return paths.helix(g0, point=g0[:3, 3] + [0.0, 0.0, -0.1], axis=[1.0, 0.0, 0.0], pitch=0.02, rate=rate)


def law_rows(table, arm, robot, q, qd, pin_setup, gain=10.0):
    """The stabilised law's step against Pinocchio in Python and Modern Robotics."""
    path = helix_for(robot, q)
    ctrl = control.StabilizedGeodesicController(robot, path.screw, gain=gain)
    tau = ctrl.torque(0.0, q, qd)
    s_d = np.array(path.screw)
    if pin_setup is not None:
        import pinocchio as pin

        model, data, fid = pin_setup
        jid = model.frames[fid].parentJoint
        swap = [3, 4, 5, 0, 1, 2]  # pinocchio (v, omega) <-> chasles (omega, v)
        s_pin = s_d[swap]
        visc, coul, cvel = np.array(robot.viscous), np.array(robot.coulomb), np.array(robot.coulomb_velocity)
        shape = (lambda x: np.tanh(x / cvel)) if np.all(cvel > 0) else np.sign

        def pin_law():
            pin.computeJointJacobiansTimeVariation(model, data, q, qd)
            J = pin.getJointJacobian(model, data, jid, pin.WORLD)
            dJ = pin.getJointJacobianTimeVariation(model, data, jid, pin.WORLD)
            rate = gain * (s_pin - J @ qd)
            a = np.linalg.solve(J, rate - dJ @ qd)
            return pin.rnea(model, data, q, qd, a) + visc * qd + coul * shape(qd)

        agree = np.max(np.abs(pin_law() - tau))
        table.add(
            arm,
            "StabilizedGeodesicController.torque",
            lambda: ctrl.torque(0.0, q, qd),
            "same law from Pinocchio calls",
            pin_law,
            f"{agree:.1e}",
        )
    import modern_robotics as mr

    Mlist, Glist, Slist = bk.mr_lists(robot)
    g = np.array([0.0, 0.0, -9.81])

    def mr_step():
        return mr.ComputedTorque(q, qd, np.zeros(6), g, Mlist, Glist, Slist, q, qd, np.zeros(6), 100.0, 0.0, 20.0)

    table.add(
        arm,
        "StabilizedGeodesicController.torque",
        lambda: ctrl.torque(0.0, q, qd),
        "mr.ComputedTorque",
        bk.Slow(mr_step),
    )


def controller_costs(robot, q, number, repeat):
    """Cost of one torque() call of each controller, and the IK share of the baselines."""
    path = helix_for(robot, q)
    qd = np.linalg.solve(robot.jacobian(q), path.twist(0.0))
    # Every law of the registry, with its default gains.
    laws = [
        (law.controller.split(":")[1], law.build(robot, law.path_for(path, law.defaults), law.defaults))
        for law in LAWS.values()
        if not law.path_kinds  # the program-only laws need a sequence (benchmarks/bench_gcode.py)
    ]
    # The adaptive law of the registry estimates the payload; this row estimates every link's parameters.
    laws.append(
        (
            "AdaptiveScrewTrackingController (all links)",
            AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, adapt="all"),
        )
    )
    print("\n| controller | torque() us | of which inverse kinematics us |")
    print("|---|---:|---:|")
    t, dt = 0.4, 1e-3
    q_prev = ik.inverse_kinematics(robot, path.pose(t - dt), q)  # the previous tick's solution: the warm start
    q_t = ik.inverse_kinematics(robot, path.pose(t), q_prev)
    costs = {}
    for name, ctrl in laws:
        if callable(getattr(ctrl, "observe_wrench", None)):  # a contact law: a measured wrench (here none)
            ctrl.observe_wrench(np.zeros(6))
        ctrl.torque(0.0, q, qd)
        us = median_us(lambda ctrl=ctrl: ctrl.torque(t, q_t, qd), number, repeat)
        if "Adaptive" in name or "Integral" in name:
            clock = itertools.count(1)
            ctrl.torque(t, q_t, qd)
            us = median_us(lambda ctrl=ctrl, clock=clock: ctrl.torque(t + 1e-6 * next(clock), q_t, qd), number, repeat)
        costs[name] = us
        ik_us = ""
        if name in ("ComputedTorqueController", "InverseDynamicsController"):
            ctrl._trajectory._last = q_prev.copy()
            us = median_us(
                lambda ctrl=ctrl: (setattr(ctrl._trajectory, "_last", q_prev), ctrl.torque(t, q_t, qd)), number, repeat
            )
            ik_us = f"{median_us(lambda: ik.joint_state(robot, path, t, q_prev), number, repeat):.1f}"
        print(f"| {name} | {us:.1f} | {ik_us} |", flush=True)
    # The stateful laws against screw tracking, timed in alternating runs so that load drift does not bias
    # the ratio (median of the per-run ratios).
    tracking = dict(laws)["ScrewTrackingController"]
    for name, ctrl in laws:
        if "Adaptive" not in name and "Integral" not in name:
            continue
        clock = itertools.count(1)
        ctrl.reset()
        ctrl.torque(t, q_t, qd)
        ratios = []
        for _ in range(repeat):
            base = timeit.timeit(lambda: tracking.torque(t, q_t, qd), number=number)
            law = timeit.timeit(
                lambda ctrl=ctrl, clock=clock: ctrl.torque(t + 1e-6 * next(clock), q_t, qd), number=number
            )
            ratios.append(law / base)
        print(f"{name} / ScrewTrackingController (alternating runs): {statistics.median(ratios):.2f}x", flush=True)


def _contact_call(law, q, qd, w):
    """One control tick of a contact law: the measured wrench, then torque() at a new time."""
    clock = itertools.count(1)
    law.observe_wrench(w)
    law.torque(0.0, q, qd)

    def call():
        law.observe_wrench(w)
        return law.torque(1e-6 * next(clock), q, qd)

    return call


def contact_costs(arms, number, repeat):
    """The contact laws' torque() with the compiled wrench step, with the Python one, and screw tracking's."""
    print("\n### Contact laws: torque() with the compiled wrench step (alternating runs, medians)\n")
    print(
        "| arm | law | compiled us | Python wrench step us | Python / compiled | screw tracking us | compiled / tracking |"
    )
    print("|---|---|---:|---:|---:|---:|---:|")
    w = np.array([0.01, -0.02, 0.03, 1.0, -2.0, 5.0])
    for arm, robot, q in arms:
        path = helix_for(robot, q)
        qd = np.linspace(-0.3, 0.3, robot.n)
        tracking = control.ScrewTrackingController(robot, path, 100.0, 20.0)
        tracking.torque(0.0, q, qd)
        options = {
            "ScrewImpedanceController": (control.ScrewImpedanceController, {}),
            "ScrewImpedanceController (inertia, tank)": (
                control.ScrewImpedanceController,
                {"inertia": (0.1, 2.0), "tank": True},
            ),
            "HybridScrewController (tank)": (control.HybridScrewController, {"tank": True}),
        }
        for name, (cls, kwargs) in options.items():
            calls = []
            for compiled in (True, False):
                law = cls(robot, path, **kwargs)
                law._wrench_kernel = compiled
                calls.append(_contact_call(law, q, qd, w))
            python_us, _, speedup = _alternating(calls[1], calls[0], number, repeat)
            compiled_us, tracking_us, versus = _alternating(
                calls[0], functools.partial(tracking.torque, 0.0, q, qd), number, repeat
            )
            print(
                f"| {arm} | {name} | {compiled_us:.1f} | {python_us:.1f} | {speedup:.1f}x | {tracking_us:.1f} "
                f"| {versus:.2f}x |",
                flush=True,
            )


def _alternating(a, b, number, repeat):
    """Medians of ``a`` and ``b`` (us per call) and of their per-run ratio, timed in alternating runs."""
    ta, tb, ratios = [], [], []
    for _ in range(repeat):
        x = timeit.timeit(a, number=number) / number * 1e6
        y = timeit.timeit(b, number=number) / number * 1e6
        ta.append(x)
        tb.append(y)
        ratios.append(x / y)
    return statistics.median(ta), statistics.median(tb), statistics.median(ratios)


def _verdict(ratio, target):
    return "met" if ratio <= target else "missed"


def _target_laws(robot, q):
    """The twist laws of the targets on one arm, built on a helix through the tool at ``q``."""
    path = helix_for(robot, q, rate=0.5)
    laws = {
        "GeodesicController": control.GeodesicController(robot),
        "StabilizedGeodesicController": control.StabilizedGeodesicController(robot, path.screw, gain=10.0),
        "AcceleratingGeodesicController": control.AcceleratingGeodesicController(robot, path.screw, 0.5, 10.0),
        "ScrewTrackingController": control.ScrewTrackingController(robot, path, 100.0, 20.0),
        "IntegralScrewTrackingController": control.IntegralScrewTrackingController(robot, path, 100.0, 20.0),
    }
    try:
        adaptive = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0)
        adaptive.torque(0.0, q, np.zeros(robot.n))
        adaptive.reset()
        laws["AdaptiveScrewTrackingController"] = adaptive
    except Exception as exc:  # a law that does not support this arm says so
        print(f"({robot.name}: no adaptive row: {type(exc).__name__}: {exc})")
    return laws


def speed_targets(arms, number, repeat):
    """Targets 1-3 of the second speed round, each with its ratio and met / missed."""
    print("\n### Speed targets (issue 16), alternating runs, medians of per-run ratios\n")
    print("Target 1: `torque()` at most 1.25x the compiled step called directly on the same state.\n")
    print("| arm | controller | torque() us | compiled step us | ratio | target | |")
    print("|---|---|---:|---:|---:|---:|---|")
    torque_us = {}
    for arm, robot, q in arms:
        qd = np.linspace(-0.3, 0.3, robot.n)
        for name, ctrl in _target_laws(robot, q).items():
            clock = itertools.count(1)
            ctrl.torque(0.0, q, qd)
            call = lambda ctrl=ctrl, clock=clock, q=q, qd=qd: ctrl.torque(1e-6 * next(clock), q, qd)  # noqa: E731
            torque_us[arm, name] = None
            tau = np.empty(robot.n)
            if isinstance(ctrl, AdaptiveScrewTrackingController):  # its own step: law, t, q, qd, tau, counts
                step, law, counts = ctrl._step, ctrl._law, ctrl.diagnostics.counts

                def kernel(step=step, law=law, c=counts, clock=clock, tau=tau, q=q, qd=qd):
                    return step(law, 1e-6 * next(clock), q, qd, tau, c)

            else:
                step, links, home, law = ctrl._step, ctrl._links, ctrl._home, ctrl._law
                counts = ctrl.diagnostics.counts

                def kernel(step=step, links=links, home=home, law=law, c=counts, clock=clock, tau=tau, q=q, qd=qd):
                    return step(links, home, law, 1e-6 * next(clock), q, qd, tau, c)

            t_us, k_us, ratio = _alternating(call, kernel, number, repeat)
            torque_us[arm, name] = t_us
            print(f"| {arm} | {name} | {t_us:.2f} | {k_us:.2f} | {ratio:.2f} | 1.25 | {_verdict(ratio, 1.25)} |")
    print("\nTarget 2: screw tracking and its variants at most 1.3x the stabilised law's `torque()`.\n")
    print("| arm | controller | ratio to StabilizedGeodesicController.torque | target | |")
    print("|---|---|---:|---:|---|")
    for arm, robot, q in arms:
        qd = np.linspace(-0.3, 0.3, robot.n)
        laws = _target_laws(robot, q)
        base = laws["StabilizedGeodesicController"]
        base.torque(0.0, q, qd)
        for name in ("ScrewTrackingController", "IntegralScrewTrackingController", "AdaptiveScrewTrackingController"):
            if name not in laws:
                continue
            ctrl, clock = laws[name], itertools.count(1)
            ctrl.torque(0.0, q, qd)
            _, _, ratio = _alternating(
                lambda ctrl=ctrl, clock=clock, q=q, qd=qd: ctrl.torque(1e-6 * next(clock), q, qd),
                lambda base=base, q=q, qd=qd: base.torque(0.0, q, qd),
                number,
                repeat,
            )
            print(f"| {arm} | {name} | {ratio:.2f} | 1.3 | {_verdict(ratio, 1.3)} |")
        if "AdaptiveScrewTrackingController" in laws:
            # issue 11: the adaptive law's torque() against screw tracking's, same arm and state
            tracking = laws["ScrewTrackingController"]
            for adapt in ("payload", "all"):
                path = tracking.path
                ctrl = laws["AdaptiveScrewTrackingController"]
                if adapt != ctrl.adapt:
                    ctrl = AdaptiveScrewTrackingController(robot, path, 100.0, 20.0, adapt=adapt)
                clock = itertools.count(1)
                ctrl.reset()
                ctrl.torque(0.0, q, qd)
                a_us, s_us, ratio = _alternating(
                    lambda ctrl=ctrl, clock=clock, q=q, qd=qd: ctrl.torque(1e-6 * next(clock), q, qd),
                    lambda tracking=tracking, q=q, qd=qd: tracking.torque(1e-6, q, qd),
                    number,
                    repeat,
                )
                verdict = _verdict(ratio, 2.0) if adapt == "payload" else "(reported)"
                print(
                    f"| {arm} | adaptive ({adapt}) / screw tracking <= 2 (issue 11): {a_us:.2f} / {s_us:.2f} us "
                    f"| {ratio:.2f} | 2 | {verdict} |"
                )
    print("\nTarget 3: the 7-joint Panda's law (full task, posture null space) at most 1.5x the six-joint law.\n")
    print("| controller | Panda / six-joint arm | ratio | target | |")
    print("|---|---|---:|---:|---|")
    panda = [a for a in arms if a[1].n == 7]
    for arm7, robot7, q7 in panda:
        qd7 = np.linspace(-0.3, 0.3, 7)
        laws7 = _target_laws(robot7, q7)
        for arm6, robot6, q6 in (a for a in arms if a[1].n == 6):
            qd6 = np.linspace(-0.3, 0.3, 6)
            laws6 = _target_laws(robot6, q6)
            for name in ("StabilizedGeodesicController", "ScrewTrackingController"):
                c7, c6 = laws7[name], laws6[name]
                c7.torque(0.0, q7, qd7)
                c6.torque(0.0, q6, qd6)
                _, _, ratio = _alternating(
                    lambda c7=c7, q7=q7, qd7=qd7: c7.torque(0.0, q7, qd7),
                    lambda c6=c6, q6=q6, qd6=qd6: c6.torque(0.0, q6, qd6),
                    number,
                    repeat,
                )
                print(f"| {name} | {arm7} / {arm6} | {ratio:.2f} | 1.5 | {_verdict(ratio, 1.5)} |")
        for name in ("StabilizedGeodesicController", "ScrewTrackingController"):
            us = torque_us[arm7, name]
            print(
                f"\n{arm7} {name}.torque {us:.2f} us from Python against 7.2 us quoted for a C++ Pinocchio "
                f"operational-space step with null space (issue 16): {_verdict(us, 7.2)}"
            )


def _limits_cases(obstacles=()):
    """The unconstrained law and the two cases of :func:`limits_cost`: ``(free, [(name, law, q, qd)], law_on)``."""
    panda = models.panda()
    q = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    q[2] = panda.upper[2] - np.radians(8.0)
    path = paths.helix(panda.fk(q), axis=[0, 0, 1], point=panda.fk(q)[:3, 3] + [0.05, 0, 0], pitch=0.02, rate=0.3)
    free = control.ScrewTrackingController(panda, path, 100.0, 20.0)
    qd = free.joint_velocity(q, path.twist(0.0))
    robot_limits = control.Limits(position_margin="robot", velocity="robot", torque="robot", obstacles=obstacles)
    # an active state: 2 s into the helix, joint 2 held at its bound by the limits (the null space gives way)
    run = control.ScrewTrackingController(panda, path, 100.0, 20.0, limits=robot_limits)
    rest = q.copy()
    rest[2] = panda.upper[2] - np.radians(3.0)
    run = control.ScrewTrackingController(panda, path, 100.0, 20.0, q_rest=rest, limits=robot_limits)
    result = chasles.simulate(panda, run, q, qd, duration=2.0, control_period=1e-3)
    q_on, qd_on = result.q[-1], result.qd[-1]
    law_on = control.ScrewTrackingController(panda, path, 100.0, 20.0, q_rest=rest, limits=robot_limits)
    law_on.torque(2.0, q_on, qd_on)
    cases = [
        ("limits='robot', inactive (joint 8 deg inside)", control.ScrewTrackingController(panda, path, 100.0, 20.0, limits=robot_limits), q, qd),
        ("joint 2 at its bound (active, task held)", law_on, q_on, qd_on),
    ]  # fmt: skip
    return free, cases, law_on


def limits_cost(number, repeat, obstacles=()):
    """Issue 25: the step with limits inside the law beside the unconstrained one (7-joint Panda)."""
    free, cases, law_on = _limits_cases(obstacles)
    extra = f", {len(obstacles)} obstacles" if obstacles else ""
    print(f"\n### Limits inside the law (issue 25): Panda, screw tracking, joint limits{extra}\n")
    print("Target: at most 3x the unconstrained law's `torque()`.\n")
    print("| case | with limits us | unconstrained us | ratio | target | |")
    print("|---|---:|---:|---:|---:|---|")
    for name, law, x, v in cases:
        k = itertools.count()
        law.torque(0.0, x, v)
        free.torque(0.0, x, v)
        a, b, r = _alternating(
            lambda law=law, x=x, v=v, k=k: law.torque(1e-3 * next(k), x, v),
            lambda x=x, v=v: free.torque(0.0, x, v),
            number,
            repeat,
        )
        print(f"| {name} | {a:.1f} | {b:.1f} | {r:.2f} | 3 | {_verdict(r, 3.0)} |")
        if law is law_on:
            log = law.limits_log
            print(
                f"\n(active case: {log.active_steps} of {log.steps} timed steps changed by the limits, "
                f"{log.relaxed_steps} relaxed)"
            )


def limits_cost_runs(runs, obstacles=()):
    """:func:`limits_cost`'s cases as whole runs: each run the 7000 timed calls of one ``limits_cost(1000, 7)``
    row (``t`` = 0 to 7 s, the same mix of steps), alternating with 7000 calls of the unconstrained law; the
    fastest run of each (the least disturbed by other work on a shared machine) and their ratio."""
    free, cases, _ = _limits_cases(obstacles)
    extra = f", {len(obstacles)} obstacles" if obstacles else ""
    print(f"\n### Limits inside the law, fastest of {runs} whole runs: Panda, screw tracking, joint limits{extra}\n")
    print("| case | with limits us | unconstrained us | ratio | target | |")
    print("|---|---:|---:|---:|---:|---|")
    times = 1e-3 * np.arange(7000)
    for name, law, x, v in cases:
        law.torque(0.0, x, v)
        free.torque(0.0, x, v)
        limited, unconstrained = [], []
        for _ in range(runs):
            start = time.perf_counter()
            for t in times:
                law.torque(t, x, v)
            limited.append((time.perf_counter() - start) / times.size * 1e6)
            start = time.perf_counter()
            for _t in times:
                free.torque(0.0, x, v)
            unconstrained.append((time.perf_counter() - start) / times.size * 1e6)
        a, b = min(limited), min(unconstrained)
        print(f"| {name} | {a:.2f} | {b:.2f} | {a / b:.2f} | 3 | {_verdict(a / b, 3.0)} |")


def batched(robot, batch, repeat):
    rng = np.random.default_rng(3)
    Q = np.array(robot.configurations["qn"]) + rng.uniform(-0.3, 0.3, (batch, 6))
    QD = rng.uniform(-0.5, 0.5, (batch, 6))
    s_d = helix_for(robot, Q[0]).screw
    rate = np.tile(10.0 * s_d, (batch, 1))
    fast.twist_control_torque(robot, Q, QD, rate, twist_gain=10.0)
    per = (
        min(
            timeit.repeat(
                lambda: fast.twist_control_torque(robot, Q, QD, rate, twist_gain=10.0), number=1, repeat=repeat
            )
        )
        / batch
        * 1e6
    )
    import numba

    threads = numba.get_num_threads()
    print(f"\nstabilised law over a stack of {batch} states in one call ({threads} threads): {per:.2f} us/state")


def closed_loop(robot, duration):
    q0 = np.array(robot.configurations["qn"])
    path = helix_for(robot, q0, rate=0.3)  # 3 rad in 10 s: inside the wrist's joint limits
    qd0 = np.linalg.solve(robot.jacobian(q0), path.twist(0.0))
    ctrl = control.StabilizedGeodesicController(robot, path.screw, gain=10.0)
    simulate = chasles.simulate
    simulate(RigidBodyPlant(robot), ctrl, q0, qd0, duration=0.01)  # load the kernels
    start = time.perf_counter()
    res = simulate(RigidBodyPlant(robot), ctrl, q0, qd0, duration=duration, control_period=1e-3)
    wall = time.perf_counter() - start
    print(
        f"\nclosed loop: chasles.simulate, puma560() on a helix at 0.3 rad/s, StabilizedGeodesicController, RK4 plant, 1 kHz: "
        f"{duration:g} s simulated in {wall:.3f} s wall ({duration / wall:.0f}x real time), status {res.status}"
    )


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a few repetitions, to check the script runs (CI)")
    parser.add_argument("--contact-only", action="store_true", help="only the contact laws' table")
    args = parser.parse_args(argv)
    number, repeat, mr_number, batch, duration = (20, 3, 1, 200, 0.2) if args.quick else (5000, 7, 5, 10_000, 10.0)
    print(f"command: python {' '.join(sys.argv)}")
    start = time.perf_counter()
    puma = models.puma560()
    q = np.array(puma.configurations["qn"])
    control.GeodesicController(puma).torque(0.0, q, np.zeros(6))
    print(f"first controller call in this process (numba import + cached kernels): {time.perf_counter() - start:.2f} s")

    arms = [("puma560", puma, q)]
    urdf = bk.find_ur5_urdf()
    if urdf is not None:
        ur5 = chasles.load_urdf(urdf, tip_link="ee_link")
        arms.append(("UR5 URDF", ur5, np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])))
    if args.contact_only:
        contact_costs(arms, number // 5, repeat)
        return
    table = bk.Table(number, repeat, mr_number)
    bk.header()
    for arm, robot, q_arm in arms:
        try:
            pin_setup = bk.pinocchio_model(robot) if arm == "puma560" else bk.pinocchio_model(robot, urdf, "ee_link")
        except Exception as exc:  # Pinocchio is an optional extra
            print(f"| {arm} | Pinocchio | skipped: {exc} |")
            pin_setup = None
        qd = np.linspace(-0.5, 0.5, 6)
        law_rows(table, arm, robot, q_arm, qd, pin_setup)
    for arm, robot, q_arm in arms:
        print(f"\n{arm}:")
        controller_costs(robot, q_arm, number // 5, repeat)
    panda = models.panda()
    speed_targets(arms + [("Panda", panda, np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8]))], number, repeat)
    contact_costs(arms, number // 5, repeat)
    limits_cost(number // 5, repeat)
    from chasles.algorithms.obstacles import Plane, Sphere

    two = (
        Plane([0.0, 0.0, 0.75], [0.0, 0.0, -1.0], ["panda_joint4"]),
        Sphere([0.6, 0.0, 0.3], 0.05, ["panda_joint6", "tool"], link_radius=0.04),
    )
    limits_cost(number // 5, repeat, obstacles=two)
    limits_cost_runs(15)
    limits_cost_runs(15, obstacles=two)
    batched(puma, batch, repeat)
    closed_loop(puma, duration)


if __name__ == "__main__":
    main()
