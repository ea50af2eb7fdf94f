# escvs-tune: trial 194 of study 'escvs-satellite_robust-tail' (sqlite:///DIR/study.db),
#   objective 'tail' = 0.0600426 (quantile 1 over 8 scenarios, 200 s runs),
#   constraints: wheel_speed_peak; from config/satellite_robust.yaml; 200 trials.
#   written by: escvs-tune config/satellite_robust.yaml --out DIR --trials 200 --space docs/tuning/satellite_hpf_space.yaml --max-wheel-speed 600 --jobs 1 --seed 2 --no-progress
#   tuned: k = 0.5641990207368787, omega = 35.27848946316704, A = [0.0017598316582121026, 0.002639536324412201, 0.0023439082560780347, -0.3505304238819403, -0.10558145297648804, -0.1393675179289642], e = 3.3974470063392705, kp = 0.0, lpf_cutoff = 0.3070255395872184, lpf_stages = 2, leak = 0.23065378498931352
#   rerun one scenario: escvs-sim best.yaml scenarios/sNN.yaml --out DIR
escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [0.0017598316582121026, 0.002639536324412201, 0.0023439082560780347, -0.3505304238819403,
      -0.10558145297648804, -0.1393675179289642]
    k: 0.5641990207368787
    omega: 35.27848946316704
    e: 3.3974470063392705
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z, none, none, none]
    input_scale: [1.0, 2.0, 3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    frame_id: base_link
    kp: 0.0
    lpf_stages: 2
    lpf_cutoff: 0.3070255395872184
    leak: 0.23065378498931352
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
