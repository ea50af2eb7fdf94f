# escvs-tune scenario 3: delay 10.30 ms, noise 0.022 % J0, inertia x[1.213, 1.123, 1.221], k_r x[1.133, 1.223, 1.168]
quadcopter_sim:
  ros__parameters:
    inertia:
    - 0.00909482271778472
    - 0.008421885117400444
    - 0.015879331382848944
    k_r:
    - 0.11330303972340923
    - 0.12233281668203054
    - 0.17520058036254552
    duration_s: 60.0
delay_injector:
  ros__parameters:
    delay_s: 0.010304673645049086
noise_injector:
  ros__parameters:
    std: 3.1454143794108105e-05
    seed: 3
    distribution: uniform
