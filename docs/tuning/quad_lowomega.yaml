# Quadcopter robust law, best set with omega <= 30 rad/s over inertia x0.7..x1.3 (escvs-tune,
# objective settle, --max-tail 1e-3). Offline: worst tail 5.7e-4 J0, worst first 1 % crossing
# 3.9 s, but J re-rises and stays below 1 % only from 30 s; in real time over DDS it crossed 1 %
# at 3.6 s and then reached the Euler singularity at 12.9 s. Kept as evidence, not to use.
# See README "Tuning the quadcopter robust config".
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [0.00194468, 0.002917, 0.00190728]
    k: 0.817
    omega: 27.235
    e: 2.662
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    kp: 47.78
    lpf_stages: 3
    lpf_cutoff: 0.857
quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]
    k_r: [0.1, 0.1, 0.15]
    euler0: [0.1745, 0.2618, 0.2094]
    euler_desired: [0.0, 0.0, 0.0]
    omega0: [0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 200.0
