"""Simulation: the closed loop, batches of it, and what a run is judged by.

- :mod:`.closed_loop`: :func:`~.closed_loop.simulate` under a zero-order hold,
  :class:`~.closed_loop.SimulationResult`;
- :mod:`.batch`: :func:`~.batch.simulate_batch`, many runs of compiled laws at once;
- :mod:`.law_timing`: :func:`~.law_timing.time_optimal_closed_loop`, the fastest timing along the
  joint path a law takes in closed loop;
- :mod:`.metrics`: errors against the desired motion, torques, ``summary``;
- :mod:`.verdict`: tolerances to a status (``ok``, ``off_path``, ``saturated``, ...);
- :mod:`.plants`: chasles' own rigid-body plant and MuJoCo.

The simulator never knows which law it runs.
"""
