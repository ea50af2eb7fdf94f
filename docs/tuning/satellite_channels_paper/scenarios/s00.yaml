# escvs-tune scenario 0: delay 0.00 ms, noise 0.000 % J0
satellite_sim:
  ros__parameters:
    duration_s: 200.0
delay_injector:
  ros__parameters:
    delay_s: 0.0
noise_injector:
  ros__parameters:
    std: 0.0
    seed: 0
    distribution: uniform
