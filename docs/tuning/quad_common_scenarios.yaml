# Batch for the quadcopter (escvs-tune --scenarios): the default batch (8 runs, Latin hypercube,
# delay 0-20 ms, noise std 0-0.1 % of J0, inertia and drag k_r +-30 %), with one factor for the
# three elements of each (the body scaled as a whole) instead of one per element. A scalar
# estimate uhat cannot follow a change of the direction of C relative to the inverse inertia
# (per-element factors): with those the tail floors at 1.8-4.2 % of J0 without any delay or noise.
count: 8
method: lhs
seed: 0
include_nominal: true
common_factor: true
delay_s: [0.0, 0.02]
noise_std_rel: [0.0, 0.001]
perturb:
  inertia: 0.3
  k_r: 0.3
