# escvs-tune: trial 234 of study 'escvs-quad_channels-t1pct' (sqlite:///DIR/study.db),
#   objective 't1pct' = 3.174 (quantile 1 over 8 scenarios, 60 s runs),
#   constraints: tail; from config/quad_channels.yaml; 300 trials.
#   written by: escvs-tune config/quad_channels.yaml --out DIR --trials 300 --duration 60 --objective t1pct --max-tail 0.01 --jobs 2 --space docs/tuning/quad_channels_space.yaml --seed 31 --no-progress --report-only
#   tuned: k = 0.19330633954060442, omega = 35.37592720335723, A = [0.17797627781206773, 0.26696308190269213, 0.17455381110207524], e = 0.0, kp = 15.72665443152121, lpf_cutoff = 8.946184258617917, lpf_stages = 3, leak = 0.2860631149503845
#   rerun one scenario: escvs-sim best.yaml scenarios/sNN.yaml --out DIR
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [0.17797627781206773, 0.26696308190269213, 0.17455381110207524]
    k: 0.19330633954060442
    omega: 35.37592720335723
    e: 0.0
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    kp: 15.72665443152121
    lpf_stages: 3
    lpf_cutoff: 8.946184258617917
    channels: [0, 1, 2]
    channel_ratios: [1.0, 1.18, 1.73]
    leak: 0.2860631149503845
quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]
    k_r: [0.1, 0.1, 0.15]
    euler0: [0.1745, 0.2618, 0.2094]
    euler_desired: [0.0, 0.0, 0.0]
    omega0: [0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 200.0
