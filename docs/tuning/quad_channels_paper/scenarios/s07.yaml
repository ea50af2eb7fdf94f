# escvs-tune scenario 7: delay 5.19 ms, noise 0.002 % J0, inertia x[0.733, 0.922, 1.204], k_r x[1.093, 0.953, 1.024]
quadcopter_sim:
  ros__parameters:
    inertia:
    - 0.005500020915415137
    - 0.0069177643051283755
    - 0.01564808242861764
    k_r:
    - 0.10925999187988729
    - 0.09532506137449204
    - 0.1536743875806061
    duration_s: 60.0
delay_injector:
  ros__parameters:
    delay_s: 0.005188153011775806
noise_injector:
  ros__parameters:
    std: 2.536050858021891e-06
    seed: 7
    distribution: uniform
