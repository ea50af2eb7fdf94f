# Second stage of the satellite study (escvs-tune config/satellite_robust.yaml --space): the space
# of satellite_hpf_space.yaml narrowed around that study's best sets (trial 194: k 0.56,
# omega 35, A x53, e 3.4, kp off, leak 0.23; worst J_tail 5.9 %). Not an analysis result: a
# refinement, reported as such in the README. A is a factor of the config's A.
params:
  k:          {low: 0.2, high: 1.0, log: true}
  omega:      {low: 25.0, high: 60.0, log: true}
  A:          {low: 20.0, high: 80.0, log: true}
  e:          {low: 1.5, high: 6.0, log: true}
  kp:         {low: 1.0, high: 10.0, log: true, "off": 0.0}
  lpf_cutoff: {low: 0.2, high: 1.0, log: true}
  lpf_stages: {choices: [2, 3]}
  leak:       {low: 0.08, high: 0.5, log: true}
