# Search space of config/quad_robust.yaml's region tuning (issue 17): the quadcopter channels law
# (docs/tuning/quad_channels_paper/best.yaml) with the bounded update (bounded_ref = J_s) on and
# the proportional path, 3 low-pass stages and the leak always on. A is a factor of the config's A.
# A first study over narrower ranges (k <= 1, A x0.5..3, kp >= 5, omega <= 120) pushed A and kp to
# their bounds within 20 trials; these ranges contain its best sets.
#   escvs-tune config/quad_robust.yaml --out DIR --space docs/tuning/quad_robust_region_space.yaml \
#     --scenarios docs/tuning/quad_region12_scenarios.yaml --objective settle --quantile 0.9 \
#     --max-tail 0.01 --duration 60 --timeout 900 --trials 600 --jobs 1 --seed 17
params:
  k:           {low: 0.03, high: 0.6, log: true}
  bounded_ref: {low: 0.005, high: 0.2, log: true}
  omega:       {low: 30.0, high: 160.0, log: true}
  A:           {low: 1.0, high: 8.0, log: true}
  kp:          {low: 2.0, high: 30.0, log: true}
  lpf_cutoff:  {low: 3.0, high: 30.0, log: true}
  leak:        {low: 0.05, high: 2.0, log: true}
