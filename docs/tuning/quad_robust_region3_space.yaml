# Search space of config/quad_robust.yaml's third region tuning (issue 17): around the second
# study's set (k 0.111, bounded_ref 0.138, omega 49.2, kp 8.6, lpf_cutoff 29.9, leak 0.18), with the
# delayed demodulation carrier (delay_comp_s) added: the lost runs carry the region's longer delays.
# A is a factor of the config's A.
#   escvs-tune config/quad_robust.yaml --out DIR --space docs/tuning/quad_robust_region3_space.yaml \
#     --scenarios docs/tuning/quad_region40_scenarios.yaml --objective settle --quantile 0.95 \
#     --duration 60 --prune-factor 1e6 --timeout 2400 --trials 400 --jobs 1 --seed 31
params:
  k:            {low: 0.05, high: 0.3, log: true}
  bounded_ref:  {low: 0.05, high: 0.4, log: true}
  omega:        {low: 36.0, high: 70.0, log: true}
  A:            {low: 0.75, high: 1.5, log: true}
  kp:           {low: 4.0, high: 16.0, log: true}
  lpf_cutoff:   {low: 12.0, high: 50.0, log: true}
  leak:         {low: 0.06, high: 0.5, log: true}
  delay_comp_s: {low: 0.0, high: 0.012}
