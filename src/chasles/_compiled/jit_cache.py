"""One line on stderr when numba is about to compile chasles' kernels (its disk cache is cold).

numba compiles the kernels of :mod:`chasles._kernels` the first time they
are imported in a new environment (or after the source changed) and caches
them on disk (``__pycache__`` next to the source, or ``NUMBA_CACHE_DIR``);
later processes load them in well under a second. The compile takes tens of
seconds, which looks like a hang, so it is announced, once per compile, by
one line on stderr, *before* it starts.

Why a plain stderr line, not :mod:`warnings` or :mod:`logging`: nothing is
wrong (a warning would be filtered once per location and read as a fault),
and a record at INFO is invisible unless the program configures logging,
which scripts and notebooks rarely do, so the wait would go unexplained.
``chasles``' command line writes its chatter to stderr too. A library user
silences the line with the environment variable ``CHASLES_QUIET=1``; the
command line's ``--quiet`` sets it.

The check is cheap (a directory listing and two small reads): the cache is
warm when an index file of the module (``<module>.*.nbi``) in numba's cache
directory was written by this numba version for this exact source file
(numba's own freshness stamp: the source's sha256 in numba 0.68, its
modification time and size in older versions).
Anything unexpected (another numba's cache layout) counts as warm: the
line is a courtesy and must never break an import.
"""

from __future__ import annotations

import contextlib
import os
import sys

# Cold compile times on the 2-core development machine (benchmarks/RESULTS.md): the single-state drivers a
# simulation calls besides the twist laws' step (fk, Jacobian, RK4, dynamics: 10.5 CPU s at load 10, about 0.7 of
# that on a quiet machine), and a multi-core driver.
IMPORT_SECONDS = 8
BATCH_SECONDS = 3


def quiet() -> bool:
    """True when ``CHASLES_QUIET`` is set to anything but ``""`` or ``"0"``."""
    return os.environ.get("CHASLES_QUIET", "") not in ("", "0")


def _index_is_fresh(path: str, version: str, stamp) -> bool:
    import pickle

    try:
        with open(path, "rb") as f:
            if pickle.load(f) != version:
                return False
            fresh, _overloads = pickle.loads(f.read())
    except Exception:
        return False
    return fresh == stamp


def is_cold(py_func, whole_module: bool = False) -> bool:
    """Will numba compile ``py_func`` (or, with ``whole_module``, its module) rather than load it?"""
    try:
        import numba
        from numba.core import config
        from numba.core.caching import FunctionCache

        if config.DISABLE_JIT:  # type: ignore[attr-defined]  # numba.core.config sets its options at import
            return False
        cache = FunctionCache(py_func)
        stamp = cache._impl.locator.get_source_stamp()
        if not whole_module:
            return not _index_is_fresh(cache._cache_file._index_path, numba.__version__, stamp)
        directory = cache.cache_path
        module = os.path.splitext(os.path.basename(py_func.__code__.co_filename))[0]
        names = [n for n in os.listdir(directory) if n.startswith(module + ".") and n.endswith(".nbi")]
        return not any(_index_is_fresh(os.path.join(directory, n), numba.__version__, stamp) for n in names)
    except FileNotFoundError:
        return True  # no cache directory yet
    except Exception:
        return False


def announce(what: str, seconds: float) -> None:
    """Write the one line, unless ``CHASLES_QUIET``."""
    if quiet():
        return
    sys.stderr.write(
        f"chasles: compiling {what} for this machine (once, about {seconds:g} s; "
        "later runs load them from the cache; CHASLES_QUIET=1 silences this line)\n"
    )
    sys.stderr.flush()


def announce_if_cold(py_func, what: str, seconds: float, whole_module: bool = False) -> None:
    """Announce ``what`` if compiling ``py_func`` (or its module) will miss the cache."""
    if not quiet() and is_cold(py_func, whole_module):
        announce(what, seconds)


@contextlib.contextmanager
def announcement(py_func, what: str, seconds: float):
    """:func:`announce_if_cold`, then run the block (the compile)."""
    announce_if_cold(py_func, what, seconds)
    yield


def drop_if_dependencies_changed(anchor, dependencies) -> None:
    """Delete the numba cache of ``anchor``'s module if a module it compiles code from has changed.

    numba stamps a cached function with its own source file only. A kernel of
    one module that calls the compiled cores of another (``_law_kernels``
    calls ``_kernels``' Newton-Euler, for example) would otherwise load its old
    machine code after those cores changed (a new release, or an edit in a
    development tree). The sha256 of the dependencies' sources is kept next
    to the cache (``<module>.deps``); when it differs, the module's cache
    files are deleted before its kernels are compiled or loaded.

    Parameters
    ----------
    anchor : function
        A plain Python function of the dependent module (defined before its
        kernels), used to find the module's cache directory.
    dependencies : sequence of module
        The modules whose compiled functions it calls.
    """
    try:
        import hashlib

        from numba.core import config
        from numba.core.caching import FunctionCache

        if config.DISABLE_JIT:  # type: ignore[attr-defined]  # numba.core.config sets its options at import
            return
        digest = hashlib.sha256()
        for module in dependencies:
            with open(module.__file__, "rb") as f:
                digest.update(f.read())
        stamp = digest.hexdigest()
        directory = FunctionCache(anchor).cache_path
        name = os.path.splitext(os.path.basename(anchor.__code__.co_filename))[0]
        path = os.path.join(directory, name + ".deps")
        try:
            with open(path) as f:
                if f.read().strip() == stamp:
                    return
        except OSError:
            pass
        os.makedirs(directory, exist_ok=True)
        for entry in os.listdir(directory):
            if entry.startswith(name + ".") and entry.endswith((".nbi", ".nbc")):
                os.remove(os.path.join(directory, entry))
        with open(path, "w") as f:
            f.write(stamp + "\n")
    except Exception:  # a courtesy like the announcement: never break an import
        return


#: Processes that announced a compile under a given ``group`` (one line per group and process).
_announced_groups: set[str] = set()


def lazy_kernel(
    signature, options: dict, namespace: dict, what: str, seconds: float, group: str | None = None, before=None
):
    """Decorator: compile a kernel with its explicit ``signature`` on its first call, not at import.

    An explicit signature compiles (or loads from the disk cache) as the
    module is imported, whether the run calls the kernel or not; a run uses
    few of them. The stand-in returned compiles ``njit(signature,
    **options)`` on the first call (announced by :func:`announce_if_cold`,
    once per ``group`` and process when a group is given) and puts the
    dispatcher in ``namespace`` (the module's ``globals()``) under the
    function's name, so later calls through the module go straight to it.
    Other argument types raise ``TypeError`` as with an eager signature.
    :func:`compiled` returns the dispatcher itself, compiling it if needed.

    Parameters
    ----------
    signature : numba signature
        The one signature compiled.
    options : dict
        ``numba.njit``'s options (``cache``, ``parallel``, ...).
    namespace : dict
        The defining module's ``globals()``.
    what : str
        What the announcement names ("the numerical kernels").
    seconds : float
        Its cold compile time on the 2-core development machine, s.
    group : str, optional
        Kernels announced together: only the first cold compile of the group says so.
    before : callable, optional
        Called with no argument before the first compile (and before the
        cache is probed): e.g. to wait for a background process compiling
        the same kernel into the cache.

    Returns
    -------
    callable
        The decorator.
    """

    def wrap(py_func):
        name = py_func.__name__

        def build():
            current = namespace[name]
            if current is not stand_in:
                return current
            if before is not None:
                before()
            if group is None or group not in _announced_groups:
                if not quiet() and is_cold(py_func):
                    announce(what, seconds)
                    if group is not None:
                        _announced_groups.add(group)
            from numba import njit

            dispatcher = namespace[name] = njit(signature, **options)(py_func)
            return dispatcher

        def stand_in(*args):
            return build()(*args)

        stand_in.__name__ = name
        stand_in.__qualname__ = py_func.__qualname__
        stand_in.__doc__ = py_func.__doc__
        stand_in.__module__ = py_func.__module__
        stand_in.py_func = py_func  # type: ignore[attr-defined]  # as a numba Dispatcher has it
        stand_in.chasles_build = build  # type: ignore[attr-defined]  # read by compiled() and warmup
        return stand_in

    return wrap


def one_signature(signature, options: dict):
    """Decorator: a core called from other kernels, compiled for ``signature`` only, on its first use.

    A compiled caller types a constant argument as a literal
    (``Literal[bool](True)``) and a view by its layout, and numba compiles the
    callee once for each: three full compiles of a Newton-Euler core in one
    run. An explicit ``njit(signature)`` compiles once but at import, whether
    the run needs it or not, and before the announcement of the compile. The
    dispatcher returned compiles ``signature`` (or loads it from the cache)
    the first time anything asks it to compile, then refuses further versions,
    so every caller's types convert to that one (as with an eager signature).
    Called from Python, the first call as every later one converts its
    arguments to the signature or raises numba's ``TypeError``.

    Parameters
    ----------
    signature : numba signature
        The one signature; inputs typed read-only accept writable arrays too.
    options : dict
        ``numba.njit``'s options.

    Returns
    -------
    callable
        The decorator.
    """
    from numba import njit
    from numba.core import sigutils

    def wrap(py_func):
        dispatcher = njit(**options)(py_func)
        general = dispatcher.compile

        def compile_declared(sig):
            entry = general(signature)
            dispatcher.disable_compile()  # from now on numba converts every caller's types to this one
            if tuple(sigutils.normalize_signature(sig)[0]) == tuple(signature.args):
                return entry
            # A call from Python runs what this returns on its own arguments: the dispatcher, which converts
            # them to the signature or raises numba's TypeError, as it does on every later call (the declared
            # machine code itself would read a strided array as a contiguous one).
            return dispatcher

        dispatcher.compile = compile_declared
        return dispatcher

    return wrap


def compiled(module, name: str):
    """The numba dispatcher of ``module.name``, compiling a :func:`lazy_kernel` stand-in first.

    Parameters
    ----------
    module : module
        A kernel module.
    name : str
        The kernel's name in it.

    Returns
    -------
    numba dispatcher
        ``module.name`` once compiled (or loaded from the cache).
    """
    kernel = getattr(module, name)
    build = getattr(kernel, "chasles_build", None)
    return kernel if build is None else build()
