# Stage 3 search space of the satellite_robust region tuning (issue 17; docs/tuning/satellite_robust_region/README.md).
# A is a factor of the stage's start config's A.
params:
  k:           {low: 4.0, high: 25.0, log: true}
  omega:       {low: 10.0, high: 30.0, log: true}
  A:           {low: 0.4, high: 2.5, log: true}
  e:           {low: 0.5, high: 5.0, log: true}
  lpf_cutoff:  {low: 0.35, high: 1.5, log: true}
  leak:        {low: 1.5, high: 10.0, log: true}
  gain_ref:    {low: 0.005, high: 0.3, log: true, "off": 0.0}
  gain_power:  {low: 0.5, high: 1.3}
  bounded_ref: {low: 0.005, high: 0.1, log: true, "off": 0.0}
