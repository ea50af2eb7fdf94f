# escvs-tune scenario 6: delay 2.67 ms, noise 0.086 % J0, inertia x[0.845, 1.156, 0.892], wheel_inertia x[0.879, 0.823, 1.260], damping x[0.774, 0.723, 0.780]
satellite_sim:
  ros__parameters:
    inertia:
    - 0.8447240054775091
    - 2.31232046704159
    - 2.675837856769616
    wheel_inertia:
    - 0.004396037019551053
    - 0.004117304494878193
    - 0.00629827664008433
    damping:
    - 0.15480525868992415
    - 0.2891244664785929
    - 0.467782502783846
    duration_s: 200.0
delay_injector:
  ros__parameters:
    delay_s: 0.0026716354965364807
noise_injector:
  ros__parameters:
    std: 0.0008394164036924533
    seed: 6
    distribution: uniform
