"""The ``[scene]`` table of a scenario: what the tool touches in a MuJoCo plant.

``kind = "bolt"`` (:class:`~chasles.plants.scenes.BoltScene`) or ``kind =
"plane"`` (:class:`~chasles.plants.scenes.PlaneScene`). ``point`` is relative
to the tool's start position (m, base frame), as a path's ``point`` is; the
other keys are those of the scene's class, with the same names and units.
``offset`` and ``tilt_deg`` place the true scene away from the nominal one the
path was written for: the controller is never told. Every ``[[plant]]`` of a
scenario with a scene must have ``engine = "mujoco"``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..caps import SCENARIO_MAX_DISTANCE
from ..sim.plants.scenes import SCENE_KINDS, BoltScene, PlaneScene
from .fields import Field, check_table, choice, fail, number, vector

__all__ = ["SCENE_FIELDS", "parse_scene", "placed_scene"]


def _common() -> dict:
    return {
        "kind": Field(choice(SCENE_KINDS)),
        "point": Field(vector(3, maximum=SCENARIO_MAX_DISTANCE), default=(0.0, 0.0, 0.0), doc="m, from the tool start"),
        "offset": Field(vector(3, maximum=1.0), default=(0.0, 0.0, 0.0), doc="m, true minus nominal placement"),
        "tilt_deg": Field(number(magnitude=45.0), default=0.0, doc="deg, true axis (normal) off the nominal"),
    }


def _positive(doc: str, maximum: float = 1e9) -> Field:
    return Field(number(positive=True, maximum=maximum), default=None, doc=doc)


def _nonnegative(doc: str, maximum: float = 1e9) -> Field:
    return Field(number(nonnegative=True, maximum=maximum), default=None, doc=doc)


#: The keys of ``[scene]`` for each kind.
SCENE_FIELDS = {
    "bolt": {
        **_common(),
        "axis": Field(vector(3, nonzero=True), default=(0.0, 0.0, -1.0), doc="direction the nut advances"),
        "pitch": Field(number(magnitude=0.1), doc="m/rad, signed (negative: left-hand thread)"),
        "length": _positive("m of thread to the shoulder", 1.0),
        "radial_stiffness": _positive("N/m"),
        "radial_damping": _nonnegative("N s/m"),
        "tilt_stiffness": _positive("N m/rad"),
        "tilt_damping": _nonnegative("N m s/rad"),
        "thread_stiffness": _positive("N/m"),
        "thread_damping": _nonnegative("N s/m"),
        "shoulder_stiffness": _positive("N/m"),
        "friction": _nonnegative("thread and shoulder friction coefficient", 10.0),
        "radius": _positive("m, mean thread radius", 1.0),
        "shoulder_radius": _nonnegative("m, shoulder face radius", 1.0),
        "clearance": _nonnegative("m, radial play of the thread", 1.0),
    },
    "plane": {
        **_common(),
        "normal": Field(vector(3, nonzero=True), default=(0.0, 0.0, 1.0), doc="outward normal of the surface"),
        "friction": _nonnegative("Coulomb friction coefficient", 10.0),
        "tip_radius": _positive("m, the sphere on the tool", 1.0),
        "size": _positive("m, half the side of the surface", 100.0),
        "contact_timeconst": _positive("s, MuJoCo contact solref time constant", 1.0),
    },
}


def parse_scene(table: Any, source: str) -> BoltScene | PlaneScene | None:
    """The ``[scene]`` table as a scene whose ``point`` is relative to the tool's start; None when absent.

    Parameters
    ----------
    table : dict or None
        The table as parsed from TOML.
    source : str
        The file, for messages.

    Returns
    -------
    BoltScene or PlaneScene or None

    Raises
    ------
    chasles.errors.ScenarioError
        On an unknown kind or key, or a bad value, naming ``scene.<key>``.
    """
    if table is None:
        return None
    if not isinstance(table, dict):
        fail(source, "scene", table, "a table")
    kind = table.get("kind")
    if kind not in SCENE_FIELDS:
        fail(source, "scene.kind", kind, f"one of {', '.join(SCENE_KINDS)}")
    v = check_table(table, SCENE_FIELDS[kind], "scene", source)
    v.pop("kind")
    given = {k: x for k, x in v.items() if x is not None}
    if kind == "bolt" and given["pitch"] == 0:
        fail(source, "scene.pitch", 0, "a nonzero number of m/rad")
    if kind == "bolt" and not math.isfinite(given["pitch"]):
        fail(source, "scene.pitch", given["pitch"], "a finite number")
    return (BoltScene if kind == "bolt" else PlaneScene)(**given)


def placed_scene(scene: BoltScene | PlaneScene, start_position: ArrayLike) -> BoltScene | PlaneScene:
    """The scene with ``point`` made absolute from the tool's start position.

    Parameters
    ----------
    scene : BoltScene or PlaneScene
        With ``point`` relative to the tool's start, m.
    start_position : array_like, shape (3,)
        The tool point at the run's start, m, base frame.

    Returns
    -------
    BoltScene or PlaneScene
        A copy with ``point`` in the base frame.
    """
    point = np.asarray(start_position, dtype=float) + np.asarray(scene.point, dtype=float)
    return replace(scene, point=tuple(float(x) for x in point))
