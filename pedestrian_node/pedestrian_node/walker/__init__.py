"""The energy-optimal biped walker: replaying an optimal gait on the deck it feels.

Pure physics, no ROS, non-dimensional (each walker in its own units):

- :mod:`.cycle` -- a periodic optimal gait as one canonical step, and the
  mirrored coordinates a walker is compared with it in;
- :mod:`.design` -- the step-to-step map of the gait's own design model and
  the feedback gains designed on it (discrete LQR);
- :mod:`.crowd` -- many walkers advanced together over coupling steps: stance,
  push-off, foot placement and heel-strike at their exact time, the leg
  constraint against the deck they receive, realised cost, falls.

:class:`pedestrian_node.models.biped.BipedCrowd` carries them at the SI
boundary of the co-simulation.
"""
