# A crowd that builds up, as on the Millennium Bridge's opening day and in
# Strogatz et al.'s figure: 100 walkers, then 10 more every 40 s up to 250.
/**:
  ros__parameters:
    duration: 640.0
    seed: 1
/crowd:
  ros__parameters:
    model: oscillator
    pedestrians: 250
    arrival: {initial: 100, batch: 10, interval: 40.0}
