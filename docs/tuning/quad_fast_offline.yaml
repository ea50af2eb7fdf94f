# Quadcopter robust law, best OFFLINE set over inertia x0.7..x1.3 (escvs-tune, wide space:
# omega up to 200 rad/s). Offline it settles below 1 % of J0 by 2.6 s at x0.7, x1 and x1.3 with
# a 60 s tail <= 1.4e-4 J0; in real time over DDS it reached the Euler singularity at 0.86 s,
# and with noise at 0.5 % of J0 its tail is 0.54 J0. Kept as evidence, not as a config to use.
# See README "Tuning the quadcopter robust config".
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [0.00455886, 0.00683826, 0.00447119]
    k: 0.7605
    omega: 185.339
    e: 0.0
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    kp: 51.5325
    lpf_stages: 3
    lpf_cutoff: 7.457
quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]
    k_r: [0.1, 0.1, 0.15]
    euler0: [0.1745, 0.2618, 0.2094]
    euler_desired: [0.0, 0.0, 0.0]
    omega0: [0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 200.0
