# escvs-tune scenario 5: delay 15.84 ms, noise 0.077 % J0, inertia x[1.013, 0.835, 1.110], k_r x[0.717, 1.122, 0.743]
quadcopter_sim:
  ros__parameters:
    inertia:
    - 0.007596723820457882
    - 0.006260269176897703
    - 0.014434195256915961
    k_r:
    - 0.0717015403815079
    - 0.11223275331201031
    - 0.11139543465626937
    duration_s: 60.0
delay_injector:
  ros__parameters:
    delay_s: 0.01583892854704407
noise_injector:
  ros__parameters:
    std: 0.00011065214055690684
    seed: 5
    distribution: uniform
