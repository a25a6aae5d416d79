"""Batches on all cores: the parallel ``*_batch`` drivers equal the per-state calls, whatever the thread count.

Also the one-line announcement of a cold numba cache (:mod:`chasles._compiled.jit_cache`).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import numpy as np
import pytest

from chasles import models
from chasles._compiled import api as fast
from chasles._compiled import jit_cache as _jit_cache

SRC = str(Path(fast.__file__).resolve().parents[1])
THREADS = [t for t in (1, 2) if t <= numba.config.NUMBA_NUM_THREADS]
B = 4200  # above the thresholds of every driver (2 x 2048 states): parallel chunks with 2 threads


@pytest.fixture(scope="module")
def puma():
    return models.puma560()


@pytest.fixture(params=THREADS, ids=lambda t: f"{t}-threads")
def threads(request):
    before = numba.get_num_threads()
    numba.set_num_threads(request.param)
    yield request.param
    numba.set_num_threads(before)


def _states(rng, n, size=B):
    return rng.uniform(-1.5, 1.5, (size, n)), rng.uniform(-1, 1, (size, n)), rng.uniform(-2, 2, (size, n))


# (name, stack call, per-state call): both return a tuple of arrays
CASES = {
    "fk": (lambda r, q, qd, x: (fast.fk(r, q),), lambda r, q, qd, x: (fast.fk(r, q),)),
    "jacobian": (lambda r, q, qd, x: (fast.jacobian(r, q),),) * 2,
    "jacobian_rate_qd": (lambda r, q, qd, x: (fast.jacobian_rate_qd(r, q, qd),),) * 2,
    "inverse_dynamics": (lambda r, q, qd, x: (fast.inverse_dynamics(r, q, qd, x),),) * 2,
    "inverse_dynamics (wrench, no friction)": (
        lambda r, q, qd, x: (fast.inverse_dynamics(r, q, qd, x, wrench=x[..., :6], friction=False),),
    )
    * 2,
    "mass_matrix": (lambda r, q, qd, x: (fast.mass_matrix(r, q),),) * 2,
    "forward_dynamics": (lambda r, q, qd, x: (fast.forward_dynamics(r, q, qd, x),),) * 2,
    "twist_control_torque": (lambda r, q, qd, x: fast.twist_control_torque(r, q, qd, x, twist_gain=2.0),) * 2,
    "rk4_step": (lambda r, q, qd, x: fast.rk4_step(r, q, qd, x, 1e-3, substeps=2),) * 2,
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_stack_equals_per_state_calls(puma, rng, threads, case):
    stacked, single = CASES[case]
    Q, QD, X = _states(rng, puma.n)
    got = stacked(puma, Q, QD, X)
    for b in range(0, B, 149):  # every 149th state: chunk edges and interiors
        want = single(puma, Q[b], QD[b], X[b])
        for g, w in zip(got, want, strict=True):
            np.testing.assert_array_equal(g[b], w)


@pytest.mark.slow
@pytest.mark.parametrize("size", [1, 2, 63, 1023, 1025, 4095, 4200])
def test_one_and_two_threads_agree_at_every_size(puma, rng, size):
    """Serial below the threshold, parallel above: the same numbers."""
    Q, QD, X = _states(rng, puma.n, size)
    before = numba.get_num_threads()
    try:
        results = []
        for t in THREADS:
            numba.set_num_threads(t)
            results.append(
                (
                    fast.fk(puma, Q),
                    fast.inverse_dynamics(puma, Q, QD, X),
                    *fast.twist_control_torque(puma, Q, QD, X),
                    *fast.rk4_step(puma, Q, QD, X, 1e-3),
                )
            )
    finally:
        numba.set_num_threads(before)
    for other in results[1:]:
        for a, b in zip(results[0], other, strict=True):
            np.testing.assert_array_equal(a, b)


def test_chunks_threshold():
    from chasles._compiled import kernels as k

    per = k._MIN_DYNAMICS
    assert k._chunks(10_000, per, 1) == 1
    assert k._chunks(2 * per - 1, per, 2) == 1
    assert k._chunks(2 * per, per, 2) == 2
    assert k._chunks(3 * per, per, 8) == 3
    assert k._chunks(10_000, per, 8) == 8


def test_a_redundant_arm_stack(rng, threads):
    """A 7-joint arm (other widths of the workspaces) through the parallel drivers."""
    robot = models.panda() if hasattr(models, "panda") else None
    if robot is None or not robot.has_dynamics:
        pytest.skip("no 7-joint model with inertias")
    Q, QD, X = _states(rng, robot.n, 300)
    tau = fast.inverse_dynamics(robot, Q, QD, X)
    A = fast.mass_matrix(robot, Q)
    for b in (0, 150, 299):
        np.testing.assert_array_equal(tau[b], fast.inverse_dynamics(robot, Q[b], QD[b], X[b]))
        np.testing.assert_array_equal(A[b], fast.mass_matrix(robot, Q[b]))


@pytest.mark.parametrize("bad", ["nan in q", "inf in qdd"])
def test_nonfinite_input_in_a_parallel_stack_is_named(puma, rng, threads, bad):
    Q, QD, X = _states(rng, puma.n)
    if bad == "nan in q":
        Q[700, 2] = np.nan
        name = "q"
    else:
        X[3, 0] = np.inf
        name = "qdd"
    with pytest.raises(ValueError, match=f"^{name} must be finite"):
        fast.inverse_dynamics(puma, Q, QD, X)


def test_forked_child_runs_batches(puma, rng):
    """GNU OpenMP kills a forked child that enters a parallel region its parent used; chasles' child runs serially."""
    if not hasattr(os, "fork"):
        pytest.skip("no fork")
    Q, QD, X = _states(rng, puma.n)
    want = fast.inverse_dynamics(puma, Q, QD, X)  # the parent uses the thread pool
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        try:
            ok = np.array_equal(fast.inverse_dynamics(puma, Q, QD, X), want)
            os.write(w, b"ok" if ok else b"differ")
        finally:
            os._exit(0)
    os.close(w)
    _, status = os.waitpid(pid, 0)
    assert os.read(r, 16) == b"ok" and status == 0
    os.close(r)


# ------------------------------------------------------------- announcement
def test_is_cold_follows_numba_cache(tmp_path, monkeypatch, capsys):
    """A module's cached function: cold before its first compile, warm after, cold again when the source changes."""
    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "cache"))
    module = tmp_path / "chasles_cache_probe.py"
    module.write_text("from numba import njit\n\n@njit(cache=True)\ndef f(x):\n    return x + 1.0\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import chasles_cache_probe as probe

    monkeypatch.delenv("CHASLES_QUIET", raising=False)
    assert _jit_cache.is_cold(probe.f.py_func)
    assert _jit_cache.is_cold(probe.f.py_func, whole_module=True)
    _jit_cache.announce_if_cold(probe.f.py_func, "the probe", 1)
    assert capsys.readouterr().err.startswith("chasles: compiling the probe for this machine (once")
    assert probe.f(1.0) == 2.0  # compiles and writes the cache
    assert not _jit_cache.is_cold(probe.f.py_func)
    assert not _jit_cache.is_cold(probe.f.py_func, whole_module=True)
    _jit_cache.announce_if_cold(probe.f.py_func, "the probe", 1)
    assert capsys.readouterr().err == ""
    module.write_text(module.read_text() + "# changed\n")  # numba's freshness stamp no longer matches
    assert _jit_cache.is_cold(probe.f.py_func)
    monkeypatch.setenv("CHASLES_QUIET", "1")
    _jit_cache.announce_if_cold(probe.f.py_func, "the probe", 1)
    assert capsys.readouterr().err == ""
    sys.modules.pop("chasles_cache_probe", None)


def test_a_kernel_module_forgets_its_cache_when_a_module_it_calls_into_changes(tmp_path, monkeypatch):
    """numba stamps a cache with its own source only; the dependencies' sha256 makes it drop stale code."""
    from numba.core import config

    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path / "cache"))
    core = "from numba import njit\n\n@njit\ndef core(x):\n    return x + {}\n"
    (tmp_path / "chasles_dep_probe.py").write_text(core.format(1.0))
    (tmp_path / "chasles_user_probe.py").write_text(
        "from numba import njit\nfrom chasles_dep_probe import core\n\ndef anchor():\n    pass\n\n"
        "@njit(cache=True)\ndef step(x):\n    return core(x)\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    import chasles_dep_probe as dep
    import chasles_user_probe as user

    def cached():
        return sorted(p.name for p in Path(user.step.stats.cache_path).glob("chasles_user_probe.*.nb[ic]"))

    assert user.step(1.0) == 2.0 and cached()  # compiled and cached
    _jit_cache.drop_if_dependencies_changed(user.anchor, (dep,))  # no record of the dependency yet: dropped
    assert cached() == [] and _jit_cache.is_cold(user.step.py_func)
    user.step.recompile()
    files = cached()
    assert files
    _jit_cache.drop_if_dependencies_changed(user.anchor, (dep,))  # the dependency unchanged: kept
    assert cached() == files
    (tmp_path / "chasles_dep_probe.py").write_text(core.format(2.0))
    _jit_cache.drop_if_dependencies_changed(user.anchor, (dep,))  # the core changed: the stale code is gone
    assert cached() == []
    for name in ("chasles_dep_probe", "chasles_user_probe"):
        sys.modules.pop(name, None)


def _first_call(cache_dir, quiet=False):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PYTHONPATH=SRC, NUMBA_NUM_THREADS="2")
    env.pop("CHASLES_QUIET", None)
    if quiet:
        env["CHASLES_QUIET"] = "1"
    code = textwrap.dedent(
        """
        import numpy as np
        from chasles import models
        from chasles._compiled import api as fast
        r = models.puma560()
        fast.inverse_dynamics(r, [0.0] * 6, [0.0] * 6, [0.0] * 6)
        fast.fk(r, np.zeros((600, 6)))  # serial: no parfor to compile
        fast.fk(r, np.zeros((4096, 6)))  # two chunks of 2048 states: the multi-core kernel
        """
    )
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_cold_cache_is_announced_once(tmp_path):
    """A fresh NUMBA_CACHE_DIR: one line before the first compile, one before the multi-core kernel; none when warm."""
    cold = _first_call(tmp_path / "cache")
    assert cold.returncode == 0, cold.stderr
    lines = [ln for ln in cold.stderr.splitlines() if ln.startswith("chasles:")]
    assert len(lines) == 2, cold.stderr
    assert lines[0].startswith("chasles: compiling the numerical kernels for this machine (once, about")
    assert "multi-core fk kernel" in lines[1]
    warm = _first_call(tmp_path / "cache")
    assert warm.returncode == 0 and "chasles:" not in warm.stderr, warm.stderr
    quiet = _first_call(tmp_path / "other", quiet=True)
    assert quiet.returncode == 0 and "chasles:" not in quiet.stderr, quiet.stderr
