"""The compiled layer: numba kernels and the one compiled API over them.

Everything here reads and writes plain arrays; it imports only :mod:`chasles.se3`,
:mod:`chasles.errors` and its own modules, never the robot model or a controller.

- :mod:`.api`: fk, Jacobian, dynamics, a twist law's step, RK4, each on a packed
  robot, with the input checks (``method="compiled"`` everywhere else);
- :mod:`.kernels` (recursive Newton-Euler, CRBA, ABA, kinematics),
  :mod:`.se3_kernels`, :mod:`.law_kernels` (the twist laws' step),
  :mod:`.regressor_kernels`, :mod:`.adaptive_kernels`, :mod:`.batch_kernels`;
- :mod:`.adaptive_layout`: the slots of the packed arrays the adaptive kernels read;
- :mod:`.jit_cache`: numba's on-disk cache, dropped when a compiled dependency changes.

numba is imported on the first compiled call, not by ``import chasles``.
"""
