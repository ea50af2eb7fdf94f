# escvs-tune scenario 2: delay 14.04 ms, noise 0.041 % J0, inertia x[1.300, 0.776, 0.753], k_r x[0.805, 0.731, 1.124]
quadcopter_sim:
  ros__parameters:
    inertia:
    - 0.009748206387293065
    - 0.005821813607795785
    - 0.009794408532650161
    k_r:
    - 0.08054836179137498
    - 0.07312951572781282
    - 0.1686292758206284
    duration_s: 60.0
delay_injector:
  ros__parameters:
    delay_s: 0.014036444506507775
noise_injector:
  ros__parameters:
    std: 5.842433163339639e-05
    seed: 2
    distribution: uniform
