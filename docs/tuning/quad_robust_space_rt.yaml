# Search space for the quadcopter robust law (escvs-tune --space), with the dither frequency kept
# at most 30 rad/s: on this loaded machine the real-time loop over DDS achieved 600-650 of the
# 1000 steps per second, and sets with omega = 77-185 rad/s reached the Euler singularity in real
# time although they converged offline. A is a factor of the starting config's A.
params:
  k:          {low: 0.5, high: 20.0, log: true}
  omega:      {low: 12.0, high: 30.0, log: true}
  A:          {low: 0.3, high: 4.0, log: true}
  e:          {low: -2.0, high: 16.0, zero_below: 0.001}
  kp:         {low: 1.0, high: 60.0, log: true}
  lpf_cutoff: {low: 0.2, high: 5.0, log: true}
  lpf_stages: {choices: [1, 2, 3, 4]}
  leak:       {low: 0.001, high: 0.5, log: true, "off": 0.0}
