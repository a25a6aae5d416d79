"""The robustness study: every law on MuJoCo, with an unknown payload, a wrong model and slow control.

Regenerates ``benchmarks/robustness.md`` and ``benchmarks/robustness/``
(one CSV table per robot, one PNG per robot and parameter set)::

    python benchmarks/robustness.py                # resumes from the CSVs already there
    python benchmarks/robustness.py --fresh        # runs every run again
    python benchmarks/robustness.py --scheduler tcp://host:8786   # on a Dask cluster

The grid is the cross product of the seven laws, payload 0 to 5 kg (unknown to
the controllers), the parameter set of the plant (PUMA 560 only: the
``puma560()`` model on a ``puma560()`` or a ``puma560_akb()`` plant) and the
control rate (250 Hz, 500 Hz, 1 kHz): 378 runs of 3 s, all in MuJoCo.

Then the adaptive and integral screw-tracking laws (``chasles.control.adaptive``),
run at the library level: their payload offset beside screw tracking's, what
the adaptive law identifies on a helix and on a persistently exciting motion,
unmodelled Coulomb friction, and a 60 s run at 250 Hz with noise and torque
limits (``robustness/adaptive.csv``; ``--fresh-adaptive`` runs only these again)::

    python benchmarks/robustness.py --fresh-adaptive
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import math
import sys
import time
from pathlib import Path

from tqdm import tqdm

from chasles.output.plot import plot_sweep
from chasles.scenario.laws import LAWS as REGISTRY
from chasles.scenario.sweep import run_sweep, sweep_from_dict

HERE = Path(__file__).resolve().parent
OUT = HERE / "robustness"
REPORT = HERE / "robustness.md"

DURATION = 3.0  # s
RATES = [250.0, 500.0, 1000.0]  # Hz
PAYLOADS = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]  # kg
PAYLOAD_COM = [0.0, 0.0, 0.05]  # m, tool frame: 5 cm out along the tool's approach axis
HELIX_RATE = 0.5  # rad/s: 1.5 rad of turn in 3 s
ACCELERATION = 2 * HELIX_RATE * DURATION / DURATION**2  # 1/s^2: the same 1.5 rad, from rest

#: Every law of the registry with its default gains (those of ``chasles compare``): label -> controller table.
#: The accelerating law runs on its own motion, from rest, with ACCELERATION.
LAWS = {
    law.title: {"law": law.name, **({"acceleration": ACCELERATION} if law.own_path else {})}
    for law in REGISTRY.values()
}


def ur5_urdf() -> Path:
    """The UR5 URDF of example-robot-data."""
    dist = importlib.metadata.distribution("example-robot-data")
    return Path(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))


def studies(duration=DURATION, payloads=PAYLOADS, rates=RATES) -> dict:
    """name -> sweep data (the tables of a sweep file)."""
    controllers = [{"label": label, **table} for label, table in LAWS.items()]
    sweep = {
        "controllers": controllers,
        "payload_mass": payloads,
        "payload_com": [PAYLOAD_COM],
        "control_rate": rates,
        "engine": ["mujoco"],
    }
    simulation = {"duration": duration, "torque_limits": "robot"}
    # About the base x axis through a point 10 cm below the tool, 2 cm/rad.
    puma_helix = {
        "kind": "helix",
        "point": [0.0, 0.0, -0.1],
        "axis": [1.0, 0.0, 0.0],
        "pitch": 0.02,
        "rate": HELIX_RATE,
    }
    return {
        "puma560": {
            "title": "PUMA 560 on a helix, in MuJoCo",
            # Viscous friction only, so that the payload and parameter errors are seen alone.
            "robot": {"model": "puma560", "start": "qn", "friction": "viscous"},
            "path": puma_helix,
            "simulation": simulation,
            "sweep": {**sweep, "parameters": ["model", "puma560_akb"]},
        },
        # The dry friction alone: the published Coulomb friction in model and plant, no payload, 1 kHz.
        "puma560_dry": {
            "title": "PUMA 560 on a helix, in MuJoCo, with Coulomb friction",
            "robot": {"model": "puma560", "start": "qn", "friction": "full"},
            "path": puma_helix,
            "simulation": simulation,
            "sweep": {**sweep, "payload_mass": [0.0], "control_rate": [1000.0]},
        },
        "ur5": {
            "title": "UR5 (example-robot-data URDF) on a helix, in MuJoCo",
            "robot": {"urdf": str(ur5_urdf()), "tip_link": "tool0", "start": [0.0, -1.9, 1.6, -1.3, -1.5708, 0.0]},
            # About the base y axis through a point 10 cm below the tool (the tool points down), 2 cm/rad.
            "path": {
                "kind": "helix",
                "point": [0.0, 0.0, -0.1],
                "axis": [0.0, 1.0, 0.0],
                "pitch": 0.02,
                "rate": HELIX_RATE,
            },
            "simulation": simulation,
            "sweep": sweep,
        },
    }


# ------------------------------------------------- adaptive and integral laws
# Run at the library level (chasles.control.adaptive), one MuJoCo run per row,
# in ADAPTIVE_CSV; the sweep layer's law names for these two laws come later.
ADAPTIVE_CSV = OUT / "adaptive.csv"
ADAPTIVE_HISTORY = OUT / "adaptive_history.npz"
ADAPTIVE_DURATION = 6.0  # s: the error is read after SETTLE
SETTLE = 2.0  # s
ADAPTIVE_PAYLOADS = [0.5, 1.0, 2.0, 5.0]  # kg (reduced grid: 2 shared cores)
ID_COM = [0.02, -0.01, 0.05]  # m, tool frame: off the axis, for identification
GAINS = {"kp": 100.0, "kv": 20.0}
ADAPTIVE_GAMMA = 20.0
ID_GAMMA = 20.0
ADAPTIVE_LAWS = ("screw tracking", "integral", "adaptive")
# N m: just below the peaks the rocking motion asks for on the shoulder and elbow (PUMA 51 and 16 N m, UR5
# 25 and 29 N m), so that the limits bite; the UR5's own limits elsewhere, the PUMA model has none.
LONG_RUN_LIMITS = {
    "puma560": [100.0, 48.0, 15.0, 20.0, 20.0, 20.0],
    "ur5": [150.0, 24.0, 28.0, 28.0, 28.0, 28.0],
}


def _arm(name):
    import numpy as np

    from chasles import models
    from chasles.urdf import load_urdf

    if name == "puma560":
        robot = models.puma560()
        return robot.replace(coulomb=np.zeros(6)), np.array(robot.configurations["qn"]), [1.0, 0.0, 0.0]
    return load_urdf(ur5_urdf(), tip_link="tool0"), np.array([0.0, -1.9, 1.6, -1.3, -1.5708, 0.0]), [0.0, 1.0, 0.0]


def _motion(robot, q0, axis, kind):
    from chasles import paths, se3
    from chasles.motion import RockingPath

    g0 = robot.fk(q0)
    if kind == "helix":
        return paths.helix(g0, point=g0[:3, 3] + [0.0, 0.0, -0.1], axis=axis, pitch=0.02, rate=HELIX_RATE)
    c = g0[:3, 3]
    amplitude = 0.8 if robot.name != "Puma 560" else 0.6  # the PUMA's wrist limit
    return RockingPath(g0, se3.screw([1, 0, 0], c), se3.screw([0, 1, 0], c), (amplitude, amplitude), (0.3, 0.47))


def adaptive_run(spec: dict) -> dict:
    """One row of the adaptive study: ``spec`` names the robot, motion, law, payload, rate, extras."""
    import numpy as np

    from chasles import control, models, simulate
    from chasles.control.adaptive import AdaptiveScrewTrackingController, IntegralScrewTrackingController
    from chasles.plants import MujocoPlant

    robot, q0, axis = _arm(spec["robot"])
    path = _motion(robot, q0, axis, spec["motion"])
    com = np.array(spec["com"])
    truth = models.with_payload(robot, spec["payload"], com)
    if spec.get("plant_coulomb"):  # the published Coulomb friction in the plant only
        truth = truth.replace(coulomb=models.puma560().coulomb)
    dt = 1.0 / spec["rate"]
    plant = MujocoPlant(truth, timestep=dt, substeps=max(1, round(dt / 2.5e-4)))
    law = spec["law"]
    if law == "screw tracking":
        ctrl = control.ScrewTrackingController(robot, path, **GAINS)
    elif law == "integral":
        ctrl = IntegralScrewTrackingController(robot, path, **GAINS)
    else:
        ctrl = AdaptiveScrewTrackingController(
            robot,
            path,
            **GAINS,
            gamma=spec.get("gamma", ADAPTIVE_GAMMA),
            adapt_friction=spec.get("adapt_friction", False),
            deadzone=spec.get("deadzone", 0.0),
            torque_limits=spec.get("torque_limits"),
            record=True,
        )
    qd0 = np.linalg.solve(robot.jacobian(q0), path.twist(0.0))
    limits = spec.get("torque_limits")
    rng = np.random.default_rng(0)
    res = simulate(
        plant,
        ctrl,
        q0,
        qd0,
        duration=spec["duration"],
        control_period=dt,
        torque_limits=limits,
        noise=spec.get("noise"),
        rng=rng,
    )
    keep = res.t > SETTLE
    gd = path.poses(res.t[keep])
    dp = np.linalg.norm(gd[:, :3, 3] - res.poses[keep, :3, 3], axis=1) * 1e3
    R = np.einsum("nji,njk->nik", gd[:, :3, :3], res.poses[keep, :3, :3])
    ang = np.degrees(np.arccos(np.clip((np.trace(R, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)))
    row = {
        **{k: v for k, v in spec.items() if k not in ("com", "noise", "torque_limits")},
        "noise": "" if spec.get("noise") is None else str(list(spec["noise"])),
        "status": res.status,
        "message": res.message,
        "max_position_mm": float(dp.max()) if len(dp) else float("nan"),
        "rms_position_mm": float(np.sqrt(np.mean(dp**2))) if len(dp) else float("nan"),
        "max_orientation_deg": float(ang.max()) if len(ang) else float("nan"),
        "saturated_steps": int(np.sum(res.saturated)) + int(getattr(ctrl, "saturated_steps", 0)),
        "cost_per_step_us": res.cost_per_step * 1e6,
    }
    if law == "adaptive":
        hist_t = np.array([t for t, _ in ctrl.history])
        masses = np.array([th[0] for _, th in ctrl.history])
        coms = np.array([th[1:4] / th[0] if th[0] > 1e-9 else np.zeros(3) for _, th in ctrl.history])
        late = hist_t > SETTLE
        est = ctrl.estimate
        row.update(
            mass_estimate=est.mass,
            mass_error_pct=100.0 * (est.mass - spec["payload"]) / spec["payload"],
            com_error_mm=float(np.linalg.norm(est.com - com) * 1e3),
            com_error_xyz_mm=str(np.round((est.com - com) * 1e3, 1).tolist()),
            worst_mass_error_pct=float(100 * np.max(np.abs(masses[late] - spec["payload"])) / spec["payload"]),
            worst_com_error_mm=float(1e3 * np.max(np.linalg.norm(coms[late] - com, axis=1))),
            projected_steps=ctrl.projected_steps,
            rate_limited_steps=ctrl.rate_limited_steps,
        )
        if est.viscous is not None:
            row["friction_estimate"] = str(np.round(est.coulomb, 2).tolist())
        step = max(1, len(hist_t) // 600)
        row["_history"] = (hist_t[::step], masses[::step], coms[::step])
    return row


def adaptive_specs() -> list[dict]:
    specs = []
    for robot in ("puma560", "ur5"):
        for m in ADAPTIVE_PAYLOADS:
            for law in ADAPTIVE_LAWS:
                specs.append(
                    {
                        "study": "offset",
                        "robot": robot,
                        "motion": "helix",
                        "law": law,
                        "payload": m,
                        "com": PAYLOAD_COM,
                        "rate": 1000.0,
                        "duration": ADAPTIVE_DURATION,
                    }
                )
        for motion in ("helix", "rocking"):
            specs.append(
                {
                    "study": "identification",
                    "robot": robot,
                    "motion": motion,
                    "law": "adaptive",
                    "payload": 2.0,
                    "com": ID_COM,
                    "rate": 1000.0,
                    "duration": 12.0 if motion == "rocking" else ADAPTIVE_DURATION,
                    "gamma": ID_GAMMA,
                }
            )
        # the adaptation's own robustness: 60 s, 250 Hz, sensor noise, the robot's torque limits
        specs.append(
            {
                "study": "long",
                "robot": robot,
                "motion": "rocking",
                "law": "adaptive",
                "payload": 2.0,
                "com": ID_COM,
                "rate": 250.0,
                "duration": 60.0,
                "gamma": ID_GAMMA,
                "noise": (1e-4, 1e-3),
                "torque_limits": LONG_RUN_LIMITS[robot],
            }
        )
    for law, extra in (("screw tracking", {}), ("adaptive", {}), ("adaptive", {"adapt_friction": True})):
        specs.append(
            {
                "study": "friction",
                "robot": "puma560",
                "motion": "helix",
                "law": law,
                "payload": 1.0,
                "com": PAYLOAD_COM,
                "rate": 1000.0,
                "duration": ADAPTIVE_DURATION,
                "plant_coulomb": True,
                **extra,
            }
        )
    return specs


def run_adaptive_study(workers: int | None, fresh: bool, quick: bool = False) -> list[dict]:
    """Run (or load) the adaptive study's rows; also writes the payload-estimate history and its plot."""
    import csv
    import os
    from concurrent.futures import ProcessPoolExecutor

    import numpy as np

    if ADAPTIVE_CSV.is_file() and not fresh:
        with ADAPTIVE_CSV.open() as f:
            rows = list(csv.DictReader(f))
        for r in rows:
            for k, v in r.items():
                try:
                    r[k] = float(v)
                except (TypeError, ValueError):
                    pass
        return rows
    specs = adaptive_specs()
    if quick:  # a smoke run: short, few rows
        specs = [dict(s, duration=min(s["duration"], 2.5)) for s in specs[:: max(1, len(specs) // 6)]]
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=workers or len(os.sched_getaffinity(0))) as pool:
        rows = list(pool.map(adaptive_run, specs))
    wall = time.perf_counter() - started
    histories = {}
    for i, r in enumerate(rows):
        h = r.pop("_history", None)
        if h is not None:
            histories[f"{i}"] = np.concatenate([h[0][:, None], h[1][:, None], h[2]], axis=1)
            r["history"] = i
    keys = sorted({k for r in rows for k in r})
    with ADAPTIVE_CSV.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    np.savez(ADAPTIVE_HISTORY, **histories)
    (OUT / "adaptive_timing.json").write_text(json.dumps({"wall_s": wall, "runs": len(rows)}) + "\n")
    plot_estimates(rows)
    return rows


def plot_estimates(rows) -> None:
    """The payload mass and centre-of-mass error against time: helix vs rocking, both robots."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    hist = np.load(ADAPTIVE_HISTORY)
    fig, (ax_m, ax_c) = plt.subplots(1, 2, figsize=(11, 4))
    for r in rows:
        if r.get("study") != "identification" or r.get("history") in (None, ""):
            continue
        h = hist[str(int(r["history"]))]
        label = f"{r['robot']}, {r['motion']}"
        ax_m.plot(h[:, 0], h[:, 1], label=label)
        ax_c.plot(h[:, 0], 1e3 * np.linalg.norm(h[:, 2:5] - np.array(ID_COM), axis=1), label=label)
    ax_m.axhline(2.0, color="k", lw=0.8, ls="--")
    ax_m.set(xlabel="t, s", ylabel="payload mass estimate, kg (true 2 kg)")
    ax_c.set(xlabel="t, s", ylabel="centre-of-mass error, mm", yscale="log")
    ax_m.legend()
    ax_c.legend()
    fig.suptitle("Adaptive screw tracking on MuJoCo: the payload estimate against time")
    fig.tight_layout()
    fig.savefig(OUT / "adaptive_estimate.png", dpi=110)
    plt.close(fig)


# ------------------------------------------------------------------ report
def _cell(row, metric="position_rms_mm") -> str:
    if row is None:
        return "-"
    if row["status"] == "error":
        return "error"
    value = row[metric]
    text = f"{value:.3g}" if math.isfinite(value) else "nan"
    if row["status"] != "ok":
        text += f" ({row['status']} at {row['duration']:.2f} s)"
    return text


def _find(rows, **where):
    hits = [r for r in rows if all(r[k] == v for k, v in where.items())]
    return hits[0] if hits else None


def _table(header, lines) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(line) + " |" for line in lines]
    return "\n".join(out)


def law_by_payload(rows, metric, rate=1000.0, parameters="model") -> str:
    masses = sorted({r["payload_mass"] for r in rows})
    lines = []
    for label in LAWS:
        lines.append(
            [label]
            + [
                _cell(_find(rows, controller=label, payload_mass=m, control_rate=rate, parameters=parameters), metric)
                for m in masses
            ]
        )
    return _table(["law"] + [f"{m:g} kg" for m in masses], lines)


def law_by_rate(rows, metric, payload, parameters="model") -> str:
    rates = sorted({r["control_rate"] for r in rows})
    lines = []
    for label in LAWS:
        lines.append(
            [label]
            + [
                _cell(
                    _find(rows, controller=label, payload_mass=payload, control_rate=f, parameters=parameters), metric
                )
                for f in rates
            ]
        )
    return _table(["law"] + [f"{f:g} Hz" for f in rates], lines)


def mismatch(rows, rate=1000.0) -> str:
    lines = []
    for label in LAWS:
        cells = [label]
        for params in ("model", "puma560_akb"):
            r = _find(rows, controller=label, payload_mass=0.0, control_rate=rate, parameters=params)
            cells += [_cell(r, "position_rms_mm"), _cell(r, "orientation_rms_deg")]
        lines.append(cells)
    return _table(
        ["law", "pos RMS mm, exact", "ori RMS deg, exact", "pos RMS mm, AKB plant", "ori RMS deg, AKB plant"], lines
    )


def pose_feedback(rows, rate=1000.0, parameters="model") -> str:
    masses = sorted({r["payload_mass"] for r in rows})
    lines = []
    for m in masses:
        st = _find(rows, controller="stabilized", payload_mass=m, control_rate=rate, parameters=parameters)
        tr = _find(rows, controller="screw tracking", payload_mass=m, control_rate=rate, parameters=parameters)
        lines.append(
            [
                f"{m:g} kg",
                _cell(st, "twist_rms"),
                _cell(tr, "twist_rms"),
                _cell(st, "final_position_mm"),
                _cell(tr, "final_position_mm"),
                _cell(st, "final_orientation_deg"),
                _cell(tr, "final_orientation_deg"),
            ]
        )
    return _table(
        [
            "payload",
            "twist RMS, stabilized",
            "twist RMS, tracking",
            "final pos mm, stabilized",
            "final pos mm, tracking",
            "final ori deg, stabilized",
            "final ori deg, tracking",
        ],
        lines,
    )


def failures(rows) -> str:
    bad = [r for r in rows if r["status"] != "ok"]
    if not bad:
        return "Every run reached its 3 s."
    lines = [
        [
            r["controller"],
            f"{r['payload_mass']:g} kg",
            r["parameters"],
            f"{r['control_rate']:g} Hz",
            r["status"],
            r["message"].replace("|", "/"),
        ]
        for r in bad
    ]
    return _table(["law", "payload", "plant parameters", "rate", "status", "message"], lines)


def check_paths(duration=DURATION) -> str:
    """Each robot's desired motions by inverse kinematics (every 10 ms): the lowest sigma_min of J and joint margin."""
    import numpy as np

    from chasles import paths
    from chasles.ik import joint_state
    from chasles.scenario.build import build_path, build_robot

    lines = []
    for name, data in studies(duration=duration).items():
        if name == "puma560_dry":  # the same motion as puma560
            continue
        sweep = sweep_from_dict(data, source=f"robustness:{name}")
        robot = build_robot(sweep.scenario.robot)
        q0 = np.asarray(sweep.scenario.robot.q0)
        helix = build_path(sweep.scenario.path, robot, q0)
        accelerating = paths.accelerating(helix.start_pose, helix.screw, ACCELERATION)
        for label, path in [("helix", helix), ("accelerating", accelerating)]:
            q, sigma, margin = q0, np.inf, np.inf
            for t in np.arange(0.0, duration + 1e-9, 0.01):
                q, _, _ = joint_state(robot, path, t, q)
                sigma = min(sigma, float(robot.smallest_singular_value(q)))
                margin = min(margin, float(np.min(np.minimum(q - robot.lower, robot.upper - q))))
            lines.append([name, label, f"{sigma:.3f}", f"{margin:.2f}"])
    return _table(["robot", "desired motion", "lowest sigma_min of J", "least joint margin, rad"], lines)


def cost(tables, rate=1000.0) -> str:
    import numpy as np

    lines = []
    for label in LAWS:
        cells = [label]
        for rows in (tables["puma560"], tables["ur5"]):
            us = [r["cost_per_step_us"] for r in rows if r["controller"] == label and r["control_rate"] == rate]
            us = [u for u in us if math.isfinite(u)]
            cells.append(f"{np.median(us):.0f}" if us else "-")
        lines.append(cells)
    return _table(["law", "puma560, us per tick", "ur5, us per tick"], lines)


def dry_friction(viscous, full, rate=1000.0) -> str:
    lines = []
    for label in LAWS:
        a = _find(viscous, controller=label, payload_mass=0.0, control_rate=rate, parameters="model")
        b = _find(full, controller=label, payload_mass=0.0, control_rate=rate, parameters="model")
        lines.append([label, _cell(a), _cell(a, "orientation_rms_deg"), _cell(b), _cell(b, "orientation_rms_deg")])
    return _table(
        ["law", "pos RMS mm, viscous", "ori RMS deg, viscous", "pos RMS mm, + Coulomb", "ori RMS deg, + Coulomb"], lines
    )


def render(tables: dict, timing: dict, findings: str, path_check: str, adaptive_rows=()) -> str:
    p, u, dry = tables["puma560"], tables["ur5"], tables["puma560_dry"]
    n = len(p) + len(u) + len(dry)
    failed = sum(r["status"] != "ok" for r in p + u + dry)
    parts = [
        "# Robustness of the geodesic laws: unknown payload, wrong model, slow control",
        "",
        "The paper closes by saying that its laws rely on exact cancellation of the modelled dynamics and that "
        'their robustness "has yet to be studied". This is that study, on a plant chasles does not simulate '
        "itself: every run is simulated by MuJoCo (`chasles.plants.MujocoPlant`, RK4, sub-stepped to at most "
        "0.25 ms whatever the control rate, torque held between control ticks).",
        "",
        "Regenerate it (tables, plots and this page) with",
        "",
        "```",
        "python benchmarks/robustness.py --fresh",
        "```",
        "",
        f"{n} runs of {DURATION:g} s took {timing.get('wall_s', float('nan')) / 60:.1f} min of wall time on "
        f"{timing.get('workers', '?')} worker processes ({timing.get('machine', 'this machine')}); "
        f"{failed} of them ended early (listed at the end). Without `--fresh` the script resumes: it runs only "
        "the rows missing from the CSV tables and rewrites this page.",
        "",
        "## Set-up",
        "",
        "- **Robots.** `puma560()` (Corke & Armstrong-Helouvry parameters) with its viscous friction "
        '(`[robot] friction = "viscous"`; the Coulomb friction is studied on its own below), starting at `qn`; the UR5 of example-robot-data\'s URDF (`ur5_robot.urdf`, tip link `tool0`, '
        "no friction), starting at `[0, -1.9, 1.6, -1.3, -pi/2, 0]`.",
        f"- **Motion.** A helix of pitch 2 cm/rad turning at {HELIX_RATE:g} rad/s about an axis through a point "
        "10 cm below the tool (base x axis for the PUMA, base y axis for the UR5), 1.5 rad in 3 s, starting on "
        "it with its twist. The accelerating law runs on its own motion: from rest along the same screw with "
        f"`V = a t s`, a = {ACCELERATION:.3g} s^-2, covering the same 1.5 rad. Along every desired motion (by inverse "
        "kinematics, every 10 ms) the arm stays away from singular configurations and inside its joint limits "
        "(table below); a run that leaves them does so because its law let the tool wander off.",
        "- **Laws** (gains of `chasles compare`): geodesic (`dV/dt = 0`); stabilized (lambda = 10 /s); "
        "accelerating (lambda = 10 /s); screw tracking (kp = 100 /s^2, kv = 20 /s); and the baselines: "
        "open-loop computed torque, joint-space inverse dynamics + PD (kp = 100, kv = 20) and task-space "
        "inverse dynamics (kp = 100, kv = 20). All use the nominal model, whatever the plant.",
        f"- **Grid.** Payload {', '.join(f'{m:g}' for m in PAYLOADS)} kg, a point mass 5 cm out along the tool's "
        "approach axis, carried by the plant and unknown to the model; the PUMA's plant either with the "
        "model's own parameters or with Armstrong, Khatib & Burdick's (`puma560_akb()`: other masses and "
        "inertias, other armature, no friction); control at 250 Hz, 500 Hz and 1 kHz. Torque limits: the "
        "robot's (none for the PUMA model, 150/28 N m for the UR5).",
        "- **Metrics** (`chasles.metrics.summary`, against the law's own desired motion g_d(t)): position and "
        "orientation RMS and final error of the tool, twist RMS error. Table cells of runs that ended early "
        "say so, with the time.",
        "",
        path_check,
        "",
        "## Findings",
        "",
        adaptive_headline(adaptive_rows) if adaptive_rows else "",
        "",
        findings.strip(),
        "",
        "### Cost of one control tick (median over the 1 kHz runs)",
        "",
        cost(tables),
        "",
        "Wall time of `controller.torque` on the machine that ran the study (shared with other work).",
        "",
        "## PUMA 560",
        "",
        "![PUMA 560, exact parameters](robustness/puma560_model.png)",
        "",
        "![PUMA 560 model on the AKB plant](robustness/puma560_puma560_akb.png)",
        "",
        "### Position RMS error (mm) against the unknown payload, 1 kHz, exact parameters",
        "",
        law_by_payload(p, "position_rms_mm"),
        "",
        "### Orientation RMS error (deg), 1 kHz, exact parameters",
        "",
        law_by_payload(p, "orientation_rms_deg"),
        "",
        "### Position RMS error (mm) against the unknown payload, 1 kHz, model on the AKB plant",
        "",
        law_by_payload(p, "position_rms_mm", parameters="puma560_akb"),
        "",
        "### The parameter-set mismatch alone (no payload, 1 kHz)",
        "",
        mismatch(p),
        "",
        "### Position RMS error (mm) against the control rate, no payload",
        "",
        law_by_rate(p, "position_rms_mm", 0.0),
        "",
        "### Position RMS error (mm) against the control rate, 2 kg payload",
        "",
        law_by_rate(p, "position_rms_mm", 2.0),
        "",
        "### What pose feedback buys: stabilized vs screw tracking, 1 kHz",
        "",
        pose_feedback(p),
        "",
        "### Dry friction (no payload, 1 kHz): viscous friction only vs the published Coulomb friction too",
        "",
        "Model and plant both carry the friction: `coulomb * tanh(qd / coulomb_velocity)`, which MuJoCo's "
        "plant applies as a force re-evaluated at each of its steps.",
        "",
        dry_friction(p, dry),
        "",
        "## UR5 (URDF)",
        "",
        "![UR5](robustness/ur5_robot_model.png)",
        "",
        "### Position RMS error (mm) against the unknown payload, 1 kHz",
        "",
        law_by_payload(u, "position_rms_mm"),
        "",
        "### Orientation RMS error (deg), 1 kHz",
        "",
        law_by_payload(u, "orientation_rms_deg"),
        "",
        "### Position RMS error (mm) against the control rate, no payload",
        "",
        law_by_rate(u, "position_rms_mm", 0.0),
        "",
        "### Position RMS error (mm) against the control rate, 2 kg payload",
        "",
        law_by_rate(u, "position_rms_mm", 2.0),
        "",
        "### What pose feedback buys: stabilized vs screw tracking, 1 kHz",
        "",
        pose_feedback(u),
        "",
        adaptive_section(adaptive_rows) if adaptive_rows else "",
        "## Runs that ended early",
        "",
        "### PUMA 560",
        "",
        failures(p),
        "",
        "### PUMA 560 with Coulomb friction",
        "",
        failures(dry),
        "",
        "### UR5",
        "",
        failures(u),
        "",
        "## Files",
        "",
        "- `robustness/puma560.csv`, `robustness/puma560_dry.csv`, `robustness/ur5.csv`: one row per run (`chasles.scenario.sweep.COLUMNS`: run id, "
        "every swept parameter, status, message, every metric of `chasles.metrics.summary`, wall time).",
        "- `robustness/*.png`: error against payload per law, one panel per control rate (`chasles.scenario.sweep.plot_sweep`).",
        "- `robustness/adaptive.csv`: one row per run of the adaptive study (`adaptive_run`), "
        "`robustness/adaptive_history.npz` the payload estimates against time (`t, m, c`) of its runs, "
        "`robustness/adaptive_estimate.png` their plot.",
        "",
    ]
    return "\n".join(parts)


# ------------------------------------------------- adaptive study: report
def _num(x, fmt=".3g"):
    try:
        x = float(x)
    except (TypeError, ValueError):
        return "-"
    return format(x, fmt) if math.isfinite(x) else "nan"


def _adaptive_cell(r) -> str:
    if r is None:
        return "-"
    text = f"{_num(r['max_position_mm'])} / {_num(r['max_orientation_deg'])}"
    if r["status"] != "ok":
        text += f" ({r['status']})"
    return text


def adaptive_offset_table(rows, robot) -> str:
    lines = []
    for law in ADAPTIVE_LAWS:
        cells = [law]
        for m in ADAPTIVE_PAYLOADS:
            cells.append(_adaptive_cell(_find(rows, study="offset", robot=robot, law=law, payload=m)))
        lines.append(cells)
    st = [_find(rows, study="offset", robot=robot, law="screw tracking", payload=m) for m in ADAPTIVE_PAYLOADS]
    lines.append(["screw tracking, mm per kg"] + [_num(r["max_position_mm"] / r["payload"]) if r else "-" for r in st])
    return _table(["law (largest error after 2 s: mm / deg)"] + [f"{m:g} kg" for m in ADAPTIVE_PAYLOADS], lines)


def adaptive_estimate_table(rows, study) -> str:
    lines = []
    for r in rows:
        if r.get("study") != study:
            continue
        lines.append(
            [
                r["robot"],
                r["motion"],
                f"{_num(r['duration'], 'g')} s",
                _num(r["mass_error_pct"], ".2f"),
                _num(r["com_error_mm"], ".2f"),
                str(r["com_error_xyz_mm"]),
                _num(r["worst_mass_error_pct"], ".2f"),
                _num(r["worst_com_error_mm"], ".2f"),
                _adaptive_cell(r),
            ]
        )
    return _table(
        [
            "robot",
            "motion",
            "run",
            "mass error at the end, %",
            "CoM error at the end, mm",
            "CoM error (x, y, z) tool frame, mm",
            "worst mass error after 2 s, %",
            "worst CoM error after 2 s, mm",
            "largest tracking error after 2 s, mm / deg",
        ],
        lines,
    )


def adaptive_long_table(rows) -> str:
    lines = []
    for r in rows:
        if r.get("study") != "long":
            continue
        lines.append(
            [
                r["robot"],
                r["status"],
                _adaptive_cell(r),
                _num(r["worst_mass_error_pct"], ".2f"),
                _num(r["worst_com_error_mm"], ".2f"),
                _num(r["mass_error_pct"], ".2f"),
                _num(r["com_error_mm"], ".2f"),
                f"{int(r['saturated_steps'])}",
            ]
        )
    return _table(
        [
            "robot",
            "status",
            "largest tracking error after 2 s, mm / deg",
            "worst mass error, %",
            "worst CoM error, mm",
            "mass error at 60 s, %",
            "CoM error at 60 s, mm",
            "saturated ticks",
        ],
        lines,
    )


def adaptive_friction_table(rows) -> str:
    lines = []
    for r in rows:
        if r.get("study") != "friction":
            continue
        label = r["law"] + (" + friction columns" if r.get("adapt_friction") in (True, "True", 1.0) else "")
        lines.append([label, _adaptive_cell(r), _num(r.get("rms_position_mm")), str(r.get("friction_estimate", "-"))])
    return _table(
        ["law", "largest error after 2 s, mm / deg", "RMS position error after 2 s, mm", "Coulomb estimate, N m"],
        lines,
    )


def adaptive_cost(rows) -> str:
    import numpy as np

    lines = []
    for law in ADAPTIVE_LAWS:
        cells = [law]
        for robot in ("puma560", "ur5"):
            us = [
                r["cost_per_step_us"]
                for r in rows
                if r.get("study") == "offset" and r["law"] == law and r["robot"] == robot
            ]
            cells.append(f"{np.median(us):.0f}" if us else "-")
        lines.append(cells)
    return _table(["law", "puma560, us per tick", "ur5, us per tick"], lines)


def adaptive_headline(rows) -> str:
    """The study's headline, its numbers read from the rows."""
    worst = {}
    for law in ADAPTIVE_LAWS:
        rs = [r for r in rows if r.get("study") == "offset" and r["law"] == law]
        worst[law] = (
            (max(r["max_position_mm"] for r in rs), max(r["max_orientation_deg"] for r in rs))
            if rs
            else (
                float("nan"),
                float("nan"),
            )
        )
    per_kg = [
        r["max_position_mm"] / r["payload"] for r in rows if r.get("study") == "offset" and r["law"] == "screw tracking"
    ]
    return (
        "**The payload offset is removed.** With payloads of "
        f"{', '.join(f'{m:g}' for m in ADAPTIVE_PAYLOADS)} kg unknown to the model, on MuJoCo at 1 kHz along the "
        "helix, after the first 2 s of a 6 s run: adaptive screw tracking (`AdaptiveScrewTrackingController`, "
        f"estimating the payload) holds both arms' tools within {_num(worst['adaptive'][0])} mm and "
        f"{_num(worst['adaptive'][1])} deg of g_d(t) at every payload; integral screw tracking "
        f"(`IntegralScrewTrackingController`) within {_num(worst['integral'][0])} mm and "
        f"{_num(worst['integral'][1])} deg; screw tracking holds the offset of "
        f"{_num(min(per_kg), '.0f')}-{_num(max(per_kg), '.0f')} mm per kg (largest error; up to "
        f"{_num(worst['screw tracking'][0])} mm and {_num(worst['screw tracking'][1])} deg). Tables, the "
        "identification figures and the friction and long-run checks are in "
        "[Adaptive and integral screw tracking](#adaptive-and-integral-screw-tracking); regenerate them with "
        "`python benchmarks/robustness.py --fresh-adaptive`."
    )


ADAPTIVE_FINDINGS = """
**The offset goes, and it goes for every payload.** Screw tracking holds 17-19 mm per kg (PUMA) and 28-32 mm
per kg (UR5) as its largest error after 2 s (the RMS figures of the tables above are lower), growing linearly
with the payload. The adaptive law settles on the payload's mass within about a second (see the plot) and
from then on tracks to 0.002 mm / 0.013 deg (PUMA, 5 kg) and 0.13 mm / 0.074 deg (UR5, 5 kg). The integral law
removes 90-91 % of the offset on the PUMA (8.4 mm at 5 kg) and 83-85 % on the UR5 (24 mm at 5 kg): the
payload's torque changes along the helix, and integral action cancels only its slowly varying part.

**What the helix identifies and what it does not.** Along the constant-twist helix the mass converges (0.03 %
PUMA, 0.18 % UR5) and so do the centre of mass's components that the tool's rotation carries through the
horizontal, but one combination is never excited: the PUMA's estimate stays 11 mm off along tool x and the
UR5's 41 mm off along tool z (its approach axis), while the tool tracks to 0.002 mm and 0.065 mm: along
this motion the estimated body and the true one exert nearly the same torques, so nothing drives the
difference away (a rotation about one fixed axis at a constant rate does not excite it). The rocking motion
(two axes, two frequencies, accelerations) identifies the centre of mass to 3.5 mm (PUMA) and 2.3 mm (UR5)
in 12 s, the mass to 0.13 %.

**Unmodelled Coulomb friction** (the PUMA's published friction in the plant, none in the model, 1 kg): screw
tracking 55 mm; the adaptive law with payload columns only 40 mm, its payload estimate absorbing the friction
(mass 94 % high); with the friction columns (`adapt_friction=True`) 6.6 mm, the waist's Coulomb level
estimated at 25.8 N m (published 26.0); the wrist joints' levels, which this motion barely exercises, are
not identified, and the payload and friction estimates share what the helix cannot separate.

**The adaptation itself stays bounded**: 60 s at 250 Hz with sensor noise on the rocking motion, estimates
within 2 % (mass) and 8 mm (centre of mass) of the truth throughout on the PUMA; on the UR5, whose torque
limits the motion exceeds on 633 ticks, the estimate is pushed to 17 % and 34 mm while the torque is clipped
(the law does not adapt on a clipped tick, but the tracking error the saturation leaves, up to 21 mm,
biases the following ones) and returns to 0.35 % and 9 mm at 60 s. No drift in either run.

**Cost.** The adaptive law's tick is 1.6-1.8x screw tracking's in this study (a loaded machine; the
side-by-side figure is in `benchmarks/RESULTS.md`), the integral law's 1.3-1.4x.
"""


def adaptive_section(rows) -> str:
    timing_file = OUT / "adaptive_timing.json"
    timing = json.loads(timing_file.read_text()) if timing_file.is_file() else {}
    return "\n".join(
        [
            "## Adaptive and integral screw tracking",
            "",
            f"{int(timing.get('runs', len(rows)))} MuJoCo runs (RK4, 0.25 ms steps) took "
            f"{timing.get('wall_s', float('nan')) / 60:.1f} min on 2 worker processes; a reduced grid (payloads "
            f"{', '.join(f'{m:g}' for m in ADAPTIVE_PAYLOADS)} kg, 1 kHz) because the machine is shared. The laws "
            "are built at the library level (`chasles.control.adaptive`) with the screw-tracking gains kp = 100, "
            f"kv = 20 (the adaptive law's lam = k = 10 /s), gamma = {ADAPTIVE_GAMMA:g} "
            f"(identification runs {ID_GAMMA:g}), the integral law's ki = 200 /s^3, integral limit 50. The "
            "adaptive law starts from no payload (zero mass) and estimates the 10 parameters of a body fixed to "
            "the tool; the model's links are as given.",
            "",
            ADAPTIVE_FINDINGS.strip(),
            "",
            "### Largest error after 2 s (mm / deg), helix, 1 kHz: PUMA 560",
            "",
            adaptive_offset_table(rows, "puma560"),
            "",
            "### The same, UR5",
            "",
            adaptive_offset_table(rows, "ur5"),
            "",
            "### What is identified: a helix against a persistently exciting motion (2 kg)",
            "",
            "The payload is a 2 kg point mass at (20, -10, 50) mm in the tool frame. *Helix*: the study's helix "
            "(constant twist: the tool turns about one fixed axis at a constant rate). *Rocking*: "
            "`chasles.paths.RockingPath`, the tool rocking about the base x and y axes through the "
            "tool point, +-0.8 rad (UR5; +-0.6 rad on the PUMA, its wrist's range) at 0.3 and 0.47 Hz.",
            "",
            adaptive_estimate_table(rows, "identification"),
            "",
            "![payload estimate against time](robustness/adaptive_estimate.png)",
            "",
            "### Unmodelled Coulomb friction (PUMA, 1 kg, plant with the published Coulomb friction, model without)",
            "",
            adaptive_friction_table(rows),
            "",
            "### The adaptation's own robustness: 60 s at 250 Hz, sensor noise, torque limits",
            "",
            "Rocking motion, 2 kg, noise of 1e-4 rad and 1e-3 rad/s (standard deviations) on every joint, "
            "torque limits below the motion's peak torques on the shoulder and elbow "
            f"(PUMA {LONG_RUN_LIMITS['puma560']} N m, UR5 {LONG_RUN_LIMITS['ur5']} N m); worst = over t > 2 s.",
            "",
            adaptive_long_table(rows),
            "",
            "### Cost of one control tick (median over the offset runs)",
            "",
            adaptive_cost(rows),
            "",
        ]
    )


FINDINGS = """
Numbers are from the tables below (1 kHz unless said; "per kg" read off the payload columns).

**With a perfect model every law does what the paper says, and the control rate is the only error.** No
payload, exact parameters: the pose-feedback laws (screw tracking, joint-space ID+PD, task-space ID) hold the
PUMA's tool within 0.001 mm and 1e-4 deg of g_d(t) and the UR5's within 0.012 mm; the stabilised and
accelerating laws within 0.016 mm and 0.007 mm (PUMA), 0.21 mm and 0.085 mm (UR5); the geodesic law, which
feeds back nothing, 0.2 mm (PUMA) and 2.6 mm (UR5). These are zero-order-hold errors: every one of them grows
linearly with the control period (4x from 1 kHz to 250 Hz). Open-loop computed torque holds the PUMA
(0.2 mm) but not the UR5: the 1 ms hold is enough to start its unstable open-loop dynamics and nothing pulls
it back (joint limit after 1.7-2.0 s at every rate).

**An unknown payload splits the laws into two classes.** Laws without pose feedback do not merely degrade,
they leave the path for good. The stabilised and accelerating laws regulate the twist only: the payload's
weight leaves a steady twist error (0.59 rad/s-and-m/s RMS at 1 kg on the PUMA), which integrates into a
drift that grows for the whole run: 301 mm off g_d(t) after 3 s at 1 kg, 625 mm at 5 kg (PUMA); on the UR5
381 mm RMS at 1 kg and a singular configuration within 1.5-2 s from 2 kg on. The geodesic law reaches a
joint limit within 0.5-0.8 s (PUMA) or a singularity (UR5) at any payload; computed torque a joint limit
within 1-2.3 s. The pose-feedback laws stay on the path with a bounded offset proportional to the payload:
about 16-18 mm and 3.5 deg per kg on the PUMA, 25 mm and 1.1 deg per kg on the UR5, at every rate, with no
failed run anywhere in the grid. The offset is the payload's weight over the feedback stiffness (kp = 100
s^-2 times the arm's inertia): nothing in any of these seven laws integrates it away; the adaptive and
integral laws (headline above, section below) do.

**The three pose-feedback laws are equally robust; the screw-tracking law is the cheap one.** Screw tracking,
joint-space ID+PD and task-space ID agree to about 2 % in every cell: the same gains on the same
model-based inverse dynamics give the same stiffness. What differs is the cost of a control tick: 25 us for
screw tracking against 115-215 us for the baselines, which solve the inverse kinematics of the path on every
tick (the twist-only laws cost 6-7 us).

**The parameter-set mismatch alone** (the `puma560()` model on a `puma560_akb()` plant, no payload) costs the
pose-feedback laws 2.8 mm and 0.36 deg, the stabilised and accelerating laws 69 mm and 41 mm, and ends the
geodesic law (singular at 1 s) and computed torque (joint limit at 2.7 s). With a payload as well, the
payload dominates: from 1 kg on, the pose-feedback laws' errors on the AKB plant are those on the exact plant
to within a few per cent.

**The control rate does not matter once the model is wrong.** With 2 kg unknown, 250 Hz, 500 Hz and 1 kHz
give the same errors to within 1 % for every law that finishes its run: the model error is three to five orders
of magnitude larger than the sampling error.

**What the pose feedback of the screw-tracking law buys** (stabilised vs screw tracking, the same model, the
same twist gain): it turns an unbounded drift into a bounded offset. After 3 s with 1 kg it leaves the PUMA's
tool 19 mm from g_d instead of 301 mm (16x) and 3.9 deg instead of 69 deg; the UR5's 28 mm instead of 629 mm
(22x); at 5 kg still 8x (PUMA) and 7x (UR5) closer, and the UR5 no longer runs into a singular configuration.
It even holds the commanded twist better (twist RMS 3-6x smaller) although the twist is all the stabilised law
regulates: a pose held near the path keeps the arm where the model's twist is right. It does not remove the
offset; integral action on `log(g_d g^-1)` and identifying the payload do (see the adaptive study).

**Dry friction costs little when it is modelled.** With the PUMA's published Coulomb friction (regularised
below 0.01 rad/s) in both model and plant, no payload, 1 kHz, the errors grow from those of viscous friction
alone: the pose-feedback laws from 0.001 to 0.005 mm, the stabilised law from 0.016 to 0.019 mm, the
geodesic law from 0.20 to 0.26 mm, and most the accelerating law, which starts every joint from rest where
the friction torque changes fastest, from 0.007 to 0.19 mm. Each law holds its friction compensation for a
control period while the joint's speed, and with it the friction, moves. MuJoCo applies the regularised
friction once per 0.25 ms step (first order in the step), so these figures give the size of the effect, not
its last digit. MuJoCo's own stick-slip friction (`frictionloss`, used for an ideal `coulomb_velocity = 0`)
is a different friction law and would be a model error of its own; it is not in this grid.

These runs use the library as it was when they were made; a sweep resumes by run parameters, not by code
version, so regenerate with `--fresh` after changing the library.
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    parser.add_argument("--scheduler", default=None, help="a Dask scheduler address")
    parser.add_argument("--fresh", action="store_true", help="run every run again (default: resume)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--fresh-adaptive", action="store_true", help="run the adaptive/integral study again (default: reuse its CSV)"
    )
    args = parser.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    timing_file = OUT / "timing.json"
    tables = {}
    started = time.perf_counter()
    ran = 0
    for name, data in studies().items():
        sweep = sweep_from_dict(data, source=f"robustness:{name}")
        csv_path = OUT / f"{name}.csv"
        count = []
        with tqdm(total=len(sweep), disable=args.quiet or not sys.stderr.isatty(), leave=False, desc=name) as bar:

            def progress(done, total, row, count=count, bar=bar):
                count.append(done)
                bar.n = done
                bar.refresh()

            tables[name] = run_sweep(
                sweep,
                csv_path,
                workers=args.workers,
                scheduler=args.scheduler,
                resume=not args.fresh,
                progress=progress,
            )
        ran += len(count)
        if name != "puma560_dry":  # one payload, one rate: nothing to plot
            plot_sweep(tables[name], OUT)
    elapsed = time.perf_counter() - started
    if ran:
        import os
        import platform

        workers = args.workers or len(os.sched_getaffinity(0))
        timing = {
            "wall_s": elapsed,
            "runs": ran,
            "workers": workers if args.scheduler is None else "Dask",
            "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        }
        if ran == sum(len(t) for t in tables.values()):
            timing_file.write_text(json.dumps(timing, indent=2) + "\n")
    timing = json.loads(timing_file.read_text()) if timing_file.is_file() else {}
    adaptive_rows = run_adaptive_study(args.workers, args.fresh or args.fresh_adaptive)
    REPORT.write_text(render(tables, timing, FINDINGS, check_paths(), adaptive_rows))
    print(f"{ran} runs in {elapsed / 60:.1f} min; wrote {REPORT} and {OUT}/", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
