"""Shared numpydoc entries: one wording for an argument that many functions take.

Sibling functions (the metrics of a run, the kinematics of a robot, the laws' constructors) take the same
arguments, and their docstrings said the same thing about them in copies that drifted. A docstring now names
a shared entry by a line holding only ``%(name)s``; :func:`fill` puts the entry there, indented like the
line, when the module is imported (as matplotlib's ``_docstring.interpd`` and scipy's ``doccer`` do). Nothing
else in a docstring is touched, so ``%`` elsewhere needs no escaping.

Example
-------
>>> @fill
... def f(q):
...     '''Joint angles, doubled.
...
...     %(params_q)s
...     '''
>>> print(f.__doc__.splitlines()[2:6])
['    Parameters', '    ----------', '    q : array_like, shape (..., n)', '        Joint coordinates, rad or m.']
"""

from __future__ import annotations

import re
import textwrap
from typing import TypeVar

_T = TypeVar("_T")

__all__ = ["ENTRIES", "fill"]

#: The shared entries, name -> numpydoc text (first line the argument and its type, then the description
#: indented by four spaces).
ENTRIES = {
    "params_q": """
        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint coordinates, rad or m.
    """,
    "params_robot_q": """
        Parameters
        ----------
        robot : SerialRobot
            The robot, with link inertias.
        q : array_like, shape (n,)
            Joint coordinates, rad or m.
    """,
    "params_g": """
        Parameters
        ----------
        g : array_like, shape (..., 4, 4)
            Pose(s) ``[[R, p], [0, 1]]``, translation ``p`` in m.
    """,
    "params_s": """
        Parameters
        ----------
        s : array_like, shape (..., 6)
            Screw(s) ``(omega, v)``.
    """,
    "name": """
        name : str
            The argument's name, used in the error message.
    """,
    "params_result_path": """
        Parameters
        ----------
        result : SimulationResult
            The run, ``m`` samples at times ``result.t`` (s).
        path : chasles.paths.ScrewPath
            The desired motion (anything with ``pose(t)`` and ``twist(t)``).
    """,
    "params_result_joints": """
        Parameters
        ----------
        result : SimulationResult
            The run, ``m`` samples of an ``n``-joint robot.
    """,
    "params_model_path": """
        Parameters
        ----------
        model : SerialRobot
            Any number of joints, with inertias.
        path : chasles.paths.ScrewPath
            The desired motion: ``pose(t)``, ``twist(t)``, ``twist_rate(t)``.
    """,
    "params_robot": """
        Parameters
        ----------
        robot : SerialRobot
            The robot.
    """,
    "params_precheck_motion": """
        Parameters
        ----------
        model : SerialRobot
            The controllers' model (its limits).
        path : chasles.paths.ScrewPath
            The commanded motion.
        q0 : array_like, shape (n,)
            Start configuration, rad (m).
        duration : float
            s.
        period : float
            Control period, s: the sampling, unless that gives more samples
            than allowed (``samples`` where it is an argument, else
            :data:`MAX_SAMPLES`).
    """,
    "params_toml_text": """
        Parameters
        ----------
        text : str
            The file's content, TOML.
        source : str
            Where the text came from (a file name), used in error messages.
        base_dir : str or pathlib.Path, optional
            Directory that relative file names are resolved against; default
            the current directory.
    """,
    "source_base_dir_text": """
        source : str
            Where it came from, used in error messages.
        base_dir : str or pathlib.Path, optional
            Directory relative file names are resolved against; default the
            current directory.
        text : str
            The file's text, kept for reports.
    """,
    "params_runs": """
        Parameters
        ----------
        runs : sequence of run
            The runs to draw, as accepted by :func:`as_runs`.
    """,
    "result_robot": """
        result : SimulationResult
            The run.
        robot : SerialRobot
            The robot that ran.
    """,
    "params_robot_spec": """
        Parameters
        ----------
        spec : RobotSpec
            The validated ``[robot]`` table.
    """,
    "params_path_spec": """
        Parameters
        ----------
        spec : PathSpec
            The validated ``[path]`` table.
    """,
    "attrs_payload": """
        Attributes
        ----------
        mass : float
            kg.
        com : numpy.ndarray, shape (3,)
            Centre of mass in the tool frame, m.
        inertia : numpy.ndarray, shape (3, 3)
            Rotational inertia about the centre of mass, tool-frame axes, kg m^2.
    """,
    "params_t": """
        Parameters
        ----------
        t : float
            Time, s.
    """,
    "params_controller_model": """
        Parameters
        ----------
        robot : SerialRobot
            The controller's model.
    """,
    "params_run_index": """
        Parameters
        ----------
        i : int
            Run index, ``0 <= i < N``.
    """,
    "params_plant_state": """
        Parameters
        ----------
        q : array_like, shape (n,)
            Joint positions, rad or m.
        qd : array_like, shape (n,)
            Joint velocities, rad/s or m/s.
    """,
    "gravity_wrench": """
        gravity : array_like, shape (3,)
            m/s^2, base frame.
        wrench : array_like, shape (6,) or (..., 6), optional
            Wrench the environment applies to the tool, ``(moment about the base
            origin, force)``, N m and N, base frame.
    """,
    "returns_out_path": """
        Returns
        -------
        pathlib.Path
            ``out_path``.
    """,
    "params_spec": """
        Parameters
        ----------
        spec : RunSpec
            The run (:meth:`chasles.scenario.Scenario.runs`, :meth:`chasles.sweep.Sweep.plan`).
    """,
    "returns_scenario": """
        Returns
        -------
        Scenario
            The validated scenario.
    """,
    "returns_torques": """
        Returns
        -------
        numpy.ndarray, shape (n,)
            Joint torques, N m (N for prismatic joints).
    """,
}

_PLACEHOLDER = re.compile(r"^([ \t]*)%\((\w+)\)s[ \t]*$", re.MULTILINE)


def _expand(doc: str) -> str:
    """``doc`` with each placeholder line replaced by its entry, indented like the line."""

    def entry(match: re.Match) -> str:
        indent, name = match.groups()
        try:
            text = ENTRIES[name]
        except KeyError:
            raise KeyError(f"no shared docstring entry {name!r}; known: {sorted(ENTRIES)}") from None
        return textwrap.indent(textwrap.dedent(text).strip("\n"), indent)

    return _PLACEHOLDER.sub(entry, doc)


def fill(obj: _T) -> _T:
    """Decorator: put the shared entries into ``obj``'s docstring (a function or a class).

    Parameters
    ----------
    obj : function or type
        Its ``__doc__`` may hold lines ``%(name)s`` naming entries of :data:`ENTRIES`.

    Returns
    -------
    function or type
        ``obj`` itself, its docstring filled.
    """
    if obj.__doc__:
        obj.__doc__ = _expand(obj.__doc__)
    return obj
