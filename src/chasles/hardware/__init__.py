"""Real robots: run chasles' controllers on an arm instead of a simulated plant.

:mod:`chasles.hardware.franka` drives Franka arms (FR3, Panda) through Franka's
own Python bindings, ``pylibfranka`` (the ``franka`` extra:
``pip install "chasles[franka]"``). Nothing here is imported by
``import chasles``.
"""

from __future__ import annotations

__all__: list[str] = []
