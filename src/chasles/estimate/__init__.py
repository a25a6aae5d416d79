"""Estimates of what the arm feels: the external joint torques and wrench from the joint torques alone.

:class:`MomentumObserver` is the generalised-momentum observer (De Luca & Mattone 2005; Haddadin et al.
2017): a residual ``r`` that follows the external joint torque through a first-order lag of bandwidth
``gain``, and the tool wrench that explains it. :func:`observed` wraps a law that has
``observe_wrench(w)`` so that it is fed the observer's wrench instead of a sensor's.

This layer sits between ``algorithms`` (the dynamics it needs) and ``motion``/``control``: it holds state
but knows no law and no plant.
"""

from .momentum import SINGULAR_THRESHOLD, MomentumObserver, ObservedLaw, coriolis_transpose_rate, observed

__all__ = ["SINGULAR_THRESHOLD", "MomentumObserver", "ObservedLaw", "coriolis_transpose_rate", "observed"]
