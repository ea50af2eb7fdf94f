# Batch for the quadcopter robust law (escvs-tune --scenarios): the nominal plant, then the whole
# inertia diag(Ixx, Iyy, Izz) scaled by x0.7, x0.9, x1.1, x1.3 (one factor for the three; the
# controller keeps the nominal B = diag(I)), each with a 3 ms measurement delay: a stand-in for
# the latency of the real-time loop over DDS, which a delay-free batch ignores (a set tuned
# without it reached the Euler singularity within 0.9 s in real time; with 5 ms the best
# worst-case settling found was 18 s). No noise.
count: 5
method: grid
include_nominal: true
common_factor: true
delay_s: [0.003, 0.003]
noise_std_rel: [0.0, 0.0]
perturb:
  inertia: 0.3
