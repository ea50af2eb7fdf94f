# Stage 3 start: stage 2's trial 12 (escvs-tune's controller values of that trial over start2.yaml).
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
    - 0.12587414921974505
    - 0.18879612014000638
    - 0.16765095468432567
    - -25.07212475459285
    - -7.551844805600256
    - -9.968435143392337
    k: 7.750698197247915
    omega: 16.83203882710831
    e: 1.3314133848428715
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
    lpf_cutoff: 0.6438222378243542
    lpf_stages: 3
    leak: 3.4831263206548893
    uhat_limit: 3.0
    command_limit:
    - 12.0
    - 24.0
    - 24.0
    - 12.0
    - 24.0
    - 24.0
    gain_ref: 0.030715729796312877
    bounded_ref: 0.02006344496064489
    gain_power: 0.8190138478013624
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
