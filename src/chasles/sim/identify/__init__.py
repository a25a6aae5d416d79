"""Payload identification: an optimised excitation, a physically consistent estimate, ``payload.json``.

- :func:`excitation` (:mod:`.fourier`): a finite Fourier series joint trajectory, at rest at ``q0``
  at both ends, inside the limits, minimising the payload regressor's condition number;
- :class:`ExcitationTracker`, :func:`run_excitation` (:mod:`.tracking`): tracking it on a plant;
- :func:`payload` (:mod:`.estimate`): the weighted least-squares payload of a run, with the
  pseudo-inertia kept positive semi-definite (:mod:`.consistent`), standard deviations and the
  condition number;
- :func:`save`, :func:`load` (:mod:`.payload_file`): ``payload.json``, which
  :func:`chasles.models.with_payload` takes.

Also importable as ``chasles.identify``.
"""

from __future__ import annotations

from .consistent import consistent_least_squares, parameters_from_pseudo_inertia, pseudo_inertia
from .estimate import FRICTION_OPTIONS, METHODS, PayloadEstimate, payload, payload_from_parameters, torque_fit
from .fourier import Excitation, excitation
from .payload_file import FORMAT, Payload, load, save, to_record
from .tracking import ExcitationTracker, run_excitation

__all__ = [
    "FORMAT",
    "FRICTION_OPTIONS",
    "METHODS",
    "Excitation",
    "ExcitationTracker",
    "Payload",
    "PayloadEstimate",
    "consistent_least_squares",
    "excitation",
    "load",
    "parameters_from_pseudo_inertia",
    "payload",
    "payload_from_parameters",
    "pseudo_inertia",
    "run_excitation",
    "save",
    "to_record",
    "torque_fit",
]
