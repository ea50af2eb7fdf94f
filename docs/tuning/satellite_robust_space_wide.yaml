# Wide search space for the satellite robust law (escvs-tune config/satellite_robust.yaml --space):
# the check that the narrowed space (satellite_robust_space.yaml) was not what limited the worst
# case. Every option can be off; A (a factor of the config's A) up to x30, omega up to 300 rad/s.
params:
  k:           {low: 0.03, high: 10.0, log: true}
  omega:       {low: 20.0, high: 300.0, log: true}
  A:           {low: 0.3, high: 30.0, log: true}
  e:           {low: -8.0, high: 30.0, zero_below: 0.001}
  kp:          {low: 0.1, high: 50.0, log: true, "off": 0.0}
  lpf_cutoff:  {low: 0.1, high: 8.0, log: true}
  lpf_stages:  {choices: [2, 3, 4]}
  leak:        {low: 0.001, high: 1.0, log: true, "off": 0.0}
  demod_phase: {low: -1.5, high: 1.5, "off": 0.0}
