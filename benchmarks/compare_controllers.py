"""Compare the geodesic laws with the paper's alternatives on the Puma 560.

Every controller drives ``puma560()`` along the same screw motion at 1 kHz
zero-order hold, first with a perfect model, then with a 2 kg payload on the
plant that the model ignores (``with_payload`` on the PLANT only). Two paths:

- ``helix``: a constant-twist helix (0.5 rad/s about a vertical axis, pitch
  0.05 m/rad) from the tool pose at ``Q0``; the stabilised geodesic law is the
  paper's law for it;
- ``accel``: the same screw, started from rest with constant acceleration
  (``paths.accelerating``), the motion of the accelerating geodesic law.

Three plant/model pairs: perfect model; a 2 kg payload on the plant that the
model ignores; and perfect with the Coulomb friction removed from both, which
shows how much of the perfect-model error comes from holding the (stiff,
near zero velocity) Coulomb compensation for 1 ms across joint-velocity
reversals.

Errors are against the path's ``g_d(t)`` and ``V_d(t)`` (chasles.metrics.summary);
cost per step is the median wall time of one ``controller.torque`` call.

Usage::

    python benchmarks/compare_controllers.py [--duration 2.0] [--markdown]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from chasles import metrics, paths
from chasles.control import (
    AcceleratingGeodesicController,
    ComputedTorqueController,
    GeodesicController,
    InverseDynamicsController,
    ScrewTrackingController,
    StabilizedGeodesicController,
    TaskSpaceInverseDynamicsController,
)
from chasles.models import puma560, with_payload
from chasles.plants import RigidBodyPlant
from chasles.scenario.laws import LAWS
from chasles.simulate import simulate

#: Start configuration, far from singularities (sigma_min(J) ~ 0.13) and limits.
Q0 = np.array([0.2, 0.7, -2.5, 0.3, 0.9, 0.2])
#: Feedback gains shared by every law: the registry's screw-tracking defaults, twist/velocity gain 1/s and
#: pose/position gain 1/s^2 (critical damping); the stabilised laws get the same twist gain KV.
KV, KP = (LAWS["tracking"].defaults[k] for k in ("kv", "kp"))
#: The payload the model ignores: kg, centre of mass in the tool frame (m).
PAYLOAD_MASS, PAYLOAD_COM = 2.0, [0.0, 0.0, 0.1]


def make_paths(robot):
    g0 = robot.fk(Q0)
    p0 = g0[:3, 3]
    helix = paths.helix(g0, point=p0 + [-0.1, 0.05, 0.0], axis=[0.0, 0.0, 1.0], pitch=0.05, rate=0.5)
    accel = paths.accelerating(g0, helix.screw / 0.5, acceleration=0.5)  # 0 -> 1 rad/s in 2 s
    return {"helix": helix, "accel": accel}


def controllers(model, kind, path):
    """(label, controller) for a path kind."""
    out = []
    if kind == "helix":
        out.append(("Geodesic (no feedback)", GeodesicController(model)))
        out.append((f"StabilizedGeodesic (gain {KV:g})", StabilizedGeodesicController(model, path.screw, KV)))
    else:
        ctrl = AcceleratingGeodesicController(model, path.screw, path.acceleration, KV)
        out.append((f"AcceleratingGeodesic (gain {KV:g})", ctrl))
    out += [
        (f"ScrewTracking (kp {KP:g}, kv {KV:g})", ScrewTrackingController(model, path, KP, KV)),
        ("ComputedTorque (open loop)", ComputedTorqueController(model, path)),
        (f"InverseDynamics (kp {KP:g}, kv {KV:g})", InverseDynamicsController(model, path, KP, KV)),
        (f"TaskSpaceInverseDynamics (kp {KP:g}, kv {KV:g})", TaskSpaceInverseDynamicsController(model, path, KP, KV)),
    ]
    return out


def run(duration: float):
    robot = puma560()
    smooth = robot.replace(coulomb=np.zeros(6))
    # (label, plant, model). The third pair drops the Coulomb friction from
    # both: it separates the error of the 1 ms hold at joint-velocity
    # reversals (the Coulomb torque, tanh(qd / 0.01 rad/s), changes much
    # within one held period there) from the rest.
    cases = [
        ("perfect", RigidBodyPlant(robot), robot),
        (f"+{PAYLOAD_MASS:g} kg payload", RigidBodyPlant(with_payload(robot, PAYLOAD_MASS, PAYLOAD_COM)), robot),
        ("perfect, no Coulomb", RigidBodyPlant(smooth), smooth),
    ]
    rows = []
    for kind, path in make_paths(robot).items():
        qd0 = np.linalg.solve(robot.jacobian(Q0), path.twist(0.0))
        for plant_name, plant, model in cases:
            for label, ctrl in controllers(model, kind, path):
                ctrl.torque(0.0, Q0, qd0)  # warm up (compiled kernels, caches) before timing
                res = simulate(plant, ctrl, Q0, qd0, duration, control_period=1e-3)
                rows.append((kind, label, plant_name, metrics.summary(res, path)))
    return robot, rows


HEADER = (
    "path",
    "controller",
    "plant vs model",
    "pos RMS mm",
    "pos peak mm",
    "ori RMS deg",
    "ori peak deg",
    "twist RMS",
    "torque RMS N m",
    "torque peak N m",
    "cost/step us",
    "status",
)


def format_rows(rows):
    out = []
    for kind, label, plant_name, s in rows:
        out.append(
            (
                kind,
                label,
                plant_name,
                f"{s['position_rms_mm']:.3g}",
                f"{s['position_peak_mm']:.3g}",
                f"{s['orientation_rms_deg']:.3g}",
                f"{s['orientation_peak_deg']:.3g}",
                f"{s['twist_rms']:.3g}",
                f"{s['torque_rms']:.3g}",
                f"{s['torque_peak']:.3g}",
                f"{s['cost_per_step_us']:.0f}",
                s["status"],
            )
        )
    return out


def print_table(rows, markdown: bool, file=sys.stdout):
    body = format_rows(rows)
    if markdown:
        print("| " + " | ".join(HEADER) + " |", file=file)
        print("|" + "|".join("---" for _ in HEADER) + "|", file=file)
        for r in body:
            print("| " + " | ".join(r) + " |", file=file)
        return
    widths = [max(len(h), *(len(r[i]) for r in body)) for i, h in enumerate(HEADER)]
    print("  ".join(h.ljust(w) for h, w in zip(HEADER, widths, strict=True)), file=file)
    for r in body:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)), file=file)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="seconds of motion (default 2)")
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table")
    args = parser.parse_args(argv)
    robot, rows = run(args.duration)
    print(
        f"{robot.name}, 1 kHz zero-order hold, {args.duration:g} s, start q0 = {Q0.tolist()}; "
        f"payload {PAYLOAD_MASS:g} kg at {PAYLOAD_COM} m (tool frame) on the plant only.\n"
    )
    print_table(rows, args.markdown)


if __name__ == "__main__":
    main()
