"""Per-call cost of the twist laws on arms that are not six-joint, beside the six-joint law and Pinocchio.

    python benchmarks/bench_redundant.py            # the run recorded in RESULTS.md
    python benchmarks/bench_redundant.py --quick    # fewer repetitions

Timed: the public call a user's loop makes, ``controller.torque(t, q, qd)``,
input checks included, for the stabilised geodesic law on

- the PUMA 560 (6 joints, the paper's case: the six-joint kernel),
- the Franka Panda (``models.panda()``, 7 joints; the any-n kernel: CRBA,
  Cholesky, ``J#``, one-sided Jacobi, RNEA) without and with the default
  null-space posture task, inertia-weighted and plain pseudo-inverse,
- an 8-joint random arm (the same kernel),
- the SO-100 (5 joints, ``task="position+axis"``; needs example-robot-data),

beside an operational-space step for the Panda assembled from Pinocchio calls
in Python: ``forwardKinematics`` + ``updateFramePlacements``,
``computeFrameJacobian`` (WORLD), the frame's ``Jdot qd`` by
``forwardKinematics`` with zero acceleration and ``getFrameAcceleration``,
``crba``, ``Lambda = (J A^-1 J')^-1``, ``nonLinearEffects``, the null-space
projector ``N = I - J# J`` and ``tau = A (J# (dV* - Jdot qd) + N qdd0) + h``.
All rows are timed in alternating rounds (medians of 7 x 2000 calls).
Nothing is asserted; the figures are printed.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import statistics
import timeit
import warnings
from pathlib import Path

import numpy as np

from chasles import SerialRobot, SpatialInertia, control, load_urdf, models, se3


def interleaved_us(fns, number, repeat):
    """Median us per call of each function, timed in alternating rounds (load drift hits all alike)."""
    times = [[] for _ in fns]
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            times[k].append(timeit.timeit(fn, number=number) / number * 1e6)
    return [statistics.median(t) for t in times]


def random_arm(n, seed=8):
    rng = np.random.default_rng(seed)
    screws, inertias = [], []
    for _ in range(n):
        w = rng.normal(size=3)
        screws.append(se3.screw(w / np.linalg.norm(w), rng.normal(size=3) * 0.3))
        A = rng.normal(size=(3, 3)) * 0.1
        S = A @ A.T
        inertias.append(
            SpatialInertia.from_mass_com_inertia(1.0, rng.normal(size=3) * 0.3, np.trace(S) * np.eye(3) - S)
        )
    return SerialRobot.from_screws(screws, se3.exp(rng.normal(size=6)), inertias=inertias, name=f"random {n}R")


def pinocchio_osc(robot_urdf):
    import pinocchio as pin

    full = pin.buildModelFromUrdf(str(robot_urdf))
    ids = [full.getJointId(n) for n in ("panda_finger_joint1", "panda_finger_joint2")]
    model = pin.buildReducedModel(full, ids, pin.neutral(full))
    data = model.createData()
    fid = model.getFrameId("panda_hand_tcp")
    zero = np.zeros(model.nv)

    def step(q, qd, dV, qdd0):
        pin.forwardKinematics(model, data, q, qd, zero)
        pin.updateFramePlacements(model, data)
        a = pin.getFrameAcceleration(model, data, fid, pin.WORLD)
        jdqd = np.concatenate([a.angular, a.linear])
        Jp = pin.computeFrameJacobian(model, data, q, fid, pin.WORLD)
        J = np.vstack([Jp[3:], Jp[:3]])
        A = pin.crba(model, data, q)
        A = np.triu(A) + np.triu(A, 1).T
        AinvJt = np.linalg.solve(A, J.T)
        Lam = np.linalg.inv(J @ AinvJt)
        h = pin.nonLinearEffects(model, data, q, qd)
        Jsharp = AinvJt @ Lam
        N = np.eye(model.nv) - Jsharp @ J
        return A @ (Jsharp @ (dV - jdqd) + N @ qdd0) + h

    return step


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    number, repeat = (200, 3) if args.quick else (2000, 7)
    rng = np.random.default_rng(1)
    s = np.array([0.0, 0.0, 0.3, 0.0, -0.1, 0.0015])
    rows = []

    def law(robot, q, label, **options):
        ctrl = control.StabilizedGeodesicController(robot, s, gain=10.0, **options)
        qd = rng.normal(size=robot.n) * 0.1
        ctrl.torque(0.0, q, qd)  # compile / load the kernels
        rows.append((label, robot.n, lambda: ctrl.torque(0.0, q, qd)))

    puma = models.puma560()
    law(puma, np.array(puma.configurations["qn"]), "PUMA 560, full task (six-joint kernel)")
    panda = models.panda()
    qp = np.array(panda.configurations["qr"])
    law(panda, qp, "Panda, full, J# dynamic, no null-space task", null_space="none")
    law(panda, qp, "Panda, full, J# dynamic, posture task (default)")
    law(panda, qp, "Panda, full, J# pseudo-inverse, posture task", inverse="pseudo")
    arm8 = random_arm(8)
    law(arm8, rng.normal(size=8), "random 8R, full, J# dynamic, posture task")
    try:
        base = importlib.metadata.distribution("example-robot-data").locate_file(
            "cmeel.prefix/share/example-robot-data/robots"
        )
        base = Path(base)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            so100 = load_urdf(base / "so_arm_description/urdf/so100.urdf").locked({"gripper": 0.0})
        law(so100, np.array([-1.114, 1.556, -0.844, -1.053, 1.571]), "SO-100, task position+axis")
    except importlib.metadata.PackageNotFoundError:
        base = None
    osc_fn = None
    if base is not None:
        try:
            step = pinocchio_osc(base / "panda_description/urdf/panda.urdf")
        except ImportError:
            step = None
        if step is not None:
            qd = rng.normal(size=7) * 0.1
            dV, qdd0 = rng.normal(size=6), rng.normal(size=7)
            step(qp, qd, dV, qdd0)
            osc_fn = lambda: step(qp, qd, dV, qdd0)  # noqa: E731
    fns = [fn for _, _, fn in rows] + ([osc_fn] if osc_fn else [])
    times = interleaved_us(fns, number, repeat)
    rows = [(label, n, us) for (label, n, _), us in zip(rows, times, strict=False)]
    osc = times[-1] if osc_fn else None
    six = rows[0][2]
    print(f"{'law':58s} {'n':>2s} {'us/call':>8s} {'/ 6-joint':>9s} {'/ Pinocchio OSC':>15s}")
    for label, n, us in rows:
        ratio = f"{us / osc:15.2f}" if osc else f"{'-':>15s}"
        print(f"{label:58s} {n:2d} {us:8.2f} {us / six:9.2f} {ratio}")
    if osc:
        print(f"{'Panda operational-space step, Pinocchio calls from Python':58s}  7 {osc:8.2f} {osc / six:9.2f}")


if __name__ == "__main__":
    main()
