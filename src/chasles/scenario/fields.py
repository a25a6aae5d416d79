"""The checks behind every key of a scenario or sweep file: one check per field, one message format.

A :class:`Field` says what a key may hold (``expected``, e.g. ``"a positive
number"``), how to turn an accepted value into plain, immutable data
(tuples, floats) and its default. :func:`check_table` applies a table's
fields to a parsed TOML table. Every refusal is a
:class:`~chasles.errors.ScenarioError` of one line::

    <source>: <where> = <value>: expected <what is allowed>

where ``where`` is the key as the user wrote it (``simulation.duration``,
``plant[1].payload_mass``, ``sweep.control_rate[2]``): a sweep checks its
axis values with the same fields as a scenario, passing its own ``where``.

Examples
--------
>>> from chasles.fields import Field, number
>>> f = Field(number(positive=True), default=1.0)
>>> f.check(2, "simulation.duration", "s.toml")
2.0
>>> f.check(-1, "simulation.duration", "s.toml")
Traceback (most recent call last):
...
chasles.errors.ScenarioError: s.toml: simulation.duration = -1: expected a positive number
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import ScenarioError

__all__ = [
    "REQUIRED",
    "Field",
    "Invalid",
    "check_table",
    "choice",
    "fail",
    "file_path",
    "integer",
    "number",
    "resolve_files",
    "show",
    "string",
    "vector",
]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: Default of a field that must be given.
REQUIRED = _Required()


class Invalid(Exception):
    """Raised by a field's converter: the value is not what ``expected`` says (internal)."""


def show(value, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters (a huge or deeply nested value stays one short line).

    Parameters
    ----------
    value : object
        The value to show.
    limit : int
        Longest text, characters.

    Returns
    -------
    str
        The representation, with ``...`` where it was cut.
    """
    try:
        text = repr(value)
    except RecursionError:
        text = f"<a {type(value).__name__} nested too deeply to show>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def fail(source: str, where: str, value, expected: str):
    """Raise the one-line :class:`ScenarioError` of a bad value.

    Parameters
    ----------
    source : str
        The file (or ``"<scenario>"``).
    where : str
        The key as written, e.g. ``"plant[0].payload_mass"``.
    value : object
        The bad value.
    expected : str
        What is allowed, e.g. ``"a positive number"``.

    Raises
    ------
    ScenarioError
        Always.
    """
    raise ScenarioError(f"{source}: {where} = {show(value)}: expected {expected}")


@dataclass(frozen=True)
class Field:
    """One key of a table: its check, its default and what it means.

    Parameters
    ----------
    convert : callable
        ``convert(value) -> plain value``; raises :class:`Invalid` with the
        text of what is expected. It carries that text as ``expected``.
    default : object
        The value when the key is absent; :data:`REQUIRED` if it must be given,
        ``None`` to leave it unset (the consumer's own default applies).
    doc : str
        One line for the documentation: unit and meaning.
    """

    convert: Callable
    default: object = REQUIRED
    doc: str = ""

    @property
    def expected(self) -> str:
        """What the field accepts, in words."""
        return getattr(self.convert, "expected", "a valid value")

    def check(self, value, where: str, source: str):
        """The checked, converted ``value`` of key ``where``.

        Parameters
        ----------
        value : object
            The value as parsed from TOML.
        where : str
            The key, as the message names it.
        source : str
            The file, as the message names it.

        Returns
        -------
        object
            Plain immutable data (floats, ints, strings, tuples).

        Raises
        ------
        ScenarioError
            Naming ``source``, ``where``, the value and :attr:`expected`.
        """
        try:
            return self.convert(value)
        except Invalid as exc:
            fail(source, where, value, str(exc) or self.expected)


def _expects(text: str):
    def mark(func):
        func.expected = text
        return func

    return mark


def _is_real(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def number(positive: bool = False, nonnegative: bool = False, maximum: float | None = None) -> Callable:
    """A finite real number (not a bool), optionally > 0, >= 0 and <= ``maximum``.

    Parameters
    ----------
    positive : bool
        Require ``> 0``.
    nonnegative : bool
        Require ``>= 0``.
    maximum : float, optional
        Largest allowed value.

    Returns
    -------
    callable
        A converter for :class:`Field`, giving a float.
    """
    text = "a positive number" if positive else "a number >= 0" if nonnegative else "a finite number"
    if maximum is not None:
        text += f" <= {maximum:g}"

    @_expects(text)
    def convert(v):
        if not _is_real(v) or not math.isfinite(v):
            raise Invalid(text)
        if (positive and v <= 0) or (nonnegative and v < 0) or (maximum is not None and v > maximum):
            raise Invalid(text)
        return float(v)

    return convert


def integer(minimum: int = 0, maximum: int | None = None) -> Callable:
    """An integer (not a bool) ``>= minimum`` (and ``<= maximum``).

    Parameters
    ----------
    minimum : int
        Smallest allowed value.
    maximum : int, optional
        Largest allowed value.

    Returns
    -------
    callable
        A converter for :class:`Field`, giving an int.
    """
    text = "a non-negative integer" if minimum == 0 else f"an integer >= {minimum}"
    if maximum is not None:
        text += f" and <= {maximum}"

    @_expects(text)
    def convert(v):
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum or (maximum is not None and v > maximum):
            raise Invalid(text)
        return int(v)

    return convert


def vector(length: int, nonzero: bool = False, nonnegative: bool = False) -> Callable:
    """A list of ``length`` finite numbers, as a tuple of floats.

    Parameters
    ----------
    length : int
        Number of entries.
    nonzero : bool
        Refuse the zero vector, and vectors so small or large that their norm
        under- or overflows.
    nonnegative : bool
        Require every entry ``>= 0``.

    Returns
    -------
    callable
        A converter for :class:`Field`, giving a tuple of floats.
    """
    text = f"a list of {length} finite numbers"

    @_expects(text)
    def convert(v):
        if not isinstance(v, list | tuple) or len(v) != length or not all(_is_real(x) and math.isfinite(x) for x in v):
            raise Invalid(text)
        out = tuple(float(x) for x in v)
        if nonnegative and any(x < 0 for x in out):
            raise Invalid(f"a list of {length} numbers >= 0")
        if nonzero:
            norm = math.hypot(*out)
            if not (1e-12 < norm < 1e12):
                raise Invalid(f"a non-zero vector of {length} numbers with a norm between 1e-12 and 1e12")
        return out

    return convert


def choice(allowed) -> Callable:
    """One of ``allowed`` (compared exactly: a string of the list, not a number).

    Parameters
    ----------
    allowed : sequence of str
        The accepted values, in the order the message lists them.

    Returns
    -------
    callable
        A converter for :class:`Field`.
    """
    allowed = tuple(allowed)
    text = "one of " + ", ".join(repr(a) for a in allowed)

    @_expects(text)
    def convert(v):
        if not isinstance(v, str) or v not in allowed:
            raise Invalid(text)
        return v

    return convert


def string(text: str = "a string") -> Callable:
    """Any string.

    Parameters
    ----------
    text : str
        What the message says is expected.

    Returns
    -------
    callable
        A converter for :class:`Field`.
    """

    @_expects(text)
    def convert(v):
        if not isinstance(v, str):
            raise Invalid(text)
        return v

    return convert


def boolean() -> Callable:
    """``true`` or ``false`` (a TOML boolean, not a number or a string).

    Returns
    -------
    callable
        A converter for :class:`Field`.
    """
    text = "true or false"

    @_expects(text)
    def convert(v):
        if not isinstance(v, bool):
            raise Invalid(text)
        return v

    return convert


def file_path(what: str = "file") -> Callable:
    """A file name (a string); :func:`resolve_files` later makes it absolute and checks that it exists.

    Parameters
    ----------
    what : str
        What the file is, for the message (``"URDF file"``).

    Returns
    -------
    callable
        A converter for :class:`Field`, marked ``is_file``.
    """
    text = f"the name of an existing {what}"

    @_expects(text)
    def convert(v):
        if not isinstance(v, str) or not v:
            raise Invalid(text)
        return v

    convert.is_file = True
    return convert


def resolve_files(values: dict, fields: dict, where: str, source: str, base_dir) -> dict:
    """``values`` with every :func:`file_path` field made absolute (against ``base_dir``), each checked to exist.

    Parameters
    ----------
    values : dict
        Checked values of a table (:func:`check_table`).
    fields : dict
        The table's fields.
    where : str
        The table's name in messages.
    source : str
        The file, as the messages name it.
    base_dir : str or pathlib.Path
        Directory relative names are resolved against (the scenario file's).

    Returns
    -------
    dict
        A copy with absolute paths.

    Raises
    ------
    ScenarioError
        Naming the key, the name as written and where it was looked for.
    """
    from pathlib import Path

    out = dict(values)
    for key, f in fields.items():
        if getattr(f.convert, "is_file", False) and out.get(key) is not None:
            name = Path(out[key])
            full = name if name.is_absolute() else Path(base_dir) / name
            if not full.is_file():
                fail(source, f"{where}.{key}", out[key], f"{f.expected} (looked for {full})")
            out[key] = str(full.resolve())
    return out


def check_table(table, fields: dict, where: str, source: str, extra: tuple = ()) -> dict:
    """Every field of a table, checked, with defaults filled in; unknown keys refused.

    Parameters
    ----------
    table : dict
        The table as parsed from TOML.
    fields : dict
        Key -> :class:`Field`.
    where : str
        The table's name in messages (``"simulation"``, ``"plant[1]"``).
    source : str
        The file, as the messages name it.
    extra : tuple of str
        Keys the caller handles itself (accepted, not checked here).

    Returns
    -------
    dict
        Key -> checked value for every field (``None`` for unset optional
        fields), and the ``extra`` keys present, unchecked.

    Raises
    ------
    ScenarioError
        On a table that is not a table, an unknown key, a missing required key
        or a bad value.
    """
    if not isinstance(table, dict):
        fail(source, where, table, "a table")
    allowed = set(fields) | set(extra)
    for key in table:
        if key not in allowed:
            name = f"{where}.{key}" if where else key
            raise ScenarioError(f"{source}: unknown key {name}; allowed: {', '.join(sorted(allowed))}")
    out = {}
    for key, f in fields.items():
        name = f"{where}.{key}" if where else key
        if key in table:
            out[key] = f.check(table[key], name, source)
        elif f.default is REQUIRED:
            raise ScenarioError(f"{source}: {name} is missing: expected {f.expected}")
        else:
            out[key] = f.default
    out.update({k: table[k] for k in extra if k in table})
    return out
