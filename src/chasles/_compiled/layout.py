"""Declared layouts of the flat arrays the compiled layer shares with Python (private; pure Python, no numba).

A packed array (a law, a robot's link rows, a kernel's scratch rows) is
declared once, as an ordered list of named fields, each line binding the
field's offset to a module-level name::

    LAW = Layout("law")
    KIND = LAW.field("KIND")          # one slot
    GRAVITY = LAW.field("GRAVITY", 3)  # three slots, right after KIND
    LAW_WIDTH = LAW.close()

The offsets are plain Python ints computed as the module is imported, so
numba, which freezes module globals when it compiles, sees compile-time
integer constants. Adding a field is adding its line. A field whose size
grows with a count (``LAW.field("JOINTS", n=1)``: one slot a joint) makes
every offset after it a tuple of coefficients, ``(a, b)`` meaning
``a + b n`` (``(a, b, c, d)`` for a layout over three counts): :func:`at`
evaluates an offset of either kind in Python, the kernels'
``_at(offset, n)`` in compiled code. Two variants that share slots (the affine and the tracking part
of a twist law) are declared with :meth:`Layout.overlay`.

:meth:`Layout.check` confirms, once the module is read, that each declared
name is bound to its offset in the module's namespace (a line that binds the
wrong name fails at import). A declaration that breaks these rules raises
:class:`~chasles.errors.ArgumentError`.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ArgumentError


@dataclass(frozen=True)
class Field:
    """One field: its name, its offset and its size, each ``(a, b1, b2, ...)`` meaning ``a + b1 n1 + b2 n2 ...``."""

    name: str
    start: tuple[int, ...]
    size: tuple[int, ...]
    variant: str = ""

    def span(self, *counts: int) -> range:
        """The slots of the field for the counts of the layout's variables (``n``, ...)."""
        a = at(_value(self.start), *counts)
        return range(a, a + at(_value(self.size), *counts))


def _value(linear: tuple[int, ...]):
    """An offset as exported: an int when it does not grow with the variables, else the tuple of coefficients."""
    return linear[0] if not any(linear[1:]) else linear


def at(offset, *counts):
    """An offset (an int, or ``(a, b1, b2, ...)`` meaning ``a + b1 n1 + b2 n2 ...``) for the given counts."""
    if isinstance(offset, tuple):
        return offset[0] + sum(b * c for b, c in zip(offset[1:], counts, strict=True))
    return offset


class Layout:
    """The ordered fields of one packed array; offsets are assigned in the order of the :meth:`field` calls.

    Parameters
    ----------
    name : str
        What the array is (for messages).
    start : int, optional
        Offset of the first field (a layout that continues another array's).
    over : tuple of str, optional
        The names of the counts that sizes may grow with (``per`` arguments of :meth:`field`).
    linear : bool, optional
        Export every offset as its tuple of coefficients, also those that do not grow (for code that
        evaluates them all alike).
    """

    def __init__(self, name: str, start: int = 0, over: tuple[str, ...] = ("n",), linear: bool = False):
        self.name = name
        self.over = over
        self.linear = linear
        self.fields: list[Field] = []
        self._at = (start,) + (0,) * len(over)
        self._base = self._at
        self._ends: list[tuple[int, ...]] = []
        self._variant = ""
        self._closed = False

    def field(self, name: str, size: int | None = None, **per: int):
        """Declare the next field, ``size + per[v] v`` slots long for each count ``v`` of ``over``
        (``size`` 1 by default, 0 with ``per``); returns its offset."""
        if self._closed:
            raise ArgumentError(f"the {self.name} layout is closed")
        unknown = set(per) - set(self.over)
        if unknown:
            raise ArgumentError(f"{self.name} layout: sizes grow with {self.over}, not {sorted(unknown)}")
        if size is None:
            size = 0 if any(per.values()) else 1
        grow = (size,) + tuple(per.get(v, 0) for v in self.over)
        start = self._at
        self.fields.append(Field(name, start, grow, self._variant))
        self._at = tuple(a + b for a, b in zip(start, grow, strict=True))
        return self._export(start)

    def reserve(self, size: int) -> None:
        """Leave ``size`` slots unused (kept so that the offsets after them do not move)."""
        self.field("", size)

    def overlay(self) -> None:
        """Start variants that share the slots from here on: declare each after :meth:`variant`, then :meth:`join`."""
        self._base = self._at
        self._ends = []

    def variant(self, name: str) -> None:
        """Declare the fields of the overlay's variant ``name`` next (each variant starts at the overlay's start)."""
        if self._variant:
            self._ends.append(self._at)
        self._variant = name
        self._at = self._base

    def join(self) -> None:
        """End the overlay: the next field follows the longest variant."""
        self._ends.append(self._at)
        if any(e[1:] != self._base[1:] for e in self._ends):
            raise ArgumentError("overlaid variants must not grow with the counts")
        self._at = max(self._ends)
        self._variant = ""

    def close(self):
        """The layout's width (an int, or its coefficients when it grows); no field may follow."""
        self._closed = True
        return self._export(self._at)

    @property
    def width(self):
        """The total width, as :meth:`close` returns it."""
        return self._export(self._at)

    def offsets(self) -> dict[str, object]:
        """Every named field's offset, as exported."""
        return {f.name: self._export(f.start) for f in self.fields if f.name}

    def _export(self, linear: tuple[int, ...]):
        return linear if self.linear else _value(linear)

    def check(self, namespace: dict) -> None:
        """Raise unless each named field's offset is bound to its name in ``namespace`` (a module's globals)."""
        for name, offset in self.offsets().items():
            if namespace.get(name) != offset:
                raise ArgumentError(f"{self.name} layout: {name} is bound to {namespace.get(name)!r}, not {offset!r}")

    def slots(self, *counts: int) -> dict[str, range]:
        """Every named field's slots for the given counts (``n``, ...)."""
        return {f.name: f.span(*counts) for f in self.fields if f.name}
