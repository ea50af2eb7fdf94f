# Search space for the unicycle's robust law over its verification region
# (escvs-tune config/unicycle_robust.yaml --space docs/tuning/unicycle_robust_space.yaml,
# scenarios = draws of config/regions/unicycle.yaml). Around the hand-found set in
# config/unicycle_robust.yaml's header: the noise (std up to 0.1 % of J0) asks for a large
# dither A with a small k (the noise's drive of uhat ~ k omega sigma, the descent ~ k A c),
# a leak to hold uhat's random walk, and omega low enough for the 20 ms delay.
# A is a factor of the config's A; bias and demod_phase stay as they are.
params:
  k:          {low: 0.1, high: 0.6, log: true}
  omega:      {low: 15.0, high: 50.0, log: true}
  A:          {low: 0.5, high: 2.0, log: true}
  leak:       {low: 0.1, high: 1.5, log: true}
  gain_ref:   {low: 5.0, high: 100.0, log: true, "off": 0.0}
