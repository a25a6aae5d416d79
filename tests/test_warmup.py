"""Compiling ahead of use (:mod:`chasles._compiled.warmup`, ``chasles warmup``) and the lazy drivers."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from chasles.errors import ArgumentError

SRC = str(Path(__file__).resolve().parents[1] / "src")


def test_warm_all_refuses_an_unknown_unit_and_no_jobs():
    from chasles._compiled import warmup

    with pytest.raises(ArgumentError, match="unknown warmup unit 'everything'"):
        warmup.warm_all(["everything"])
    with pytest.raises(ArgumentError, match="jobs = -1: expected at least 1"):
        warmup.warm_all(["law"], jobs=-1)


def test_a_small_stack_runs_the_serial_build_and_equals_the_single_state_driver():
    """Below two chunks the stand-in calls the serial build (no parfor compiled); same numbers as one by one."""
    from chasles import models
    from chasles._compiled import api as fast
    from chasles._compiled import kernels

    robot = models.puma560()
    q = np.random.default_rng(0).uniform(-2.0, 2.0, (50, 6))
    stacked = fast.fk(robot, q)
    assert False in kernels.fk_batch.chasles_builds  # the serial build (key: parallel=False)
    one_by_one = np.array([fast.fk(robot, qi) for qi in q])
    assert np.array_equal(stacked, one_by_one)
    # the oracle: the numpy reference of the same forward kinematics
    assert np.allclose(stacked, robot.fk(q, method="numpy"), atol=1e-12)


def _run(code: str, cache: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=SRC)
    env.pop("CHASLES_QUIET", None)
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env, capture_output=True, text=True)


@pytest.mark.slow
def test_warmup_fills_the_cache_a_later_process_loads(tmp_path):
    """``chasles warmup law`` in a fresh cache: a later twist-law step compiles nothing and says nothing."""
    cache = tmp_path / "cache"
    warm = _run("from chasles.cli import main; raise SystemExit(main(['warmup', 'law']))", cache)
    assert warm.returncode == 0, warm.stderr
    assert "chasles: law:" in warm.stderr and "cache is warm" in warm.stderr
    later = _run(
        """
        from chasles._compiled import jit_cache, law_kernels
        assert not jit_cache.is_cold(law_kernels.law_step_one.py_func)
        jit_cache.compiled(law_kernels, "law_step_one")
        """,
        cache,
    )
    assert later.returncode == 0, later.stderr
    assert "chasles: compiling" not in later.stderr, later.stderr


@pytest.mark.slow
def test_importing_the_kernel_modules_compiles_nothing(tmp_path):
    """A background compile imports the adaptive law's module and, through it, every module of the cores it
    calls: in a fresh cache that import compiles nothing (no dispatcher of the modules has a version yet)."""
    done = _run(
        """
        import importlib, pkgutil
        from numba.core.registry import CPUDispatcher
        import chasles._compiled as package
        names = [m.name for m in pkgutil.iter_modules(package.__path__) if m.name.endswith("kernels")]
        modules = [importlib.import_module("chasles._compiled." + name) for name in names]
        built = [f"{m.__name__}.{k}" for m in modules for k, v in vars(m).items()
                 if isinstance(v, CPUDispatcher) and v.overloads]
        print(len(modules), built)
        """,
        tmp_path / "cache",
    )
    assert done.returncode == 0, done.stderr
    count, built = done.stdout.split(" ", 1)
    assert int(count) >= 10 and built.strip() == "[]"


def _demo_text() -> str:
    from importlib import resources

    return resources.files("chasles").joinpath("scenario/data/demo.toml").read_text()


def test_the_demo_compiles_the_adaptive_step_ahead_and_a_scenario_without_it_the_simulation(monkeypatch):
    from chasles._compiled import warmup
    from chasles.scenario.load import parse_scenario
    from chasles.scenario.run import compile_ahead

    started = []
    monkeypatch.setattr(warmup, "start_background", started.append)
    demo = parse_scenario(_demo_text(), source="demo")
    assert "adaptive" in [c.law for c in demo.controllers]
    compile_ahead(demo)
    assert started == ["adaptive_square"]  # the PUMA's six joints, the full task: the square step only
    started.clear()
    reduced = [{"law": "adaptive", "label": "adaptive, position", "kp": 100.0, "kv": 20.0, "task": "position"}]
    compile_ahead(demo.with_controllers(reduced))
    assert started == ["adaptive"]  # a reduced task: the general step
    started.clear()
    compile_ahead(demo.with_controllers([{"law": "tracking", "label": "screw tracking"}]))
    assert started == ["simulation"]  # no adaptive law: the plant's and the metrics' kernels


def test_runs_whose_step_compiles_in_the_background_go_last_and_come_back_in_order(monkeypatch):
    """While the adaptive step compiles in a background process the other runs go first; the list returned is
    in the scenario's order (controllers x plants) whatever the order they ran in."""
    from chasles.scenario import build, run
    from chasles.scenario.load import parse_scenario

    demo = parse_scenario(_demo_text(), source="demo")
    ran = []

    def execute(spec, progress=None):
        ran.append(spec.label)
        return spec.label

    monkeypatch.setattr(build, "execute", execute)
    labels = [spec.label for spec in demo.runs()]
    monkeypatch.setattr(run, "_compiling_in_background", lambda c: c.law == "adaptive")
    assert run.run_scenario(demo) == labels
    adaptive = [label for label in labels if label.startswith("adaptive")]
    assert len(adaptive) == 2 and ran[-2:] == adaptive
    assert ran[:-2] == [label for label in labels if label not in adaptive]
    ran.clear()
    monkeypatch.setattr(run, "_compiling_in_background", lambda c: False)
    assert run.run_scenario(demo) == labels and ran == labels  # nothing compiling: the scenario's order


def test_no_background_compile_of_a_module_already_imported_and_wait_without_one_returns():
    import chasles._compiled.kernels  # noqa: F401 - imported: nothing to compile ahead
    from chasles._compiled import warmup

    assert not warmup.start_background("kernels")
    warmup.wait("chasles._compiled.adaptive_kernels")  # no child: returns at once


@pytest.mark.slow
def test_the_cold_probe_of_a_lazy_step_names_its_cache_files_without_importing_it(tmp_path):
    """``_is_cold`` of a one-kernel unit finds the kernel's first line from the source as its code object has
    it: cold in an empty cache, warm once that kernel (only) is in the cache, in a process that never imported
    the module."""
    cache = tmp_path / "cache"
    probe = """
        import sys
        from chasles._compiled import warmup
        print(warmup._is_cold("adaptive_square"), warmup._is_cold("adaptive"))
        assert "chasles._compiled.adaptive_kernels" not in sys.modules
        """
    before = _run(probe, cache)
    assert before.returncode == 0, before.stderr
    assert before.stdout.split() == ["True", "True"]
    from chasles._compiled import adaptive_kernels, warmup

    line = adaptive_kernels.adaptive_law_square_one.py_func.__code__.co_firstlineno
    assert warmup._first_line(adaptive_kernels.__file__, "adaptive_law_square_one") == line
    built = _run(
        """
        from chasles._compiled import adaptive_kernels, jit_cache
        jit_cache.compiled(adaptive_kernels, "adaptive_law_square_one")
        """,
        cache,
    )
    assert built.returncode == 0, built.stderr
    after = _run(probe, cache)
    assert after.returncode == 0, after.stderr
    assert after.stdout.split() == ["False", "True"]


def test_a_core_with_one_signature_compiles_once_for_constant_flags_and_both_layouts():
    # numba types a constant flag as a literal and a strided view by its layout: one version of the core
    # per call here. With one signature every call converts to it, and each branch still runs.
    from numba import boolean, float64, njit, types

    from chasles._compiled import jit_cache

    read_only = types.Array(float64, 1, "A", readonly=True)

    @jit_cache.one_signature(float64(read_only, boolean), {"cache": False})
    def first_or_minus_first(a, flag):
        return a[0] if flag else -a[0]

    @njit(cache=False)
    def caller(a, b):
        return first_or_minus_first(a, True) + 10.0 * first_or_minus_first(b[1::2], False)

    assert caller(np.array([2.0, 0.0]), np.array([0.0, 3.0, 0.0])) == 2.0 - 30.0
    assert list(first_or_minus_first.overloads) == [(read_only, boolean)]

    plain = njit(cache=False)(first_or_minus_first.py_func)  # the premise: without it, a version per call

    @njit(cache=False)
    def plain_caller(a, b):
        return plain(a, True) + 10.0 * plain(b[1::2], False)

    assert plain_caller(np.array([2.0, 0.0]), np.array([0.0, 3.0, 0.0])) == 2.0 - 30.0
    assert len(plain.overloads) == 2  # Literal[bool](True) with a C array, Literal[bool](False) with an A view
    with pytest.raises(RuntimeError, match="compilation disabled"):
        first_or_minus_first.compile((types.Array(float64, 2, "C"), boolean))


def test_a_first_call_from_python_with_other_types_is_refused_or_converted_as_later_calls():
    # The first call compiles the one signature; the arguments it was called with are then converted to it or
    # refused, as on every later call. A strided view given to a contiguous signature is refused: before, the
    # first call ran the contiguous machine code on it, which read the view's base as if contiguous (3.0 here).
    from numba import float64, int64, types

    from chasles._compiled import jit_cache

    @jit_cache.one_signature(float64(float64[::1]), {"cache": False})
    def total(a):
        x = 0.0
        for k in range(a.shape[0]):
            x += a[k]
        return x

    values = np.arange(6.0)
    with pytest.raises(TypeError, match="No matching definition"):
        total(values[::2])
    assert total(values) == 15.0
    with pytest.raises(TypeError, match="No matching definition"):
        total(values[::2])

    read_only = types.Array(float64, 1, "A", readonly=True)

    @jit_cache.one_signature(int64(read_only), {"cache": False})
    def second(a):
        return int(a[1])

    assert second(values[::2]) == 2  # a writable strided view converts to the read-only one: the right element
    assert list(second.overloads) == [(read_only,)]
