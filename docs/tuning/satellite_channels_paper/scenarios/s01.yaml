# escvs-tune scenario 1: delay 8.04 ms, noise 0.060 % J0, inertia x[1.076, 1.256, 0.805], wheel_inertia x[1.283, 1.209, 0.957], damping x[0.967, 1.285, 1.217]
satellite_sim:
  ros__parameters:
    inertia:
    - 1.0757437903653042
    - 2.5118574900854496
    - 2.4155548097657262
    wheel_inertia:
    - 0.0064127104015516976
    - 0.006046619904502785
    - 0.004783612787957996
    damping:
    - 0.19339884514195838
    - 0.5139099598014767
    - 0.7300302187772667
    duration_s: 200.0
delay_injector:
  ros__parameters:
    delay_s: 0.008037914969143635
noise_injector:
  ros__parameters:
    std: 0.0005814412664413929
    seed: 1
    distribution: uniform
