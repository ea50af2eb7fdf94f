# Quadcopter robust law, best set over inertia x0.7, x1, x1.3 with uniform noise of std 0.5 % of J0
# (escvs-tune, docs/tuning/quad_inertia_noise_scenarios.yaml, omega <= 30 rad/s, objective tail).
# With the noise its tail max is 1.3e-3 J0 (target 5 %); without noise it settles monotonically
# but slowly: below 1 % of J0 only at 22-26 s (target 3 s), after J first rises to 2-4 J0.
# Kept as evidence of the trade-off, not to use. See README "Tuning the quadcopter robust config".
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [0.00259181, 0.0038877, 0.00254197]
    k: 0.6669
    omega: 25.7328
    e: 4.5214
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    kp: 15.7132
    lpf_stages: 4
    lpf_cutoff: 1.285
    leak: 0.1691
quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]
    k_r: [0.1, 0.1, 0.15]
    euler0: [0.1745, 0.2618, 0.2094]
    euler_desired: [0.0, 0.0, 0.0]
    omega0: [0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 200.0
