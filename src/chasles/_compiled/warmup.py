"""Compile chasles' kernels ahead of use: in a background process during a run, or all at once.

numba compiles a kernel in the process that first calls it, on one core.
Kernel modules that do not call each other's entry points can compile in
separate processes at the same time, each filling numba's disk cache; a
process that then imports the module loads the machine code instead of
compiling it. Two uses:

- :func:`start_background`: a command that will need, say, the adaptive law's
  step starts its compile in a child process at the beginning, goes on with
  its other work (the twist laws' step, the first simulations), and
  :func:`wait` blocks only if the child is not finished when the module is
  imported (it never compiles the same module twice at once);
- :func:`warm_all` (``chasles warmup``): every unit, one process per core, for
  a container image or a CI cache.

A unit is a name of :data:`UNITS`; ``python -m chasles._compiled.warmup
UNIT`` compiles it in the current process (what a child runs).
"""

from __future__ import annotations

import atexit
import importlib
import importlib.util
import os
import subprocess
import sys
import time

from . import jit_cache as _jit_cache


def _kernels() -> None:
    from . import kernels

    for name in kernels.SINGLE_DRIVERS:
        _jit_cache.compiled(kernels, name)
    _serial_stacks()


def _simulation() -> None:
    from . import kernels

    for name in SIMULATION_DRIVERS:
        _jit_cache.compiled(kernels, name)
    _serial_stacks()


def _serial_stacks() -> None:
    from . import kernels

    for name in ("fk_batch", "jacobian_batch"):  # a run's recorded samples: their serial build
        getattr(kernels, name).chasles_build(False)


#: The single-state drivers a simulation calls after its law's step: the plant's integrator and the inverse
#: dynamics (computed torque, the torques' checks). With the serial stacks of its metrics' kinematics, unit
#: ``simulation``: a part of unit ``kernels``, which is all the single-state drivers.
SIMULATION_DRIVERS = ("rk4_one", "inverse_dynamics_one")


def _law() -> None:
    from . import law_kernels

    for square in (True, False):
        _jit_cache.compiled(law_kernels, law_kernels.step_kernel_name(square))


def _adaptive(square: bool) -> None:
    # by name: the module imports this one to wait for a background compile
    adaptive_kernels = importlib.import_module("chasles._compiled.adaptive_kernels")
    _jit_cache.compiled(adaptive_kernels, adaptive_kernels.STEP_KERNEL[square])


def _observer() -> None:
    from . import observer_kernels

    for name in ("observer_step_one", "coriolis_transpose_rate_one"):
        _jit_cache.compiled(observer_kernels, name)


def _contact() -> None:
    from . import contact_kernels

    _jit_cache.compiled(contact_kernels, "contact_wrench_one")


def _multicore() -> None:
    from . import kernels

    for name in kernels.BATCH_DRIVERS:
        getattr(kernels, name).chasles_build(parallel=True)


#: name -> (the module whose compile it is, the function that compiles it in this process). ``adaptive`` is the
#: adaptive law's step for any joint count and task, ``adaptive_square`` the one for six joints and the full task;
#: ``simulation`` the kernels a simulation calls besides its law's step and the kinematics of its validation.
UNITS = {
    "kernels": ("chasles._compiled.kernels", _kernels),
    "simulation": ("chasles._compiled.kernels", _simulation),
    "law": ("chasles._compiled.law_kernels", _law),
    "adaptive": ("chasles._compiled.adaptive_kernels", lambda: _adaptive(False)),
    "adaptive_square": ("chasles._compiled.adaptive_kernels", lambda: _adaptive(True)),
    "multicore": ("chasles._compiled.kernels", _multicore),
    "observer": ("chasles._compiled.observer_kernels", _observer),
    "contact": ("chasles._compiled.contact_kernels", _contact),
}

#: Units that compile one kernel (its name) on its first call rather than a module as it is imported: such a
#: unit is cold when that kernel's cache is.
_KERNEL_OF = {
    "adaptive": "adaptive_law_one",
    "adaptive_square": "adaptive_law_square_one",
    "simulation": SIMULATION_DRIVERS[0],
}

_children: dict[str, subprocess.Popen] = {}  # module -> the process compiling it


def _command(unit: str) -> list[str]:
    return [sys.executable, "-m", "chasles._compiled.warmup", unit]


def _child_env() -> dict:
    env = dict(os.environ, CHASLES_QUIET="1")
    src = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (src, env.get("PYTHONPATH", "")) if p)
    return env


def start_background(unit: str) -> bool:
    """Start compiling ``unit`` in a child process, if its cache is cold and numba compiles at all.

    Nothing starts on a single core, for a unit whose module has a child already, or for one this process has
    compiled (or loaded) already.

    Parameters
    ----------
    unit : str
        A key of :data:`UNITS`.

    Returns
    -------
    bool
        Whether a child was started.
    """
    module, _ = UNITS[unit]
    if module in _children or (os.cpu_count() or 1) < 2:
        return False
    if module in sys.modules and (unit not in _KERNEL_OF or _is_built(module, _KERNEL_OF[unit])):
        return False
    if not _is_cold(unit):
        return False
    _children[module] = subprocess.Popen(
        _command(unit), env=_child_env(), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    return True


def _is_built(module: str, kernel: str) -> bool:
    """Is ``kernel`` of the imported ``module`` a dispatcher already (its lazy stand-in was called)?"""
    return not hasattr(getattr(sys.modules[module], kernel, None), "chasles_build")


def _is_cold(unit: str) -> bool:
    """Will compiling ``unit`` miss numba's cache? Read from the index files of its module (or of its one kernel),
    without importing it: the command that starts the child goes on at once, and importing a kernel module
    imports (and may compile) the modules it calls."""
    module, _ = UNITS[unit]
    spec = importlib.util.find_spec(module)
    if spec is None or not spec.origin:
        return False

    def probe():
        """Stands for a function of ``module``: where its cache is."""

    code = probe.__code__.replace(co_filename=spec.origin)
    kernel = _KERNEL_OF.get(unit)
    if kernel is not None:
        line = _first_line(spec.origin, kernel)
        if line is None:
            return False
        code = code.replace(co_firstlineno=line, co_name=kernel)
        probe.__name__ = probe.__qualname__ = kernel
    probe.__code__ = code
    probe.__module__ = module
    return _jit_cache.is_cold(probe, whole_module=kernel is None)


def _first_line(path: str, name: str) -> int | None:
    """The line of the top-level function ``name`` in the source ``path`` as its code object has it (its first
    decorator's), which names its numba cache files; None if absent."""
    import ast

    try:
        with open(path, encoding="utf-8") as f:
            tree = ast.parse(f.read())
    except (OSError, SyntaxError):
        return None
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name == name:
            return min([node.lineno] + [d.lineno for d in node.decorator_list])
    return None


def compiling(module: str) -> bool:
    """Is a background process compiling ``module`` (a module name) now?

    Parameters
    ----------
    module : str
        The kernel module's name, e.g. ``"chasles._compiled.adaptive_kernels"``.

    Returns
    -------
    bool
        Whether a child started by :func:`start_background` for it is still running.
    """
    child = _children.get(module)
    return child is not None and child.poll() is None


def wait(module: str) -> None:
    """Block until the background compile of ``module`` (a module name) ends, if one is running.

    Parameters
    ----------
    module : str
        The kernel module's name, e.g. ``"chasles._compiled.adaptive_kernels"``.
    """
    child = _children.pop(module, None)
    if child is None:
        return
    if child.poll() is None and not _jit_cache.quiet():
        sys.stderr.write(f"chasles: waiting for the background compile of {module.rsplit('.', 1)[-1]}\n")
        sys.stderr.flush()
    child.wait()


@atexit.register
def _stop_children() -> None:
    for child in _children.values():
        if child.poll() is None:
            child.terminate()
            child.wait()
    _children.clear()


def warm_all(units=None, jobs: int | None = None, report=None) -> dict[str, float]:
    """Compile ``units`` into numba's cache, ``jobs`` processes at a time.

    Parameters
    ----------
    units : sequence of str, optional
        Keys of :data:`UNITS` (default: all but ``simulation``, a part of ``kernels``).
    jobs : int, optional
        Processes at once (default: the number of cores).
    report : callable, optional
        Called as ``report(unit, seconds)`` when a unit is done.

    Returns
    -------
    dict
        Unit -> the wall seconds its process took.
    """
    from ..errors import ArgumentError

    units = [u for u in UNITS if u != "simulation"] if units is None else list(units)
    unknown = [u for u in units if u not in UNITS]
    if unknown:
        raise ArgumentError(f"unknown warmup unit {unknown[0]!r}: expected one of {', '.join(UNITS)}")
    jobs = jobs or os.cpu_count() or 1
    if jobs < 1:
        raise ArgumentError(f"jobs = {jobs}: expected at least 1")
    pending = list(units)
    running: dict[str, tuple[subprocess.Popen, float]] = {}
    seconds: dict[str, float] = {}
    while pending or running:
        while pending and len(running) < jobs:
            unit = pending.pop(0)
            running[unit] = (subprocess.Popen(_command(unit), env=_child_env()), time.perf_counter())
        time.sleep(0.05)
        for unit, (child, start) in list(running.items()):
            if child.poll() is not None:
                del running[unit]
                if child.returncode != 0:
                    raise RuntimeError(f"compiling {unit} failed (exit {child.returncode})")
                seconds[unit] = time.perf_counter() - start
                if report is not None:
                    report(unit, seconds[unit])
    return seconds


if __name__ == "__main__":
    for name in sys.argv[1:]:
        UNITS[name][1]()
