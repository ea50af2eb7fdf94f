# escvs-tune: trial 268 of study 'escvs-quad-t1pct' (sqlite:///DIR/study.db),
#   objective 't1pct' = 3.034 (quantile 1 over 8 scenarios, 60 s runs),
#   constraints: tail; from config/quad.yaml, docs/tuning/quad_channels_overlay.yaml; 300 trials.
#   written by: escvs-tune config/quad.yaml docs/tuning/quad_channels_overlay.yaml --out DIR --trials 300 --duration 60 --objective t1pct --max-tail 0.01 --jobs 2 --space docs/tuning/quad_channels_on_space.yaml --seed 41 --no-progress
#   tuned: k = 0.1615910077493232, omega = 36.87349331952042, A = [0.16465899080734306, 0.24698725127475826, 0.16149261424600067], e = 0.0, kp = 20.163551632254368, lpf_cutoff = 6.9287846697382305, lpf_stages = 3, leak = 0.23051559709585107
#   rerun one scenario: escvs-sim best.yaml scenarios/sNN.yaml --out DIR
escvs_controller:
  ros__parameters:
    C: [20.5333, 31.6, 14.2308]
    A: [0.16465899080734306, 0.24698725127475826, 0.16149261424600067]
    k: 0.1615910077493232
    omega: 36.87349331952042
    e: 0.0
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z]
    input_scale: [0.0075, 0.0075, 0.013]
    rate_hz: 1000.0
    frame_id: base_link
    channels: [0, 1, 2]
    channel_ratios: [1.0, 1.18, 1.73]
    kp: 20.163551632254368
    lpf_cutoff: 6.9287846697382305
    lpf_stages: 3
    leak: 0.23051559709585107
quadcopter_sim:
  ros__parameters:
    inertia: [0.0075, 0.0075, 0.013]
    k_r: [0.1, 0.1, 0.15]
    euler0: [0.1745, 0.2618, 0.2094]
    euler_desired: [0.0, 0.0, 0.0]
    omega0: [0.0, 0.0, 0.0]
    dt: 0.001
    duration_s: 200.0
