"""Algorithms on a robot model: functions ``algo(robot, q, ...)`` that never hold state.

- :mod:`.dynamics`: mass matrix ``A``, its derivatives ``B``, Coriolis ``C``,
  gravity, friction, inverse and forward dynamics, the regressor;
- :mod:`.geometry`: Christoffel symbols, singular values, the explicit
  ``A, B, C, Gamma`` form of the paper;
- :mod:`.ik`: inverse kinematics and the joint state along a path;
- :mod:`.obstacles`: planes and spheres for the links, and their clearance rows;
- :mod:`.task`: which tool rows a law controls (tasks) and the start velocity.
"""
