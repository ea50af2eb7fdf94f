# Stage 2 search space of the satellite_robust region tuning (issue 17; docs/tuning/satellite_robust_region/README.md).
# A is a factor of the stage's start config's A.
params:
  k:           {low: 2.0, high: 8.0, log: true}
  omega:       {low: 15.0, high: 40.0, log: true}
  A:           {low: 0.5, high: 2.0, log: true}
  e:           {low: 0.25, high: 1.5, log: true}
  lpf_cutoff:  {low: 0.4, high: 1.5, log: true}
  leak:        {low: 0.8, high: 3.5, log: true}
  gain_ref:    {low: 0.03, high: 0.5, log: true, "off": 0.0}
  gain_power:  {low: 0.5, high: 1.5}
  bounded_ref: {low: 0.02, high: 0.15, log: true, "off": 0.0}
