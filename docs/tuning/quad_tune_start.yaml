# Start point of the wide escvs-tune study of the quadcopter robust law (its trial 0): the
# paper's plant values, the robust law with the best set of a first 60 s study over per-element
# inertia draws (k 1.18, omega 77.5, A x2.67, e 0.85, kp 10.8, 3 stages at 1.25 rad/s).
# Not a recommended config: see README "Tuning the quadcopter robust config".
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [0.00177928, 0.0026689, 0.00174506]
    k: 1.1842
    omega: 77.4595
    e: 0.847
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    kp: 10.8202
    lpf_stages: 3
    lpf_cutoff: 1.2505
quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]
    k_r: [0.1, 0.1, 0.15]
    euler0: [0.1745, 0.2618, 0.2094]
    euler_desired: [0.0, 0.0, 0.0]
    omega0: [0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 200.0
