# escvs-tune scenario 4: delay 19.23 ms, noise 0.047 % J0, inertia x[0.930, 0.988, 1.029], k_r x[0.992, 1.011, 0.851]
quadcopter_sim:
  ros__parameters:
    inertia:
    - 0.00697641984716616
    - 0.00740858262645583
    - 0.013370660621670928
    k_r:
    - 0.09918187291275596
    - 0.10110664129891178
    - 0.12759937086824946
    duration_s: 60.0
delay_injector:
  ros__parameters:
    delay_s: 0.01922713303138285
noise_injector:
  ros__parameters:
    std: 6.733196458054219e-05
    seed: 4
    distribution: uniform
