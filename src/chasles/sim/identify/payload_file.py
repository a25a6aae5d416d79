"""``payload.json``: an identified payload written for people, the models and the Franka.

Keys: ``mass`` kg, ``com`` m, ``inertia`` 3x3 kg m^2 about the centre of mass, all in the tool frame
(``frame``); ``mass_std``, ``com_std``, ``inertia_std``; ``inertia_identified``;
``condition_number``; ``residual_rms`` N m per joint; ``franka_set_load``: the three arguments of
libfranka's ``setLoad`` (``mass``, ``F_x_Cload``, ``load_inertia`` column-major, 9 numbers).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ...errors import ArgumentError
from .estimate import PayloadEstimate

__all__ = ["FORMAT", "Payload", "load", "save", "to_record"]

#: The ``format`` key of the file.
FORMAT = "chasles.payload/1"


class Payload:
    """A payload read from ``payload.json``: what :func:`chasles.models.with_payload` takes.

    Parameters
    ----------
    record : dict
        The file's keys; ``mass`` and ``com`` are required.

    Attributes
    ----------
    mass : float
        kg.
    com : numpy.ndarray, shape (3,)
        Tool frame, m.
    inertia : numpy.ndarray, shape (3, 3)
        About the centre of mass, kg m^2; zero where the file says the
        inertia was not identified (a point mass).
    record : dict
        Every key of the file.
    """

    def __init__(self, record: dict) -> None:
        self.record = record
        self.mass = float(record["mass"])
        self.com = np.asarray(record["com"], dtype=float)
        identified = bool(record.get("inertia_identified", True))
        inertia = record.get("inertia")
        self.inertia = np.asarray(inertia, dtype=float) if identified and inertia is not None else np.zeros((3, 3))

    def __repr__(self) -> str:
        return f"Payload(mass={self.mass:.6g}, com={np.round(self.com, 6).tolist()})"


def to_record(estimate: PayloadEstimate) -> dict:
    """The keys of ``payload.json`` for ``estimate`` (JSON-ready: lists and floats).

    Parameters
    ----------
    estimate : PayloadEstimate
        From :func:`chasles.identify.payload`.

    Returns
    -------
    dict
        What :func:`save` writes.
    """
    if not isinstance(estimate, PayloadEstimate):
        raise ArgumentError(f"estimate must be a PayloadEstimate, got {type(estimate).__name__}")

    def listed(x):
        return np.asarray(x, dtype=float).tolist()

    record = {
        "format": FORMAT,
        "frame": estimate.details.get("frame", "tool"),
        "robot": estimate.details.get("robot", ""),
        "mass": float(estimate.mass),
        "com": listed(estimate.com),
        "inertia": listed(estimate.inertia) if estimate.inertia_identified else None,
        "inertia_identified": bool(estimate.inertia_identified),
        "mass_std": float(estimate.mass_std),
        "com_std": listed(estimate.com_std),
        "inertia_std": listed(estimate.inertia_std),
        "condition_number": float(estimate.condition_number),
        "residual_rms": listed(estimate.residual_rms),
        "pseudo_inertia_eigenvalues": listed(estimate.pseudo_inertia_eigenvalues),
        "method": estimate.details.get("method", ""),
        "bandwidth": estimate.details.get("bandwidth"),
        "franka_set_load": estimate.franka_set_load(),
    }
    if estimate.friction is not None:
        record["friction"] = {k: listed(v) for k, v in estimate.friction.items()}
    return record


def save(estimate: PayloadEstimate, path: str | os.PathLike[str]) -> Path:
    """Write ``estimate`` as JSON.

    Parameters
    ----------
    estimate : PayloadEstimate
        From :func:`chasles.identify.payload`.
    path : str or pathlib.Path
        The file (conventionally ``payload.json``); its directory must exist.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    record = to_record(estimate)
    path = Path(path)
    path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    return path


def load(path: str | os.PathLike[str]) -> Payload:
    """Read a ``payload.json`` written by :func:`save`.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    Payload
        ``with_payload(robot, load(path))`` adds it to a model.

    Raises
    ------
    chasles.errors.ArgumentError
        If the file is missing, not JSON, or lacks ``mass`` or ``com``, or
        they are not finite (the message names the file).
    """
    path = Path(path)
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ArgumentError(f"cannot read the payload file {str(path)!r}: {exc}") from None
    if not isinstance(record, dict) or "mass" not in record or "com" not in record:
        raise ArgumentError(f"{str(path)!r} is not a payload file: it needs 'mass' (kg) and 'com' (m, tool frame)")
    try:
        out = Payload(record)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{str(path)!r}: bad mass, com or inertia ({exc})") from None
    if not (np.isfinite(out.mass) and out.com.shape == (3,) and np.all(np.isfinite(out.com))):
        raise ArgumentError(f"{str(path)!r}: mass must be a finite number and com 3 finite numbers")
    if out.inertia.shape != (3, 3) or not np.all(np.isfinite(out.inertia)):
        raise ArgumentError(f"{str(path)!r}: inertia must be 3x3 finite numbers, kg m^2")
    return out
