"""chasles on a Franka arm through pylibfranka, against franka-sim on 127.0.0.1.

The simulator is started and stopped through ``tools/franka_sim.sh`` (its own
venv; ``.ci/run`` installs it). Without it these tests skip, naming the command.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

pylibfranka = pytest.importorskip("pylibfranka", reason='pylibfranka is missing: pip install "chasles[franka]"')

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "tools" / "franka_sim.sh"
HOST = "127.0.0.1"


def _sim(command: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", str(SCRIPT), command], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def franka_sim():
    """A running franka-sim on 127.0.0.1; stopped afterwards if this fixture started it."""
    home = Path(os.environ.get("FRANKA_SIM_HOME", ROOT / ".franka-sim"))
    if not (home / "venv" / "bin" / "python").exists() or not (home / "fr3.xml").exists():
        out = _sim("install")
        if out.returncode != 0:
            pytest.skip(
                f"franka-sim could not be installed ({out.stderr.strip()[-300:]}): run tools/franka_sim.sh install"
            )
    already = _sim("status").returncode == 0
    if not already:
        out = _sim("start")
        if out.returncode != 0:
            pytest.fail(f"franka-sim did not start: {out.stdout}{out.stderr}")
    yield home / "server.log"
    if not already:
        _sim("stop")


def test_arm_sits_still_when_idle(franka_sim):
    # With no controller running, franka-sim holds the arm with its own
    # position servo; the armature of the offline model is what keeps that
    # servo stable (without it the wrist drifted 2 rad in 3 s).
    robot = pylibfranka.Robot(HOST, pylibfranka.RealtimeConfig.kIgnore)
    first = robot.read_once()
    q0 = np.array(first.q)
    peak_speed = 0.0
    start = time.monotonic()
    while time.monotonic() - start < 2.0:
        state = robot.read_once()
        peak_speed = max(peak_speed, float(np.max(np.abs(state.dq))))
    drift = float(np.max(np.abs(np.array(state.q) - q0)))
    assert drift < 1e-9, f"idle arm drifted {drift:.3g} rad"
    assert peak_speed < 1e-9, f"idle arm moved at {peak_speed:.3g} rad/s"
