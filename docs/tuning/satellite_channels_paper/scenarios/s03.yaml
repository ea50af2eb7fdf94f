# escvs-tune scenario 3: delay 10.30 ms, noise 0.022 % J0, inertia x[1.213, 1.123, 1.221], wheel_inertia x[1.133, 1.223, 1.168], damping x[0.865, 1.063, 0.873]
satellite_sim:
  ros__parameters:
    inertia:
    - 1.2126430290379626
    - 2.2458360313067853
    - 3.664461088349756
    wheel_inertia:
    - 0.0056651519861704615
    - 0.006116640834101527
    - 0.005840019345418184
    damping:
    - 0.1730415530621353
    - 0.4251099286733475
    - 0.5236795746612122
    duration_s: 200.0
delay_injector:
  ros__parameters:
    delay_s: 0.010304673645049086
noise_injector:
  ros__parameters:
    std: 0.00021464154267170928
    seed: 3
    distribution: uniform
