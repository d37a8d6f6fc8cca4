# The Strogatz onset experiment: fixed crowds of phase oscillators on the
# Millennium Bridge, long enough (600 s) for the deck to reach its steady
# state. Walker frequencies are the crowd's quantiles of N(Omega_0, 0.63 rad/s)
# (stratified sampling), so a finite crowd represents the distribution the
# analytic N_c assumes. Used by `crowdbridge sweep` for the README figure.
/**:
  ros__parameters:
    duration: 600.0
    seed: 1
/crowd:
  ros__parameters:
    model: oscillator
    pedestrians: 150
    walkers:
      lateral_frequency: {distribution: normal_quantiles, mean: deck, std: 0.63}
