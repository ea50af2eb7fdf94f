# Search space for the quadcopter robust law (escvs-tune --space): the paper's gains and the
# robust options of escvs_ros/core/law/. A is a factor of the starting config's A.
params:
  k:          {low: 0.2, high: 10.0, log: true}
  omega:      {low: 20.0, high: 200.0, log: true}
  A:          {low: 0.3, high: 3.0, log: true}
  e:          {low: -2.0, high: 16.0, zero_below: 0.001}
  kp:         {low: 1.0, high: 60.0, log: true}
  lpf_cutoff: {low: 0.2, high: 8.0, log: true}
  lpf_stages: {choices: [1, 2, 3, 4]}
  leak:       {low: 0.001, high: 0.5, log: true, "off": 0.0}
