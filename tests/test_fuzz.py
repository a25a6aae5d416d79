"""Fuzzing every public function of se3, fast, robot, dynamics, paths, control and simulate (#12), and scenarios.

The cases are in tests/fuzz_cases.py (see its docstring for the inputs and
the property: a finite result or a ValueError/TypeError naming the
argument). Each target runs in a subprocess, so a crash of a compiled
kernel (a segfault reading past an array, as ``fast.exp`` of a 5-vector did)
fails its test here instead of killing pytest. Hypothesis is derandomised
when ``CI`` is set, as in tests/conftest.py.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

CASES = Path(__file__).with_name("fuzz_cases.py")
TARGETS = ("se3", "fast", "robot", "dynamics", "paths", "control", "simulate", "scenario")


@pytest.mark.slow
@pytest.mark.parametrize("target", TARGETS)
def test_fuzz(target):
    env = dict(os.environ)
    env.setdefault("CHASLES_FUZZ_EXAMPLES", "60")
    proc = subprocess.run(
        [sys.executable, str(CASES), target], capture_output=True, text=True, timeout=600, env=env, check=False
    )
    if proc.returncode < 0:
        pytest.fail(
            f"fuzzing {target} crashed the interpreter ({signal.Signals(-proc.returncode).name}):\n{proc.stderr[-4000:]}"
        )
    assert proc.returncode == 0, (
        f"fuzzing {target} found a failing input:\n{proc.stdout[-2000:]}\n{proc.stderr[-6000:]}"
    )
    assert proc.stdout.strip().endswith(f"{target}: ok")


def test_a_crash_in_the_subprocess_fails_the_test_instead_of_pytest():
    """The harness itself: a segfaulting child is reported, not fatal."""
    proc = subprocess.run(
        [sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGSEGV)"], check=False
    )
    assert proc.returncode == -signal.SIGSEGV
