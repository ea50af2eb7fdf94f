# escvs-tune scenario 1: delay 8.04 ms, noise 0.060 % J0, inertia x[1.076, 1.256, 0.805], k_r x[1.283, 1.209, 0.957]
quadcopter_sim:
  ros__parameters:
    inertia:
    - 0.00806807842773978
    - 0.009419465587820435
    - 0.010467404175651479
    k_r:
    - 0.12825420803103396
    - 0.1209323980900557
    - 0.14350838363873988
    duration_s: 60.0
delay_injector:
  ros__parameters:
    delay_s: 0.008037914969143635
noise_injector:
  ros__parameters:
    std: 8.520595302675501e-05
    seed: 1
    distribution: uniform
