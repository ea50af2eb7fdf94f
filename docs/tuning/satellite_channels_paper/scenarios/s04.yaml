# escvs-tune scenario 4: delay 19.23 ms, noise 0.047 % J0, inertia x[0.930, 0.988, 1.029], wheel_inertia x[0.992, 1.011, 0.851], damping x[1.126, 0.940, 0.851]
satellite_sim:
  ros__parameters:
    inertia:
    - 0.9301893129554881
    - 1.9756220337215549
    - 3.085537066539445
    wheel_inertia:
    - 0.004959093645637798
    - 0.005055332064945589
    - 0.004253312362274982
    damping:
    - 0.22516444897013677
    - 0.3760644769846277
    - 0.5104089086926162
    duration_s: 200.0
delay_injector:
  ros__parameters:
    delay_s: 0.01922713303138285
noise_injector:
  ros__parameters:
    std: 0.0004594700413174691
    seed: 4
    distribution: uniform
