# crowdbridge scenario: the London Millennium Bridge (first lateral mode of
# the south span) and a crowd of Strogatz et al. (2005) phase oscillators.
# A ROS 2 parameter YAML; every value in SI. See the README, "Scenarios".
/**:
  ros__parameters:
    duration: 60.0          # s of simulated time
    seed: 1                 # the crowd's random seed
    coupling_step: 0.01     # s, h of the lockstep coupling
/bridge:
  ros__parameters:
    mass: 1.13e5            # kg, modal mass
    damping: 1.1e4          # N s/m, modal damping (0.75 % of critical)
    stiffness: 4.73e6       # N/m, modal stiffness (1.03 Hz)
    damping_scale: 1.0      # "0.4x damping" multiplies damping
    stiffness_scale: 1.0
    initial_displacement: 0.0   # m
    loss_timeout: 10.0      # wall-clock s before a silent walker is lost
/crowd:
  ros__parameters:
    model: oscillator
    pedestrians: 200
    per_process: 1000       # walker nodes per host process
    walkers:                # a number, or {distribution: normal|uniform, ...}
      mass: 70.0                        # kg
      lateral_frequency: {distribution: normal, mean: deck, std: 0.63}   # rad/s
      initial_phase: {distribution: uniform, low: 0.0, high: 6.283185307179586}
      force_amplitude: 30.0             # N, G
      coupling: 16.0                    # 1/(m s), C
      phase_lag: 1.5707963267948966     # rad, alpha = pi/2
