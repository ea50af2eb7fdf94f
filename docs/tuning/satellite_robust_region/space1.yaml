# Stage 1 search space of the satellite_robust region tuning (issue 17; docs/tuning/satellite_robust_region/README.md).
# A is a factor of the stage's start config's A.
params:
  k:           {low: 1.2, high: 8.0, log: true}
  omega:       {low: 14.0, high: 45.0, log: true}
  A:           {low: 0.5, high: 2.5, log: true}
  e:           {low: 0.4, high: 4.0, log: true}
  lpf_cutoff:  {low: 0.2, high: 1.0, log: true}
  leak:        {low: 0.3, high: 3.0, log: true}
  gain_ref:    {low: 0.05, high: 2.0, log: true, "off": 0.0}
  bounded_ref: {low: 0.003, high: 0.1, log: true, "off": 0.0}
