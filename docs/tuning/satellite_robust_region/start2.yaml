# Stage 2 start: stage 1's trial 1 (escvs-tune's controller values of that trial over start1.yaml).
escvs_controller:
  ros__parameters:
    C:
    - 3.375
    - 3.4167
    - 2.3056
    - -675.0
    - -1366.6667
    - -1383.3333
    A:
    - 0.06838164438456422
    - 0.10256426143593146
    - 0.09107706415510713
    - -13.620533918691699
    - -4.102570457437259
    - -5.415393003817181
    k: 4.121262417548264
    omega: 25.260130849248128
    e: 0.6079952925107288
    h0: 0.0
    uhat0: 0.0
    axes:
    - torque.x
    - torque.y
    - torque.z
    - none
    - none
    - none
    input_scale:
    - 1.0
    - 2.0
    - 3.0
    - -0.005
    - -0.005
    - -0.005
    rate_hz: 1000.0
    frame_id: base_link
    channels:
    - 0
    - 1
    - 2
    - 0
    - 1
    - 2
    channel_ratios:
    - 1.0
    - 1.21
    - 1.4641
    kp: 0.0
    lpf_cutoff: 0.7883432389970921
    lpf_stages: 3
    leak: 1.6875534642407097
    uhat_limit: 3.0
    command_limit:
    - 12.0
    - 24.0
    - 24.0
    - 12.0
    - 24.0
    - 24.0
    gain_ref: 0.1290175626834153
    bounded_ref: 0.05854304130474367
satellite_sim:
  ros__parameters:
    inertia:
    - 1.0
    - 2.0
    - 3.0
    wheel_inertia:
    - 0.005
    - 0.005
    - 0.005
    damping:
    - 0.2
    - 0.4
    - 0.6
    q0:
    - 0.57
    - 0.57
    - 0.57
    - 0.159
    q_desired:
    - 0.0
    - 0.0
    - 0.0
    - 1.0
    omega0:
    - 0.01
    - 0.01
    - 0.01
    wheel_speed0:
    - 0.0
    - 0.0
    - 0.0
    dt: 0.001
    duration_s: 200.0
