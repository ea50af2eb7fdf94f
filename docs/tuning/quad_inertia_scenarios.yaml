# Batch for the quadcopter robust law (escvs-tune --scenarios): the nominal plant, then the whole
# inertia diag(Ixx, Iyy, Izz) scaled by x0.7, x0.85, x1.0, x1.15, x1.3 (one factor for the three,
# as in the README's inertia rows); the controller keeps the nominal B = diag(I). No delay, no noise.
count: 6
method: grid
include_nominal: true
common_factor: true
delay_s: [0.0, 0.0]
noise_std_rel: [0.0, 0.0]
perturb:
  inertia: 0.3
