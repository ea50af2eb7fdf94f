# Stage 1 start of the satellite_robust region tuning: docs/tuning/satellite_channels_paper/best.yaml
# with the limits of config/satellite_robust.yaml (uhat_limit, command_limit).
escvs_controller:
  ros__parameters:
    C: [3.375, 3.4167, 2.3056, -675.0, -1366.6667, -1383.3333]
    A: [0.033254732739470404, 0.04987810886049677, 0.04429176066812113, -6.623812856673971,
      -1.9951243544198707, -2.633564147834229]
    k: 2.403713745536858
    omega: 20.817535705608247
    e: 1.2931016639271746
    h0: 0.0
    uhat0: 0.0
    axes: [torque.x, torque.y, torque.z, none, none, none]
    input_scale: [1.0, 2.0, 3.0, -0.005, -0.005, -0.005]
    rate_hz: 1000.0
    frame_id: base_link
    channels: [0, 1, 2, 0, 1, 2]
    channel_ratios: [1.0, 1.21, 1.4641]
    kp: 0.0
    lpf_cutoff: 0.4106649936239791
    lpf_stages: 3
    leak: 0.9558029849963409
    uhat_limit: 3.0
    command_limit: [12.0, 24.0, 24.0, 12.0, 24.0, 24.0]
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
