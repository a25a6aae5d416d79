"""An energy tank: the passivity guard of the contact laws.

A contact law's command splits into a *passive* part (a spring and a damper on
the path's pose error, which can only return the energy stored in the spring)
and a *non-passive* part (force tracking, the shaping of the task inertia),
which can inject energy the controller never stored. The tank keeps the books:

- it is filled by the power the damper dissipates, ``P_in = u' D u >= 0`` (W),
  ``u`` the tool's twist relative to the path's and ``D`` the damping on that
  twist (spatial form);
- it pays for the power the non-passive wrench delivers to the arm,
  ``P_out = w_np . V`` (W, a wrench paired with the tool's spatial twist);
  a negative ``P_out`` (the non-passive part brakes the arm) refills it;
- it lends that energy at a bounded rate: the non-passive part may draw at most
  ``P_max = P_in + E / tau`` (``tau`` the tank's ``time_constant``, at least
  the control period), so when it would draw more it is scaled by
  ``s = P_max / P_out``. The energy then never goes negative (each period it
  falls at most by the fraction ``dt / tau``), the law never injects energy it
  has not stored, and ``s`` is continuous: 1 whenever ``P_out <= P_max``, in
  particular when the non-passive part does no work (a set force held at
  rest), however little energy is left;
- it holds at most ``capacity`` (what is dissipated beyond is lost, as in a
  real damper: a full tank cannot fund a long burst later).

The update is the discrete tank of a sampled law: at each ``torque`` call at
time ``t`` the interval ``dt`` since the previous call is charged with the
powers at the current state and command (forward Euler, ``dt = 0`` on the
first call and whenever time does not advance). It is an account of the
controller's energy over its control period, not the physics' energy: its
guarantee is the one above (``E >= 0`` and ``s`` in ``[0, 1]`` at every call). An empty tank lends
nothing: a law whose non-passive part must start the motion (a set force carrying the tool onto a
surface from rest) needs some initial energy.
"""

from __future__ import annotations

import numpy as np

from ..errors import ArgumentError
from ._checks import check_gain

__all__ = ["EnergyTank"]


class EnergyTank:
    """The energy account of a contact law (module docstring).

    Parameters
    ----------
    energy : float
        Initial energy, J, non-negative (default 1 J).
    capacity : float
        Largest energy, J, at least ``energy`` (default 5 J).
    time_constant : float
        ``tau``, s: the non-passive part draws at most ``P_in + E / tau``
        (default 0.05 s; positive).

    Attributes
    ----------
    energy : float
        The energy now, J.
    scale : float
        The factor applied to the non-passive part at the last call, in [0, 1].
    times, energies, scales : list of float
        Each call's time (s), energy after it (J) and scale, since :meth:`reset`.
    """

    def __init__(self, energy: float = 1.0, capacity: float = 5.0, time_constant: float = 0.05) -> None:
        self.initial = check_gain(energy, "tank energy")
        self.capacity = check_gain(capacity, "tank capacity", allow_zero=False)
        self.time_constant = check_gain(time_constant, "tank time_constant", allow_zero=False)
        if self.initial > self.capacity:
            raise ArgumentError(f"tank energy must be at most its capacity {self.capacity:g} J, got {energy!r}")
        self.reset()

    def __repr__(self) -> str:
        return f"EnergyTank(energy={self.energy:g}, capacity={self.capacity:g}, time_constant={self.time_constant:g})"

    def reset(self) -> None:
        """Refill to the initial energy and forget the log, before a new run."""
        self.energy = self.initial
        self.scale = 1.0
        self._t: float | None = None
        self.times: list[float] = []
        self.energies: list[float] = []
        self.scales: list[float] = []

    def step(self, t: float, dissipated: float, delivered: float) -> float:
        """Charge the interval since the previous call and return the scale of the non-passive part.

        Parameters
        ----------
        t : float
            Time of the call, s.
        dissipated : float
            ``P_in``, the damper's dissipated power, W (negative values count as 0).
        delivered : float
            ``P_out``, the power the *unscaled* non-passive wrench delivers to the arm, W.

        Returns
        -------
        float
            ``s`` in [0, 1]: the law applies ``s w_np``.
        """
        dt = 0.0 if self._t is None or not t > self._t else float(t - self._t)
        if self._t is None or t > self._t:
            self._t = float(t)
        p_in = max(float(dissipated), 0.0)
        p_out = float(delivered)
        s = 1.0
        if p_out > 0.0:
            # at most E / tau (E / dt when the period is longer than tau): E falls by at most E dt / tau
            allowed = p_in + self.energy / max(self.time_constant, dt)
            s = min(1.0, allowed / p_out)
        self.energy = min(max(self.energy + dt * (p_in - s * p_out), 0.0), self.capacity)
        self.scale = s
        self.times.append(float(t))
        self.energies.append(self.energy)
        self.scales.append(s)
        return s

    def log(self) -> dict:
        """The calls since :meth:`reset` as arrays.

        Returns
        -------
        dict
            ``{"t": (m,) s, "energy": (m,) J, "scale": (m,)}``.
        """
        return {"t": np.array(self.times), "energy": np.array(self.energies), "scale": np.array(self.scales)}
