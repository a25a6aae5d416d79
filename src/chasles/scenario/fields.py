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
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import ScenarioError

__all__ = [
    "REQUIRED",
    "boolean",
    "check_table",
    "choice",
    "fail",
    "Field",
    "file_path",
    "integer",
    "Invalid",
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


_NO_VALUE = object()


class Invalid(ScenarioError):
    """Raised by a field's converter: the value is not what ``expected`` says.

    Its text is only what is expected; :meth:`Field.check` turns it into the one-line
    ``<source>: <where> = <value>: expected <what>``. A converter of nested data (a list of
    tables) names the part that is wrong with ``key`` (appended to ``where``, e.g.
    ``"[2].speed"``) and ``value`` (that part's value).

    Parameters
    ----------
    expected : str
        What is allowed.
    key : str
        The part of the value that is wrong, appended to the key's name.
    value : object, optional
        That part's value (default: the whole value).
    """

    def __init__(self, expected: str = "", key: str = "", value: Any = _NO_VALUE) -> None:
        super().__init__(expected)
        self.key = key
        self.value = value


def show(value: Any, limit: int = 80) -> str:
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


def fail(source: str, where: str, value: Any, expected: str) -> None:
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

    def check(self, value: Any, where: str, source: str) -> Any:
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
            shown = value if exc.value is _NO_VALUE else exc.value
            fail(source, where + exc.key, shown, str(exc) or self.expected)


def _expects(text: str):
    def mark(func):
        func.expected = text
        return func

    return mark


def _accepting(text: str, ok: Callable) -> Callable:
    """The converter that passes a value on unchanged where ``ok(value)``, else raises :class:`Invalid` expecting ``text``."""

    @_expects(text)
    def convert(v):
        if not ok(v):
            raise Invalid(text)
        return v

    return convert


def _is_real(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _finite_real(v) -> bool:
    """A real number (not a bool) that is a finite float: an int beyond a float's range is not."""
    if not _is_real(v):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _bound_text(text: str, minimum, maximum) -> str:
    """``text`` with its bounds: ``"a positive number between 1e-09 and 1000"``, ``"a number >= 0 and <= 1"``."""
    if minimum is not None and maximum is not None:
        return f"{text} between {minimum:g} and {maximum:g}"
    if minimum is not None:
        return f"{text} >= {minimum:g}"
    if maximum is None:
        return text
    return f"{text} and <= {maximum:g}" if ">=" in text else f"{text} <= {maximum:g}"


def number(
    positive: bool = False,
    nonnegative: bool = False,
    maximum: float | None = None,
    minimum: float | None = None,
    magnitude: float | None = None,
) -> Callable:
    """A finite real number (not a bool), optionally > 0, >= 0, within ``[minimum, maximum]``, ``|v| <= magnitude``.

    Parameters
    ----------
    positive : bool
        Require ``> 0`` (``-0.0`` is not positive).
    nonnegative : bool
        Require ``>= 0``.
    maximum : float, optional
        Largest allowed value (allowed itself).
    minimum : float, optional
        Smallest allowed value (allowed itself).
    magnitude : float, optional
        Largest allowed ``abs(value)``, for a signed number.

    Returns
    -------
    callable
        A converter for :class:`Field`, giving a float.
    """
    text = "a positive number" if positive else "a number >= 0" if nonnegative else "a finite number"
    if magnitude is not None:
        text += f" of magnitude <= {magnitude:g}"
    text = _bound_text(text, minimum, maximum)

    @_expects(text)
    def convert(v):
        if not _finite_real(v):
            raise Invalid(text)
        v = float(v)
        if (positive and v <= 0) or (nonnegative and v < 0) or (magnitude is not None and abs(v) > magnitude):
            raise Invalid(text)
        if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
            raise Invalid(text)
        return v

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


def vector(length: int, nonzero: bool = False, nonnegative: bool = False, maximum: float | None = None) -> Callable:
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
    maximum : float, optional
        Largest allowed norm (allowed itself).

    Returns
    -------
    callable
        A converter for :class:`Field`, giving a tuple of floats.
    """
    text = f"a list of {length} finite numbers"
    if maximum is not None:
        text += f" of norm <= {maximum:g}"

    @_expects(text)
    def convert(v):
        if not isinstance(v, list | tuple) or len(v) != length or not all(_finite_real(x) for x in v):
            raise Invalid(text)
        out = tuple(float(x) for x in v)
        if nonnegative and any(x < 0 for x in out):
            raise Invalid(f"a list of {length} numbers >= 0")
        norm = math.hypot(*out)  # no overflow: hypot scales
        if maximum is not None and norm > maximum:
            raise Invalid(text)
        if nonzero and not (1e-12 < norm < 1e12):
            raise Invalid(f"a non-zero vector of {length} numbers with a norm between 1e-12 and 1e12")
        return out

    return convert


def choice(allowed: Sequence[str]) -> Callable:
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
    return _accepting("one of " + ", ".join(repr(a) for a in allowed), lambda v: isinstance(v, str) and v in allowed)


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
    return _accepting(text, lambda v: isinstance(v, str))


def boolean() -> Callable:
    """``true`` or ``false`` (a TOML boolean, not a number or a string).

    Returns
    -------
    callable
        A converter for :class:`Field`.
    """
    return _accepting("true or false", lambda v: isinstance(v, bool))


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
    convert = _accepting(f"the name of an existing {what}", lambda v: isinstance(v, str) and bool(v))
    convert.is_file = True  # type: ignore[attr-defined]  # a function attribute
    return convert


def resolve_files(values: dict, fields: dict, where: str, source: str, base_dir: str | os.PathLike[str]) -> dict:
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


def check_table(table: dict[str, Any], fields: dict, where: str, source: str, extra: tuple = ()) -> dict:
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
