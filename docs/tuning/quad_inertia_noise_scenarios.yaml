# Batch for the quadcopter robust law with measurement noise (escvs-tune --scenarios): the nominal
# plant without noise, then the whole inertia scaled by x0.7, x1.0, x1.3, each with uniform noise
# of std 0.5 % of J0 (seeds 1..3). No delay.
count: 4
method: grid
include_nominal: true
common_factor: true
delay_s: [0.0, 0.0]
noise_std_rel: [0.005, 0.005]
perturb:
  inertia: 0.3
