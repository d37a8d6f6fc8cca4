"""Energy-optimal gaits of a 3D inverted-pendulum biped on moving ground.

Joshi & Srinivasan, "Walking on a moving surface" (Proc. R. Soc. A), as
restated in ``docs/model.md``.  Pure numpy/CasADi, no ROS:

- :mod:`.units` -- non-dimensionalisation to and from SI;
- :mod:`.biped` -- stance dynamics with a moving foot, heel-strike and
  push-off impulses and their work (CasADi functions, usable numerically);
- :mod:`.cost` -- the four metabolic cost terms;
- :mod:`.ip_problem` -- the periodic IP-gait optimal control problem on
  fixed ground, a shaken treadmill and a shaky bridge;
- :mod:`.gaitfile` -- saving and loading optimal gaits;
- :mod:`.continuation` -- parameter sweeps, forward and backward.
"""
