# Energy-optimal biped walkers (Joshi & Srinivasan's inverted-pendulum model)
# on the Millennium Bridge: each walker replays the planar optimum for its
# own body from its own phase, with step-to-step feedback. The default of
# `crowdbridge run --model biped`. SI units.
/**:
  ros__parameters:
    duration: 60.0
    seed: 1
/crowd:
  ros__parameters:
    model: biped
    pedestrians: 100
    walkers:
      mass: {distribution: normal, mean: 75.0, std: 10.0}          # kg
      leg_length: {distribution: normal, mean: 0.95, std: 0.07}    # m
      initial_phase: {distribution: uniform, low: 0.0, high: 6.283185307179586}
      gait: planar            # a library gait or a gait file
      gait_mode: replay       # or synchronised
