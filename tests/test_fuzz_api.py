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

#: The fuzz's budget, CPU seconds (a hang spins; SIGXCPU ends it): CPU time, not wall time, which a machine
#: shared with other jobs stretches (on a loaded 2-core host, load average 13-18: 578 s and 794 s of wall time
#: for 9 s of CPU time with a warm numba cache, against the 900 s wall-clock timeout this replaced; a cold cache
#: adds the kernels' compilation). The wall-clock timeout is only for a process that hangs without spinning.
CPU_BUDGET_S = 900


def _cpu_budget():
    """In the child: SIGXCPU after :data:`CPU_BUDGET_S` of CPU time."""
    import resource

    resource.setrlimit(resource.RLIMIT_CPU, (CPU_BUDGET_S, resource.RLIM_INFINITY))


@pytest.mark.slow
def test_every_public_function_refuses_extremes_naming_them_or_returns_finite():
    env = dict(os.environ, CHASLES_QUIET="1")
    proc = subprocess.run(
        [sys.executable, str(HERE / "fuzz_api.py")],
        capture_output=True,
        text=True,
        timeout=2 * CPU_BUDGET_S,
        env=env,
        check=False,
        preexec_fn=_cpu_budget if sys.platform.startswith("linux") else None,
    )
    if proc.returncode == -signal.SIGXCPU:
        pytest.fail(f"the API fuzz ran over its {CPU_BUDGET_S} s of CPU time (a hang?):\n{proc.stdout[-3000:]}")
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
