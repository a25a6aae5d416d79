"""The whole public API at extreme numbers (issue 29): a ChaslesError naming the argument, or a finite result.

The functions are enumerated from ``chasles.__all__`` and the public modules'
``__all__`` by tests/fuzz_api.py (see its docstring: the valid values by
argument name, the extremes, the property, the skip list of names that take
no number). It runs in a subprocess, so that a crash of a compiled kernel
fails this test instead of killing pytest; hypothesis is derandomised, 8
examples a function (``CHASLES_FUZZ_API_EXAMPLES`` for more).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import fuzz_api  # noqa: E402


@pytest.mark.slow
def test_every_public_function_refuses_extremes_naming_them_or_returns_finite():
    env = dict(os.environ, CHASLES_QUIET="1")
    proc = subprocess.run(
        [sys.executable, str(HERE / "fuzz_api.py")], capture_output=True, text=True, timeout=900, env=env, check=False
    )
    if proc.returncode < 0:
        pytest.fail(f"the API fuzz crashed the interpreter ({signal.Signals(-proc.returncode).name}):\n{proc.stderr}")
    failures = [line for line in proc.stdout.splitlines() if line.startswith("FAIL")]
    assert proc.returncode == 0 and not failures, "\n".join(failures) + proc.stderr[-3000:]


def test_the_fuzz_reaches_every_public_module_and_function():
    """The enumeration itself: the functions of issue 29's list are in it, and the skips take no number."""
    found = {name for group in fuzz_api.public_callables().values() for name, _ in group}
    for name in (
        "chasles.simulate",
        "chasles.simulate_batch",
        "se3.Qp",
        "se3.pitch",
        "dynamics.inverse_dynamics",
        "geometry.christoffel",
        "ik.inverse_kinematics",
        "paths.helix",
        "gcode.parse",
        "metrics.summary",
        "identify.excitation",
        "plants.RigidBodyPlant",
        "batch.PlantStack",
        "control.StabilizedGeodesicController",
        "control.AdaptiveScrewTrackingController",
    ):
        assert name in found, name
    assert len(found) > 100, len(found)
    assert not {"simulate", "helix", "inverse_dynamics"} & fuzz_api.SKIP
