"""Named configurations from an SRDF next to a URDF (MoveIt's ``group_state``, as example-robot-data ships them).

example-robot-data keeps ``<robot>_description/urdf/<name>.urdf`` and
``<robot>_description/srdf/<name>.srdf``; the SRDF's ``<group_state>``
elements name reference configurations (``"default"``, ``"home"``,
``"ready"``). :func:`srdf_configurations` reads those that set every joint
of a robot's chain, as a start pose search's seeds.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from chasles.model.robot import SerialRobot

__all__ = ["srdf_configurations", "srdf_files"]


def srdf_files(urdf: str | os.PathLike[str]) -> list[Path]:
    """The SRDF files that may belong to a URDF: same stem first, in ``../srdf/`` or beside it.

    Parameters
    ----------
    urdf : str or pathlib.Path
        The URDF file.

    Returns
    -------
    list of pathlib.Path
        Existing files, the one with the URDF's stem first.
    """
    urdf = Path(urdf)
    found = []
    for folder in (urdf.parent.parent / "srdf", urdf.parent):
        if folder.is_dir():
            files = sorted(folder.glob("*.srdf"), key=lambda f: (f.stem != urdf.stem, f.name))
            found += [f for f in files if f not in found]
    return found


def srdf_configurations(urdf: str | os.PathLike[str], robot: SerialRobot) -> dict:
    """The SRDF ``group_state`` configurations that set every joint of ``robot``, by name.

    Parameters
    ----------
    urdf : str or pathlib.Path
        The URDF file ``robot`` was loaded from.
    robot : SerialRobot
        The robot (its joint names and limits).

    Returns
    -------
    dict of str to numpy.ndarray, shape (n,)
        ``"srdf:<state>"`` -> joint values, rad (m), within the limits; empty
        when there is no SRDF or no state covers the chain (an unreadable SRDF
        counts as none).
    """
    out = {}
    for path in srdf_files(urdf):
        try:
            root = ET.parse(path).getroot()
        except (ET.ParseError, OSError):
            continue
        for state in root.iter("group_state"):
            values = {}
            for joint in state.iter("joint"):
                try:
                    values[joint.get("name")] = float(joint.get("value", "").split()[0])
                except (ValueError, IndexError):
                    continue
            if not all(name in values for name in robot.joint_names):
                continue
            q = np.array([values[name] for name in robot.joint_names])
            name = f"srdf:{state.get('name', '?')}"
            if np.all(np.isfinite(q)) and robot.within_limits(q) and name not in out:
                out[name] = q
    return out
