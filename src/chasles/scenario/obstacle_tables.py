"""The ``[[obstacle]]`` tables of a scenario file: planes and spheres the named links must keep clear of.

::

    [[obstacle]]
    kind = "plane"                 # the half-space normal . (x - point) >= radius
    point = [0.0, 0.0, 0.75]       # m, base frame
    normal = [0.0, 0.0, -1.0]      # towards the side the links stay on (normalised)
    links = ["panda_joint4", "panda_joint5", "tool"]
    radius = 0.05                  # of each link's capsule, m (default 0)

    [[obstacle]]
    kind = "sphere"
    center = [0.5, 0.2, 0.4]       # m
    radius = 0.1                   # m
    links = ["tool", {link = "panda_joint6", point = [0.088, 0.0, 0.9]}]
    link_radius = 0.03             # m (default 0)

A link is a joint name of the robot (the link that joint moves, a capsule from its joint's point to the
next one's), a 0-based joint index, ``"tool"`` (the tool point), or an inline table ``{link = ..., point =
[x, y, z]}`` for a point on a link given where it is at home, base frame (see
:mod:`chasles.algorithms.obstacles`). Every value is checked where it is read, and a link the robot does
not have is refused naming its key (``obstacle[1].links[0]``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..algorithms.obstacles import OBSTACLE_KINDS, Plane, Sphere
from .fields import REQUIRED, Field, Invalid, _expects, check_table, choice, fail, number, vector

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = ["OBSTACLE_FIELDS", "parse_obstacles"]

_LINK_TEXT = "a joint name, a joint index >= 0, 'tool', or a table {link = ..., point = [x, y, z]}"


def _one_link(v):
    if isinstance(v, str) and v:
        return v
    if isinstance(v, int) and not isinstance(v, bool) and v >= 0:
        return v
    if isinstance(v, dict):
        if set(v) != {"link", "point"}:
            raise Invalid(_LINK_TEXT)
        link = _one_link(v["link"])
        if isinstance(link, tuple):
            raise Invalid(_LINK_TEXT)
        return (link, vector(3)(v["point"]))
    raise Invalid(_LINK_TEXT)


@_expects("a non-empty list of links, each " + _LINK_TEXT)
def _links(v):
    if not isinstance(v, list) or not v:
        raise Invalid()
    out = []
    for i, x in enumerate(v):
        try:
            out.append(_one_link(x))
        except Invalid as exc:
            raise Invalid(str(exc), key=f"[{i}]", value=x) from None
    return tuple(out)


#: The fields of each kind of ``[[obstacle]]`` table (besides ``kind``).
OBSTACLE_FIELDS = {
    "plane": {
        "point": Field(vector(3), doc="a point of the plane, m, base frame"),
        "normal": Field(vector(3, nonzero=True), doc="towards the side the links must stay on (normalised)"),
        "links": Field(_links, doc="the links kept on that side"),
        "radius": Field(number(nonnegative=True), default=0.0, doc="radius of each link's capsule, m"),
    },
    "sphere": {
        "center": Field(vector(3), doc="the centre, m, base frame"),
        "radius": Field(number(nonnegative=True), doc="the sphere's radius, m"),
        "links": Field(_links, doc="the links kept out"),
        "link_radius": Field(number(nonnegative=True), default=0.0, doc="radius of each link's capsule, m"),
    },
}


def _parse_one(table, where: str, source: str):
    if not isinstance(table, dict):
        fail(source, where, table, "a table")
    kind = Field(choice(OBSTACLE_KINDS)).check(table.get("kind", REQUIRED), f"{where}.kind", source)
    rest = {k: x for k, x in table.items() if k != "kind"}
    v = check_table(rest, OBSTACLE_FIELDS[kind], where, source)
    return Plane(**v) if kind == "plane" else Sphere(**v)


def parse_obstacles(tables: list | dict | None, source: str, model: SerialRobot) -> tuple:
    """The ``[[obstacle]]`` tables as :class:`~chasles.algorithms.obstacles.Plane` and ``Sphere`` objects.

    Parameters
    ----------
    tables : list of dict or None
        The parsed ``obstacle`` array of tables (None: none given).
    source : str
        The file, as the messages name it.
    model : SerialRobot
        The scenario's robot: each link named must be one of its own.

    Returns
    -------
    tuple
        The obstacles in the file's order (empty when there are none).

    Raises
    ------
    ScenarioError
        Naming the key (``obstacle[0].normal``, ``obstacle[1].links[2]``) and what is expected.
    """
    if tables is None:
        return ()
    if isinstance(tables, dict):
        tables = [tables]
    if not isinstance(tables, list):
        fail(source, "obstacle", tables, "one or more [[obstacle]] tables")
    out = tuple(_parse_one(t, f"obstacle[{i}]", source) for i, t in enumerate(tables))
    names = ", ".join(repr(x) for x in model.joint_names)
    for k, ob in enumerate(out):
        for j, entry in enumerate(ob.links):
            link = entry[0] if isinstance(entry, tuple) else entry
            known = (link == "tool" or link in model.joint_names) if isinstance(link, str) else link < model.n
            if not known:
                expected = f"a link of {model.name!r}: one of {names}, 'tool' or an index 0-{model.n - 1}"
                fail(source, f"obstacle[{k}].links[{j}]", link, expected)
    return out
