# escvs-tune: trial 90 of study 'escvs-satellite_channels-tail' (sqlite:///DIR/study.db),
#   objective 'tail' = 0.0119541 (quantile 1 over 8 scenarios, 200 s runs),
#   constraints: wheel_speed_peak; from config/satellite_channels.yaml; 200 trials.
#   written by: escvs-tune config/satellite_channels.yaml --out DIR --trials 200 --max-wheel-speed 600 --jobs 2 --space docs/tuning/satellite_channels_space.yaml --seed 21 --no-progress --report-only
#   tuned: k = 0.583143404082331, omega = 42.20728787023569, A = [0.00993643612864097, 0.014903531359317627, 0.013234358945366155, -1.9791867830120158, -0.5961396503246424, -0.7869042742666056], e = 2.8345315635592985, kp = 0.0, lpf_cutoff = 0.27758335744293616, lpf_stages = 3, leak = 0.4036571580650502
#   rerun one scenario: escvs-sim best.yaml scenarios/sNN.yaml --out DIR
escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [0.00993643612864097, 0.014903531359317627, 0.013234358945366155, -1.9791867830120158,
      -0.5961396503246424, -0.7869042742666056]
    k: 0.583143404082331
    omega: 42.20728787023569
    e: 2.8345315635592985
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z, none, none, none]
    input_scale: [1.0, 2.0, 3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    frame_id: base_link
    leak: 0.4036571580650502
    channels: [0, 1, 2, 0, 1, 2]
    channel_ratios: [1.0, 1.21, 1.4641]
    kp: 0.0
    lpf_cutoff: 0.27758335744293616
    lpf_stages: 3
satellite_sim:
  ros__parameters:
    inertia: [1.0, 2.0, 3.0]
    wheel_inertia: [0.005, 0.005, 0.005]
    damping: [0.2, 0.4, 0.6]
    q0: [0.57, 0.57, 0.57, 0.159]
    q_desired: [0.0, 0.0, 0.0, 1.0]
    omega0: [0.01, 0.01, 0.01]
    wheel_speed0: [0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 200.0
