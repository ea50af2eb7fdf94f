# Search space of a fourth region tuning of the quadcopter (issue 17, 2026-12-24): around
# config/quad_robust.yaml with yaw on the base dither frequency
# (docs/tuning/quad_robust_channels210.yaml laid over it). A is a factor of the config's A.
#   escvs-tune config/quad_robust.yaml docs/tuning/quad_robust_channels210.yaml --out DIR \
#     --space docs/tuning/quad_robust_region4_space.yaml --scenarios docs/tuning/quad_region40_scenarios.yaml \
#     --n-scenarios 60 --objective settle --quantile 0.95 --duration 60 --prune-factor 1e6 --timeout 2700 \
#     --trials 400 --jobs 1 --seed 41
# (70 trials before it was stopped; trial 58 is docs/tuning/quad_robust_t58.yaml)
params:
  k:            {low: 0.035, high: 0.09, log: true}
  bounded_ref:  {low: 0.2, high: 0.6, log: true}
  omega:        {low: 38.0, high: 60.0, log: true}
  A:            {low: 0.8, high: 1.4, log: true}
  kp:           {low: 6.0, high: 16.0, log: true}
  lpf_cutoff:   {low: 10.0, high: 30.0, log: true}
  leak:         {low: 0.1, high: 0.4, log: true}
  delay_comp_s: {low: 0.0, high: 0.01}
